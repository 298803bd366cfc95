"""Replay a session log: recompute every step from the logged observations and compare.

The logged domain text and settings rebuild the model and the policy (same seed). Each
``belief`` event is recomputed from the observations logged for its step, and each
``action`` event is decided again from the recomputed belief: a seeded policy makes
the same calls in the same order, so it must choose the same actions. The first step
that differs is named. A torn last line (a session killed mid-write) is reported and
skipped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dialog.actions import Action
from dialog.errors import UserError
from dialog.filter import BeliefFilter
from dialog.observation import Observation
from dialog.session.log import LogProblem, read_log
from dialog.session.setup import model_from_record, record_sensors
from dialog.turns import decide_and_act

TOLERANCE = 1e-9


@dataclass
class ReplayResult:
    steps: int = 0
    decisions: int = 0
    mismatch: str | None = None
    problems: list[LogProblem] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.mismatch is None


def replay(path: str) -> ReplayResult:
    events, problems = read_log(path)
    result = ReplayResult(problems=problems)
    if not events or events[0]["event"] != "session":
        raise UserError(f"{path}: not a session log (the first event must be 'session')")
    model, policy = model_from_record(events[0])
    filt = BeliefFilter(model, sensors=record_sensors(events[0], model))
    pending: dict[int, list[Observation]] = {}
    for number, record in enumerate(events[1:], start=2):
        try:
            done = _replay_event(record, model, policy, filt, pending, result)
        except (KeyError, ValueError, TypeError) as exc:
            raise UserError(f"{path}: event {number} ({record.get('event')!r}) is malformed: {exc!r}") from None
        if done:
            return result
    return result


def _belief_difference(logged: dict[str, Any], recomputed: dict[str, float]) -> str | None:
    if set(logged) != set(recomputed):
        return f"logged items {sorted(logged)}, model items {sorted(recomputed)}"
    ids = sorted(logged)
    a = np.array([logged[i] for i in ids])
    b = np.array([recomputed[i] for i in ids])
    worst = int(np.argmax(np.abs(a - b)))
    if abs(a[worst] - b[worst]) > TOLERANCE:
        return f"{ids[worst]}: logged {a[worst]:.12g}, recomputed {b[worst]:.12g}"
    return None


def _replay_event(
    record: dict[str, Any],
    model,
    policy,
    filt: BeliefFilter,
    pending: dict[int, list[Observation]],
    result: ReplayResult,
) -> bool:
    """Replay one event; True when a step differs (``result.mismatch`` says how)."""
    kind = record["event"]
    if kind == "trial" and record["status"] == "started":
        filt.reset()
    elif kind == "observation":
        pending.setdefault(record["step"], []).append(Observation.from_json(record["observation"]))
    elif kind == "belief":
        filt.step(pending.pop(record["step"], []), record["t"])
        result.steps += 1
        difference = _belief_difference(record["belief"], filt.belief.as_dict())
        if difference:
            result.mismatch = f"step {record['step']} (t={record['t']:.3f}s): belief differs: {difference}"
            return True
    elif kind == "action":
        logged = Action.from_json(record["action"], model.item_ids)
        recomputed = decide_and_act(
            model, filt, policy, None, record["t"]
        ).action  # a pick's trial events reset the filter
        result.decisions += 1
        if recomputed != logged:
            ids = model.item_ids
            result.mismatch = (
                f"step {record['step']} (t={record['t']:.3f}s): action differs: "
                f"logged {logged.label(ids)}, recomputed {recomputed.label(ids)}"
            )
            return True
    return False
