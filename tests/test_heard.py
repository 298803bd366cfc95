"""What opens a trial and counts as the person's turn (``dialog.turns.heard_in``).

The observations that moved the belief, and speech with a word of an item's vocabulary that
moved nothing: the person asked. Without the second, a domain of one item, or of items no word
tells apart, never opened a trial (every trial timed out in ``deixis simulate``, and the robot of
``deixis script`` never acted). Unknown words and a yes or no with no question pending still
open nothing.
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
    sensors = Sensors.chat(model)
    return solver_policy(compile_pomdp(model, sensors), "sparse-sampling", {}, 0), sensors


def test_a_one_item_domain_picks_its_item_when_asked(build):
    model = build(ONE)
    policy, sensors = policy_for(model)
    (result,) = run_script(model, ["the cup"], policy, sensors)
    assert result.action is not None and result.action.label(model.item_ids) == "pick(cup)"


def test_a_word_every_item_shares_is_the_persons_turn_in_a_chat(shared):
    policy, sensors = policy_for(shared)
    first, answer = run_script(shared, ["the thing", "no"], policy, sensors)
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
