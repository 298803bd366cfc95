"""Session events: one JSON object each, with an ``event`` field, in the log and in ``--json``.

- ``session``: the settings (domain text, layout, policy, feedback, modalities, rate, seed)
- ``trial``: a trial ``started``, or ended ``picked`` / ``timeout`` / ``abandoned`` (a new
  trial asked for by the front end), with the picked ``item``
- ``observation``: an observation with its time, source and the step that consumed it
- ``belief``: the belief after a step: ``{"ITEM_ID": probability, ...}``
- ``action``: a decision, ``{"kind": ..., "item": ...}`` with every action's value, the
  decision time and what the robot waits for now; the robot decides when the rules of a
  turn let it (``dialog.turns``)
- ``no_evidence``: an observation that favoured no item over another, or that a person said or
  typed but no modality of the session reads, with the reason and what the person ``said`` (the
  turn's text as typed: ``/point wrench``)
- ``sensors``: a source changed what it delivers, and the robot plans with these sensors from now on
- ``error``: a plugin or source that failed, by name; the session goes on
- ``disabled``: a plugin taken out of the session from here on (it raised, returned garbage or
  overran its budget: ``dialog.guard``); replay takes it out at the same place
- ``end``: why the session ended

The models below are what a replay (and ``deixis fit``) accepts of each event read back
from a log: every field the writers put there, with its type (strict: a seed is an
integer, not ``"7"`` or ``7.0``; words a list of strings, not a string) and range (every
number finite; a probability within [0, 1]). An optional field may be absent or null.
An observation's ``data`` is checked by its kind (``dialog.payloads``: the built-in kinds,
as the live session checks them where they come in); a third-party kind's data is its
modality's business, and a ``made_at`` that is not a number is ignored, for any kind, as
the session ignores it. Fields the models do not name are left alone.
"""

from __future__ import annotations

import os
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from dialog.bounds import SEED_LIMIT
from dialog.payloads import PAYLOADS, Finite, NonNegative, Payload, Probability

FORMAT = "deixis-session"
VERSION = 1


TRIAL_ENDINGS: dict[str, str] = {"picked": "picked", "timeout": "timed out", "abandoned": "abandoned"}
"""How a trial that ended with each status is said (a new trial asked for abandons the one under way)."""


def event(kind: str, **fields: Any) -> dict[str, Any]:
    return {"event": kind, **fields}


Seconds = NonNegative
Count = Annotated[int, Field(ge=0)]
Index = Annotated[int, Field(ge=1)]  # steps and trials count from 1


class LoggedEvent(BaseModel):
    model_config = ConfigDict(strict=True, extra="ignore")


class SessionHeader(LoggedEvent):
    event: Literal["session"]
    t: Seconds
    format: str  # ``model_from_record`` says which format and version it reads
    version: int
    domain: str
    domain_file: str | None = None
    domain_folder: str | None = None  # where the domain's relative paths started (None: an older log)
    domain_path: str | None = None  # the domain file itself, links followed (None: an older log, or no file)
    domain_text: str
    layout: str | None
    feedback: list[str]
    modalities: list[str]
    policy: str
    seed: Annotated[int, Field(ge=0, lt=SEED_LIMIT)]
    rate_hz: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    timeout_s: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None  # None: trials never time out
    inputs: list[str]
    sensors: dict[str, Literal["streamed", "turns", "absent"]] | None = None  # None: all streamed (older logs)

    @property
    def domain_location(self) -> str | None:
        """Where the session's domain file was: ``domain_path``; in a log from before that field,
        ``domain_file``'s name in ``domain_folder``; in one older still, ``domain_file`` as named
        (relative to where that session ran)."""
        if self.domain_path is not None:
            return self.domain_path
        if self.domain_file is not None and self.domain_folder is not None:
            return os.path.join(self.domain_folder, os.path.basename(self.domain_file))
        return self.domain_file


class TrialEvent(LoggedEvent):
    event: Literal["trial"]
    trial: Index
    status: Literal["started", "picked", "timeout", "abandoned"]
    t: Seconds
    item: str | None = None
    prior: str | None = None  # a started trial's prior, in words ("uniform", ...)
    duration_s: Seconds | None = None  # an ended trial's
    desired: str | None = None  # the item the simulated person wanted (``deixis simulate --log``)


class LoggedObservation(LoggedEvent):
    kind: Annotated[str, Field(min_length=1)]
    data: dict[str, Any]
    time: Finite
    source: str = ""

    @field_validator("data")
    @classmethod
    def _payload_of_its_kind(cls, data: dict[str, Any], info: ValidationInfo) -> dict[str, Any]:
        """The data checked by the observation's kind; a ValidationError here is located under ``data``."""
        PAYLOADS.get(info.data.get("kind", ""), Payload).model_validate(data)
        return data


class ObservationEvent(LoggedEvent):
    event: Literal["observation"]
    step: Index
    t: Seconds
    observation: LoggedObservation


class BeliefEvent(LoggedEvent):
    event: Literal["belief"]
    step: Index
    trial: Index
    t: Seconds
    belief: dict[str, Probability]
    time_update: bool = True  # False: a measurement update alone (dialog.session.loop)


class LoggedAction(LoggedEvent):
    kind: str
    item: str | None = None


class ActionEvent(LoggedEvent):
    event: Literal["action"]
    step: Index
    trial: Index
    t: Seconds
    action: LoggedAction
    text: str | None = None
    values: dict[str, Finite] | None = None  # every candidate action's value; none for a wait that brings nothing
    decision_ms: NonNegative | None = None
    waiting_for: str | None = None


class ErrorEvent(LoggedEvent):
    event: Literal["error"]
    source: str
    message: str
    t: Seconds


class DisabledEvent(LoggedEvent):
    event: Literal["disabled"]
    plugin: str
    reason: str
    t: Seconds


class NoEvidenceEvent(LoggedEvent):
    event: Literal["no_evidence"]
    step: Index
    t: Seconds
    observation: LoggedObservation
    reason: str
    said: str | None = None  # the person's words or command as typed (older logs: none)


class SensorsEvent(LoggedEvent):
    event: Literal["sensors"]
    t: Seconds
    sensors: dict[str, Literal["streamed", "turns", "absent"]]


class EndEvent(LoggedEvent):
    event: Literal["end"]
    reason: str
    t: Seconds
    steps: Count
    idle_fraction: Probability | None = None


EVENT_MODELS: dict[str, type[LoggedEvent]] = {
    "session": SessionHeader,
    "trial": TrialEvent,
    "observation": ObservationEvent,
    "belief": BeliefEvent,
    "action": ActionEvent,
    "error": ErrorEvent,
    "disabled": DisabledEvent,
    "no_evidence": NoEvidenceEvent,
    "sensors": SensorsEvent,
    "end": EndEvent,
}
