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
the thesis's streams does not fit a chat; the refusal names the ``deixis solve`` that fits, with the
file's solver, options and seed, writing a new file) or
format version, or when it is not a policy file at all. Every field is checked before it is
used: the options against the solver's own ``Config`` (the limits ``deixis solve --option``
enforces), the sensors against the modes there are, and the solver's ``policy`` data by the
solver's ``load_policy``, whose failure of any kind is one line naming the file; what it gives is
checked and named as ``solver_policy`` names a solved one (``labelled_policy``).
"""

from __future__ import annotations

import hashlib
import json
import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from dialog.errors import UserError, first_validation_error
from dialog.model import DialogModel, component_label
from dialog.pomdp import compile_pomdp
from dialog.registry import UnknownComponent
from dialog.sensors import Sensors
from dialog.solver import domain_solver_options, labelled_policy
from dialog.spec import ModelSpec

FORMAT = "deixis-policy"
VERSION = 1
DEFAULT_SOLVER = "perseus"  # ``deixis solve``'s ``--solver``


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
    seed: int | None = None  # ``deixis solve --seed``; None: a file made before it was written (seed 0)
    policy: dict[str, Any]


def fingerprint(model: DialogModel) -> str:
    """sha256 of the domain's canonical JSON: any change to the domain file's content changes it."""
    return hashlib.sha256(model.domain.model_dump_json().encode()).hexdigest()


def write_policy_file(
    path: str | Path,
    model: DialogModel,
    solver: str,
    options: dict[str, Any],
    policy,
    sensors: Sensors | None = None,
    seed: int = 0,
) -> None:
    """Write ``policy``, solved by ``solver`` with ``options`` and ``seed`` for ``model`` observed by
    ``sensors`` (None: all streamed)."""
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
        seed=seed,
        policy=payload,
    )
    try:
        Path(path).write_text(envelope.model_dump_json() + "\n")
    except OSError as exc:
        raise UserError(f"cannot write the policy file {path}: {exc.strerror}") from None


def _kinds(kinds: list[str]) -> str:
    return ", ".join(kinds) if kinds else "none"


def read_policy_file(
    path: str | Path, model: DialogModel, sensors: Sensors | None = None, command: Sequence[str] | None = None
):
    """The policy in ``path``, for ``model`` observed by ``sensors`` (None: all streamed);
    ``UserError`` when the file does not fit them. ``command``: DOMAIN and the model's options
    as the user gave them, for the ``deixis solve`` the refusal names (None: spelled out from ``model``)."""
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
    _check_fits(path, envelope, model, sensors, command)
    try:
        solver = model.registry.get("solver", envelope.solver)
    except UnknownComponent:
        raise UserError(f"{path} was solved by {envelope.solver!r}, a solver that is not installed") from None
    try:
        solver.Config.model_validate(envelope.options)
    except ValidationError as exc:
        raise UserError(f"{path} is not a valid policy file: options.{first_validation_error(exc)}") from None
    label = component_label(model.registry, "solver", envelope.solver)
    try:
        loaded = solver.load_policy(compile_pomdp(model, sensors), envelope.policy)
    except UserError as exc:  # it cannot load policy files
        raise UserError(f"{path} was solved by {envelope.solver!r}: {exc}") from None
    except ValueError as exc:
        raise UserError(f"{path} is not a valid {envelope.solver} policy: {exc}") from None
    except Exception as exc:  # a solver plugin's bug, or data its load_policy did not check: one line, no traceback
        raise UserError(f"{path}: {label} failed to load its policy: {exc!r}") from None
    return labelled_policy(loaded, label, f"{path}: {label} failed to load its policy: load_policy")


def _check_fits(
    path, envelope: PolicyEnvelope, model: DialogModel, sensors: Sensors, command: Sequence[str] | None
) -> None:
    """Refuse a file solved for another domain, domain version, layout, feedback, modalities, items or sensors."""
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
    if envelope.items != list(model.item_ids):  # the α-vectors' entries are in this order
        raise UserError(f"{path} is not a valid policy file: items: not this domain's, {', '.join(model.item_ids)}")
    try:
        solved_for = Sensors.with_modes(model, envelope.sensors) if envelope.sensors else Sensors.streaming(model)
    except ValueError as exc:
        raise UserError(f"{path} is not a valid policy file: sensors: {exc}") from None
    if solved_for != sensors:
        raise UserError(
            f"{path} was solved for sensors ({solved_for.describe()}), not this session's ({sensors.describe()}): "
            + _solve_advice(path, envelope, model, sensors, command)
        )


def _solve_advice(
    path, envelope: PolicyEnvelope, model: DialogModel, sensors: Sensors, command: Sequence[str] | None
) -> str:
    """The ``deixis solve`` that makes the refused file's policy (its solver, options and seed) for
    ``sensors``, or what to do when none can. It writes a new file (``_fitting_name``): the refused one
    still fits the sensors it was solved for."""
    from dialog.session.setup import inputs_for

    inputs = inputs_for(model, sensors)
    if inputs is None:
        return (
            "no deixis solve --input gives these sensors; use --policy perseus to solve for them as the session starts"
        )
    if command is None:
        spelled = ModelSpec(model.domain.name, model.world.layout_name, model.feedback_kinds, list(model.modalities))
        command = spelled.command_arguments()
    inputs_args = [arg for name in inputs for arg in ("--input", name)]
    solved_as = _solved_as(envelope, model)
    output = ["-o", _fitting_name(path, inputs)]
    return "make one with: " + shlex.join(["deixis", "solve", *command, *inputs_args, *solved_as, *output])


def _solved_as(envelope: PolicyEnvelope, model: DialogModel) -> list[str]:
    """``--solver``, ``--option``s and ``--seed`` of the ``deixis solve`` that made ``envelope``'s policy:
    each only where it is not ``deixis solve``'s default (an option: not its solver's default)."""
    args = [] if envelope.solver == DEFAULT_SOLVER else ["--solver", envelope.solver]
    try:  # what deixis solve starts from: the solver's defaults and the domain's policy options for it
        start = domain_solver_options(model.domain, envelope.solver)
        defaults = model.registry.get("solver", envelope.solver).Config.model_validate(start).model_dump()
    except (UnknownComponent, ValidationError):  # not installed, or an option without a default: all of them
        defaults = {}
    for key, value in envelope.options.items():
        if key not in defaults or defaults[key] != value:
            args += ["--option", f"{key}={_yaml_value(value)}"]
    return args + (["--seed", str(envelope.seed)] if envelope.seed else [])


def _yaml_value(value: Any) -> str:
    """``value`` as ``--option`` reads it back exactly (YAML 1.1: ``1.0e-05``, ``.inf``, ``'yes'``;
    JSON's ``1e-05`` and ``Infinity`` read as strings)."""
    return yaml.safe_dump(value, default_flow_style=True).removesuffix("\n...\n").removesuffix("\n")


def _fitting_name(path, inputs: Sequence[str]) -> str:
    """Where the suggested ``deixis solve`` writes: beside ``path``, named after it and the inputs
    (``fetch.json`` for ``--input text``: ``fetch-text.json``)."""
    refused = Path(path)
    return str(refused.with_name(f"{refused.stem}-{'-'.join(inputs)}{refused.suffix or '.json'}"))
