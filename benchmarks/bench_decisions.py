"""Decision time of sparse sampling (d = 2, n = 10 and d = 3) on the 6-item domains and on
200 items, against a baseline run in the same process: the same tree expanded node by
node (plain recursion, one belief at a time), which is what the level-vectorised
planner replaces.

    python benchmarks/bench_decisions.py

Targets (issue 3): at most 0.1 ms per decision at d = 2 on 6 items, 10 ms on 200 items,
and 5 ms at d = 3 on 6 items.
"""

from __future__ import annotations

import time

import numpy as np

from dialog.belief import Belief
from dialog.context import BatchContext
from dialog.domain import load_domain, parse_domain
from dialog.filter import BeliefFilter
from dialog.model import compile_model
from dialog.pomdp import compile_pomdp
from dialog.solver import solver_policy
from dialog.textlang import parse_turn
from plugins.solvers.sparse_sampling import sample_items


def recursive_value(pomdp, probs, batch, depth, width, rng) -> np.ndarray:
    """Q(b, a) by plain recursion: the baseline."""
    q = pomdp.rewards(probs[None, :])[0]
    if depth <= 1:
        return q
    for a_index, child in zip(pomdp.nonterminal, range(len(pomdp.nonterminal)), strict=True):
        children = pomdp.child_contexts(batch, width)
        total = 0.0
        for k in range(width):
            row = child * width + k
            ctx = BatchContext(
                pomdp.kinds, children.kind[row : row + 1], children.item[row : row + 1], children.since[row : row + 1]
            )
            item = sample_items(probs[None, :], 1, rng)
            posterior = probs * pomdp.sample_likelihoods(item, ctx, rng)[0]
            posterior = posterior / posterior.sum() if posterior.sum() > 0 else probs
            total += recursive_value(pomdp, posterior, ctx, depth - 1, width, rng).max()
        q[a_index] += pomdp.discount * total / width
    return q


def synthetic_domain(n: int) -> str:
    kinds = ["bowl", "cup", "spoon", "marker", "glass", "plate", "knife", "fork", "duck", "box"]
    colours = ["red", "green", "blue", "black", "white", "yellow", "silver", "clear", "pink", "brown"]
    items, positions = [], []
    for i in range(n):
        kind, colour = kinds[i % len(kinds)], colours[(i // len(kinds)) % len(colours)]
        items.append(f"  - {{id: item_{i}, words: [{kind}, {colour}], attributes: {{colour: {colour}, type: {kind}}}}}")
        positions.append(f"      item_{i}: [{(i % 20) * 0.1 - 1.0:.2f}, {0.4 + (i // 20) * 0.1:.2f}, 0.0]")
    return "\n".join(
        [
            "name: synthetic",
            "items:",
            *items,
            "layouts:",
            "  table:",
            "    items:",
            *positions,
            "    person: {head: [0, 3, 0.9], hand: [0.2, 2.5, 0.5]}",
            "    robot: {face: [0, 0, 0.9]}",
            "modalities:",
            "  language: {model: unigram}",
            "  response: {model: pvd}",
            "  gesture: {sigma: 0.06, p_g: 0.3}",
            "  gaze: {sigma: 0.02, p_g: 0.8}",
            "feedback:",
            "  highlight: {}",
            "  point: {}",
        ]
    )


def time_per_call(function, minimum_s: float = 0.5) -> float:
    function()
    calls, started = 0, time.perf_counter()
    while time.perf_counter() - started < minimum_s:
        function()
        calls += 1
    return (time.perf_counter() - started) / calls


def main(argv=None) -> None:
    cases = [
        ("fetch (6 items, point)", compile_model(load_domain("fetch"), layout="ambiguous"), "marker", 2),
        ("pvd (6 items, highlight)", compile_model(load_domain("pvd")), "glass", 2),
        ("pvd (6 items, point+look)", compile_model(load_domain("pvd"), feedback=["point", "look"]), "glass", 2),
        ("synthetic (200 items)", compile_model(parse_domain(synthetic_domain(200))), "bowl", 2),
        ("pvd (6 items, highlight)", compile_model(load_domain("pvd")), "glass", 3),
        ("pvd (6 items, point+look)", compile_model(load_domain("pvd"), feedback=["point", "look"]), "glass", 3),
    ]
    print("| domain | depth | vectorised (ms) | recursive baseline (ms) | speed-up | target (ms) |")
    print("|---|---|---|---|---|---|")
    for label, model, turn, depth in cases:
        pomdp = compile_pomdp(model)
        filt = BeliefFilter(model)
        filt.step(parse_turn(turn, model.commands, model.world))
        belief: Belief = filt.belief
        ctx = filt.context(0.0)
        policy = solver_policy(pomdp, "sparse-sampling", {"depth": depth, "width": 10}, 0)
        fast = time_per_call(lambda policy=policy, belief=belief, ctx=ctx: policy.decide(belief, ctx))
        rng = np.random.default_rng(0)
        batch = BatchContext.repeat(ctx, 1, pomdp.kinds)
        slow = time_per_call(
            lambda pomdp=pomdp, belief=belief, batch=batch, depth=depth, rng=rng: recursive_value(
                pomdp, belief.probs, batch, depth, 10, rng
            ),
            minimum_s=1.0,
        )
        target = {2: 10.0 if model.world.n > 6 else 0.1, 3: 5.0}[depth]
        print(f"| {label} | {depth} | {fast * 1000:.3f} | {slow * 1000:.2f} | {slow / fast:.0f}× | {target:g} |")


if __name__ == "__main__":
    main()
