"""Draws from discrete distributions, row by row, as the planners and the modalities' samplers make them."""

from __future__ import annotations

import numpy as np


def sample_cumulative(
    cumulative: np.ndarray, repeats: int, rng: np.random.Generator, normalised: bool = False
) -> np.ndarray:
    """For each row of cumulative weights (m, n), ``repeats`` draws of an index: shape (m * repeats,).

    A draw is the number of cumulative weights below a uniform number scaled by the row's
    total (not scaled when ``normalised``: the rows end at 1), capped at n - 1. The rows must
    ascend (cumulative sums of non-negative weights do).
    """
    u = rng.random((len(cumulative), repeats))
    if not normalised:
        u *= cumulative[:, -1:]
    if len(cumulative) == 1:  # one row (a tree's root): a binary search counts the same, since the row ascends
        draws = cumulative[0].searchsorted(u[0], side="left")
    else:  # counted with the rows across (n, repeats, m): every comparison runs along contiguous memory
        across = np.ascontiguousarray(cumulative.T)[:, None, :] < u.T
        draws = np.add.reduce(across, axis=0).T.reshape(-1)
    return np.minimum(draws, cumulative.shape[1] - 1, out=draws)


def sample_items(probs: np.ndarray, repeats: int, rng: np.random.Generator) -> np.ndarray:
    """For each belief row (m, n), ``repeats`` draws of i ~ b: shape (m * repeats,)."""
    return sample_cumulative(probs.cumsum(axis=1), repeats, rng)
