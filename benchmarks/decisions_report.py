"""Print the action values behind docs/decisions.md: what the POMDP decides, and why.

    python benchmarks/decisions_report.py

Values are sparse sampling's Q(b, a) at depth 2 with a wide tree (width 2,000) so that
sampling noise is small, and the mean and SD of width-10 values over 50 seeds (what
the robot actually computes each step), planning for the thesis's sensors (every
modality streamed). The first table compares, for a chat's sensors, the exact
expectation the planner takes with sampling at several widths.
"""

from __future__ import annotations

import time

import numpy as np

from dialog.belief import Belief
from dialog.context import StepContext
from dialog.domain import load_domain
from dialog.filter import BeliefFilter
from dialog.model import compile_model
from dialog.pomdp import compile_pomdp
from dialog.sensors import Sensors
from dialog.solver import solver_policy
from dialog.textlang import parse_turn


def values_after(model, turn, width, seed):
    filt = BeliefFilter(model)
    filt.step(parse_turn(turn, model.commands, model.world))
    policy = solver_policy(compile_pomdp(model), "sparse-sampling", {"width": width}, seed)
    return filt.belief, policy.decide(filt.belief, filt.context(0.0)).values


def chat_exact_or_sampled() -> None:
    print("## In a chat: the exact expectation against sampling\n")
    print("A sampled decision counts as right when its action is one of those the exact expectation values best")
    print("(a question about either of two identical glasses is as good as the other).\n")
    print("| domain | turn | exact: action | exact: ms | width | sampled: a best action (50 seeds) | ms |")
    print("|---|---|---|---|---|---|---|")
    cases = [("pvd", None, "the marker"), ("pvd", None, "the glass"), ("fetch", "ambiguous", "the marker")]
    for domain, layout, turn in cases:
        model = compile_model(load_domain(domain), layout=layout)
        sensors = Sensors.chat(model)
        filt = BeliefFilter(model, sensors=sensors)
        filt.step(parse_turn(turn, model.commands, model.world))
        exact = solver_policy(compile_pomdp(model, sensors), "sparse-sampling", {}, 0)
        action, exact_ms = timed(exact, filt)
        label = action.label(model.item_ids)
        values = exact.decide(filt.belief, filt.context(0.0)).values
        top = max(values.values())
        best = {a for a in exact.pomdp.actions if values.get(a.label(model.item_ids), -np.inf) >= top - 1e-9}
        for width in (10, 100, 1000):
            same, spent = 0, []
            for seed in range(50):
                pomdp = compile_pomdp(model, sensors)
                pomdp.__dict__["exact"] = False  # force the sampled tree, for comparison only
                sampled = solver_policy(pomdp, "sparse-sampling", {"width": width}, seed)
                chosen, ms = timed(sampled, filt)
                same += chosen in best
                spent.append(ms)
            print(
                f"| {domain} | {turn} | {label} | {exact_ms:.3f} | {width} | {same / 50:.0%} | {np.median(spent):.3f} |"
            )
    print()


