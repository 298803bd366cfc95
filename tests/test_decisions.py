"""What the MSF-POMDP decides: the thesis's examples and every solver on a hand-solvable domain."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dialog.actions import Action
from dialog.belief import Belief
from dialog.context import Question, StepContext
from dialog.domain import load_domain
from dialog.errors import UserError
from dialog.model import compile_model
from dialog.pomdp import compile_pomdp
from dialog.script import run_script
from dialog.solver import solver_policy

ROOT = Path(__file__).resolve().parent.parent


def actions(model, turns, policy="sparse-sampling", **options):
    policy = solver_policy(compile_pomdp(model), policy, options, seed=0)
    return [r.action.label(model.item_ids) for r in run_script(model, turns, policy)]


# The PVD table with an eye tracker expects gaze (p_e = 0.8, sigma = 0.02): waiting for it is
# worth more than a question, so the figure-4.1 dialogue is shown without the gaze modality.
NO_GAZE = ["language", "response", "gesture"]


def test_implicature_after_no_picks_the_other_glass():
    model = compile_model(load_domain("pvd"), feedback=["highlight"], modalities=NO_GAZE)
    first, second = actions(model, ["glass", "no"])
    assert first in {"highlight(glass_1)", "highlight(glass_2)"}
    other = "glass_2" if first.endswith("glass_1)") else "glass_1"
    assert second == f"pick({other})"


def test_two_noes_about_markers_end_in_a_pick_of_the_third():
    model = compile_model(load_domain("pvd"), feedback=["highlight"], modalities=NO_GAZE)
    first, second, third = actions(model, ["marker", "no", "no"])
    asked = {first, second}
    assert all(a.startswith("highlight(marker_") for a in asked) and len(asked) == 2
    remaining = {"marker_1", "marker_2", "marker_3"} - {a[len("highlight(") : -1] for a in asked}
    assert third == f"pick({remaining.pop()})"


def test_with_gaze_expected_the_robot_waits_for_it_rather_than_ask():
    model = compile_model(load_domain("pvd"), feedback=["highlight"])
    policy = solver_policy(compile_pomdp(model), "sparse-sampling", {"width": 200}, seed=0)
    result = next(run_script(model, ["glass"], policy))
    assert result.action == Action("wait")
    # wait: -1 + 0.99 (0.8 * 10 + ...) against highlight: -2 + 0.99 (0.6 * 10 + ...), docs/model.md §3.3-3.4
    assert result.values["wait"] > result.values["highlight(glass_1)"] + 1.0


def test_an_unambiguous_request_with_an_exact_point_is_picked_at_once():
    model = compile_model(load_domain("pvd"))
    assert actions(model, ["duck /point duck"]) == ["pick(duck)"]


def test_waiting_is_worth_more_the_more_the_person_is_expected_to_point():
    """A wait is worth what the next observation may reveal (FETCH, unambiguous layout).

    The depth-2 leaf is the best immediate reward, so a wait gains only when one more
    observation can make a pick worthwhile: a gesture can (items 45 cm apart, sigma 0.15),
    a one-word utterance after "marker" cannot. So p_g moves the wait's value, p_l does not.
    """
    values = {}
    for p_g in (0.9, 0.1):
        domain = load_domain("fetch")
        modalities = dict(domain.modalities)
        modalities["gesture"] = {**modalities["gesture"], "p_g": p_g}
        model = compile_model(domain.model_copy(update={"modalities": modalities}), layout="unambiguous")
        policy = solver_policy(compile_pomdp(model), "sparse-sampling", {"width": 400}, seed=1)
        values[p_g] = next(run_script(model, ["marker"], policy)).values["wait"]
    assert values[0.9] > values[0.1] + 3.0


# Two items no modality but the response can tell apart; a highlight question always gets
# an answer (p_r = 1) that is right with p_rc.
HAND = """
name: hand
items:
  - {id: a, words: [cup]}
  - {id: b, words: [cup]}
layouts:
  t:
    items: {a: [-0.1, 0.5, 0], b: [0.1, 0.5, 0]}
    person: {head: [0, 2, 1], hand: [0, 1.5, 0.5]}
    robot: {face: [0, 0, 0.5]}
modalities:
  response: {model: pvd, p_r: 1.0, p_rc: P_RC}
feedback:
  highlight: {reward: -2}
  point: {reward: -6}
actions:
  wait: {reward: -1}
  pick: {reward_correct: 10, reward_wrong: -12.5}
