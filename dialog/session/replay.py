"""Replay a session log: recompute every step from the logged observations and compare.

Each ``session`` event starts a replay of its own (``--log`` appends, so one file may
hold several sessions): its domain text and settings rebuild the model and the policy
(same seed). Each ``belief`` event is recomputed from the observations logged for its
step, and each ``action`` event is decided again from the recomputed belief: a seeded
policy makes the same calls in the same order, so it must choose the same actions. The
first step that differs is named.

Before an event is replayed it must be readable (``dialog.session.log``) and in its
place: steps numbered 1, 2, ... with one belief each, an observation logged for the
step about to be taken, at most one action per step, trials started and ended in
turn, step times that never go back, and nothing after ``end`` (whose step count must
match, as must the trial under way: none when the last trial ended the session, one when
the input ran out). A line that is not is a damaged log, named by its line: the session fails, and
the sessions after it are still replayed. Only a torn last line (a session killed
mid-write) is skipped, with a note.

A session with no ``end`` event is what a session killed with SIGKILL leaves, or a log cut
short (``head -n``): it is replayed up to its last event, and a note says the session has
no end after that line (``ReplayResult.ended`` is False). That is not damage, as a torn
last line is not: every event written was replayed. A header with nothing after it is a
session killed or cut right after it when it is the log's last line, else a duplicated
header, which is damage (the two cannot be told apart in the middle of a log: a session
restarted with the same settings writes the same header).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dialog.acting import InvalidAction, checked_action
from dialog.actions import Action
from dialog.errors import UserError
from dialog.filter import BeliefFilter
from dialog.observation import Observation
from dialog.policy import resolve_policy
from dialog.session.log import LogLine, read_lines
from dialog.session.setup import model_from_record, record_sensors
from dialog.turns import Handovers, decide_and_act

TOLERANCE = 1e-9


@dataclass
class ReplayResult:
    """One session of a log, replayed: what matched, the first step that differs, or the damage."""

    line: int = 0  # the line of the session's header
    steps: int = 0
    decisions: int = 0
    mismatch: str | None = None
    error: str | None = None  # "LOG:LINE: why", when a line of the session cannot be replayed
    # False: the log stops before the session's 'end' event (killed, or the log was cut); None: not
    # known, the session failed before its end
    ended: bool | None = True

    @property
    def ok(self) -> bool:
        return self.mismatch is None and self.error is None


@dataclass
class LogReplay:
    """Every session of a log, in order; ``error`` for damage that belongs to no session."""

    path: str
    sessions: list[ReplayResult] = field(default_factory=list)
    error: str | None = None
    notes: list[str] = field(default_factory=list)  # torn last lines, skipped; sessions with no end

    @property
    def ok(self) -> bool:
        return self.error is None and bool(self.sessions) and all(s.ok for s in self.sessions)

    @property
    def steps(self) -> int:
        return sum(s.steps for s in self.sessions)

    @property
    def decisions(self) -> int:
        return sum(s.decisions for s in self.sessions)

    @property
    def mismatch(self) -> str | None:
        """The first step that differs, in any session."""
        return next((s.mismatch for s in self.sessions if s.mismatch), None)

    @property
    def first_error(self) -> str | None:
        """The first damage: the log's own (a line before any session), else any session's."""
        return self.error or next((s.error for s in self.sessions if s.error), None)


def replay(path: str) -> LogReplay:
    """Replay every session of the log at ``path``; ``UserError`` when it cannot be read at all."""
    log = LogReplay(path)
    session: _SessionReplay | None = None
    for line in read_lines(path):
        if line.kind == "session":
            if session is not None:
                log.sessions.append(session.finish(last=False))
            session = _SessionReplay(path, line, log.notes)
        elif session is not None:
            session.feed(line)
        elif line.torn:
            log.notes.append(f"{path}:{line.number}: {line.problem}; skipped")
        elif log.error is None:
            why = line.problem or f"the log must begin with a 'session' event, not {line.kind!r}"
            log.error = f"{path}:{line.number}: {why}"
    if session is not None:
        log.sessions.append(session.finish(last=True))
    elif log.error is None:
        log.error = f"{path}: not a session log (no 'session' event)"
    return log


class _SessionReplay:
    """The replay of one session, fed its lines in order."""

    def __init__(self, path: str, header: LogLine, notes: list[str]):
        assert header.record is not None
        self.path, self.notes = path, notes
        self.result = ReplayResult(line=header.number)
        self.last_line = header.number  # the session's last event read, torn lines aside
        self.header = header.record
        self.order = EventOrder()
        try:
            self.model, self.policy = model_from_record(header.record, f"{path}:{header.number}")
        except UserError as exc:
            self.result.error = str(exc)
            return
        try:
            self.filter = BeliefFilter(self.model, sensors=record_sensors(header.record, self.model))
        except UserError as exc:
            self.result.error = f"{path}:{header.number}: {exc}"
        self.pending: dict[int, list[Observation]] = {}
        self.handovers = Handovers(self.model)

    @property
    def done(self) -> bool:
        return not self.result.ok

    def feed(self, line: LogLine) -> None:
        if self.done:
            return
        if line.torn:
            self.notes.append(f"{self.path}:{line.number}: {line.problem}; skipped")
            return
        self.last_line = line.number
        record = line.record
        if record is None:
            self._fail(line, line.problem or "unreadable")
            return
        problem = self.order.check(record) or action_problem(record, self.model)
        if problem:
            self._fail(line, problem)
            return
        if record["event"] == "sensors":  # a source redeclared what it delivers: the loop replanned
            self._replan(line, record)
            return
        try:
            _replay_event(record, self.model, self.policy, self.filter, self.pending, self.result, self.handovers)
        except (KeyError, ValueError, TypeError, UserError) as exc:
            self._fail(line, f"the {record['event']!r} event is malformed: {exc}")

    def _replan(self, line: LogLine, record: dict[str, Any]) -> None:
        try:
            sensors = record_sensors(record, self.model)
            self.policy = resolve_policy(self.model, self.header["policy"], seed=self.header["seed"], sensors=sensors)
        except UserError as exc:
            self._fail(line, f"the 'sensors' event is malformed: {exc}")
            return
        self.filter.use_sensors(sensors)

    def finish(self, last: bool) -> ReplayResult:
        """The result, once the session's lines are over; ``last``: the log's lines are over too."""
        if self.done:  # failed: its lines after the failure were not read
            self.result.ended = None
            return self.result
        problem = self.order.at_end()
        if problem and not last:  # the log's last header with nothing after it is a session killed right after it
            self.result.error = f"{self.path}:{self.result.line}: {problem}"
        elif not self.order.ended:
            self.result.ended = False
            self.notes.append(
                f"{self.path}:{self.last_line}: the session of line {self.result.line} has no 'end' event after "
                "this line: the session was killed or the log was cut; replayed up to here"
            )
        return self.result

    def _fail(self, line: LogLine, problem: str) -> None:
        self.result.error = f"{self.path}:{line.number}: {problem}"


class EventOrder:
    """Where each event of a session may come, whatever the loop decided (see the module's docstring)."""

    def __init__(self) -> None:
        self.step = 0  # the last step taken
        self.step_t = 0.0  # its time: its observations and its action carry it too
        self.t = 0.0  # the latest time of a step or a trial event: no step comes before it
        self.observed_t: float | None = None  # the time of observations logged for the next step
        self.action: dict[str, Any] | None = None  # the last step's action
        self.trial = 0  # the last trial started
        self.under_way = False
        self.ended = False
        self.events = 0

    def check(self, record: dict[str, Any]) -> str | None:
        """Why ``record`` cannot come here, or None; the order is updated for what comes next."""
        kind = record["event"]
        self.events += 1
        if self.ended:
            return f"{_an(kind)} {kind!r} event after the session's 'end'"
        if kind == "trial":
            return self._trial(record)
        if kind == "end":
            self.ended = True
            cut = record["reason"] == "interrupted"  # ctrl-C may come between a step's start and its belief
            if not self.step <= record["steps"] <= self.step + cut:
                return f"the 'end' event counts {record['steps']} steps, the log has {self.step}"
            # the last trial ended the session, or the input ended while the next one waited for it
            expected = {"trials": False, "end of input": True}.get(record["reason"], self.under_way)
            if self.under_way != expected:
                state = f"trial {self.trial} under way" if self.under_way else "no trial under way"
                return f"the session ends for {record['reason']!r} with {state}"
            return self._not_before(record["t"], "the session's end")
        if kind not in ("observation", "belief", "action"):
            return None
        if not self.under_way:
            return f"{_an(kind)} {kind!r} event while no trial is under way"
        if kind != "observation" and record["trial"] != self.trial:
            return f"{_an(kind)} {kind!r} event of trial {record['trial']} during trial {self.trial}"
        if kind == "observation":
            return self._observation(record["step"], record["t"])
        if kind == "belief":
            return self._belief(record["step"], record["t"])
        return self._action(record)

    def _not_before(self, t: float, what: str) -> str | None:
        if t < self.t:
            return f"{what} at {t:g} s, before {self.t:g} s, when the event before it happened"
        self.t = t
        return None

    def _trial(self, record: dict[str, Any]) -> str | None:
        number, status = record["trial"], record["status"]
        if status == "started":
            if self.under_way:
                return f"trial {number} started while trial {self.trial} is under way"
            if number != self.trial + 1:
                return f"trial {number} started after trial {self.trial}"
            self.trial, self.under_way = number, True
        elif not self.under_way or number != self.trial:
            state = "under way" if self.under_way else "over"
            return f"trial {number} {status}, but the trial {state} is trial {self.trial}"
        elif status == "picked" and (
            self.action is None or self.action != {"kind": "pick", "item": record.get("item")}
        ):
            return f"trial {number} picked {record.get('item')!r}, but step {self.step} did not pick it"
        else:
            self.under_way = False
        return self._not_before(record["t"], f"trial {number} {status}")

    def _observation(self, step: int, t: float) -> str | None:
        if step != self.step + 1:
            return f"an observation for step {step} after step {self.step}"
        if self.observed_t is not None and t != self.observed_t:
            return f"observations for step {step} at {self.observed_t:g} s and at {t:g} s"
        self.observed_t = t
        return None

    def _belief(self, step: int, t: float) -> str | None:
        if step != self.step + 1:
            return f"step {step} after step {self.step}"
        if self.observed_t is not None and t != self.observed_t:
            return f"step {step} at {t:g} s, its observations at {self.observed_t:g} s"
        self.step, self.step_t, self.observed_t, self.action = step, t, None, None
        return self._not_before(t, f"step {step}")

    def _action(self, record: dict[str, Any]) -> str | None:
        step = record["step"]
        if step != self.step or self.action is not None:
            had = " had its action" if self.action is not None else ""
            return f"an action for step {step} after step {self.step}{had}"
        if record["t"] != self.step_t:
            return f"the action of step {step} at {record['t']:g} s, the step at {self.step_t:g} s"
        self.action = {"kind": record["action"]["kind"], "item": record["action"].get("item")}
        return None

    def at_end(self) -> str | None:
        """Why the session cannot end here, or None."""
        return None if self.events else "a session header with no events after it (a duplicated line?)"


def action_problem(record: dict[str, Any], model) -> str | None:
    """Why a logged action is none of the model's actions, or None."""
    if record["event"] != "action":
        return None
    try:
        checked_action(model, Action.from_json(record["action"], model.item_ids))
    except InvalidAction as exc:
        return f"the 'action' event is malformed: {exc}"
    except ValueError:  # not among the model's item ids
        return f"the 'action' event is malformed: unknown item {record['action'].get('item')!r}"
    return None


def _belief_difference(logged: dict[str, Any], recomputed: dict[str, float]) -> str | None:
    if set(logged) != set(recomputed):
        missing, extra = sorted(set(recomputed) - set(logged)), sorted(set(logged) - set(recomputed))
        said = [f"lacks {', '.join(missing)}"] if missing else []
        said += [f"has {', '.join(map(repr, extra))}, not an item of the model"] if extra else []
        return f"the logged belief {' and '.join(said)}"
    ids = sorted(logged)
    a = np.array([logged[i] for i in ids])
    b = np.array([recomputed[i] for i in ids])
    gaps = np.abs(a - b)
    worst = int(np.argmax(np.where(np.isnan(gaps), np.inf, gaps)))
    if not gaps[worst] <= TOLERANCE:  # NaN recomputed is a difference too
        return f"{ids[worst]}: logged {a[worst]:.12g}, recomputed {b[worst]:.12g}"
    return None


def _replay_event(
    record: dict[str, Any],
    model,
    policy,
    filt: BeliefFilter,
    pending: dict[int, list[Observation]],
    result: ReplayResult,
    handovers: Handovers,
) -> bool:
    """Replay one event; True when a step differs (``result.mismatch`` says how)."""
    kind = record["event"]
    if kind == "trial" and record["status"] == "started":
        filt.reset(handovers.prior()[0])  # the items handed over before give the trial's prior
    elif kind == "trial" and record["status"] == "picked":
        handovers.handed(model.world.index(record["item"]))
    elif kind == "disabled":  # the session took the plugin out here (it failed or overran its budget)
        model.faults.disable(record["plugin"], record["reason"])
    elif kind == "observation":
        pending.setdefault(record["step"], []).append(Observation.from_json(record["observation"]))
    elif kind == "belief":
        filt.step(pending.pop(record["step"], []), record["t"], time_update=record.get("time_update", True))
        result.steps += 1
        difference = _belief_difference(record["belief"], filt.belief.as_dict())
        if difference:
            result.mismatch = f"step {record['step']} (t={record['t']:.3f}s): belief differs: {difference}"
            return True
    elif kind == "action":
        logged = Action.from_json(record["action"], model.item_ids)
        # the same decide-and-act step as the loop's (a pick's trial events reset the filter)
        recomputed = decide_and_act(model, filt, policy, None, record["t"]).action
        result.decisions += 1
        if recomputed != logged:
            ids = model.item_ids
            result.mismatch = (
                f"step {record['step']} (t={record['t']:.3f}s): action differs: "
                f"logged {logged.label(ids)}, recomputed {recomputed.label(ids)}"
            )
            return True
    return False


def _an(word: str) -> str:
    """The article before ``word`` in a message: "an 'observation'", "a 'trial'"."""
    return "an" if word[:1] in "aeiou" else "a"
