"""The belief over the desired item i_d (q is known: docs/model.md §2, mixed observability).

Kept in log space and renormalised on every update, so however long a run is, the
belief never underflows, never goes NaN and always sums to 1: an item pushed to
``exp(-5000)`` by a sharp gaze Gaussian can still come back when the evidence turns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dialog.errors import UserError


class ImpossibleEvidence(UserError, ValueError):
    """Every item has probability zero after an observation; the belief is kept."""


class InvalidEvidence(ValueError):
    """A log-likelihood with NaN or +inf in it: a bug in whatever computed it."""


def _normalise_log(log: np.ndarray) -> np.ndarray:
    """``log - logsumexp(log)``, shifted by the maximum so that nothing overflows or underflows.

    ``log`` must be a fresh array: it is normalised in place and returned.
    """
    top = float(log.max())  # NaN and +inf propagate to the maximum
    if not math.isfinite(top):
        if top == -math.inf:
            raise ImpossibleEvidence("the observation has probability zero for every item")
        raise InvalidEvidence(f"the log-likelihood has {'NaN' if math.isnan(top) else '+inf'} in it")
    log -= top
    log -= math.log(np.exp(log).sum())
    return log


@dataclass(frozen=True, eq=False)
class Belief:
    item_ids: tuple[str, ...]
    log: np.ndarray

    def __post_init__(self) -> None:
        self.log.setflags(write=False)

    @classmethod
    def uniform(cls, item_ids: Sequence[str]) -> Belief:
        n = len(item_ids)
        return cls(tuple(item_ids), np.full(n, -np.log(n)))

    @classmethod
    def from_probs(cls, item_ids: Sequence[str], probs: Sequence[float]) -> Belief:
        p = np.asarray(probs, dtype=float)
        if p.shape != (len(item_ids),) or not np.all(np.isfinite(p)) or np.any(p < 0) or p.sum() <= 0:
            raise ValueError("a belief needs one finite, non-negative probability per item, not all zero")
        with np.errstate(divide="ignore"):
            return cls(tuple(item_ids), _normalise_log(np.log(p)))

    @property
    def probs(self) -> np.ndarray:
        return np.exp(self.log)

    def updated(self, log_likelihood: np.ndarray) -> Belief:
        """Measurement update ``bel ∝ p(z | x) bel⁻`` (eq. 2.4), in log space."""
        return Belief(self.item_ids, _normalise_log(self.log + log_likelihood))

    def predicted(self, predict) -> Belief:
        """Time update (eq. 2.2) through a transition's ``predict(probs) -> probs``."""
        return Belief.from_probs(self.item_ids, predict(self.probs))

    def as_dict(self) -> dict[str, float]:
        return {item_id: float(p) for item_id, p in zip(self.item_ids, self.probs, strict=True)}

    def top(self, k: int = 3) -> list[tuple[str, float]]:
        order = np.argsort(-self.log, kind="stable")[:k]
        probs = self.probs
        return [(self.item_ids[i], float(probs[i])) for i in order]

    @property
    def argmax(self) -> int:
        return int(np.argmax(self.log))