discount: 0.99
"""


def hand_model(p_rc):
    from dialog.domain import parse_domain

    return compile_model(parse_domain(HAND.replace("P_RC", str(p_rc))))


def decide(model, solver, probs, **options):
    policy = solver_policy(compile_pomdp(model), solver, options, seed=0)
    return policy.decide(Belief.from_probs(model.item_ids, probs), StepContext())


def test_sparse_sampling_values_derived_by_hand():
    model = hand_model(0.9)
    decision = decide(model, "sparse-sampling", [0.5, 0.5], depth=2, width=10)
    v = decision.values
    # pick: 0.5 * 10 + 0.5 * -12.5
    assert v["pick(a)"] == pytest.approx(-1.25)
    # wait: no question pending, so the answer carries nothing: -1 + 0.99 * max(-1.25, -1, -2, -6)
    assert v["wait"] == pytest.approx(-1 - 0.99)
    # highlight: yes and no are each 0.5 likely and leave (0.9, 0.1) or (0.1, 0.9),
    # whose best is a pick worth 0.9 * 10 - 0.1 * 12.5 = 7.75, whatever the samples
    assert v["highlight(a)"] == pytest.approx(-2 + 0.99 * 7.75)
    assert v["point(a)"] == pytest.approx(-6 + 0.99 * 7.75)
    assert decision.action.kind == "highlight"
    # depth 1 sees only immediate rewards: waiting (-1) is best
    assert decide(model, "sparse-sampling", [0.5, 0.5], depth=1).action == Action("wait")


def test_qmdp_values_derived_by_hand():
    model = hand_model(0.9)
    v = decide(model, "qmdp", [0.5, 0.5]).values
    assert v["wait"] == pytest.approx(-1 + 0.99 * 10)
    assert v["highlight(a)"] == pytest.approx(-2 + 0.99 * 10)
    assert v["pick(a)"] == pytest.approx(-1.25)
    assert decide(model, "qmdp", [0.5, 0.5]).action == Action("wait")
    # pick(a) = 0.99 * 10 - 0.01 * 12.5 = 9.775 > wait = 8.9
    assert decide(model, "qmdp", [0.99, 0.01]).action == Action("pick", 0)


def test_baselines_follow_their_thresholds():
    model = hand_model(0.9)
    assert decide(model, "no-feedback", [0.6, 0.4]).action == Action("wait")
    assert decide(model, "no-feedback", [0.3, 0.7]).action == Action("pick", 1)
    # always-ask uses the cheapest enabled kind (highlight, -2) until 0.95
    assert decide(model, "always-ask", [0.8, 0.2]).action == Action("highlight", 0)
    assert decide(model, "always-ask", [0.96, 0.04]).action == Action("pick", 0)
    assert decide(model, "no-feedback", [0.6, 0.4], threshold=0.55).action == Action("pick", 0)


def test_a_no_answers_the_question_just_asked():
    """A turn opens the trial, the robot asks about the likelier item, and "no" answers that question."""
    from dialog.domain import parse_domain

    # p_r < 1: with p_r = 1 a turn without yes or no (the first) would be impossible
    text = (
        HAND.replace("P_RC", "0.999").replace("p_r: 1.0", "p_r: 0.6").replace("words: [cup]}", "words: [cup, red]}", 1)
    )
    text = text.replace("words: [cup]}", "words: [cup, blue]}").replace(
        "modalities:\n", "modalities:\n  language: {}\n"
    )
    model = compile_model(parse_domain(text))
    policy = solver_policy(compile_pomdp(model), "always-ask", {}, seed=0)
    results = list(run_script(model, ["red", "no"], policy))
    # unigram (eq. 4.5, α = 0.2, three words, two per item): p(red | a) = 1.2 / 2.6, p(red | b) = 0.2 / 2.6
    assert results[0].belief.probs == pytest.approx([6 / 7, 1 / 7])
    assert results[0].action == Action("highlight", 0)
    # "no" to a question about a: Pr(no | a) = p_r (1 - p_rc), Pr(no | b) = p_r p_rc (eq. 7.7, 7.8); p_r cancels
    assert results[1].belief.probs[1] == pytest.approx((0.999 / 7) / (0.999 / 7 + 6 * 0.001 / 7))
    assert results[1].action == Action("pick", 1)


def test_the_pending_question_shapes_the_response_likelihood():
    model = hand_model(0.9)
    from dialog.filter import BeliefFilter
    from dialog.observation import speech

    filt = BeliefFilter(model)
    filt.asked(Question("highlight", 1), now=0.0)
    filt.step([speech(["yes"])], now=1.0)
    np.testing.assert_allclose(filt.belief.probs, [0.1, 0.9])


def test_a_planner_budget_that_cannot_fit_is_refused_at_validation_with_its_estimate(tmp_path, capsys):
    from dialog.commands import main
    from plugins.solvers.sparse_sampling import BYTES_PER_BELIEF_ROW, tree_bytes

    text = (
        (ROOT / "domains" / "pvd.yaml")
        .read_text()
        .replace(
            "policy: {name: sparse-sampling, depth: 2, width: 10}",
            "policy: {name: sparse-sampling, depth: 6, width: 100000}",
        )
    )
    path = tmp_path / "deep.yaml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 1
    err = capsys.readouterr().out
    assert "policy.width: a depth-6 tree over 6 items, 7 actions and 100,000 observations" in err
    # the estimate: the rows of levels 1..5, each of 6 beliefs of BYTES_PER_BELIEF_ROW bytes per item
    need = sum((7 * 100_000) ** level for level in range(1, 6)) * 6 * BYTES_PER_BELIEF_ROW
    assert tree_bytes(6, 7, 100_000, 6) == need and "TiB per decision, over memory_mb 1,024" in err


def test_a_tree_that_grows_past_the_budget_with_feedback_from_the_command_line_is_refused(capsys):
    from dialog.commands import main

    assert main(["script", "pvd", "--feedback", "point,look,highlight,speak", "--policy", "sparse-sampling", "x"]) == 0
    capsys.readouterr()
    # with a budget too small for the tree the command line asks for, the policy is refused
    from dialog.sensors import Sensors

    model = compile_model(load_domain("pvd"), feedback=["point", "look", "highlight", "speak"])
    with pytest.raises(UserError, match="over memory_mb 1"):
        solver_policy(compile_pomdp(model, Sensors.streaming(model)), "sparse-sampling", {"depth": 3, "memory_mb": 1})


def test_tied_questions_ask_about_the_likelier_item_and_the_lockstep_chooses_alike():
    """best_index by hand: point at item 0 and at item 1 are worth the same; the belief favours 1."""
    from dialog.sim.lockstep import likeliest_tied
    from dialog.solver import best_index

    n = 3
    ask = [Action("point", i) for i in range(n)] + [Action("look", i) for i in range(n)]
    acts = [Action("wait"), *(Action("pick", i) for i in range(n)), *ask]
    q = np.array([0.0, -5.0, -5.0, -5.0, 2.37, 2.37, 1.0, 2.37, 2.37, 2.37])
    probs = np.array([0.319, 0.638, 0.043])
    assert best_index(q) == 4  # without the belief: the first of the tied
    assert best_index(q, probs, acts) == 5  # point(1): of the first's kind, the likeliest item
    assert best_index(q, np.array([0.5, 0.5, 0.0]), acts) == 4  # equal beliefs: the first
    q[0] = 2.37  # wait tied first: wait
    assert best_index(q, probs, acts) == 0
    rng = np.random.default_rng(0)
    for _ in range(2000):  # the lockstep's rule, row by row, is best_index's
        q = rng.integers(0, 3, size=len(acts)).astype(float)
        p = rng.dirichlet(np.ones(n))
        p[1] = p[0] if rng.random() < 0.3 else p[1]
        tied = (q >= q.max())[None, :]
        assert int(likeliest_tied(tied, p[None, :], n)[0]) == best_index(q, p, acts)


DESK = """\
name: desk
items:
  - {id: pen_1, name: blue pen, words: [pen, blue], attributes: {colour: blue, type: pen}}
  - {id: pen_2, name: black pen, words: [pen, black], attributes: {colour: black, type: pen}}
  - {id: mug, words: [mug, cup], attributes: {colour: white, type: mug}}
