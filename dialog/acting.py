"""Carrying out an action: the one place the known part of the state (q) follows the robot.

A question sets ``q := (kind, item)`` (docs/model.md §2) (in a live session its feedback
plugin also carries it out, ``dialog.turns``: the speak kind says it aloud); a pick and a wait
change nothing the filter knows. Every loop reaches it through ``dialog.turns.decide_and_act``, whose rules
of a turn decide what ends a trial.
"""

from __future__ import annotations

import numbers
from typing import Any

from dialog.actions import PICK, WAIT, Action
from dialog.context import Question
from dialog.filter import BeliefFilter
from dialog.model import DialogModel


class InvalidAction(ValueError):
    """A policy's action that the model does not have (an unknown kind, an item out of range)."""


def checked_action(model: DialogModel, action: Any) -> Action:
    """``action`` if it is one of the model's actions, its item a plain ``int`` (a policy's numpy
    integer, ``np.int64(2)``, is the item 2); else ``InvalidAction`` saying what is wrong."""
    if not isinstance(action, Action):
        raise InvalidAction(f"the decision's action should be a dialog.actions.Action, not {action!r:.80}")
    kinds = f"kinds: wait, pick, {', '.join(model.feedback)}"
    if action.kind == WAIT:
        if action.item is None:
            return action
        raise InvalidAction(f"{action!r} is not an action of this model: a wait names no item")
    if action.kind != PICK and action.kind not in model.feedback:
        raise InvalidAction(f"{action!r} is not an action of this model ({kinds})")
    item = action.item
    if not isinstance(item, numbers.Integral) or isinstance(item, bool):
        raise InvalidAction(f"{action!r} is not an action of this model: its item should be an integer index")
    if not 0 <= item < model.world.n:
        raise InvalidAction(
            f"{action!r} is not an action of this model: item {int(item)} is not one of its {model.world.n}"
        )
    return action if type(item) is int else Action(action.kind, int(item))


def carry_out(model: DialogModel, filt: BeliefFilter, action: Action, now: float) -> str:
    """Update the known state for ``action`` at ``now``; return its line of text (a question's
    phrase: the live session has its feedback plugin carry it out, ``dialog.turns``)."""
    if action.is_question:
        assert action.item is not None  # a question names an item
        filt.asked(Question(action.kind, action.item), now)
        return model.feedback[action.kind].describe(action.item)
    if action.kind == PICK:
        assert action.item is not None  # a pick names an item
        return f"picks {model.world.items[action.item].display_name}"
    return "waits"
