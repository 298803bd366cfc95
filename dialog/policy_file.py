"""Solved policy files: what ``deixis solve`` writes and ``--policy FILE`` reads.

A JSON object::

    {"format": "deixis-policy", "version": 1, "solver": "perseus", "options": {...},
     "domain": {"name": "pvd", "fingerprint": "<sha256 of the domain's canonical JSON>"},
     "layout": "table", "feedback": ["highlight"], "items": ["duck", ...],
     "modalities": ["language", "response", "gesture", "gaze"],
     "sensors": {"language": "streamed", ...}, "policy": {...}}

``policy`` is the solver's own data (Perseus: its α-vector sets per context, with their
actions). The solver named in the file rebuilds the policy with ``load_policy(pomdp, data)``
and writes it with ``policy.to_payload()``. A file is refused, with one sentence naming what
differs, when it was made for another domain (name or contents), layout, feedback set,
set of modalities (``--modalities``), sensors (``deixis solve --input``: a policy planned for
the thesis's streams does not fit a chat) or format version, or when it is not a policy file at all.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from dialog.errors import UserError, first_validation_error
from dialog.model import DialogModel
from dialog.pomdp import compile_pomdp
from dialog.registry import UnknownComponent
from dialog.sensors import Sensors

FORMAT = "deixis-policy"
VERSION = 1


class DomainStamp(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    fingerprint: str


class PolicyEnvelope(BaseModel):
    model_config = ConfigDict(extra="forbid")
    format: str
    version: int
    solver: str
    options: dict[str, Any]
    domain: DomainStamp
    layout: str | None
    feedback: list[str]
    items: list[str]
    modalities: list[str]
    sensors: dict[str, str] | None = None  # None: every modality streamed (files made before sensors)
    policy: dict[str, Any]


def fingerprint(model: DialogModel) -> str:
    """sha256 of the domain's canonical JSON: any change to the domain file's content changes it."""
    return hashlib.sha256(model.domain.model_dump_json().encode()).hexdigest()


def write_policy_file(
    path: str | Path, model: DialogModel, solver: str, options: dict[str, Any], policy, sensors: Sensors | None = None
) -> None:
    """Write ``policy``, solved by ``solver`` for ``model`` observed by ``sensors`` (None: all streamed)."""
    sensors = sensors or Sensors.streaming(model)
    payload = policy.to_payload()
    if payload is None:
        raise UserError(f"solver {solver!r} decides online and has nothing to write; use --policy {solver}")
    envelope = PolicyEnvelope(
        format=FORMAT,
        version=VERSION,
        solver=solver,
        options=options,
        domain=DomainStamp(name=model.domain.name, fingerprint=fingerprint(model)),
        layout=model.world.layout_name,
        feedback=list(model.feedback_kinds),
        items=list(model.item_ids),
        modalities=list(model.modalities),
        sensors=sensors.to_json(),
        policy=payload,
    )
    try:
        Path(path).write_text(envelope.model_dump_json() + "\n")
    except OSError as exc:
        raise UserError(f"cannot write the policy file {path}: {exc.strerror}") from None


def _kinds(kinds: list[str]) -> str:
    return ", ".join(kinds) if kinds else "none"


def read_policy_file(path: str | Path, model: DialogModel, sensors: Sensors | None = None):
    """The policy in ``path``, for ``model`` observed by ``sensors`` (None: all streamed);
    ``UserError`` when the file does not fit them."""
    sensors = sensors or Sensors.streaming(model)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise UserError(f"cannot read the policy file {path}: {exc.strerror}") from None
    try:
        raw = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise UserError(f"{path} is not a policy file: it is not JSON") from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise UserError(f'{path} is not a policy file: it has no "format": "{FORMAT}"')
    if raw.get("version") != VERSION:
        raise UserError(
            f"{path} is policy format version {raw.get('version')!r}, but this Deixis reads version {VERSION}: solve it again"
        )
    try:
        envelope = PolicyEnvelope.model_validate(raw)
    except ValidationError as exc:
        raise UserError(f"{path} is not a valid policy file: {first_validation_error(exc)}") from None
    _check_fits(path, envelope, model, sensors)
    try:
        solver = model.registry.get("solver", envelope.solver)
    except UnknownComponent:
        raise UserError(f"{path} was solved by {envelope.solver!r}, a solver that is not installed") from None
    try:
        return solver.load_policy(compile_pomdp(model, sensors), envelope.policy)
    except UserError as exc:  # it cannot load policy files
        raise UserError(f"{path} was solved by {envelope.solver!r}: {exc}") from None
    except ValueError as exc:
        raise UserError(f"{path} is not a valid {envelope.solver} policy: {exc}") from None


def _check_fits(path, envelope: PolicyEnvelope, model: DialogModel, sensors: Sensors) -> None:
    """Refuse a file solved for another domain, domain version, layout, feedback, modalities or sensors."""
    if envelope.domain.name != model.domain.name:
        raise UserError(f"{path} was solved for domain {envelope.domain.name!r}, not {model.domain.name!r}")
    if envelope.domain.fingerprint != fingerprint(model):
        raise UserError(
            f"{path} was solved for a different version of domain {model.domain.name!r} (its contents changed): solve it again"
        )
    if envelope.layout != model.world.layout_name:
        raise UserError(f"{path} was solved for layout {envelope.layout!r}, not {model.world.layout_name!r}")
    if sorted(envelope.feedback) != sorted(model.feedback_kinds):
        raise UserError(
            f"{path} was solved for feedback {_kinds(envelope.feedback)}, not {_kinds(list(model.feedback_kinds))} (use --feedback)"
        )
    if sorted(envelope.modalities) != sorted(model.modalities):
        raise UserError(
            f"{path} was solved with modalities {_kinds(envelope.modalities)}, not {_kinds(list(model.modalities))} (use --modalities)"
        )
    solved_for = envelope.sensors or Sensors.streaming(model).to_json()
    if solved_for != sensors.to_json():
        found = (
            Sensors.with_modes(model, solved_for).describe() if set(solved_for) == set(model.modalities) else solved_for
        )
        raise UserError(
            f"{path} was solved for sensors ({found}), not this session's ({sensors.describe()}): "
            "solve it again with the same --input"
        )
