"""The fitting hook: what a modality can fit, and its log-likelihood as a function of the values.

A modality (``dialog.modality.Modality``) lists its fittable options with ``fit_parameters``
and, with ``fit_terms``, turns a log's evidence (``Records``) into ``Terms``: for any values
of those options, ``Pr(trial t's observations of this modality | i_d = i)`` in logs, a
(trials, items) array. Everything a built-in modality can precompute (angles, word counts,
answers) is done once in ``fit_terms``, so that the optimiser's many evaluations are a few
array operations. A feedback kind (``dialog.feedback.FeedbackKind``) lists its options with
``fit_parameters`` and rebuilds its interpretation ``Pr(k | j)`` for values with
``fitted_interpretation``; the terms of a modality that reads answers (``uses_feedback``) get
the interpretations of the values being tried.

``Recompiled`` is the default ``fit_terms``: it recompiles the modality with the values and
asks its ``log_likelihood`` of every logged group, so that any third-party modality that
declares parameters can be fitted, only more slowly.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from dialog.context import StepContext
from dialog.observation import Observation

if TYPE_CHECKING:
    from dialog.modality import CompileContext, Modality


@dataclass(frozen=True)
class FitParameter:
    """An option a plugin can fit, by its key in the plugin's section, within ``[low, high]``."""

    name: str
    low: float
    high: float

    def clip(self, value: float) -> float:
        return float(min(max(value, self.low), self.high))


Group = tuple[StepContext, tuple[Observation, ...]]


@dataclass(frozen=True)
class Records:
    """One modality's logged evidence: for each trial, the groups of observations it was asked
    about (a step's observations of its kinds made in one context; an empty tuple for a step
    that had none of them, when the modality streams), in the order they came.

    **Epochs**, for the arrival probabilities (p_l, p_g, p_r), which the planner uses as the chance
    that the next decision epoch brings that part (docs/model.md §5c): ``openers[t]`` names, for
    each epoch of trial t that ended in a decision, the action that opened it (``wait`` or a
    question's kind), and ``epochs[t][g]`` is the epoch of group g (-1: none of those, as before
    the first decision)."""

    trials: list[list[Group]]
    n: int  # items
    epochs: list[list[int]]
    openers: list[list[str]]

    def __len__(self) -> int:
        return len(self.trials)

    def epochs_with(self, arrived, opened_by) -> tuple[np.ndarray, np.ndarray]:
        """Per trial: how many epochs opened by an action ``opened_by(kind)`` accepts there were, and
        in how many some group made ``arrived(ctx, observations)`` true."""
        total, hits = np.zeros(len(self.trials)), np.zeros(len(self.trials))
        for t, (groups, epochs, openers) in enumerate(zip(self.trials, self.epochs, self.openers, strict=True)):
            chosen = {e for e, kind in enumerate(openers) if opened_by(kind)}
            total[t] = len(chosen)
            hits[t] = len(
                {e for (ctx, obs), e in zip(groups, epochs, strict=True) if e in chosen and arrived(ctx, obs)}
            )
        return total, hits


def arrival_log_likelihood(total: np.ndarray, hits: np.ndarray, p: float) -> np.ndarray:
    """``hits·log p + (total − hits)·log(1 − p)`` per trial, 0·log 0 taken as 0."""
    with np.errstate(divide="ignore"):
        came = np.where(hits > 0, hits * np.log(p), 0.0)
        missed = total - hits
        return came + np.where(missed > 0, missed * np.log1p(-p), 0.0)


class Terms(Protocol):
    """A modality's log-likelihood of every trial as a function of its fitted options."""

    uses_feedback: bool

    def log_likelihood(self, values: Mapping[str, float], interpretations: Mapping[str, np.ndarray]) -> np.ndarray:
        """(trials, n): the sum over the trial's groups of ``log Pr(o | i_d = i)`` at ``values``."""
        ...


def with_values(config: Any, values: Mapping[str, float]) -> Any:
    """``config`` with ``values`` in place, validated by its own model."""
    return type(config).model_validate({**config.model_dump(), **values})


class Recompiled:
    """The default terms: the modality compiled at each values tried, asked of every group."""

    uses_feedback = True

    def __init__(self, plugin: Modality, config: Any, context: CompileContext, records: Records):
        self.plugin, self.config, self.context, self.records = plugin, config, context, records

    def log_likelihood(self, values: Mapping[str, float], interpretations: Mapping[str, np.ndarray]) -> np.ndarray:
        feedback = {
            kind: dataclasses.replace(compiled, interpretation=interpretations.get(kind, compiled.interpretation))
            for kind, compiled in self.context.feedback.items()
        }
        context = dataclasses.replace(self.context, feedback=feedback)
        compiled = self.plugin.compile(with_values(self.config, values), context)
        total = np.zeros((len(self.records), self.records.n))
        for t, groups in enumerate(self.records.trials):
            for ctx, observations in groups:
                total[t] += np.asarray(compiled.log_likelihood(list(observations), ctx), dtype=float)
        return total


def sum_by_trial(trials: np.ndarray, rows: np.ndarray, count: int) -> np.ndarray:
    """Rows (m, n) added up by their trial index (m,) into (count, n)."""
    total = np.zeros((count, rows.shape[1]) if rows.ndim == 2 else count)
    np.add.at(total, trials, rows)
    return total
