"""Decision time of sparse sampling on the 6-item domains and on 200 items, for the thesis's
streamed sensors (every modality sampled, width n) and for a chat's exact expectation (only the
answer to a question expected: yes, no or nothing), against a baseline run in the same process:
the same tree expanded node by node (plain recursion, one belief at a time), which is what the
level-vectorised planner replaces.

    python benchmarks/bench_decisions.py [--quick] [--json]

Then how a decision's cost grows with the items (a synthetic table of 6 to 200), the depth (PVD,
highlight) and the width (PVD, streamed), for ``--plot``. Targets (issue 14): at most 20 µs per
decision at d = 2 on 6 items, 2 ms on 200 items; 5 ms at d = 3 on 6 items (issue 3).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout, or by `deixis bench`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from harness import FULL, Budget, calls, cli, per_unit, row, times_as_fast

from dialog.belief import Belief
from dialog.context import BatchContext
from dialog.domain import load_domain, parse_domain
from dialog.filter import BeliefFilter
from dialog.model import DialogModel, compile_model
from dialog.pomdp import Pomdp, compile_pomdp
from dialog.sampling import sample_items
from dialog.sensors import Sensors
from dialog.solver import solver_policy
from dialog.textlang import parse_turn


def recursive_value(pomdp: Pomdp, probs, batch, depth, width, rng) -> np.ndarray:
    """Q(b, a) by plain recursion over sampled observations: the baseline of a streamed tree."""
    q = pomdp.rewards(probs[None, :])[0]
    if depth <= 1:
        return q
    for a_index, child in zip(pomdp.expanded, range(len(pomdp.expanded)), strict=True):
        children = pomdp.child_contexts(batch, width)
        total = 0.0
        for k in range(width):
            ctx = children.take(np.array([child * width + k]))
            item = sample_items(probs[None, :], 1, rng)
            posterior = probs * pomdp.sample_likelihoods(item, ctx, rng)[0]
            posterior = posterior / posterior.sum() if posterior.sum() > 0 else probs
            total += recursive_value(pomdp, posterior, ctx, depth - 1, width, rng).max()
        q[a_index] += pomdp.discount * total / width
    return q


def recursive_exact(pomdp: Pomdp, probs, batch, depth) -> np.ndarray:
    """Q(b, a) by plain recursion over every listed outcome: the baseline of an exact tree."""
    q = pomdp.rewards(probs[None, :])[0]
    if not pomdp.waiting_pays:
        q[0] = -np.inf
    if depth <= 1:
        return q
    posterior, weights, children = pomdp.enumerate_children(probs[None, :], batch)
    outcomes = weights.shape[1]
    for child, a_index in enumerate(pomdp.expanded):
        total = 0.0
        for k in range(outcomes):
            r = child * outcomes + k
            total += (
                weights[child, k] * recursive_exact(pomdp, posterior[r], children.take(np.array([r])), depth - 1).max()
            )
        q[a_index] += pomdp.discount * total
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


class Case:
    """A decision to time: a model after a turn, planned for streamed sensors or for a chat."""

    def __init__(self, label: str, model: DialogModel, turn: str, depth: int, chat: bool, width: int = 10):
        self.label, self.model, self.depth, self.chat, self.width = label, model, depth, chat, width
        self.pomdp = compile_pomdp(model, Sensors.chat(model) if chat else None)
        filt = BeliefFilter(model)
        filt.step(parse_turn(turn, model.commands, model.world))
        self.belief: Belief = filt.belief
        self.ctx = filt.context(0.0)
        self.policy = solver_policy(self.pomdp, "sparse-sampling", {"depth": depth, "width": width}, 0)

    @property
    def sensors(self) -> str:
        return "chat (exact)" if self.chat else f"streamed (n = {self.width})"

    def decide(self) -> None:
        self.policy.decide(self.belief, self.ctx)

    def baseline(self):
        batch = BatchContext.repeat(self.ctx, 1, self.pomdp.kinds)
        if self.chat:
            return lambda: recursive_exact(self.pomdp, self.belief.probs, batch, self.depth)
        rng = np.random.default_rng(0)
        return lambda: recursive_value(self.pomdp, self.belief.probs, batch, self.depth, self.width, rng)


def target_s(case: Case) -> float:
    if case.depth == 3:
        return 5e-3
    return 20e-6 if case.model.world.n <= 6 else 2e-3


def cases() -> list[Case]:
    fetch = compile_model(load_domain("fetch"), layout="ambiguous")
    pvd = compile_model(load_domain("pvd"))
    pvd_point_look = compile_model(load_domain("pvd"), feedback=["point", "look"])
    synthetic = compile_model(parse_domain(synthetic_domain(200)))
    listed = []
    for chat in (False, True):
        listed += [
            Case("fetch (6 items, point)", fetch, "marker", 2, chat),
            Case("pvd (6 items, highlight)", pvd, "glass", 2, chat),
            Case("pvd (6 items, point+look)", pvd_point_look, "glass", 2, chat),
            Case("synthetic (200 items)", synthetic, "bowl", 2, chat),
            Case("pvd (6 items, highlight)", pvd, "glass", 3, chat),
            Case("pvd (6 items, point+look)", pvd_point_look, "glass", 3, chat),
        ]
    return listed


def sweeps() -> list[tuple[str, int, Case]]:
    """(what varies, its value, the case): the items, the depth and the width."""
    pvd = compile_model(load_domain("pvd"))
    found = []
    for n in (6, 12, 25, 50, 100, 200):
        model = compile_model(parse_domain(synthetic_domain(n)))
        found += [("items", n, Case(f"synthetic ({n} items)", model, "bowl", 2, chat)) for chat in (False, True)]
    for depth in (1, 2, 3):
        found.append(("depth", depth, Case("pvd (6 items, highlight)", pvd, "glass", depth, False)))
    for depth in (1, 2, 3, 4):
        found.append(("depth", depth, Case("pvd (6 items, highlight)", pvd, "glass", depth, True)))
    for width in (5, 10, 20, 50, 100, 200):
        found.append(("width", width, Case("pvd (6 items, highlight)", pvd, "glass", 2, False, width)))
    return found


def results(budget: Budget = FULL) -> list[dict]:
    rows = []
    for case in cases():
        ours = per_unit(calls(case.decide), budget, warm=20)
        slow = per_unit(calls(case.baseline()), budget, warm=0, repeats=1 if budget.quick else 3)
        name = f"sparse sampling d={case.depth}, {case.label}, {case.sensors}"
        rows.append(
            row(
                name,
                case.model.world.n,
                "decision",
                ours,
                "the same tree node by node",
                slow,
                domain=case.label,
                depth=case.depth,
                sensors=case.sensors,
                target_s=target_s(case),
            )
        )
    for vary, x, case in sweeps():
        ours = per_unit(calls(case.decide), budget, warm=5)
        series = f"decision, {case.sensors}" if vary != "width" else "decision, streamed"
        name = f"sparse sampling d={case.depth}, {case.label}, {case.sensors}"
        rows.append(row(name, case.model.world.n, "decision", ours, vary=vary, x=x, series=series, depth=case.depth))
    return rows


def table(rows: list[dict]) -> str:
    lines = [
        "| domain | depth | sensors | vectorised (ms) | recursive baseline (ms) | speed-up | target (ms) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "vary" in r:
            continue
        lines.append(
            f"| {r['domain']} | {r['depth']} | {r['sensors']} | {r['median_s'] * 1000:.3f} | "
            f"{r['baseline_median_s'] * 1000:.2f} | {times_as_fast(r['ratio'])} | {r['target_s'] * 1000:g} |"
        )
    lines += ["", "How a decision's cost grows (ms):", "", "| varies | value | sensors | ms |", "|---|---|---|---|"]
    for r in rows:
        if "vary" in r:
            lines.append(
                f"| {r['vary']} | {r['x']} | {r['series'].removeprefix('decision, ')} | {r['median_s'] * 1000:.3f} |"
            )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    return cli(__doc__, results, table, argv)


if __name__ == "__main__":
    sys.exit(main())
