"""How well a set of values predicts trials the fit did not see.

The trials are split once, at random from ``--seed``, into those fitted and ``--holdout`` of
them held out. On the held-out trials, before (the domain's values) and after (the fitted ones):

- the mean observed-data log-likelihood a trial, ``log Pr(o_t | d_t)`` where the outcome is known and
  ``log (1/n) Σ_i Pr(o_t | i)`` where it is not (nats; higher is better);
- pick accuracy: how often the item the belief favours after all of a trial's observations (a
  uniform prior, the values' model) is the known outcome. With outcomes taken from the robot's own
  uncorrected picks this starts near 1 by construction; it means most with ``desired`` outcomes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dialog.fit.estimate import observed


@dataclass(frozen=True)
class Score:
    trials: int
    log_likelihood: float  # mean a trial
    known: int  # trials with a known outcome
    accuracy: float | None


def split(count: int, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(fitted rows, held-out rows): a seeded shuffle; nothing held out when it would leave none fitted."""
    order = np.random.default_rng(seed).permutation(count)
    held = int(round(count * fraction))
    if held >= count:
        held = count - 1
    return np.sort(order[held:]), np.sort(order[:held])


def score(total: np.ndarray, desired: np.ndarray) -> Score:
    """``total``: (trials, n) log-likelihoods of the held-out trials; ``desired``: their outcomes (-1 unknown)."""
    if not len(total):
        return Score(0, float("nan"), 0, None)
    known = desired >= 0
    accuracy = float(np.mean(np.argmax(total[known], axis=1) == desired[known])) if known.any() else None
    return Score(len(total), float(np.mean(observed(total, desired))), int(known.sum()), accuracy)
