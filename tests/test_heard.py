"""What opens a trial and counts as the person's turn (``dialog.turns.heard_in``).

The observations that moved the belief, speech with a word of an item's vocabulary that moved
nothing, and a ray at an item that moved nothing (``refers_to_an_item``): the person asked.
Without the last two, a domain of one item, or of items no word tells apart, never opened a trial
(every trial timed out in ``deixis simulate``, and the robot of ``deixis script`` never acted).
Unknown words, a ray far from every item and a yes or no with no question pending still open
nothing.
"""

from __future__ import annotations

import numpy as np
import pytest

from dialog.domain import parse_domain
from dialog.filter import BeliefFilter
from dialog.observation import speech
from dialog.pomdp import compile_pomdp
from dialog.script import run_script
from dialog.sensors import Sensors
from dialog.sim.lockstep import LOCKSTEP_MIN_TRIALS
from dialog.sim.runner import RunSpec, Worker
from dialog.solver import solver_policy
from dialog.textlang import parse_turn
from dialog.turns import heard_in

ONE = """
name: one
items:
  - {id: cup, words: [cup]}
"""
TWINS = """
name: twins
items:
  - {id: cup_1, words: [cup]}
  - {id: cup_2, words: [cup]}
"""
SHARED = """
name: shared
items:
  - {id: red_thing, words: [thing, red]}
  - {id: blue_thing, words: [thing, blue]}
  - {id: green_thing, words: [thing, green]}
feedback:
  speak: {}
"""


@pytest.fixture
def shared(build):
    return build(SHARED)


@pytest.mark.parametrize(
    ("words", "heard"),
    [(["the", "thing"], True), (["red"], True), (["um"], False), (["no"], False), (["yes", "please"], False)],
)
def test_an_item_word_is_heard_even_where_it_moves_nothing(shared, words, heard):
    filt = BeliefFilter(shared)
    step = filt.step([speech(words)], 0.0)
    assert bool(heard_in(step, shared.world)) == heard
    if words == ["the", "thing"]:  # every item's word: no evidence, and yet the person asked
        assert step.evidence == () and len(step.uninformative) == 1


def policy_for(model):
    """Sparse sampling planning for a chat, as ``run_script`` runs one (its default sensors)."""
    return solver_policy(compile_pomdp(model, Sensors.chat(model)), "sparse-sampling", {}, 0)


def test_a_one_item_domain_picks_its_item_when_asked(build):
    model = build(ONE)
    policy = policy_for(model)
    (result,) = run_script(model, ["the cup"], policy)
    assert result.action is not None and result.action.label(model.item_ids) == "pick(cup)"


def test_a_word_every_item_shares_is_the_persons_turn_in_a_chat(shared):
    policy = policy_for(shared)
    first, answer = run_script(shared, ["the thing", "no"], policy)
    assert first.action is not None and first.action.is_question  # asked back instead of waiting
    assert answer.action is not None  # and the answer was the next turn


@pytest.mark.parametrize("lockstep", [False, True])
def test_items_no_word_tells_apart_are_guessed_not_timed_out(lockstep):
    """Both simulators: the person's request opens the trial and the robot picks one of the twins."""
    worker = Worker(RunSpec(parse_domain(TWINS), None, seed=1))
    assert worker.lockstep is not None  # the lockstep takes this domain
    if not lockstep:
        worker.lockstep = None
    trials, _ = worker.run(range(LOCKSTEP_MIN_TRIALS if lockstep else 40))
    desired, picked = trials[:, 0], trials[:, 1]
    assert np.all(picked >= 0)  # no timeouts: every trial picked an item
    assert 0.2 < np.mean(picked == desired) < 0.8  # a guess between two items no word tells apart


POINTED = """
name: pointed
items:
  - {id: wrench, words: [wrench]}
layouts:
  bench:
    items: {wrench: [0.0, 0.5, 0.02]}
    person: {head: [0.0, 1.8, 1.0], hand: [0.1, 1.4, 0.6]}
    robot: {face: [0.0, 0.0, 0.9]}
modalities:
  gesture: {sigma: 0.1}
feedback:
  point: {}
"""


def test_a_point_at_the_only_item_is_the_persons_turn_and_one_elsewhere_is_not(build):
    """A ray at an item refers to it (``refers_to_an_item``) though one item leaves it flat."""
    model = build(POINTED)
    policy = policy_for(model)
    (at,) = run_script(model, ["/point wrench"], policy)
    assert at.action is not None and at.action.label(model.item_ids) == "pick(wrench)"
    (away,) = run_script(model, ["/point 0 -5 0"], policy)  # behind the person: no gesture (4.3.2)
    assert away.action is None
    turn = parse_turn("/point wrench", model.commands, model.world, 0.0, "text")
    step = BeliefFilter(model).step(turn, 0.0)
    assert step.evidence == () and step.referring == step.uninformative and len(step.referring) == 1


def test_both_simulators_open_a_trial_at_a_point_at_the_only_item():
    """Gestures alone, one item: every trial used to time out trial by trial (and the lockstep,
    which counted words no modality reads, took 4 s). Both pick at once now, in one distribution."""
    worker = Worker(RunSpec(parse_domain(POINTED), None, seed=1))
    assert worker.lockstep is not None
    fast, _ = worker.run(range(4 * LOCKSTEP_MIN_TRIALS))
    worker.lockstep = None
    slow, _ = worker.run(range(200))
    for trials in (fast, slow):
        assert np.all(trials[:, 1] == 0)  # every trial picked the wrench: none timed out
    a, b = fast[:, 2], slow[:, 2]
    z = (a.mean() - b.mean()) / np.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
    assert abs(z) < 3.4 and b.mean() < 5.0, (a.mean(), b.mean())


@pytest.mark.parametrize("answer", [RuntimeError("boom"), "yes"])
def test_a_refers_to_an_item_that_raises_or_answers_no_bool_takes_its_modality_out(build, answer):
    model = build(POINTED)
    gesture = model.modalities["gesture"]

    def refers(observations, ctx):
        if isinstance(answer, Exception):
            raise answer
        return answer

    gesture.refers_to_an_item = refers  # this compiled modality only
    filt = BeliefFilter(model)
    step = filt.step(parse_turn("/point wrench", model.commands, model.world, 0.0, "text"), 0.0)
    assert step.referring == () and "gesture" in model.faults.disabled
    assert [e.source for e in step.errors] == ["gesture"]


def test_refers_to_an_item_is_asked_in_the_context_the_observation_was_made_in(build):
    """A ray made before the robot's question is read (likelihood and ``refers_to_an_item``) with no
    question pending, as the person made it (docs/model.md §5d); the step's own context has one."""
    from dialog.context import Question
    from dialog.observation import MADE_AT

    model = build(POINTED)
    contexts = []

    def refers(observations, ctx):
        contexts.append(ctx.question)
        return ctx.question is None

    model.modalities["gesture"].refers_to_an_item = refers
    filt = BeliefFilter(model)
    filt.asked(Question("point", 0), 1.0)
    (point,) = parse_turn("/point wrench", model.commands, model.world, 1.2, "text")
    early = type(point)(point.kind, {**point.data, MADE_AT: 0.5}, point.time, point.source)
    step = filt.step([early], 1.2)
    assert contexts == [None] and step.referring == (early,)
