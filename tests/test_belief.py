"""The belief: the log-space vector, the time update (static; sticky, eq. 3.7), and property tests
on random observation streams (finite, non-negative, summing to 1, however long the run)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dialog.belief import Belief, ImpossibleEvidence, InvalidEvidence
from dialog.context import Question
from dialog.filter import BeliefFilter
from dialog.observation import ray, speech
from plugins.transitions import StaticTransition, StickyTransition

IDS = ("a", "b", "c")


# --- the belief vector ------------------------------------------------------------------------------


def test_uniform_and_from_probs():
    assert Belief.uniform(IDS).probs == pytest.approx([1 / 3] * 3, rel=1e-15)
    belief = Belief.from_probs(IDS, [2.0, 1.0, 1.0])
    assert belief.probs == pytest.approx([0.5, 0.25, 0.25], rel=1e-15)
    assert belief.as_dict() == pytest.approx({"a": 0.5, "b": 0.25, "c": 0.25})
    assert belief.top(2) == [("a", pytest.approx(0.5)), ("b", pytest.approx(0.25))]
    assert belief.argmax == 0
    assert Belief.from_probs(IDS, [0.0, 1.0, 0.0]).probs == pytest.approx([0, 1, 0], abs=0)


@pytest.mark.parametrize(
    "bad",
    [[1.0, 1.0], [1.0, -0.1, 1.0], [0.0, 0.0, 0.0], [1.0, math.nan, 1.0], [1.0, math.inf, 0.0]],
)
def test_from_probs_rejects(bad):
    with pytest.raises(ValueError):
        Belief.from_probs(IDS, bad)


def test_measurement_update_eq_2_4():
    prior = Belief.from_probs(IDS, [0.5, 0.3, 0.2])
    # bel ∝ p(z | x) bel⁻: (0.5·0.1, 0.3·0.6, 0.2·0.3) = (0.05, 0.18, 0.06), total 0.29
    posterior = prior.updated(np.log([0.1, 0.6, 0.3]))
    assert posterior.probs == pytest.approx([0.05 / 0.29, 0.18 / 0.29, 0.06 / 0.29], rel=1e-12)
    assert prior.probs == pytest.approx([0.5, 0.3, 0.2])  # beliefs are immutable
    with pytest.raises(ValueError):
        prior.log[0] = 0.0


def test_impossible_and_invalid_evidence():
    with pytest.raises(ImpossibleEvidence):
        Belief.uniform(IDS).updated(np.full(3, -np.inf))
    for bad in ([0.0, np.nan, 0.0], [0.0, np.inf, -1.0], [np.inf, -np.inf, 0.0]):
        with pytest.raises(InvalidEvidence):
            Belief.uniform(IDS).updated(np.array(bad))


def test_tiny_beliefs_come_back():
    """exp(-5000) underflows as a probability, not in log space."""
    belief = Belief.uniform(IDS).updated(np.array([0.0, -5000.0, -5000.0]))
    assert belief.probs == pytest.approx([1.0, 0.0, 0.0], abs=1e-300)
    assert np.all(np.isfinite(belief.log))
    back = belief.updated(np.array([-6000.0, 0.0, -7000.0]))
    assert back.probs == pytest.approx([0.0, 1.0, 0.0], abs=1e-300)


# --- time update ------------------------------------------------------------------------------------


def test_sticky_transition_eq_3_7():
    # c = 0.9, |X| = 3: move = (1 - 0.9) / 2 = 0.05
    # bel⁻(a) = 0.9·0.7 + 0.05·(0.2 + 0.1) = 0.645; bel⁻(b) = 0.9·0.2 + 0.05·0.8 = 0.22; bel⁻(c) = 0.135
    predicted = StickyTransition(0.9, 3).predict(np.array([0.7, 0.2, 0.1]))
    assert predicted == pytest.approx([0.645, 0.22, 0.135], rel=1e-12)
    # two items: (1 - c) / 1 moves to the other one
    assert StickyTransition(0.75, 2).predict(np.array([1.0, 0.0])) == pytest.approx([0.75, 0.25], rel=1e-12)
    assert StickyTransition(0.5, 1).predict(np.array([1.0])) == pytest.approx([1.0])


def test_sticky_decays_to_uniform():
    transition = StickyTransition(0.9995, 3)
    belief = Belief.from_probs(IDS, [1.0, 0.0, 0.0])
    for _ in range(30_000):  # 0.9995 at 14 Hz: about 36 minutes of nothing
        belief = belief.predicted(transition.predict)
    assert belief.probs == pytest.approx([1 / 3] * 3, abs=1e-6)
    # the gap to uniform shrinks by (c - (1 - c)/(n - 1)) per step: 0.99925^30000
    expected_gap = (2 / 3) * (0.9995 - 0.0005 / 2) ** 30_000
    assert belief.probs[0] - 1 / 3 == pytest.approx(expected_gap, rel=1e-6)


def test_static_transition_is_identity():
    assert StaticTransition.identity
    probs = np.array([0.2, 0.3, 0.5])
    assert StaticTransition().predict(probs) is probs


SPATIAL = """
name: walk
items:
  - {id: a, words: [red, marker]}
  - {id: b, words: [green, marker]}
  - {id: c, words: [red, bowl]}
