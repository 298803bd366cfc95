"""The benchmarks' one harness: timing by repeats, the JSON row, ``--quick`` and ``--json``.

Every ``bench_*.py`` module has ``results(budget) -> list[dict]`` (its rows), ``table(rows) -> str``
(its human-readable table, with ratios against a baseline measured in the same process) and a
``main(argv)`` made by ``cli``. ``deixis bench`` runs the same functions.

A row is one measured cost: ``name``, ``n_items``, ``unit`` (what one unit is: "decision", "belief
update", "simulated trial", ...), ``median_s``, ``min_s`` and ``max_s`` (seconds per unit over the
repeats), ``repeats``, and, where there is one, the ``baseline`` (what it is), ``baseline_median_s``
and ``ratio`` (``median_s / baseline_median_s``: below 1, faster than the baseline). A row of a sweep
(``--plot`` draws them) also has ``vary`` (``items``, ``depth``, ``width``, ``trials`` or ``sims``), ``x`` (its
value) and ``series``. Anything else a benchmark measures (idle fraction, return, accuracy) is an
extra field of its row.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Budget:
    """How long to measure: ``repeats`` timings of about ``seconds`` each. ``quick`` runs every
    benchmark in under a minute in all, with the same rows: fewer and shorter repeats."""

    quick: bool = False

    @property
    def repeats(self) -> int:
        return 3 if self.quick else 7

    @property
    def seconds(self) -> float:
        return 0.03 if self.quick else 0.25

    def scaled(self, full: float, quick: float) -> float:
        """A benchmark's own size (trials, episodes, seconds): ``full``, or ``quick`` when quick."""
        return quick if self.quick else full


FULL = Budget()


def per_unit(run: Callable[[int], object], budget: Budget, warm: int = 1, repeats: int | None = None) -> list[float]:
    """Seconds per unit of ``run(k)`` (which does k units), one figure per repeat; ``k`` is grown
    until one repeat lasts about ``budget.seconds``. ``repeats`` overrides the budget's (a
    baseline that takes seconds a unit)."""
    return interleaved([run], budget, warm, repeats)[0]


def interleaved(
    runs: Sequence[Callable[[int], object]], budget: Budget, warm: int = 1, repeats: int | None = None
) -> list[list[float]]:
    """``per_unit`` for several runs that take turns in every repeat, so that a busy machine slows
    them alike and their ratio holds."""
    sizes = []
    timings: list[list[float]] = [[] for _ in runs]
    for k, run in enumerate(runs):
        if warm:
            run(warm)  # warm up: caches, banks, the first call's imports
        units, elapsed = 1, 0.0
        while True:
            began = time.perf_counter()
            run(units)
            elapsed = time.perf_counter() - began
            if elapsed >= budget.seconds / 4 or units >= 1 << 24:
                break
            units *= 4
        if units == 1 and elapsed >= budget.seconds:  # one unit outlasts a repeat: that call was the first
            timings[k].append(elapsed)
        sizes.append(max(1, round(units * budget.seconds / max(elapsed, 1e-9))))
    for _ in range(repeats or budget.repeats):
        for k, (run, units) in enumerate(zip(runs, sizes, strict=True)):
            if len(timings[k]) >= (repeats or budget.repeats):
                continue
            began = time.perf_counter()
            run(units)
            timings[k].append((time.perf_counter() - began) / units)
    return timings


def calls(function: Callable[[], object]) -> Callable[[int], None]:
    """``function`` as a ``run(k)``: k calls, each one unit."""

    def run(units: int) -> None:
        for _ in range(units):
            function()

    return run


def row(
    name: str,
    n_items: int | None,
    unit: str,
    seconds: Iterable[float],
    baseline: str | None = None,
    baseline_seconds: Iterable[float] | None = None,
    **extra: Any,
) -> dict[str, Any]:
    """One JSON row from the seconds per unit of each repeat (and the baseline's)."""
    values = sorted(float(s) for s in seconds)
    result: dict[str, Any] = {
        "name": name,
        "n_items": n_items,
        "unit": unit,
        "median_s": statistics.median(values),
        "min_s": values[0],
        "max_s": values[-1],
        "repeats": len(values),
    }
    if baseline is not None and baseline_seconds is not None:
        base = statistics.median(float(s) for s in baseline_seconds)
        result.update(baseline=baseline, baseline_median_s=base, ratio=result["median_s"] / base if base else None)
    result.update(extra)
    return result


def ratio_text(ratio: float | None) -> str:
    """A row's ``ratio`` for a table ("—" where the baseline took no time)."""
    return "—" if ratio is None else f"{ratio:.1f}"


def times_as_fast(ratio: float | None) -> str:
    """How many times as fast as its baseline a row is, for a table ("—" where the baseline took no time)."""
    return "—" if not ratio else f"{1 / ratio:.0f}×"


def one_core() -> Callable[[], None]:
    """Pin the process to one CPU; returns a function that restores the old affinity."""
    if not hasattr(os, "sched_getaffinity"):
        return lambda: None
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(before)})
    return lambda: os.sched_setaffinity(0, before)


def cli(
    doc: str | None,
    results: Callable[..., list[dict]],
    table: Callable[[list[dict]], str],
    argv: Sequence[str] | None = None,
    add_arguments: Callable[[argparse.ArgumentParser], None] | None = None,
) -> int:
    """A benchmark's ``main``: ``--quick``, ``--json`` and its own options (passed to ``results``
    as keyword arguments by their names)."""
    parser = argparse.ArgumentParser(description=(doc or "").split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer, shorter repeats (same rows)")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    if add_arguments is not None:
        add_arguments(parser)
    args = vars(parser.parse_args(argv))
    budget = Budget(args.pop("quick"))
    as_json = args.pop("json")
    rows = results(budget, **args)
    print(json.dumps(rows, indent=2) if as_json else table(rows))
    return 0


PANELS = (
    ("items", "items", True),
    ("depth", "tree depth d", False),
    ("width", "width n", True),
    ("trials", "trials in the run", True),
)


def plot(rows: Sequence[dict], path: str) -> None:
    """How each cost grows: one panel per quantity a sweep varies (items, depth, width, trials),
    a line per series, the median with the min-max range; saved to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.8), constrained_layout=True)
    for axis, (vary, label, log_x) in zip(axes, PANELS, strict=True):
        swept = [r for r in rows if r.get("vary") == vary]
        for series in dict.fromkeys(r["series"] for r in swept):
            points = sorted((r for r in swept if r["series"] == series), key=lambda r: r["x"])
            x = [r["x"] for r in points]
            median = [r["median_s"] * 1000 for r in points]
            low = [(r["median_s"] - r["min_s"]) * 1000 for r in points]
            high = [(r["max_s"] - r["median_s"]) * 1000 for r in points]
            axis.errorbar(x, median, yerr=[low, high], marker="o", capsize=3, label=series)
        axis.set_xlabel(label)
        axis.set_ylabel("ms per unit")
        axis.set_yscale("log")
        if log_x:
            axis.set_xscale("log")
        axis.set_title(f"cost against {label}")
        axis.grid(True, which="both", alpha=0.3)
        if swept:
            axis.legend(fontsize=7)
        else:
            axis.text(0.5, 0.5, "not measured", ha="center", va="center", transform=axis.transAxes)
    figure.savefig(path, dpi=110)
    plt.close(figure)
