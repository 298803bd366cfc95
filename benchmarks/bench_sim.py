"""Simulated trials per second for FETCH with sparse sampling (d = 2, n = 10), one core and all cores.

    python benchmarks/bench_sim.py [--trials N] [--profile] [--quick] [--json]

Prints, per person (simple, realistic) and layout: trials/s of the lockstep simulator
(``dialog.sim.lockstep``: blocks of ``BLOCK`` trials as arrays) on one core against the per-trial
runner on the same model and person, taking turns in this process, and the lockstep on every core;
then how the rate grows with the trials in a run (the pool's start-up spread over more trials; runs
of fewer than ``LOCKSTEP_MIN_TRIALS`` go trial by trial) and with the trials of a lockstep block.
``--profile`` adds where one core's time goes in a lockstep block of the realistic person. The
target (issue 14) is at least 10,000 trials/s on one core.
"""

from __future__ import annotations

import cProfile
import pstats
import sys
import time
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout, or by `deixis bench`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import FULL, Budget, cli, row

from dialog.domain import load_domain
from dialog.sim.lockstep import BLOCK, LOCKSTEP_MIN_TRIALS
from dialog.sim.runner import RunSpec, default_workers, run_trials, worker_for


def all_cores(spec: RunSpec, trials: int, workers: int, repeats: int) -> list[float]:
    """Seconds per trial of ``run_trials`` on every core (the process pool's start-up included)."""
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        run_trials(spec, trials, workers=workers)
        times.append((time.perf_counter() - began) / trials)
    return times


SWEEP = (10, 100, 1000)
BLOCKS = (64, 256, 1024, 4096, BLOCK)  # trials in one lockstep block


def lockstep_vs_runner(spec: RunSpec, block: int, trials: int, repeats: int) -> tuple[list[float], list[float]]:
    """Seconds per trial of the lockstep simulator (one block of ``block`` trials a repeat) and of
    the per-trial runner (``trials`` a repeat) on the same model and person, taking turns."""
    worker = worker_for(spec)
    lockstep = worker.lockstep
    assert lockstep is not None, f"the {spec.person} person's FETCH trials run in lockstep"
    lockstep.run(0, min(block, 256), spec.seed)  # warm up
    fast, slow = [], []
    for r in range(repeats):
        began = time.perf_counter()
        lockstep.run(r * block, (r + 1) * block, spec.seed)
        fast.append((time.perf_counter() - began) / block)
        worker.lockstep = None
        began = time.perf_counter()
        worker.run(range(r * trials, (r + 1) * trials))
        slow.append((time.perf_counter() - began) / trials)
        worker.lockstep = lockstep
    return fast, slow


def block_sweep(spec: RunSpec, sizes: Sequence[int], repeats: int) -> list[list[float]]:
    """Seconds per trial of one lockstep block of each size (one core)."""
    lockstep = worker_for(spec).lockstep
    assert lockstep is not None
    out = []
    for size in sizes:
        times = []
        for r in range(repeats):
            began = time.perf_counter()
            lockstep.run(r * size, (r + 1) * size, spec.seed)
            times.append((time.perf_counter() - began) / size)
        out.append(times)
    return out