layouts:
  table:
    items: {a: [-0.3, 0.0, 0.0], b: [0.0, 0.0, 0.0], c: [0.3, 0.0, 0.0]}
    person: {head: [0.0, -1.5, 0.6], hand: [0.1, -1.2, 0.3]}
    robot: {face: [0.0, 0.6, 0.5]}
modalities:
  language: {LANGUAGE}
  response: {RESPONSE}
  gesture: {GESTURE}
  gaze: {GAZE}
transition: {TRANSITION}
"""


def spatial(language="{}", response="{}", gesture="{}", gaze="{}", transition="{name: static}") -> str:
    return (
        SPATIAL.replace("{LANGUAGE}", language)
        .replace("{RESPONSE}", response)
        .replace("{GESTURE}", gesture)
        .replace("{GAZE}", gaze)
        .replace("{TRANSITION}", transition)
    )


def test_filter_time_update_then_measurement(build):
    model = build(spatial(transition="{name: sticky, stay: 0.9}", gaze="{p_g: 1.0}"))
    model.modalities = {"gaze": model.modalities["gaze"]}
    filt = BeliefFilter(model, Belief.from_probs(model.item_ids, [0.7, 0.2, 0.1]))
    filt.question, filt.question_time = (
        Question("point", 0),
        0.0,
    )  # gaze ignored: only the time update
    assert filt.step([], now=0.5).belief.probs == pytest.approx([0.645, 0.22, 0.135], rel=1e-12)


def test_sticky_with_stay_one_keeps_log_precision(build):
    """c = 1 moves nothing: it must not round an item's exp(-5000) to zero for good."""
    model = build(spatial(transition="{name: sticky, stay: 1.0}", gaze="{sigma: 0.001}"))
    filt = BeliefFilter(model)
    head = model.world.head
    at = {i: ray("gaze", head, model.world.positions[i] - head) for i in range(3)}
    for _ in range(20):
        filt.step([at[0]])
    assert filt.belief.probs[1] == 0.0  # underflowed as a probability
    for _ in range(40):
        filt.step([at[1]])
    assert filt.belief.probs[1] == pytest.approx(1.0)


# --- property tests on random observation streams ------------------------------------------------------

VOCABULARY = ["red", "marker", "green", "bowl", "the", "um", "yes", "no", "yeah", "other"]
VARIANTS = {
    "fetch-static": dict(language="{model: unigram}", response="{model: fetch}", gaze="{sigma: 0.002}"),
    "pvd-static": dict(language="{model: pragmatic, p_l: 0.1}", response="{model: pvd}", gaze="{sigma: 0.001}"),
    "fetch-sticky": dict(
        language="{model: unigram}",
        response="{model: fetch}",
        gaze="{sigma: 0.002}",
        transition="{name: sticky, stay: 0.9995}",
    ),
    "pvd-sticky": dict(
        language="{model: pragmatic}",
        response="{model: pvd, p_rc: 1.0}",
        gesture="{sigma: 0.06, p_g: 0.3}",
        gaze="{sigma: 0.0005}",
        transition="{name: sticky, stay: 0.99}",
    ),
}
LOOK = [[0.8, 0.2, 0.0], [0.15, 0.7, 0.15], [0.0, 0.2, 0.8]]


@pytest.fixture(scope="module")
def models(build, feedback, questions):
    kinds = {"point": feedback("point", np.eye(3)), "look": feedback("look", LOOK)}
    return {name: questions(build(spatial(**options)), kinds) for name, options in VARIANTS.items()}


def check(belief: Belief) -> None:
    probs = belief.probs
    assert np.all(np.isfinite(probs)) and np.all(probs >= 0)
    assert abs(probs.sum() - 1.0) <= 1e-9
    assert not np.any(np.isnan(belief.log)) and np.all(belief.log <= 1e-12)


