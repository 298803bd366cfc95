"""Session logs read into the evidence a fit needs: per trial, each modality's groups of
observations in the context the filter read them in, and the trial's outcome where it is known.

The log is read as ``deixis replay`` reads it (``dialog.session.log.read_lines``: bounded, every
event validated), and the steps are taken apart as the filter takes them in
(``dialog.filter.BeliefFilter``): a step's observations grouped by the question pending when
each was made (docs/model.md §5d), each modality asked about the observations of its kinds, and,
if it streams in that session (``Sensors.planned_always``), about a step that had none of them.

**Outcomes.** A trial's desired item is known when its ``trial`` event names it (``desired``: a
simulated trial, or a study whose participants were told what to ask for), or when the robot
picked and the person did not correct the pick: a negative answer word (``no``) within
``CORRECTION_S`` of the pick, before the next trial's first question, marks the pick wrong.
Every other trial (a corrected pick, a timeout, an abandoned trial) is unknown, for EM.

**Damage.** Every session must be of the fit's domain, layout and modalities (the logged
domain's text, parsed, equal to the fit's domain; the same layout; the same modalities): a session
of another is refused with one line naming it and the first difference (``ForeignLog``). Each line
must be readable and in its place as ``deixis replay`` has it (``EventOrder``: sessions, trials,
steps, observations, beliefs, actions and ``end`` in order; an action one of the model's), and a
trial's ``desired`` must be one of the domain's items. A line that is not damages its session:
the trial under way and the rest of the session are skipped (the trials that ended before it are
kept), and the line is counted. A torn last line (a session killed mid-write) is counted apart,
as replay notes it. The logged beliefs are not recomputed (docs/fitting.md, "Damaged or foreign
input"): a deleted observation is caught by ``deixis replay`` only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError

from dialog.actions import PICK, Action
from dialog.context import Question, StepContext
from dialog.domain.errors import DomainError
from dialog.domain.schema import Domain
from dialog.errors import UserError, first_validation_error
from dialog.filter import BeliefFilter
from dialog.model import DialogModel
from dialog.observation import Observation
from dialog.session.events import FORMAT, VERSION, SessionHeader
from dialog.session.log import LogLine, read_lines
from dialog.session.replay import EventOrder, action_problem
from dialog.session.setup import logged_domain, record_sensors

CORRECTION_S = 3.0  # a "no" this soon after a pick corrects it (assumption: the answer window's 2 s and a reaction)

OUTCOMES = ("logged", "em")  # use the outcomes the logs know, or treat every trial as unknown


class ForeignLog(UserError):
    """A session of another domain or layout than the fit's, or a log that is not a session log."""


@dataclass
class Trial:
    where: str  # LOG:LINE of its 'started' event
    groups: dict[str, list[tuple[StepContext, tuple[Observation, ...]]]]
    desired: int | None = None  # known outcome
    picked: int | None = None
    picked_at: float | None = None
    epochs: dict[str, list[int]] = field(default_factory=dict)  # per modality, each group's epoch
    openers: list[str] = field(default_factory=list)  # the action that opened each epoch
    current: int = -1  # the epoch under way

    def closed(self) -> Trial:
        """The trial as the fit uses it: the epoch no decision ended (a timeout's) is not one."""
        if self.current >= 0:
            self.openers, self.current = self.openers[: self.current], -1
        last = len(self.openers)
        self.epochs = {name: [e if e < last else -1 for e in epochs] for name, epochs in self.epochs.items()}
        return self


@dataclass
class Evidence:
    """Every trial of the logs, and what had to be skipped."""

    domain: Domain
    text: str  # the logged domain's text (the file the fitted values go into)
    file: str  # the file it was logged from
    layout: str | None
    feedback: list[str]
    modalities: list[str]
    trials: list[Trial] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  # "LOG:LINE: why", lines that could not be read
    torn: list[str] = field(default_factory=list)  # torn last lines (killed sessions)
    sessions: int = 0
    texts: set[str] = field(default_factory=set)  # logged domain texts found to be the fit's domain

    @property
    def known(self) -> int:
        return sum(t.desired is not None for t in self.trials)


def header_domain(record: dict[str, Any], where: str, registry: Any = None) -> tuple[SessionHeader, Domain]:
    """The session header and its logged domain; ``ForeignLog`` for a log of another format."""
    if record.get("format") != FORMAT or record.get("version") != VERSION:
        raise ForeignLog(f"{where}: not a {FORMAT} log of version {VERSION}")
    try:
        header = SessionHeader.model_validate(record)
    except ValidationError as exc:
        raise ForeignLog(f"{where}: the 'session' event is malformed: {first_validation_error(exc)}") from None
    try:
        return header, logged_domain(header, where, registry)
    except DomainError as exc:
        raise ForeignLog(str(exc.problems[0])) from None


