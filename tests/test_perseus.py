"""Perseus on small domains whose optimal actions are derived by hand, and the simulator.

The domain: two items with the same vocabulary (speech never tells them apart) and an exact
``highlight`` question (eq. 7.4) answered truthfully (p_rc = 1). Rewards: pick +10 / -12.5,
highlight -2, wait -1, γ = 0.99.
"""

from __future__ import annotations

import numpy as np
import pytest

from dialog.actions import PICK, WAIT
from dialog.belief import Belief
from dialog.context import Question, StepContext
from dialog.evaluate import simulate_return
from dialog.pomdp import compile_pomdp
from dialog.solver import solver_policy
from plugins.solvers.perseus import Contexts, observation_weights, settling_age

TWINS = """
name: twins
items:
  - {id: left, words: [cup]}
  - {id: right, words: [cup]}
layouts:
  table:
    items: {left: [-0.2, 0.6, 0.0], right: [0.2, 0.6, 0.0]}
    person: {head: [0.0, 2.0, 0.9], hand: [0.0, 1.6, 0.5]}
    robot: {face: [0.0, 0.0, 0.9]}
discount: 0.99
modalities:
  language: {model: unigram, p_l: 0.5}
  response: {model: pvd, p_r: P_R, p_rc: 1.0}
feedback:
  highlight: {reward: -2.0, duration_s: 1.0}
actions:
  wait: {reward: -1.0, duration_s: 0.5}
  pick: {reward_correct: 10.0, reward_wrong: -12.5}
"""

GAMMA, RIGHT, WRONG, ASK, WAIT_R = 0.99, 10.0, -12.5, -2.0, -1.0


def twins(build, p_r: float):
    return compile_pomdp(build(TWINS.replace("P_R", str(p_r))))


def decide(policy, pomdp, probs, ctx=None):
    return policy.decide(Belief.from_probs(pomdp.model.item_ids, probs), ctx or StepContext())


@pytest.fixture(scope="module")
def always_answers(build):
    """p_r = 1: every question is answered at once, so one question reveals i_d."""
    pomdp = twins(build, 1.0)
    return pomdp, solver_policy(pomdp, "perseus", {"beliefs": 200}, seed=0)


def test_asking_beats_picking_at_the_uniform_belief(always_answers):
    pomdp, policy = always_answers
    # pick: ½·10 + ½·(−12.5) = −1.25; wait: no evidence, −1 + γ V(b) < V(b);
    # highlight: −2 + γ·10 = 7.9, since the answer reveals i_d and the next step picks it.
    ask_value = ASK + GAMMA * RIGHT
    decision = decide(policy, pomdp, [0.5, 0.5])
    assert decision.action.kind == "highlight"
    assert decision.values["highlight(left)"] == pytest.approx(ask_value, abs=1e-6)
    assert decision.values["pick(left)"] == pytest.approx(0.5 * RIGHT + 0.5 * WRONG)
    assert policy.value(Belief.uniform(pomdp.model.item_ids), StepContext()) == pytest.approx(ask_value, abs=1e-6)


def test_picking_beats_asking_when_the_belief_is_sharp(always_answers):
    pomdp, policy = always_answers
    # pick(left) at b = 0.99: 0.99·10 + 0.01·(−12.5) = 9.775 > 7.9. Picking wins once
    # 22.5 p − 12.5 ≥ 7.9, i.e. p ≥ 20.4 / 22.5 = 0.9067: ask at 0.88, pick at 0.93.
    threshold = (ASK + GAMMA * RIGHT - WRONG) / (RIGHT - WRONG)
    assert decide(policy, pomdp, [0.99, 0.01]).action.kind == PICK
    assert decide(policy, pomdp, [0.99, 0.01]).action.item == 0
    assert decide(policy, pomdp, [threshold - 0.03, 1 - threshold + 0.03]).action.kind == "highlight"
    assert (
        decide(policy, pomdp, [threshold + 0.03, 1 - threshold - 0.03]).action
        == decide(policy, pomdp, [0.99, 0.01]).action
    )


