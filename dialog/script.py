"""Scripted turns: one chat turn per string, the belief after each, and the robot's reply.

A script is a chat (``Sensors.chat``): the robot plans for turns, and follows the rules of
a turn (``dialog.turns``) on a clock of its own. Each turn comes when the robot's reply to
the previous one is carried out (a question takes its ``duration_s``), the robot replies to
it at once, and a pick ends the trial: the next turn starts a new one with a uniform
belief. So ``deixis script`` decides as ``deixis run`` does with the same turns piped in.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from dialog.actions import PICK, Action
from dialog.belief import Belief
from dialog.evidence import moved_nothing, no_evidence_reason, said
from dialog.filter import BeliefFilter, FilterError
from dialog.hookspecs import StepRecord
from dialog.model import DialogModel
from dialog.sensors import Sensors
from dialog.textlang import TextInputError, parse_turn
from dialog.turns import Floor, Handovers, TurnRules, decide_and_act, heard_in

UNDECIDED_TURN_S = 1.0  # the time between turns the robot did not reply to (no policy, or nothing heard)


@dataclass(frozen=True)
class TurnResult:
    turn: str
    belief: Belief
    action: Action | None = None
    values: dict[str, float] | None = None
    error: str | None = None
    plugin_errors: tuple[FilterError, ...] = ()
    carried_out: str | None = None
    no_evidence: tuple[tuple[str, str], ...] = ()  # (what was typed, why it moved nothing)
    time: float = 0.0
    waiting_for: str | None = None


def run_script(
    model: DialogModel, turns: Sequence[str], policy=None, sensors: Sensors | None = None
) -> Iterator[TurnResult]:
    """Run ``turns`` through the filter and, with a ``policy``, the robot's replies."""
    sensors = sensors or Sensors.chat(model)
    filt = BeliefFilter(model, sensors=sensors)
    rules = TurnRules.of(model, sensors)
    floor = Floor(rules, 0.0)
    handovers = Handovers(model)
    filt.reset(handovers.prior()[0])  # the first request starts from the transition's prior
    registry = model.registry
    observer_errors = tuple(FilterError(f.plugin, f.message) for f in registry.notify("session_started", session=filt))
    now = 0.0
    for index, turn in enumerate(turns, start=1):
        try:
            observations = parse_turn(turn, model.commands, model.world, time=now, source="script")
        except TextInputError as exc:
            yield TurnResult(turn, filt.belief, error=str(exc), time=now)
            continue
        step = filt.step(observations, now)
        heard = heard_in(step, model.world)
        floor.heard(heard, now, model.world)
        unmoved = tuple(
            (said(o), no_evidence_reason(o, model, filt.context_for(o, now), taken=o in heard))
            for o in moved_nothing(step)
        )
        act = None
        if policy is not None and floor.may_decide(now):
            act = decide_and_act(model, filt, policy, floor, now)
        record: StepRecord = {
            "step": index,
            "time": now,
            "belief": step.belief,
            "observations": observations,
            "action": act.action if act else None,
            "time_update": True,
        }
        failures = registry.notify("step_completed", session=filt, step=record)
        errors = (
            observer_errors
            + step.errors
            + tuple(FilterError(source, message) for source, message in (act.errors if act else ()))
            + tuple(FilterError(f.plugin, f.message) for f in failures)
        )
        observer_errors = ()
        yield TurnResult(
            turn,
            step.belief,
            act.action if act else None,
            act.values if act else None,
            plugin_errors=errors,
            carried_out=act.text if act else None,
            no_evidence=unmoved,
            time=now,
            waiting_for=floor.waiting_for() if act else None,
        )
        if act is None:
            now += UNDECIDED_TURN_S
            continue
        now = max(now, floor.action_end)
        if act.action.kind == PICK and act.action.item is not None:  # the next turn starts a new trial
            handovers.handed(act.action.item)
            filt.reset(handovers.prior()[0])
            floor = Floor(rules, now)
