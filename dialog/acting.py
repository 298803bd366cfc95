"""Carrying out an action: the one place the known part of the state (q) follows the robot.

A question sets ``q := (kind, item)`` (docs/model.md §2) and, with ``perform``, is carried
out by its feedback plugin (the speak kind says it aloud); a pick and a wait change nothing
the filter knows. Every loop reaches it through ``dialog.turns.decide_and_act``, whose rules
of a turn decide what ends a trial.
"""

from __future__ import annotations

from dialog.actions import PICK, WAIT, Action
from dialog.context import Question
from dialog.filter import BeliefFilter
from dialog.model import DialogModel


class InvalidAction(ValueError):
    """A policy's action that the model does not have (an unknown kind, an item out of range)."""


def check_action(model: DialogModel, action: Action) -> None:
    """Raise ``InvalidAction`` unless ``action`` is one of the model's actions."""
    if action.kind == WAIT:
        if action.item is None:
            return
    elif action.kind == PICK or action.kind in model.feedback:
        if isinstance(action.item, int) and 0 <= action.item < model.world.n:
            return
    raise InvalidAction(f"{action!r} is not an action of this model (kinds: wait, pick, {', '.join(model.feedback)})")


def carry_out(model: DialogModel, filt: BeliefFilter, action: Action, now: float, perform: bool = False) -> str:
    """Update the known state for ``action`` at ``now``; return its line of text.

    With ``perform`` the feedback plugin carries a question out (and gives the text).
    """
    if action.is_question:
        assert action.item is not None  # a question names an item
        filt.asked(Question(action.kind, action.item), now)
        feedback = model.feedback[action.kind]
        if perform:
            return model.registry.get("feedback", action.kind).perform(feedback, action.item, model.world)
        return feedback.describe(action.item)
    if action.kind == PICK:
        assert action.item is not None  # a pick names an item
        return f"picks {model.world.items[action.item].display_name}"
    return "waits"
