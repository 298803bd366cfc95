"""The bridge under load on loopback, bounded in time: 50 clients × 30 gaze rays/s for 5 s (the
benchmark, ``deixis bench bridge``, runs the same for 20 s; its figures are in docs/bridge.md).

Nothing is lost (every ray becomes one observation, in its client's order; every client gets
every belief from its first to its last), the loop keeps its 14 Hz, and memory stays bounded.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_bridge.py"


@pytest.fixture(scope="module")
def bench():
    pytest.importorskip("websockets", reason="the bridge needs websockets (the 'test' extra)")
    spec = importlib.util.spec_from_file_location("bench_bridge", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_fifty_clients_streaming_gaze_lose_nothing_and_the_loop_keeps_its_rate(bench):
    clients, rate, seconds = 50, 30.0, 5.0
    r = bench.measure(clients, rate, seconds, rest_s=1.5)
    each = round(rate * seconds)
    assert (r["sent"], r["received"], r["sources"], r["per_source"]) == (
        clients * each,
        clients * each,
        clients,
        [each],
    )
    assert r["out_of_order"] == 0 and r["missing_steps"] == 0 and r["statuses"] == []
    # the time update at 14 Hz at rest and under load (the domain's rate_hz), and no step more than
    # three periods after the last; under load the rays between a period's steps take steps of their own
    assert r["rest_steps_per_s"] == pytest.approx(14.0, rel=0.03)
    assert r["periods_per_s"] == pytest.approx(14.0, rel=0.03)
    assert r["steps_per_s"] > r["periods_per_s"]
    assert r["max_gap_ms"] < 3 * r["period_ms"]
    # a ray reaches the belief as it arrives, not at the next period's step (half a period on average)
    assert r["latency_mean_ms"] < r["period_ms"] / 4
    # memory: 7,500 rays and 50 connections cost little, and nothing is left queued
    assert r["rss_peak_mb"] - r["rss_before_mb"] < 50 and r["queued_bytes"] == 0
