"""Faster forms of a few numpy idioms on the lockstep simulator's arrays: many short rows.

On a block's sizes (thousands of rows of a few columns) numpy's general machinery costs more than
the arithmetic: indexing a 2-D array by two index arrays, a multi-dimensional ``np.nonzero`` and
``np.add.reduceat`` over short runs each take several times what these take for the same numbers.
The simulator also calls the arrays' own methods (``a.take``, ``a.put``, ``a.nonzero()``) rather than
numpy's functions of the same names, whose Python wrappers cost about a microsecond a call: a block
of trials makes hundreds of thousands of such calls, most on a few rows.
"""

from __future__ import annotations

import numpy as np


def cells(table: np.ndarray, rows: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """The flat indices of ``table[rows, columns]`` (C order), for ``np.take`` and ``np.put``, which
    read and write them several times faster than indexing by the two arrays."""
    return rows * table.shape[1] + columns


def nonzero_2d(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.nonzero`` of a 2-D mask (rows, then columns, in C order): numpy builds a
    multi-dimensional nonzero's indices element by element."""
    return np.divmod(mask.ravel().nonzero()[0], mask.shape[1])


def run_sums(rows: np.ndarray, count: np.ndarray) -> np.ndarray:
    """The sums of consecutive runs of ``rows``, ``count[j]`` (at least one) rows in run j, each added
    from its first row on: ``np.add.reduceat``'s sums (which may add in another order: equal to
    rounding), at half its cost on many short runs (a gesture's few frames a tick)."""
    first = count.cumsum() - count
    sums = rows.take(first, axis=0)
    last = len(rows) - 1
    for k in range(1, int(count.max(initial=0))):
        sums += rows.take(np.minimum(first + k, last), axis=0) * (count > k)[:, None]
    return sums


def whole_runs(count: np.ndarray, size: int) -> list[tuple[int, int]]:
    """Consecutive runs ``[a, b)`` of the entries of ``count`` (entry j has ``count[j]`` rows) with
    about ``size`` rows each (at most ``size`` and one entry's more): an entry's rows stay in one run."""
    ends = count.cumsum()
    if not len(ends):
        return []
    cuts = np.searchsorted(ends, np.arange(size, ends[-1], size), side="right")  # the entries ending by each multiple
    bounds = np.unique(np.concatenate(([0], cuts, [len(count)])))
    return list(zip(bounds[:-1].tolist(), bounds[1:].tolist(), strict=True))
