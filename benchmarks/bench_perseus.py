"""Perseus on the thesis's three PVD conditions: training time and simulated return.

    python benchmarks/bench_perseus.py [--episodes 2000] [--k-sweep] [--quick] [--json]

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

import sys
import time
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout, or by `deixis bench`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from harness import FULL, Budget, cli, row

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


def conditions(budget: Budget, episodes: int, seed: int) -> list[dict]:
    """A row per condition for the training (against the thesis's time) and one for its policy's
    simulated episodes (against sparse sampling's, with both returns)."""
    rows = []
    domain = load_domain("pvd")
    for name, feedback, thesis in CONDITIONS:
        pomdp = compile_pomdp(compile_model(domain, None, feedback))
        policy, seconds = solve(pomdp)
        s = policy.stats
        extra = {"condition": name, "stages": s["stages"], "vectors": s["vectors"], "contexts": s["contexts"]}
        rows.append(
            row(f"perseus training, PVD {name}", 6, "policy solved", [seconds], "the thesis", [thesis], **extra)
        )
        began = time.perf_counter()
        ours = simulate_return(pomdp, policy, episodes, seed)
        ours_s = (time.perf_counter() - began) / episodes
        began = time.perf_counter()
        theirs = simulate_return(pomdp, solver_policy(pomdp, "sparse-sampling", SPARSE, seed), episodes, seed)
        theirs_s = (time.perf_counter() - began) / episodes
        diff, err = paired(ours, theirs)
        rows.append(
            row(
                f"perseus episodes, PVD {name} (the POMDP's own model)",
                6,
                "simulated episode",
                [ours_s],
                "sparse sampling d=2 n=10",
                [theirs_s],
                condition=name,
                episodes=episodes,
                return_mean=ours.mean,
                return_stderr=ours.stderr,
                baseline_return_mean=theirs.mean,
                baseline_return_stderr=theirs.stderr,
                paired_difference=diff,
                paired_stderr=err,
                accuracy=ours.accuracy,
                baseline_accuracy=theirs.accuracy,
                steps=float(ours.steps.mean()),
                baseline_steps=float(theirs.steps.mean()),
            )
        )
    return rows


def table(rows: list[dict]) -> str:
    training = [r for r in rows if r["unit"] == "policy solved"]
    episodes = [r for r in rows if r["unit"] == "simulated episode"]
    lines = [
        "Perseus training time, PVD (default options, seed 0)",
        f"  {'condition':<14}{'ours':>9}{'thesis':>10}{'speed-up':>10}  stages  α-vectors  contexts",
    ]
    for r in training:
        ours, thesis = r["median_s"], r["baseline_median_s"]
        lines.append(
            f"  {r['condition']:<14}{ours:>8.2f}s{thesis:>9.0f}s{thesis / ours:>9.0f}×  {r['stages']:>6}  {r['vectors']:>9}  {r['contexts']:>8}"
        )
    total = sum(r["median_s"] for r in training)
    verdict = "meets" if total <= TARGET_SECONDS else "misses"
    thesis_total = sum(r["baseline_median_s"] for r in training)
    lines += [f"  all three: {total:.2f} s (thesis {thesis_total:.0f} s); target {TARGET_SECONDS:.0f} s: {verdict}", ""]
    if episodes:
        lines.append(f"Simulated discounted return, {episodes[0]['episodes']} episodes (mean ± standard error)")
    lines.append(
        f"  {'condition':<14}{'perseus':>16}{'sparse d2 n10':>16}{'difference':>17}{'ratio':>8}  accuracy  steps"
    )
    for r in episodes:
        ratio = r["return_mean"] / r["baseline_return_mean"]
        verdict = "meets" if ratio >= TARGET_RATIO else "misses"
        lines.append(
            f"  {r['condition']:<14}{r['return_mean']:>9.3f} ± {r['return_stderr']:.3f}"
            f"{r['baseline_return_mean']:>9.3f} ± {r['baseline_return_stderr']:.3f}"
            f"{r['paired_difference']:>+10.3f} ± {r['paired_stderr']:.3f}{ratio:>8.4f}  {r['accuracy']:.3f}/{r['baseline_accuracy']:.3f}"
            f"  {r['steps']:.2f}/{r['baseline_steps']:.2f}  ({verdict} 2 %)"
        )
    return "\n".join(lines)


def results(budget: Budget = FULL, episodes: int | None = None, seed: int = 1, k_sweep: bool = False) -> list[dict]:
    episodes = episodes or int(budget.scaled(2000, 200))
    rows = conditions(budget, episodes, seed)
    if k_sweep:
        sweep(episodes, seed)
    return rows


def sweep(episodes: int, seed: int, solver_seeds=(0, 1, 2)) -> None:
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


def add_arguments(parser) -> None:
    parser.add_argument("--episodes", type=int, default=None, help="simulated episodes (default 2000, quick 200)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the simulated episodes")
    parser.add_argument("--k-sweep", action="store_true", help="also print the return for K = 4, 16, 64, 256")


def main(argv: Sequence[str] | None = None) -> int:
    return cli(__doc__, results, table, argv, add_arguments)


if __name__ == "__main__":
    sys.exit(main())
