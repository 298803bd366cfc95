"""Reductions along the items of a batch of rows (m, n) when n is small.

numpy reduces a short last axis one row at a time (a call into the inner loop per row):
for FETCH's six items ``np.maximum.reduce(rows, axis=1)`` takes about 15 times as long as
taking the maximum of the columns pairwise, and a sum 6 times. These give the same
numbers, bit for bit: a maximum in any order, and a sum of fewer than 8 numbers, which
numpy adds from left to right (its pairwise summation starts at 8) as the columns are
added here. Wider rows go to numpy's own reduction, and so do few rows (a tree's root
level), where one call into numpy costs less than a call per column.
"""

from __future__ import annotations

import numpy as np

COLUMNS_MAX = 32  # up to this many items the columns are compared pairwise
COLUMNS_SUM = 8  # below this many the columns are added in order (numpy's order)
# up to this many rows per item numpy's own reduction is the cheaper (measured at 3 to 24 items)
FEW_ROWS_MAX = 8
FEW_ROWS_SUM = 20


def _few(rows: np.ndarray, n: int, per_item: int) -> bool:
    """Whether ``rows`` (..., n) has at most ``per_item · n`` rows: numpy's one call beats n calls."""
    return rows.size <= per_item * n * n


def row_max(rows: np.ndarray) -> np.ndarray:
    """``np.maximum.reduce(rows, axis=-1)`` for rows (..., n)."""
    return _extreme(np.maximum, rows)


def row_min(rows: np.ndarray) -> np.ndarray:
    """``np.minimum.reduce(rows, axis=-1)`` for rows (..., n)."""
    return _extreme(np.minimum, rows)


def _extreme(pick: np.ufunc, rows: np.ndarray) -> np.ndarray:
    """``pick.reduce(rows, axis=-1)`` (a maximum or a minimum: any order gives the same numbers),
    column by column when the rows are many and short."""
    n = rows.shape[-1]
    if n < 2 or n > COLUMNS_MAX or _few(rows, n, FEW_ROWS_MAX):
        return pick.reduce(rows, axis=-1)
    out = pick(rows[..., 0], rows[..., 1])
    for j in range(2, n):
        pick(out, rows[..., j], out=out)
    return out


def row_sum(rows: np.ndarray) -> np.ndarray:
    """``np.add.reduce(rows, axis=-1)`` for rows (..., n) of floats (or integers, summed exactly)."""
    n = rows.shape[-1]
    exact = rows.dtype.kind in "biu"
    if n < 2 or (n >= COLUMNS_SUM and not (exact and n <= COLUMNS_MAX)) or _few(rows, n, FEW_ROWS_SUM):
        return np.add.reduce(rows, axis=-1)
    out = rows[..., 0].astype(np.intp) if rows.dtype.kind == "b" else rows[..., 0].copy()
    out += rows[..., 1]
    for j in range(2, n):
        out += rows[..., j]
    return out


def row_max_sum(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``row_max(rows), row_sum(rows)`` for rows (m, n) of floats. Many rows of fewer than
    ``COLUMNS_SUM`` items are copied across once, (n, m), and both reduced along its first axis:
    numpy then runs each step over contiguous memory, and adds the columns from left to right as
    ``row_sum`` does, so the same numbers, in about three quarters of the time of the two."""
    n = rows.shape[-1]
    if rows.ndim != 2 or n < 2 or n >= COLUMNS_SUM or _few(rows, n, FEW_ROWS_SUM):
        return row_max(rows), row_sum(rows)
    across = np.ascontiguousarray(rows.T)
    return np.maximum.reduce(across, axis=0), np.add.reduce(across, axis=0)
