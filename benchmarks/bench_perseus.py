"""Perseus on the thesis's three PVD conditions: training time and simulated return.

    python benchmarks/bench_perseus.py [--episodes 2000] [--k-sweep]

Training time of ``perseus`` (default options, seed 0) for no questions (``--feedback none``),
point and look (``point,look``) and highlight, against the thesis's 6 s / 5,191 s / 724 s
(7.3.3); target (issue 3): all three together under 60 s. Then each policy's mean discounted
return under the POMDP's own model (``dialog.evaluate.simulate_return``) against sparse
sampling's (d = 2, n = 10) on the same model, seeds and episodes; target: within 2 % or better.
The difference is paired (common random numbers), so its standard error is the one to read.
``--k-sweep`` also prints the effect of the observations drawn per item, K, on the return
(docs/perseus.md), on PVD highlight and on FETCH (whose point question Perseus does use).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dialog.domain import load_domain
from dialog.evaluate import simulate_return
from dialog.model import compile_model
from dialog.pomdp import compile_pomdp
from dialog.solver import solver_policy

CONDITIONS = (
    ("no questions", [], 6.0),
    ("point, look", ["point", "look"], 5191.0),
    ("highlight", ["highlight"], 724.0),
)
TARGET_SECONDS, TARGET_RATIO = 60.0, 0.98
SPARSE = {"depth": 2, "width": 10}


def solve(pomdp, options=None, seed=0):
    start = time.perf_counter()
    policy = solver_policy(pomdp, "perseus", options or {}, seed)
    return policy, time.perf_counter() - start


def paired(a, b) -> tuple[float, float]:
    """Mean and standard error of the per-episode difference of two runs on the same seeds."""
    d = a.returns - b.returns
    return float(d.mean()), float(d.std(ddof=1) / np.sqrt(len(d)))


def conditions(episodes: int, seed: int) -> None:
    print("Perseus training time, PVD (default options, seed 0)")
    print(f"  {'condition':<14}{'ours':>9}{'thesis':>10}{'speed-up':>10}  stages  α-vectors  contexts")
    solved, total = [], 0.0
    domain = load_domain("pvd")
    for name, feedback, thesis in CONDITIONS:
        pomdp = compile_pomdp(compile_model(domain, None, feedback))
        policy, seconds = solve(pomdp)
        total += seconds
        s = policy.stats
        print(
            f"  {name:<14}{seconds:>8.2f}s{thesis:>9.0f}s{thesis / seconds:>9.0f}×  {s['stages']:>6}  {s['vectors']:>9}  {s['contexts']:>8}"
        )
        solved.append((name, pomdp, policy))
    verdict = "meets" if total <= TARGET_SECONDS else "misses"
    print(
        f"  all three: {total:.2f} s (thesis {sum(c[2] for c in CONDITIONS):.0f} s); target {TARGET_SECONDS:.0f} s: {verdict}"
    )
    print()
    print(f"Simulated discounted return, {episodes} episodes, seed {seed} (mean ± standard error)")
    print(f"  {'condition':<14}{'perseus':>16}{'sparse d2 n10':>16}{'difference':>17}{'ratio':>8}  accuracy  steps")
    for name, pomdp, policy in solved:
        ours = simulate_return(pomdp, policy, episodes, seed)
        theirs = simulate_return(pomdp, solver_policy(pomdp, "sparse-sampling", SPARSE, seed), episodes, seed)
        diff, err = paired(ours, theirs)
        ratio = ours.mean / theirs.mean
        verdict = "meets" if ratio >= TARGET_RATIO else "misses"
        print(
            f"  {name:<14}{ours.mean:>9.3f} ± {ours.stderr:.3f}{theirs.mean:>9.3f} ± {theirs.stderr:.3f}"
            f"{diff:>+10.3f} ± {err:.3f}{ratio:>8.4f}  {ours.accuracy:.3f}/{theirs.accuracy:.3f}"
            f"  {ours.steps.mean():.2f}/{theirs.steps.mean():.2f}  ({verdict} 2 %)"
        )


def k_sweep(episodes: int, seed: int, solver_seeds=(0, 1, 2)) -> None:
    print()
    print(
        f"Effect of K (observations per item and context): mean over solver seeds {solver_seeds},"
        f" {episodes} episodes each (± the spread over solver seeds)"
    )
    models = (("pvd highlight", "pvd", ["highlight"]), ("fetch", "fetch", None))
    for label, name, feedback in models:
        pomdp = compile_pomdp(compile_model(load_domain(name), None, feedback))
        for k in (4, 16, 64, 256):
            runs = [solve(pomdp, {"samples_per_item": k}, s) for s in solver_seeds]
            means = [simulate_return(pomdp, policy, episodes, seed).mean for policy, _ in runs]
            seconds = np.mean([t for _, t in runs])
            observations = np.mean([policy.stats["observations"] for policy, _ in runs])
            print(
                f"  {label:<14} K={k:<4} train {seconds:6.2f} s  return {np.mean(means):7.3f}"
                f" ± {np.std(means):.3f}  observations {observations:.0f}"
            )
        sparse = simulate_return(pomdp, solver_policy(pomdp, "sparse-sampling", SPARSE, seed), episodes, seed)
        print(f"  {label:<14} sparse sampling d=2 n=10: return {sparse.mean:7.3f} ± {sparse.stderr:.3f}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=1, help="seed of the simulated episodes")
    parser.add_argument("--k-sweep", action="store_true", help="also print the return for K = 4, 16, 64, 256")
    args = parser.parse_args(argv)
    conditions(args.episodes, args.seed)
    if args.k_sweep:
        k_sweep(args.episodes, args.seed)


if __name__ == "__main__":
    main()