def results(budget: Budget = FULL, trials: int | None = None, profile: bool = False) -> list[dict]:
    trials = trials or int(budget.scaled(3000, 300))
    workers = default_workers()
    domain = load_domain("fetch")
    rows = []
    block = int(budget.scaled(BLOCK, 4096))
    for person in ("simple", "realistic"):
        for layout in ("unambiguous", "ambiguous"):
            spec = RunSpec(domain, layout, seed=0, person=person)
            fast, slow = lockstep_vs_runner(spec, block, max(1, trials // 3), 3 if not budget.quick else 1)
            label = f"FETCH {layout}, sparse sampling d=2 n=10, {person} person"
            rows.append(
                row(
                    f"simulated trials, 1 core, lockstep blocks of {block:,}, {label}",
                    6,
                    "simulated trial",
                    fast,
                    "the per-trial runner, 1 core",
                    slow,
                    layout=layout,
                    cores=1,
                    person=person,
                    engine="lockstep",
                    block=block,
                )
            )
            parallel = all_cores(spec, workers * BLOCK, workers, 1 if budget.quick else 2)
            rows.append(
                row(
                    f"simulated trials, {workers} cores, lockstep, {workers * BLOCK:,} trials, {label}",
                    6,
                    "simulated trial",
                    parallel,
                    f"lockstep, 1 core, blocks of {block:,}",
                    fast,
                    layout=layout,
                    cores=workers,
                    person=person,
                    engine="lockstep",
                )
            )
    realistic = RunSpec(domain, "ambiguous", seed=0, person="realistic")
    for count in SWEEP:
        times = all_cores(realistic, count, workers, 1 if budget.quick else 2)
        rows.append(
            row(
                f"simulated trials, {workers} cores, FETCH ambiguous, {count} trials (start-up included)",
                6,
                "simulated trial",
                times,
                vary="trials",
                x=count,
                series=f"simulated trial, {workers} cores",
                layout="ambiguous",
                cores=workers,
                person="realistic",
                engine="lockstep" if count >= LOCKSTEP_MIN_TRIALS else "per-trial",
            )
        )
    sizes = BLOCKS if not budget.quick else (64, 1024, 4096)
    for size, times in zip(sizes, block_sweep(realistic, sizes, 1 if budget.quick else 2), strict=True):
        rows.append(
            row(
                f"simulated trials, 1 core, FETCH ambiguous, lockstep block of {size:,} trials",
                6,
                "simulated trial",
                times,
                vary="trials",
                x=size,
                series="lockstep block, 1 core",
                layout="ambiguous",
                cores=1,
                person="realistic",
                engine="lockstep",
            )
        )
    if profile:
        lockstep = worker_for(realistic).lockstep
        assert lockstep is not None
        profiler = cProfile.Profile()
        profiler.runcall(lockstep.run, 0, block, realistic.seed)
        pstats.Stats(profiler).sort_stats("tottime").print_stats(18)
    return rows


def table(rows: list[dict]) -> str:
    lines = [
        "| person, layout | lockstep 1 core trials/s | per-trial runner 1 core trials/s | lockstep / runner | lockstep all cores trials/s | all/1 |",
        "|---|---|---|---|---|---|",
    ]
    fast = [r for r in rows if r.get("engine") == "lockstep" and r.get("cores") == 1 and "vary" not in r]
    for one in fast:
        parallel = next(
            r
            for r in rows
            if r.get("engine") == "lockstep"
            and (r["person"], r["layout"]) == (one["person"], one["layout"])
            and r["cores"] != 1
            and "vary" not in r
        )
        lines.append(
            f"| {one['person']}, {one['layout']} | {1 / one['median_s']:,.0f} | {1 / one['baseline_median_s']:,.0f} | "
            f"×{one['baseline_median_s'] / one['median_s']:.1f} | {1 / parallel['median_s']:,.0f} | "
            f"{one['median_s'] / parallel['median_s']:.2f} |"
        )
    lines += [
        "",
        "| trials in the run (all cores, start-up included, realistic person) | engine | trials/s |",
        "|---|---|---|",
    ]
    lines += [
        f"| {r['x']:,} | {r['engine']} | {1 / r['median_s']:,.0f} |"
        for r in rows
        if r.get("vary") == "trials" and r["cores"] != 1
    ]
    lines += ["", "| trials in a lockstep block (1 core, realistic person) | trials/s |", "|---|---|"]
    lines += [
        f"| {r['x']:,} | {1 / r['median_s']:,.0f} |" for r in rows if r.get("vary") == "trials" and r["cores"] == 1
    ]
    return "\n".join(lines)


def add_arguments(parser) -> None:
    parser.add_argument("--trials", type=int, default=None, help="trials per measurement (default 3000, quick 300)")
    parser.add_argument("--profile", action="store_true", help="also print where one core's time goes")


def main(argv: Sequence[str] | None = None) -> int:
    return cli(__doc__, results, table, argv, add_arguments)


if __name__ == "__main__":
    sys.exit(main())
