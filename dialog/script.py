"""Scripted turns: one chat turn per string, the belief after each, and the action chosen.

The action chosen after a turn is carried out before the next turn's observations,
so a "no" in the next turn answers the question just asked. A pick ends the trial;
the next turn starts a new one with a uniform belief.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from dialog.acting import carry_out
from dialog.actions import PICK, Action
from dialog.belief import Belief
from dialog.filter import BeliefFilter, FilterError
from dialog.model import DialogModel
from dialog.textlang import TextInputError, parse_turn


@dataclass(frozen=True)
class TurnResult:
    turn: str
    belief: Belief
    action: Action | None = None
    values: dict[str, float] | None = None
    error: str | None = None
    plugin_errors: tuple[FilterError, ...] = ()
    carried_out: str | None = None


def run_script(
    model: DialogModel, turns: Sequence[str], policy=None, turn_seconds: float = 1.0
) -> Iterator[TurnResult]:
    filt = BeliefFilter(model)
    registry = model.registry
    observer_errors = tuple(FilterError(f.plugin, f.message) for f in registry.notify("session_started", session=filt))
    now = 0.0
    for index, turn in enumerate(turns, start=1):
        try:
            observations = parse_turn(turn, model.commands, model.world, time=now, source="script")
        except TextInputError as exc:
            yield TurnResult(turn, filt.belief, error=str(exc))
            continue
        step = filt.step(observations, now)
        action = values = line = None
        if policy is not None:
            decision = policy.decide(filt.belief, filt.context(now))
            action, values = decision.action, decision.values
            line = carry_out(model, filt, action, now)
            if action.kind == PICK:
                filt.reset()  # the next turn starts a new trial
        record = {"step": index, "time": now, "belief": step.belief, "observations": observations, "action": action}
        failures = registry.notify("step_completed", session=filt, step=record)
        errors = observer_errors + step.errors + tuple(FilterError(f.plugin, f.message) for f in failures)
        observer_errors = ()
        yield TurnResult(turn, step.belief, action, values, plugin_errors=errors, carried_out=line)
        now += turn_seconds
