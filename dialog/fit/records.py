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

**Damage.** Every session must be of the fit's domain and layout (the logged domain's text,
parsed, equal to the fit's domain; the same layout): a session of another is refused with one
line naming it (``ForeignLog``). A line that cannot be read (torn, not JSON, an unknown or
malformed event) is skipped and counted: the evidence around it is kept. A torn last line (a
session killed mid-write) is counted apart, as replay notes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError

from dialog.actions import PICK, Action
from dialog.context import Question, StepContext
from dialog.domain.errors import DomainError
from dialog.domain.load import parse_domain
from dialog.domain.schema import Domain
from dialog.errors import UserError, first_validation_error
from dialog.filter import BeliefFilter
from dialog.model import DialogModel
from dialog.observation import Observation
from dialog.session.events import FORMAT, VERSION, SessionHeader
from dialog.session.log import read_lines
from dialog.session.setup import record_sensors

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
        return header, parse_domain(header.domain_text, f"{where} (logged domain)", registry)
    except DomainError as exc:
        raise ForeignLog(str(exc.problems[0])) from None


class _Reader:
    """One log file's sessions, fed line by line into ``evidence``."""

    def __init__(self, evidence: Evidence, model: DialogModel, path: str):
        self.evidence, self.model, self.path = evidence, model, path
        self.filter = BeliefFilter(model)
        self.trial: Trial | None = None
        self.last: Trial | None = None  # the trial that ended last (a pick that may be corrected)
        self.pending: list[Observation] = []
        self.streams: frozenset[str] = frozenset()
        self.ids = model.item_ids
        self.negative = model.world.negative_words

    def session(self, record: dict[str, Any], where: str) -> None:
        ev = self.evidence
        if record.get("format") != FORMAT or record.get("version") != VERSION:
            raise ForeignLog(f"{where}: not a {FORMAT} log of version {VERSION}")
        known = record.get("domain_text") in ev.texts and record.get("layout") == ev.layout
        if not known:  # parsed once per text: a simulated log repeats its domain in every trial's header
            header, domain = header_domain(record, where, self.model.registry)
            if domain.model_dump() != ev.domain.model_dump() or header.layout != ev.layout:
                raise ForeignLog(
                    f"{where}: a session of domain {domain.name!r}, layout {header.layout!r}; this fit is of "
                    f"domain {ev.domain.name!r}, layout {ev.layout!r} (fit one domain and layout at a time)"
                )
            ev.texts.add(header.domain_text)
        self.flush()
        sensors = record_sensors(record, self.model)
        self.streams = frozenset(name for name in self.model.modalities if sensors.planned_always(name))
        self.trial, self.last, self.pending = None, None, []
        ev.sessions += 1

    def event(self, record: dict[str, Any], where: str) -> None:
        kind = record["event"]
        if kind == "trial":
            self._trial(record, where)
        elif self.trial is None:
            return
        elif kind == "observation":
            self.pending.append(Observation.from_json(record["observation"]))
        elif kind == "belief":
            self._step(record["t"])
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
            self.pending = []
            return
        trial, self.trial = self.trial, None
        if trial is None:
            return
        desired = record.get("desired")
        if isinstance(desired, str) and desired in self.ids:
            trial.desired = self.ids.index(desired)
        elif record["status"] == "picked" and record.get("item") in self.ids:
            trial.desired = trial.picked = self.ids.index(record["item"])
            trial.picked_at = record["t"]
        if any(trial.groups.values()):
            self.evidence.trials.append(trial.closed())
        self.last = trial

    def _step(self, now: float) -> None:
        assert self.trial is not None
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
            if not groups and name in self.streams:
                groups = [(own, ())]
            self.trial.groups[name].extend(groups)
            self.trial.epochs[name].extend([self.trial.current] * len(groups))

    def _action(self, record: dict[str, Any]) -> None:
        try:
            action = Action.from_json(record["action"], self.ids)
        except ValueError:
            return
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
    """Every trial of the logs at ``paths`` into ``evidence`` (of ``model``'s domain and layout)."""
    for path in paths:
        reader: _Reader | None = None
        for line in read_lines(path):
            where = f"{path}:{line.number}"
            if line.record is None:
                (evidence.torn if line.torn else evidence.skipped).append(f"{where}: {line.problem}")
                continue
            if line.kind == "session":
                reader = reader or _Reader(evidence, model, path)
                reader.session(line.record, where)
            elif reader is None:
                evidence.skipped.append(f"{where}: a {line.kind!r} event before any 'session' event")
            else:
                try:
                    reader.event(line.record, where)
                except (KeyError, TypeError, ValueError) as exc:
                    evidence.skipped.append(f"{where}: the {line.kind!r} event is malformed: {exc}")
        if reader is not None:
            reader.flush()
        else:
            raise ForeignLog(f"{path}: no session in the log (not a session log, or empty)")
    return evidence
