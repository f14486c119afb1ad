"""The compiled assignment (bamax.search.lsap) returns SciPy's pairs, ties included."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment as scipy_assignment

from bamax.search.frontier import FAR
from bamax.search.lsap import assign_into, assign_scratch, linear_sum_assignment


def tie_heavy_matrices(count: int, seed: int):
    """Small integer matrices, square, wide and tall, with few distinct values and FAR entries."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        rows, cols = rng.integers(1, 9), rng.integers(1, 12)
        matrix = rng.integers(0, rng.integers(1, 6), (rows, cols)).astype(np.int64)
        if rng.random() < 0.5:
            matrix[rng.random((rows, cols)) < rng.random()] = FAR
        yield matrix


@pytest.mark.parametrize("seed", range(4))
def test_the_same_pairs_as_scipy_on_tied_integer_matrices(seed):
    for matrix in tie_heavy_matrices(1500, seed):
        rows, cols = linear_sum_assignment(matrix)
        want_rows, want_cols = scipy_assignment(matrix)
        np.testing.assert_array_equal(rows, want_rows)
        np.testing.assert_array_equal(cols, want_cols)


def test_the_same_pairs_as_scipy_on_float_and_constant_matrices():
    rng = np.random.default_rng(7)
    for shape in [(1, 1), (3, 3), (5, 2), (2, 7), (8, 8)]:
        for matrix in (rng.random(shape) * 10 - 5, np.full(shape, 3.0), np.zeros(shape)):
            rows, cols = linear_sum_assignment(matrix)
            want_rows, want_cols = scipy_assignment(matrix)
            np.testing.assert_array_equal(rows, want_rows)
            np.testing.assert_array_equal(cols, want_cols)


def test_an_empty_matrix_and_a_tall_matrix_leave_rows_out():
    assert [a.size for a in linear_sum_assignment(np.zeros((0, 3)))] == [0, 0]
    rows, cols = linear_sum_assignment(np.array([[5, 1], [1, 5], [0, 0]]))
    assert rows.tolist() == [1, 2] and cols.tolist() == [0, 1]  # cost 1 + 0: row 0 is left out


def test_one_scratch_reused_across_shapes_gives_scipys_pairs():
    """Compiled episodes match every step in the same arrays (``assign_into``): nothing a
    larger or differently shaped matrix left there may change a later answer."""
    scratch = assign_scratch(8, 11)
    for matrix in tie_heavy_matrices(1500, 11):
        col4row = np.empty(matrix.shape[0], dtype=np.int64)
        assign_into(matrix.astype(np.float64), col4row, scratch)
        want_rows, want_cols = scipy_assignment(matrix)
        np.testing.assert_array_equal(np.flatnonzero(col4row >= 0), want_rows)
        np.testing.assert_array_equal(col4row[col4row >= 0], want_cols)