layouts:
  desk:
    items: {pen_1: [-0.10, 0.50, 0.01], pen_2: [0.10, 0.50, 0.01], mug: [0.30, 0.60, 0.05]}
    person: {head: [0.0, 2.00, 0.90], hand: [-0.13, 1.50, 0.50]}
    robot: {face: [0.0, 0.0, 0.90]}
modalities:
  language: {model: unigram, alpha: 0.2, p_l: 0.95}
  response: {model: fetch}
  gesture: {sigma: 0.15, p_g: 0.1, origin: hand}
feedback:
  point: {reward: -6.0, duration_s: 2.5}
"""


def test_after_pointing_at_one_of_two_pens_the_robot_asks_about_that_pen(tmp_path, capsys):
    """In a chat, asking about either pen is worth the same (a yes or a no settles both); it asked
    about the first pen, the one the person did not point at."""
    import json

    from dialog.commands import main

    domain = tmp_path / "desk.yaml"
    domain.write_text(DESK)
    for pen in ("pen_1", "pen_2"):
        assert main(["script", str(domain), "the pen", f"/point {pen}", "--json"]) == 0
        last = json.loads(capsys.readouterr().out.splitlines()[-1])  # a JSON line a turn
        assert last["values"][f"point({pen})"] == pytest.approx(max(last["values"].values()), rel=1e-12)  # the tie
        assert last["action"] == {"kind": "point", "item": pen}
