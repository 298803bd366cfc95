"""Simulated trials per second for FETCH with sparse sampling (d = 2, n = 10), one core and all cores.

    python benchmarks/bench_sim.py [--trials N] [--profile]

Prints, per layout: trials/s on one core (in this process), trials/s on every core (the
local process pool, start-up included), the decisions per trial, and two ratios: all
cores to one core, and one core to what the policy's decisions alone would allow (the
cost of ``decide`` measured in this process on the trials' own beliefs). ``--profile``
adds where one core's time goes. The target is at least 1,000 trials/s on one core.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

from dialog.domain import load_domain
from dialog.sim.runner import RunSpec, default_workers, run_trials, worker_for


class Timed:
    """Wraps a policy: counts and times its decisions."""

    def __init__(self, policy):
        self.policy, self.calls, self.seconds = policy, 0, 0.0

    def decide(self, belief, ctx):
        began = time.perf_counter()
        decision = self.policy.decide(belief, ctx)
        self.seconds += time.perf_counter() - began
        self.calls += 1
        return decision

    def __getattr__(self, name):
        return getattr(self.policy, name)

    def __setattr__(self, name, value):
        if name == "rng":
            setattr(self.policy, name, value)
        else:
            super().__setattr__(name, value)


def one_core(spec: RunSpec, trials: int) -> tuple[float, float, float]:
    """Trials/s in this process, decisions per trial, and seconds per decision."""
    worker = worker_for(spec)
    worker.run(range(50))  # warm up: the planner's observation banks, caches
    timed = Timed(worker.policy)
    worker.runner.policy = worker.policy = timed
    began = time.perf_counter()
    worker.run(range(trials))
    elapsed = time.perf_counter() - began
    worker.runner.policy = worker.policy = timed.policy
    return trials / elapsed, timed.calls / trials, timed.seconds / timed.calls


def all_cores(spec: RunSpec, trials: int, workers: int) -> float:
    began = time.perf_counter()
    run_trials(spec, trials, workers=workers)
    return trials / (time.perf_counter() - began)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=3000)
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args(argv)
    workers = default_workers()
    domain = load_domain("fetch")
    print(f"FETCH, sparse sampling d=2 n=10, {args.trials} trials per measurement, {workers} cores\n")
    print(
        "| layout | 1 core trials/s | all cores trials/s | all/1 | decisions/trial | decide ms | decisions alone trials/s | 1 core / decisions alone |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for layout in ("unambiguous", "ambiguous"):
        spec = RunSpec(domain, layout, seed=0)
        rate, per_trial, per_decision = one_core(spec, args.trials)
        parallel = all_cores(spec, args.trials, workers)
        alone = 1.0 / (per_trial * per_decision)
        print(
            f"| {layout} | {rate:,.0f} | {parallel:,.0f} | {parallel / rate:.2f} | {per_trial:.1f} | "
            f"{1000 * per_decision:.3f} | {alone:,.0f} | {rate / alone:.2f} |"
        )
    if args.profile:
        spec = RunSpec(domain, "ambiguous", seed=0)
        worker = worker_for(spec)
        profiler = cProfile.Profile()
        profiler.runcall(worker.run, range(args.trials))
        print()
        pstats.Stats(profiler).sort_stats("tottime").print_stats(18)


if __name__ == "__main__":
    main()