unit = st.floats(-1.0, 1.0, allow_nan=False)
directions = st.tuples(unit, unit, unit).filter(lambda v: sum(x * x for x in v) > 1e-6)
aimed = st.tuples(st.integers(0, 2), st.tuples(*[st.floats(-0.05, 0.05)] * 3))  # at an item, a little off
step_strategy = st.fixed_dictionaries(
    {
        "words": st.lists(st.sampled_from(VOCABULARY), max_size=5),
        "gestures": st.lists(st.one_of(directions, aimed), max_size=2),
        "gaze": st.lists(st.one_of(directions, aimed), max_size=1),
        "ask": st.one_of(st.none(), st.tuples(st.sampled_from(["point", "look"]), st.integers(0, 2))),
        "dt": st.sampled_from([0.0, 1 / 14, 0.5, 1.0, 3.0]),
        "hand_moved": st.one_of(st.none(), st.tuples(*[st.floats(-0.2, 0.2)] * 3)),  # a tracked hand
    }
)


def observations_of(step, world):
    def direction(spec, origin):
        if isinstance(spec[0], int):
            item, offset = spec
            return world.positions[item] - origin + np.array(offset)
        return np.array(spec)

    hand = world.hand if step["hand_moved"] is None else world.hand + np.array(step["hand_moved"])
    found = [speech(step["words"])] if step["words"] else []
    found += [ray("gesture", hand, direction(g, hand)) for g in step["gestures"]]
    found += [ray("gaze", world.head, direction(g, world.head)) for g in step["gaze"]]
    return found


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    variant=st.sampled_from(sorted(VARIANTS)),
    steps=st.lists(step_strategy, min_size=1, max_size=40),
)
def test_random_streams_keep_a_proper_belief(models, variant, steps):
    model = models[variant]
    filt = BeliefFilter(model)
    now = 0.0
    for step in steps:
        result = filt.step(observations_of(step, model.world), now)
        assert result.errors == ()
        check(result.belief)
        if step["ask"] is not None:
            filt.asked(Question(*step["ask"]), now)
        now += step["dt"]
    assert filt.disabled == set()


@settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    variant=st.sampled_from(sorted(VARIANTS)),
    phases=st.lists(st.tuples(st.integers(0, 2), st.integers(1, 1500)), min_size=2, max_size=4),
)
def test_long_runs_with_sharp_gaze(models, variant, phases):
    """Thousands of steps of a very sharp gaze at one item, then another: no underflow, no NaN."""
    model = models[variant]
    world = model.world
    filt = BeliefFilter(model)
    now = 0.0
    for item, steps in phases:
        observation = [ray("gaze", world.head, world.positions[item] - world.head)]
        for _ in range(steps):
            result = filt.step(observation, now)
            assert result.errors == ()
            now += 1 / 14
        check(filt.belief)
    last_item, last_steps = phases[-1]
    if model.transition.identity:
        # static: the log belief is the exact sum of every step's evidence, however far it went
        gaze = model.modalities["gaze"]
        total = sum(
            steps * gaze.log_likelihood([ray("gaze", world.head, world.positions[i] - world.head)], filt.context(now))
            for i, steps in phases
        )
        if np.sort(total)[-1] - np.sort(total)[-2] > 1.0:
            assert filt.belief.argmax == int(np.argmax(total))
            assert filt.belief.log - filt.belief.log.max() == pytest.approx(total - total.max(), rel=1e-9)
    elif last_steps >= 2:
        # sticky: the person may switch, and the last item looked at wins at once
        assert filt.belief.argmax == last_item


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_five_thousand_random_steps(models, variant):
    model = models[variant]
    world = model.world
    rng = np.random.default_rng(31)
    filt = BeliefFilter(model)
    now = 0.0
    for _ in range(5_000):
        observations = []
        if rng.random() < 0.3:
            observations.append(speech(list(rng.choice(VOCABULARY, rng.integers(1, 4)))))
        for kind, origin in (("gesture", world.hand), ("gaze", world.head)):
            if rng.random() < 0.5:
                target = world.positions[rng.integers(3)] if rng.random() < 0.7 else rng.normal(0, 1, 3)
                observations.append(ray(kind, origin, target - origin + rng.normal(0, 0.02, 3)))
        result = filt.step(observations, now)
        assert result.errors == ()
        check(result.belief)
        if rng.random() < 0.05:
            filt.asked(Question(["point", "look"][rng.integers(2)], int(rng.integers(3))), now)
        now += 1 / 14
