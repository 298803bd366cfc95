"""Solvers and policies, one interface (the ``solve`` / ``action`` verbs of POMDPs.jl).

``Solver.solve(pomdp, config, rng) -> Policy``; ``Policy.decide(belief, ctx)`` returns
the action and, where the solver has them, every action's value. Online solvers do
their work in ``decide``, offline ones in ``solve``. No solver updates a belief: the
``BeliefFilter`` does that, in one place.

An offline solver whose policies can be saved (``deixis solve -o FILE``) also gives its
policies ``to_payload() -> dict`` and itself ``load_policy(pomdp, payload) -> Policy``;
``dialog.policy_file`` wraps the payload with what the file was made for.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ValidationError

from dialog.actions import Action
from dialog.belief import Belief
from dialog.context import StepContext
from dialog.errors import UserError, first_validation_error
from dialog.modality import NoOptions
from dialog.model import component_label
from dialog.pomdp import Pomdp

if TYPE_CHECKING:
    from dialog.domain.schema import Domain


@dataclass(frozen=True)
class Decision:
    action: Action
    values: dict[str, float] | None = field(default=None, compare=False)


class Policy:
    made_by: str = "policy"  # the solver and its plugin, for a line naming a fault (set by ``labelled_policy``)

    def decide(self, belief: Belief, ctx: StepContext) -> Decision:
        raise NotImplementedError

    def to_payload(self) -> dict[str, Any] | None:
        """The policy as JSON-ready data for a policy file (``deixis solve -o``); None (the default)
        for a policy with nothing to save, one that decides online."""
        return None

    @property
    def stats(self) -> dict[str, Any]:
        """Figures about how the policy was made, for ``deixis solve`` to print (none by default)."""
        return {}

    def reseed(self, rng: np.random.Generator) -> None:
        """Draw from ``rng`` from now on (a policy that samples; the simulator gives each trial its own)."""


class Solver:
    name: ClassVar[str]
    Config: ClassVar[type[BaseModel]] = NoOptions
    description: ClassVar[str] = ""

    def solve(self, pomdp: Pomdp, config: Any, rng: np.random.Generator) -> Policy:
        raise NotImplementedError

    def load_policy(self, pomdp: Pomdp, payload: dict[str, Any]) -> Policy:
        """Rebuild a policy from its ``to_payload`` data; ``ValueError`` says what is wrong with it.
        A solver whose policies cannot be saved keeps this default, which refuses."""
        raise UserError(f"solver {self.name!r} decides online: it cannot load policy files")

    def check_domain(self, domain: Domain, config: Any) -> Iterable[tuple[tuple[Any, ...], str]]:
        """Checks of a domain file beyond ``Config`` (phase two of ``deixis validate``): yield
        ``(key_path, message)`` pairs, the key path below this plugin's section. None by default."""
        return ()


def domain_solver_options(domain: Domain, solver: str) -> dict[str, Any]:
    """The options a domain's ``policy`` section gives ``solver`` (none if it names another)."""
    return dict(domain.policy.options) if domain.policy.name == solver else {}


def solver_policy(pomdp: Pomdp, name: str, options: dict[str, Any], seed: int = 0) -> Policy:
    solver = pomdp.model.registry.get("solver", name)
    try:
        config = solver.Config.model_validate(options)
    except ValidationError as exc:
        raise UserError(f"solver {name!r}: {first_validation_error(exc)}") from None
    label = component_label(pomdp.model.registry, "solver", name)
    try:
        policy = solver.solve(pomdp, config, np.random.default_rng(seed))
    except UserError:  # a solver's own refusal (a budget that cannot fit), meant for a person
        raise
    except Exception as exc:  # a plugin's bug: named in one line
        raise UserError(f"{label} failed to make a policy: solve raised {exc!r}") from None
    return labelled_policy(policy, label, f"{label} failed to make a policy: solve")


def labelled_policy(policy: Any, label: str, made_by_call: str) -> Policy:
    """``policy``, as a solver's ``solve`` or ``load_policy`` gave it, checked to be a ``Policy`` and
    named after the solver and its plugin (``made_by``, the ``label``) for the lines naming its faults;
    ``UserError`` (``made_by_call`` says which call, and where) when it is something else: a policy
    without a working ``decide`` would fail at every decision instead of once, here."""
    if not isinstance(policy, Policy):
        raise UserError(f"{made_by_call} should give a dialog.solver.Policy, not {policy!r:.80}")
    object.__setattr__(policy, "made_by", label)  # a frozen dataclass's too
    return policy


TIE = 1e-9  # relative: values this close are equal


def best_index(q: np.ndarray, probs: np.ndarray | None = None, actions: Sequence[Action] | None = None) -> int:
    """The action to take of those whose value is within rounding of the best: of the first in the
    action order's kind, the one about the likeliest item (given the belief ``probs`` and the
    ``actions``), and of those the first. A question about either of two pens, the one the person
    pointed at likelier, asks about that one; one about either of two identical glasses goes to
    the first, on every machine, instead of to the last bit of floating-point noise."""
    values = q.tolist()  # a handful to a few thousand actions: plain floats beat array calls here
    top = max(values)
    floor = top - TIE * max(1.0, abs(top))
    first = next(i for i, v in enumerate(values) if v >= floor)
    if probs is None or actions is None or actions[first].item is None:
        return first
    kind = actions[first].kind
    tied = [i for i in range(first, len(values)) if values[i] >= floor and actions[i].kind == kind]
    return max(tied, key=lambda i: (probs[actions[i].item], -i))


def values_dict(pomdp: Pomdp, q: np.ndarray) -> dict[str, float]:
    """Every action's value by its label; actions a policy left out (value -inf) are not listed."""
    if len(q) > 64 and np.minimum.reduce(q) > -math.inf:  # many actions, none left out (nor NaN): one call
        return dict(zip(pomdp.labels, q.tolist(), strict=True))
    return {label: v for label, v in zip(pomdp.labels, q.tolist(), strict=True) if v > -math.inf}


def load_policy_file(path: str, model, sensors=None, command=None) -> Policy:
    from dialog.policy_file import read_policy_file

    return read_policy_file(path, model, sensors, command)
