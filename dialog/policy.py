"""Choosing the policy a command decides with: a solver by name, or a solved policy file."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from dialog.model import DialogModel

if TYPE_CHECKING:
    from dialog.sensors import Sensors


def resolve_policy(
    model: DialogModel,
    spec: str | None,
    seed: int = 0,
    sensors: Sensors | None = None,
    command: Sequence[str] | None = None,
):
    """``spec`` is a solver name, a policy file, or None for the domain's own solver; the
    policy plans for ``sensors`` (None: every modality streamed, the thesis's lab).
    ``command``: DOMAIN and the model's options as the user gave them (``ModelSpec.command_arguments``),
    for the ``deixis solve`` a refused file's message names (None: spelled out from ``model``)."""
    from dialog.pomdp import compile_pomdp
    from dialog.solver import load_policy_file, solver_policy

    if spec is not None and (spec.endswith(".json") or "/" in spec):
        return load_policy_file(spec, model, sensors, command)
    name = spec or model.domain.policy.name
    options = model.domain.policy.options if spec is None or spec == model.domain.policy.name else {}
    return solver_policy(compile_pomdp(model, sensors), name, options, seed)
