"""``deixis bench``: the shared harness's rows, the command's --json, --quick and --plot, and every
benchmark module's shape (``results``, ``table``, ``main``)."""

from __future__ import annotations

import importlib
import json
import shutil
import sys
import time
from pathlib import Path

import pytest

from dialog.commands import main

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
REQUIRED = {"name", "n_items", "median_s", "min_s", "max_s", "unit"}


@pytest.fixture
def harness(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    return importlib.import_module("harness")


def test_a_row_is_the_median_min_and_max_per_unit_with_its_ratio_to_the_baseline(harness):
    r = harness.row("x", 6, "decision", [3.0, 1.0, 2.0], "by hand", [4.0, 8.0, 6.0], depth=2)
    assert (r["median_s"], r["min_s"], r["max_s"], r["repeats"]) == (2.0, 1.0, 3.0, 3)
    assert (r["baseline"], r["baseline_median_s"], r["depth"]) == ("by hand", 6.0, 2)
    assert r["ratio"] == pytest.approx(2.0 / 6.0)
    assert "baseline" not in harness.row("y", None, "run", [1.0])
    instant = harness.row("z", 6, "decision", [1.0], "nothing at all", [0.0, 0.0])
    assert instant["ratio"] is None  # JSON's null, not NaN, which JSON has not
    assert harness.times_as_fast(instant["ratio"]) == harness.ratio_text(None) == "—"  # and the tables say so
    assert (harness.times_as_fast(0.02), harness.ratio_text(2.0)) == ("50×", "2.0")


def test_per_unit_divides_each_repeat_by_its_units(harness):
    """A run whose unit sleeps 2 ms: every repeat's figure is about 2 ms, whatever the count."""

    def run(units: int) -> None:
        time.sleep(0.002 * units)

    figures = harness.per_unit(run, harness.Budget(quick=True), warm=1)
    assert len(figures) == harness.Budget(quick=True).repeats
    assert all(0.0019 < f < 0.004 for f in figures), figures


def test_a_unit_longer_than_a_repeat_is_timed_once_not_twice(harness):
    calls = []

    def run(units: int) -> None:
        calls.append(units)
        time.sleep(0.05)

    figures = harness.per_unit(run, harness.Budget(quick=True), warm=0, repeats=1)
    assert calls == [1] and len(figures) == 1 and figures[0] >= 0.05


@pytest.mark.parametrize("name", sorted(p.stem for p in BENCHMARKS.glob("bench_*.py")))
def test_every_benchmark_has_results_a_table_and_a_main(name, monkeypatch):
    from dialog.commands.bench import load

    monkeypatch.syspath_prepend(str(BENCHMARKS))
    module = load(name.removeprefix("bench_"), BENCHMARKS / f"{name}.py")
    assert callable(module.results) and callable(module.table) and callable(module.main)


FAKE = """
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import FULL, Budget, cli, row


def results(budget: Budget = FULL):
    found = [row("a sum", 6, "sum", [0.5, 0.25, 1.0], "twice as slow", [1.0, 2.0, 0.5])]
    found += [row(f"a sum of {n}", n, "sum", [n / 1e6], vary="items", x=n, series="sum") for n in (6, 60)]
    for row_ in found:
        row_["quick"] = budget.quick
    return found


def table(rows):
    return "\\n".join(f"{r['name']}: {r['median_s']}" for r in rows)


def main(argv=None):
    return cli(__doc__, results, table, argv)
"""


@pytest.fixture
def fake_benchmarks(tmp_path, monkeypatch):
    shutil.copy(BENCHMARKS / "harness.py", tmp_path / "harness.py")
    (tmp_path / "bench_fake.py").write_text(FAKE)
    monkeypatch.setattr("dialog.commands.bench.DIRECTORY", tmp_path)
    monkeypatch.delitem(sys.modules, "harness", raising=False)
    monkeypatch.setattr(sys, "path", list(sys.path))
    return tmp_path


def test_bench_json_prints_every_row_of_the_benchmarks_run_as_one_list(fake_benchmarks, capsys):
    assert main(["bench", "--json", "--quick"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == ["a sum", "a sum of 6", "a sum of 60"]
    assert all(REQUIRED <= set(r) and r["benchmark"] == "fake" and r["quick"] for r in rows)
    assert (rows[0]["median_s"], rows[0]["baseline_median_s"], rows[0]["ratio"]) == (0.5, 1.0, 0.5)


def test_bench_prints_each_benchmark_s_table_and_plot_draws_the_sweeps(fake_benchmarks, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    figure = tmp_path / "growth.png"
    assert main(["bench", "fake", "--plot", str(figure)]) == 0
    out = capsys.readouterr().out
    assert "## fake" in out and "a sum of 60: 6e-05" in out
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_an_unknown_benchmark_is_one_line(fake_benchmarks, capsys):
    assert main(["bench", "nothing"]) == 1
    assert "unknown benchmark 'nothing' (known: fake)" in capsys.readouterr().err


def test_a_real_benchmark_s_rows_have_the_fields(capsys):
    """The kitchen's (the quickest): the JSON rows a run of ``deixis bench`` is rendered from."""
    assert main(["bench", "kitchen", "--quick", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 2 and all(REQUIRED | {"baseline", "baseline_median_s", "ratio"} <= set(r) for r in rows)
    assert all(r["n_items"] == 70 and r["min_s"] <= r["median_s"] <= r["max_s"] for r in rows)


@pytest.mark.parametrize("n", [6, 70])
def test_the_batched_belief_updates_are_the_filters(monkeypatch, n):
    """bench belief's batched steps (the lockstep simulator's tables, every trial's belief a row of
    one matrix) give, step after step, the beliefs ``BeliefFilter.step`` gives one trial at a time."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    bench = importlib.import_module("bench_belief")
    import numpy as np

    from dialog.context import Question
    from dialog.filter import BeliefFilter

    model = bench.build_model(n)
    pool = bench.observation_pool(model, np.random.default_rng(1))
    batched = bench.BatchedSteps(model, pool)
    filters = [BeliefFilter(model) for _ in pool]
    for filt in filters:
        filt.asked(Question("point", 0), now=-5.0)
    for _ in range(3):
        beliefs = batched.step(len(pool))
        for k, filt in enumerate(filters):
            filt.step(pool[k], 0.0)
            np.testing.assert_allclose(np.exp(beliefs[k]), filt.belief.probs, rtol=0, atol=1e-12)


def test_the_peer_s_table_says_what_pomcp_s_root_made_of_the_first_decision(monkeypatch):
    """Rows as ``bench_peer.results`` makes them (pomdp_py itself is in the ``bench`` extra)."""
    from dialog.commands.bench import load

    monkeypatch.syspath_prepend(str(BENCHMARKS))
    peer = load("peer", BENCHMARKS / "bench_peer.py")
    common = dict(median_s=0.001, return_mean=-8.0, return_stderr=0.5, questions_per_episode=0.0, episodes=20)
    rows = [
        dict(planner="sparse sampling", settings="d = 2", accuracy=0.95, decisions_per_episode=4.05, **common),
        dict(
            planner="pomdp_py POMCP 100",
            settings="100 simulations",
            accuracy=0.3,
            decisions_per_episode=1.0,
            first_root_pick_value=-6.75,
            first_root_wait_value=-17.7,
            first_root_picks=1.0,
            **common,
        ),
    ]
    text = peer.table(rows)
    assert "| sparse sampling | d = 2 | 1.000 | -8.000 ± 0.500 | 95.0% | 0.00 | 4.05 | 20 |" in text
    assert "- pomdp_py POMCP 100: best pick -6.75, wait -17.70, picks in 100% of fresh trees" in text
    assert "first decision" not in peer.table(rows[:1])