def timed(policy, filt, repeats: int = 20):
    """The policy's decision and its median time in ms."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        decision = policy.decide(filt.belief, filt.context(0.0))
        times.append((time.perf_counter() - start) * 1000)
    return decision.action, float(np.median(times))


def fetch_marker() -> None:
    print("## FETCH, after a bare 'marker'\n")
    print("| layout | action | Q (width 2000) | Q width 10: mean ± SD over 50 seeds | chosen at width 10 |")
    print("|---|---|---|---|---|")
    for layout in ("unambiguous", "ambiguous"):
        model = compile_model(load_domain("fetch"), layout=layout)
        _, wide = values_after(model, "marker", 2000, 0)
        runs = [values_after(model, "marker", 10, seed)[1] for seed in range(50)]
        chosen = [max(r, key=r.get) for r in runs]
        for label in ("wait", "point(marker_1)", "point(marker_2)", "pick(marker_1)"):
            xs = np.array([r[label] for r in runs])
            share = chosen.count(label) / len(chosen)
            print(f"| {layout} | {label} | {wide[label]:.2f} | {xs.mean():.2f} ± {xs.std():.2f} | {share:.0%} |")
    print()


def pvd_point_or_look() -> None:
    print("## PVD with point and look: which question for each item\n")
    print("Belief 0.6 on the item, 0.08 on each other; Pr_l(j|j) is how surely a look at j is read as j.\n")
    print("| item | Pr_l(j\\|j) | Q(point(j)) | Q(look(j)) | asks with |")
    print("|---|---|---|---|---|")
    model = compile_model(
        load_domain("pvd"), feedback=["point", "look"], modalities=["language", "response", "gesture"]
    )
    policy = solver_policy(compile_pomdp(model), "sparse-sampling", {"width": 2000}, 0)
    look = model.feedback["look"].interpretation
    for j, item_id in enumerate(model.item_ids):
        probs = np.full(model.world.n, 0.4 / (model.world.n - 1))
        probs[j] = 0.6
        values = policy.decide(Belief.from_probs(model.item_ids, probs), StepContext()).values
        qp, ql = values[f"point({item_id})"], values[f"look({item_id})"]
        print(f"| {item_id} | {look[j, j]:.3f} | {qp:.2f} | {ql:.2f} | {'point' if qp > ql else 'look'} |")
    print()


def pvd_gap_sweep() -> None:
    print("## Where pointing starts to pay: marker_3 moved towards marker_2\n")
    print("Belief 0.6 on marker_3, 0.08 on each other item; the PVD layout otherwise.\n")
    print(
        "| gap marker_2-marker_3 (cm) | R(point) | Pr_l(j\\|j) | Q(point(marker_3)) | Q(look(marker_3)) | asks with |"
    )
    print("|---|---|---|---|---|---|")
    domain = load_domain("pvd")
    layout = domain.layouts["table"]
    x2 = layout.items["marker_2"][0]
    for gap_cm, point_reward in [(g, -6.0) for g in (10, 5, 3, 2, 1, 0.5)] + [(2, r) for r in (-5.0, -4.0, -3.5)]:
        items = dict(layout.items)
        x, y, z = items["marker_3"]
        items["marker_3"] = (x2 + gap_cm / 100, y, z)
        feedback = {**domain.feedback, "point": {**domain.feedback["point"], "reward": point_reward}}
        update = {"layouts": {"table": layout.model_copy(update={"items": items})}, "feedback": feedback}
        model = compile_model(
            domain.model_copy(update=update), feedback=["point", "look"], modalities=["language", "response", "gesture"]
        )
        policy = solver_policy(compile_pomdp(model), "sparse-sampling", {"width": 2000}, 0)
        j = model.world.index("marker_3")
        probs = np.full(model.world.n, 0.4 / (model.world.n - 1))
        probs[j] = 0.6
        values = policy.decide(Belief.from_probs(model.item_ids, probs), StepContext()).values
        qp, ql = values["point(marker_3)"], values["look(marker_3)"]
        read = model.feedback["look"].interpretation[j, j]
        print(
            f"| {gap_cm:g} | {point_reward:g} | {read:.3f} | {qp:.2f} | {ql:.2f} | {'point' if qp > ql else 'look'} |"
        )
    print()


def pvd_gaze() -> None:
    print("## PVD with highlight, after 'glass': the eye tracker's effect\n")
    print("| modalities | wait | highlight(glass_1) | pick(glass_1) |")
    print("|---|---|---|---|")
    for modalities in (None, ["language", "response", "gesture"]):
        model = compile_model(load_domain("pvd"), feedback=["highlight"], modalities=modalities)
        _, v = values_after(model, "glass", 2000, 0)
        name = "all (with gaze)" if modalities is None else "without gaze"
        print(f"| {name} | {v['wait']:.2f} | {v['highlight(glass_1)']:.2f} | {v['pick(glass_1)']:.2f} |")
    print()


def main() -> None:
    chat_exact_or_sampled()
    fetch_marker()
    pvd_point_or_look()
    pvd_gap_sweep()
    pvd_gaze()


if __name__ == "__main__":
    main()