def test_a_pending_question_is_waited_for_not_asked_again(build):
    # p_r = 0.6: an answer comes with probability 0.6, silence says nothing. With the question
    # pending, waiting (−1) gets the same chance of an answer as asking again (−2), so
    # V_q = −1 + γ (0.6·10 + 0.4 V_q)  ⇒  V_q = (−1 + 6γ) / (1 − 0.4γ) = 8.179,
    # and at the start asking is worth −2 + γ (0.6·10 + 0.4 V_q) = V_q − 1 = 7.179.
    pomdp = twins(build, 0.6)
    policy = solver_policy(pomdp, "perseus", {"beliefs": 300, "samples_per_item": 512}, seed=0)
    pending = (WAIT_R + 0.6 * GAMMA * RIGHT) / (1 - 0.4 * GAMMA)
    asked = StepContext(Question("highlight", 0), 0.0)
    uniform = Belief.uniform(pomdp.model.item_ids)
    assert decide(policy, pomdp, [0.5, 0.5]).action.kind == "highlight"
    assert decide(policy, pomdp, [0.5, 0.5], asked).action.kind == WAIT
    # the discretised answer rate is a sample of 512 draws per item (±0.02), V_q moves ≈ 3× that
    assert policy.value(uniform, asked) == pytest.approx(pending, abs=0.2)
    assert policy.value(uniform, StepContext()) == pytest.approx(pending - 1, abs=0.2)


def test_discretised_observations_are_a_distribution_per_item(build):
    pomdp = twins(build, 0.6)
    contexts = Contexts(pomdp, settling_age(pomdp))
    weights = observation_weights(contexts, 256, seed=1)
    asked_left = contexts.of(StepContext(Question("highlight", 0), 0.0))
    for w in weights:
        assert np.all(w >= 0)
        np.testing.assert_allclose(w.sum(axis=0), 1.0)
    # a "no" (a row that rules out left) has probability 0 for left and p_r = 0.6 for right
    w = weights[asked_left]
    rules_out_left = w[:, 0] == 0
    assert w[rules_out_left, 1].sum() == pytest.approx(0.6, abs=0.1)


GAZE = """
name: glance
items:
  - {id: a, words: [cup]}
  - {id: b, words: [cup]}
layouts:
  table:
    items: {a: [-0.3, 0.6, 0.0], b: [0.3, 0.6, 0.0]}
    person: {head: [0.0, 2.0, 0.9], hand: [0.0, 1.6, 0.5]}
    robot: {face: [0.0, 0.0, 0.9]}
modalities:
  response: {model: pvd}
  gaze: {sigma: 0.05, p_g: 0.8, ignore_after_question_s: IGNORE}
feedback:
  highlight: {}
actions:
  wait: {duration_s: 0.5}
"""


@pytest.mark.parametrize("ignore, ages", [(0.0, 0), (1.0, 2), (1.2, 3)])
def test_questions_age_until_gaze_counts_again(build, ignore, ages):
    # gaze is ignored while since_question < ignore; waits last 0.5 s, so after ceil(ignore / 0.5)
    # waits the observation model is that of a question asked long ago.
    pomdp = compile_pomdp(build(GAZE.replace("IGNORE", str(ignore))))
    assert settling_age(pomdp) == ages
    contexts = Contexts(pomdp, ages)
    assert contexts.count == 1 + 2 * (ages + 1)
    assert contexts.of(StepContext(Question("highlight", 1), 0.5 * ages)) == contexts.of(
        StepContext(Question("highlight", 1), 99.0)
    )


def test_simulated_return_of_an_always_answered_question(always_answers):
    pomdp, policy = always_answers
    # ask once (−2), then pick i_d (+10 one step later): every episode returns −2 + γ·10
    result = simulate_return(pomdp, policy, 200, seed=3)
    np.testing.assert_allclose(result.returns, ASK + GAMMA * RIGHT)
    assert result.accuracy == 1.0 and result.stderr == pytest.approx(0.0, abs=1e-12)


def test_simulated_return_is_deterministic_for_a_seed(build):
    pomdp = twins(build, 0.6)
    policy = solver_policy(pomdp, "perseus", {"beliefs": 200}, seed=0)
    first, again = (
        simulate_return(pomdp, policy, 300, seed=1),
        simulate_return(pomdp, policy, 300, seed=1),
    )
    np.testing.assert_array_equal(first.returns, again.returns)
    # answers come with probability 0.6, so how long an episode takes depends on the seed
    other = simulate_return(pomdp, policy, 300, seed=2)
    assert not np.array_equal(first.steps, other.steps)
    # and on average it is the hand-derived value at the start, 7.179 (see above)
    start = (WAIT_R + 0.6 * GAMMA * RIGHT) / (1 - 0.4 * GAMMA) - 1
    assert first.mean == pytest.approx(start, abs=4 * first.stderr + 0.2)
