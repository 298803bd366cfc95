"""The one place a belief is updated: a time update, then a measurement update, per step.

Script runs, the live loop, the simulator and replay all step a ``BeliefFilter``.
It also keeps the known part of the state, the last question q, and hands every
modality a ``StepContext``. A modality that raises or returns garbage (NaN, negative,
the wrong shape) is reported by name and taken out of the filter; the session goes on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from dialog.belief import Belief, ImpossibleEvidence
from dialog.context import Question, StepContext
from dialog.modality import CompiledModality
from dialog.model import DialogModel
from dialog.observation import Observation


@dataclass(frozen=True)
class FilterError:
    source: str  # the plugin (modality) name, or "filter"
    message: str

    def __str__(self) -> str:
        return f"{self.source}: {self.message}"


@dataclass(frozen=True)
class StepResult:
    belief: Belief
    errors: tuple[FilterError, ...] = ()
    ignored: tuple[Observation, ...] = ()  # observations no modality reads


def check_likelihood(values: object, n: int, log: bool) -> str | None:
    """Why a modality's output is unusable, or None when it is fine."""
    array = np.asarray(values, dtype=float) if not isinstance(values, np.ndarray) else values
    if array.shape != (n,):
        return f"returned shape {array.shape}, expected ({n},)"
    if np.any(np.isnan(array)):
        return "returned NaN"
    if log:
        if np.any(array == np.inf):
            return "returned +inf log-likelihood"
    elif np.any(array < 0) or np.any(np.isinf(array)):
        return "returned a negative or infinite likelihood"
    return None


@dataclass
class BeliefFilter:
    model: DialogModel
    belief: Belief = None  # type: ignore[assignment]
    question: Question | None = None
    question_time: float = float("-inf")
    disabled: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        if self.belief is None:
            self.belief = Belief.uniform(self.model.item_ids)

    def reset(self) -> None:
        """A new trial: uniform belief, no question asked."""
        self.belief = Belief.uniform(self.model.item_ids)
        self.question = None
        self.question_time = float("-inf")

    def asked(self, question: Question | None, now: float) -> None:
        """The robot asked ``question`` at ``now``: q := question (MODEL.md §2)."""
        self.question = question
        self.question_time = now

    def context(self, now: float) -> StepContext:
        return StepContext(self.question, now - self.question_time if self.question else float("inf"))

    def step(self, observations: Sequence[Observation], now: float = 0.0) -> StepResult:
        errors: list[FilterError] = []
        belief = self.belief
        if not self.model.transition.identity:
            belief = belief.predicted(self.model.transition.predict)
        ctx = self.context(now)
        total = np.zeros(self.model.world.n)
        read: set[str] = set()
        for name, modality in self.model.modalities.items():
            kinds = self.model.reads[name]
            read.update(kinds)
            if name in self.disabled:
                continue
            mine = [o for o in observations if o.kind in kinds]
            try:
                values = self._log_likelihood(modality, mine, ctx)
            except Exception as exc:  # a plugin's bug: report it and go on without it
                errors.append(FilterError(name, f"raised {exc!r}; modality disabled"))
                self.disabled.add(name)
                continue
            if isinstance(values, str):
                errors.append(FilterError(name, f"{values}; modality disabled"))
                self.disabled.add(name)
                continue
            total += values
        try:
            belief = belief.updated(total)
        except ImpossibleEvidence as exc:
            errors.append(FilterError("filter", f"{exc}; observation ignored"))
        self.belief = belief
        ignored = tuple(o for o in observations if o.kind not in read)
        return StepResult(belief, tuple(errors), ignored)

    def _log_likelihood(self, modality, observations, ctx) -> np.ndarray | str:
        n = self.model.world.n
        own_log = type(modality).log_likelihood is not _base_log_likelihood
        if own_log:
            values = modality.log_likelihood(observations, ctx)
            problem = check_likelihood(values, n, log=True)
            return problem if problem else np.asarray(values, dtype=float)
        values = modality.likelihood(observations, ctx)
        problem = check_likelihood(values, n, log=False)
        if problem:
            return problem
        with np.errstate(divide="ignore"):
            return np.log(np.asarray(values, dtype=float))


_base_log_likelihood = CompiledModality.log_likelihood