def first_difference(ours: Any, theirs: Any, path: str = "") -> tuple[str, Any, Any] | None:
    """The first key (dotted) where two parsed domains differ, with both values; None when equal."""
    if isinstance(ours, dict) and isinstance(theirs, dict):
        for key in [*ours, *(k for k in theirs if k not in ours)]:
            found = first_difference(ours.get(key), theirs.get(key), f"{path}.{key}" if path else str(key))
            if found:
                return found
        return None
    if isinstance(ours, list) and isinstance(theirs, list) and len(ours) == len(theirs):
        for index, (a, b) in enumerate(zip(ours, theirs, strict=True)):
            found = first_difference(a, b, f"{path}[{index}]")
            if found:
                return found
        return None
    return None if ours == theirs else (path, ours, theirs)


class _Reader:
    """One log file's sessions, fed line by line into ``evidence``; a damaged line ends its session."""

    def __init__(self, evidence: Evidence, model: DialogModel, path: str, first: str):
        self.evidence, self.model, self.path, self.first = evidence, model, path, first
        self.filter = BeliefFilter(model)
        self.trial: Trial | None = None
        self.last: Trial | None = None  # the trial that ended last (a pick that may be corrected)
        self.pending: list[Observation] = []
        self.silent_at: dict[str, int] = {}  # the silent group of the period's step, by modality
        self.streams: frozenset[str] = frozenset()
        self.ids = model.item_ids
        self.negative = model.world.negative_words
        self.order: EventOrder | None = None  # None: no session under way, or its rest is skipped
        self.header = ""  # LOG:LINE of the session's header

    def session(self, record: dict[str, Any], where: str) -> None:
        ev = self.evidence
        if record.get("format") != FORMAT or record.get("version") != VERSION:
            raise ForeignLog(f"{where}: not a {FORMAT} log of version {VERSION}")
        known = record.get("domain_text") in ev.texts and record.get("layout") == ev.layout
        if not known:  # parsed once per text: a simulated log repeats its domain in every trial's header
            header, domain = header_domain(record, where, self.model.registry)
            difference = first_difference(ev.domain.model_dump(), domain.model_dump())
            if difference or header.layout != ev.layout:
                what = (
                    f"layout {header.layout!r}, the fit's {ev.layout!r}"
                    if difference is None
                    else f"{difference[0]}: {difference[2]!r}, the fit's {difference[1]!r}"
                )
                raise ForeignLog(
                    f"{where}: a session of domain {domain.name!r} that differs from the fit's domain "
                    f"{ev.domain.name!r} at {what} (fit one domain and layout at a time)"
                )
            ev.texts.add(header.domain_text)
        if list(record.get("modalities", ())) != ev.modalities:
            raise ForeignLog(
                f"{where}: a session with the modalities {', '.join(record.get('modalities', ())) or 'none'}; "
                f"{self.first} has {', '.join(ev.modalities) or 'none'} (fit one set of modalities at a time)"
            )
        self.end_session()
        try:
            sensors = record_sensors(record, self.model)
        except UserError as exc:
            raise ForeignLog(f"{where}: {exc}") from None
        self.streams = frozenset(name for name in self.model.modalities if sensors.planned_always(name))
        self.trial, self.last, self.pending = None, None, []
        self.order, self.header = EventOrder(), where
        ev.sessions += 1

    def line(self, line: LogLine, where: str) -> None:
        """A line of the session under way: its event taken in, or the session damaged from here."""
        if self.order is None:
            if line.record is None:  # unreadable in a session already damaged: counted too
                self.evidence.skipped.append(f"{where}: {line.problem}")
            return
        record = line.record
        problem: str | None = line.problem or "unreadable"
        if record is not None:
            problem = self.order.check(record) or action_problem(record, self.model) or self._desired(record)
        if not problem:
            assert record is not None
            try:
                self.event(record, where)
                return
            except (KeyError, TypeError, ValueError, UserError) as exc:
                problem = f"the {record['event']!r} event is malformed: {exc}"
        self.evidence.skipped.append(f"{where}: {problem}")
        self.trial, self.last, self.order = None, None, None  # the trial under way is not evidence

    def _desired(self, record: dict[str, Any]) -> str | None:
        desired = record.get("desired") if record["event"] == "trial" else None
        if desired is not None and desired not in self.ids:
            return f"trial {record['trial']} {record['status']}: its desired item {desired!r} is not the domain's"
        return None

    def end_session(self) -> None:
        """The session's last trial, if under way, and its check that it had events."""
        if self.order is not None:
            problem = self.order.at_end()
            if problem:
                self.evidence.skipped.append(f"{self.header}: {problem}")
        self.flush()
        self.order = None

    def event(self, record: dict[str, Any], where: str) -> None:
        kind = record["event"]
        if kind == "trial":
            self._trial(record, where)
        elif kind == "sensors":  # a source redeclared what it delivers: the streams change from here
            sensors = record_sensors(record, self.model)
            self.streams = frozenset(name for name in self.model.modalities if sensors.planned_always(name))
        elif self.trial is None:
            return
        elif kind == "observation":
            self.pending.append(Observation.from_json(record["observation"]))
        elif kind == "belief":
            self._step(record["t"], record.get("time_update", True))
        elif kind == "action":
            self._action(record)
        elif kind == "no_evidence":
            self._maybe_correction(Observation.from_json(record["observation"]), record["t"])

    def flush(self) -> None:
        """A trial the log ends in the middle of (the input ran out, the session was killed): unknown."""
        if self.trial is not None and any(self.trial.groups.values()):
            self.evidence.trials.append(self.trial.closed())
        self.trial = None

    def _trial(self, record: dict[str, Any], where: str) -> None:
        if record["status"] == "started":
            self.flush()
            self.trial = Trial(where, {name: [] for name in self.model.modalities})
            self.trial.epochs = {name: [] for name in self.model.modalities}
            self.filter.reset()
            self.pending, self.silent_at = [], {}
            return
        trial, self.trial = self.trial, None
        if trial is None:
            return
        desired = record.get("desired")  # one of the items (``_desired``) or absent
        if isinstance(desired, str):
            trial.desired = self.ids.index(desired)
        elif record["status"] == "picked" and record.get("item") in self.ids:
            trial.desired = trial.picked = self.ids.index(record["item"])
            trial.picked_at = record["t"]
        if any(trial.groups.values()):
            self.evidence.trials.append(trial.closed())
        self.last = trial

    def _step(self, now: float, time_update: bool) -> None:
        """A step's observations, by modality and context, read as the filter read them
        (``BeliefFilter.step``): a streamed modality's silence counts in a period's step only, and
        a measurement update alone that brings its observations takes the period's silence back."""
        assert self.trial is not None
        if time_update:
            self.silent_at.clear()
        observations, self.pending = self.pending, []
        for o in observations:
            self._maybe_correction(o, now)
        grouped: dict[StepContext, list[Observation]] = {}
        for o in observations:
            grouped.setdefault(self.filter.context_for(o, now), []).append(o)
        own = self.filter.context(now)
        for name, kinds in self.model.reads.items():
            groups = [(ctx, tuple(o for o in group if o.kind in kinds)) for ctx, group in grouped.items()]
            groups = [(ctx, group) for ctx, group in groups if group]
            if not groups and name in self.streams and time_update:
                groups = [(own, ())]
                self.silent_at[name] = len(self.trial.groups[name])
            elif groups and name in self.silent_at:
                del self.trial.groups[name][self.silent_at[name]]
                del self.trial.epochs[name][self.silent_at.pop(name)]
            self.trial.groups[name].extend(groups)
            self.trial.epochs[name].extend([self.trial.current] * len(groups))

    def _action(self, record: dict[str, Any]) -> None:
        action = Action.from_json(record["action"], self.ids)  # its item checked (``action_problem``)
        trial = self.trial
        assert trial is not None
        trial.current = -1  # this decision ends the epoch under way
        if action.kind == PICK:
            return
        if action.is_question and action.item is not None:
            self.filter.asked(Question(action.kind, action.item), record["t"])
        trial.openers.append(action.kind)
        trial.current = len(trial.openers) - 1

    def _maybe_correction(self, observation: Observation, now: float) -> None:
        """A "no" soon after the last trial's pick, before any question: that pick was wrong."""
        last = self.last
        if last is None or last.picked is None or last.picked_at is None or self.filter.asked_times:
            return
        if now - last.picked_at <= CORRECTION_S and any(w in self.negative for w in observation.data.get("words", ())):
            if last.desired == last.picked:
                last.desired = None


def read_evidence(paths: list[str], model: DialogModel, evidence: Evidence) -> Evidence:
    """Every trial of the logs at ``paths`` into ``evidence`` (of ``model``'s domain, layout and modalities)."""
    first = ""  # the first session's header, which the modalities are compared with
    for path in paths:
        reader: _Reader | None = None
        for line in read_lines(path):
            where = f"{path}:{line.number}"
            if line.torn:
                evidence.torn.append(f"{where}: {line.problem}")
            elif line.kind == "session":
                assert line.record is not None
                first = first or where
                reader = reader or _Reader(evidence, model, path, first)
                reader.session(line.record, where)
            elif reader is None:
                why = line.problem or f"a {line.kind!r} event before any 'session' event"
                evidence.skipped.append(f"{where}: {why}")
            else:
                reader.line(line, where)
        if reader is not None:
            reader.end_session()
        else:
            raise ForeignLog(f"{path}: no session in the log (not a session log, or empty)")
    return evidence
