"""dialog/sim/arrays.py: each faster form gives exactly what the numpy idiom it replaces gives."""

from __future__ import annotations

import numpy as np
import pytest

from dialog.sim.arrays import cells, nonzero_2d, run_sums, whole_runs


@pytest.mark.parametrize("shape", [(0, 3), (1, 1), (7, 3), (500, 6)])
def test_nonzero_2d_is_np_nonzero(shape):
    mask = np.random.default_rng(0).random(shape) < 0.4
    rows, columns = nonzero_2d(mask)
    expected = np.nonzero(mask)
    assert np.array_equal(rows, expected[0]) and np.array_equal(columns, expected[1])


def test_cells_read_and_write_what_two_index_arrays_do():
    rng = np.random.default_rng(1)
    table = rng.random((40, 9))
    rows, columns = rng.integers(0, 40, 300), rng.integers(0, 9, 300)
    assert np.array_equal(np.take(table, cells(table, rows, columns)), table[rows, columns])
    written, expected = table.copy(), table.copy()
    values = rng.random(300)
    np.put(written, cells(table, rows, columns), values)
    expected[rows, columns] = values
    assert np.array_equal(written, expected)


@pytest.mark.parametrize("longest", [1, 3, 12])
def test_run_sums_are_reduceat_s_added_in_order(longest):
    rng = np.random.default_rng(longest)
    count = rng.integers(1, longest + 1, 200)
    rows = rng.normal(size=(int(count.sum()), 6))
    first = np.cumsum(count) - count
    sums = run_sums(rows, count)
    np.testing.assert_allclose(sums, np.add.reduceat(rows, first, axis=0), rtol=0, atol=1e-13)
    in_order = [sum(rows[f + 1 : f + c], start=rows[f].copy()) for f, c in zip(first, count, strict=True)]
    assert np.array_equal(sums, np.array(in_order))


@pytest.mark.parametrize("size", [1, 4, 50, 10_000])
def test_whole_runs_cover_the_entries_in_order_in_runs_of_about_size(size):
    count = np.random.default_rng(size).integers(1, 9, 300)
    runs = whole_runs(count, size)
    assert runs[0][0] == 0 and runs[-1][1] == len(count)
    assert all(a < b and b == c for (a, b), (c, _) in zip(runs, runs[1:] + [(len(count), 0)], strict=True))
    assert all(count[a:b].sum() <= size + count[a:b].max() for a, b in runs)
    assert whole_runs(count[:0], size) == []
