"""Choosing the policy a command decides with: a solver by name, or a solved policy file."""

from __future__ import annotations

from dialog.model import DialogModel


def resolve_policy(model: DialogModel, spec: str | None, seed: int = 0):
    """``spec`` is a solver name, a policy file, or None for the domain's own solver."""
    from dialog.pomdp import compile_pomdp
    from dialog.solver import load_policy_file, solver_policy

    if spec is not None and (spec.endswith(".json") or "/" in spec):
        return load_policy_file(spec, model)
    name = spec or model.domain.policy.name
    options = model.domain.policy.options if spec is None or spec == model.domain.policy.name else {}
    return solver_policy(compile_pomdp(model), name, options, seed)
