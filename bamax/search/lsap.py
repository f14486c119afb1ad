"""Minimum-cost assignment in compiled code: SciPy's ``linear_sum_assignment``, ported to numba.

``hungarian`` matches agents to frontier cells every step of every maze; calling SciPy from
Python that often costs more than the matching itself, and compiled episodes cannot call it
at all. :func:`assign` is the shortest augmenting path algorithm of SciPy's
``scipy/optimize/rectangular_lsap/rectangular_lsap.cpp`` (Crouse 2016, by PM Larsen), step
for step: float64 costs shifted to be non-negative, a tall matrix solved transposed, the
rows augmented in order, the remaining columns scanned in reverse order, and among equally
cheap columns an unassigned one (a sink) preferred. It therefore returns the very same
assignment as SciPy, ties included (``tests/test_lsap.py`` checks it on many small integer
matrices full of ties). Costs must be finite (``hungarian``'s unreached pairs cost
``FAR = 2**30``); with integer costs every sum is exact in float64.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def assign(cost, col4row):
    """Minimum-cost assignment of the rows of ``cost`` ``(nr, nc)`` to distinct columns.

    Writes ``col4row[i]``: the column of row ``i``, -1 for a row left out (only when
    ``nr > nc``). The pairs are those of ``scipy.optimize.linear_sum_assignment(cost)``."""
    nr, nc = cost.shape
    assign_into(cost, col4row, assign_scratch(min(nr, nc), max(nr, nc)))


@njit(cache=True)
def assign_scratch(rows, cols):
    """Room for :func:`assign_into` on matrices of up to ``rows`` rows and ``cols`` columns
    (either way round: a tall matrix is solved transposed)."""
    return (
        np.empty(rows * cols, dtype=np.float64),
        np.empty(rows),
        np.empty(cols),
        np.empty(cols),
        np.empty(cols, dtype=np.int64),
        np.empty(rows, dtype=np.int64),
        np.empty(cols, dtype=np.int64),
        np.empty(rows, dtype=np.bool_),
        np.empty(cols, dtype=np.bool_),
        np.empty(cols, dtype=np.int64),
    )


@njit(cache=True, _nrt=False)  # type: ignore[call-overload]  # _nrt is valid at runtime, missing from the stubs
def assign_into(cost, col4row, scratch):
    """:func:`assign` in the arrays of ``scratch`` (:func:`assign_scratch`): it allocates nothing,
    so compiled episodes call it every step without the allocator."""
    nr, nc = cost.shape
    for i in range(nr):
        col4row[i] = -1
    if nr == 0 or nc == 0:
        return
    transpose = nc < nr
    rows, cols = (nc, nr) if transpose else (nr, nc)
    grid, u, v, shortest, path, col_of, row_of, in_rows, in_cols, remaining = scratch
    work = grid[: rows * cols].reshape(rows, cols)
    lowest = cost[0, 0]
    for i in range(nr):
        for j in range(nc):
            lowest = min(lowest, cost[i, j])
    for i in range(nr):
        for j in range(nc):
            if transpose:
                work[j, i] = cost[i, j] - lowest
            else:
                work[i, j] = cost[i, j] - lowest
    for i in range(rows):
        u[i], col_of[i] = 0.0, -1
    for j in range(cols):
        v[j], path[j], row_of[j] = 0.0, -1, -1
    for current in range(rows):
        min_val, sink = _augmenting_path(work, u, v, path, row_of, shortest, current, in_rows, in_cols, remaining)
        u[current] += min_val  # update the dual variables
        for i in range(rows):
            if in_rows[i] and i != current:
                u[i] += min_val - shortest[col_of[i]]
        for j in range(cols):
            if in_cols[j]:
                v[j] -= min_val - shortest[j]
        j = sink  # augment the previous solution
        while True:
            i = path[j]
            row_of[j] = i
            col_of[i], j = j, col_of[i]
            if i == current:
                break
    if transpose:
        for j in range(rows):  # row j of the transposed matrix is column j of cost
            col4row[col_of[j]] = j
    else:
        for i in range(rows):
            col4row[i] = col_of[i]


@njit(cache=True, _nrt=False)  # type: ignore[call-overload]  # _nrt is valid at runtime, missing from the stubs
def _augmenting_path(cost, u, v, path, row_of, shortest, i, in_rows, in_cols, remaining):
    """SciPy's ``augmenting_path``: the shortest augmenting path from row ``i``; returns
    ``(its length, the sink column)``. Costs are finite, so a sink is always found."""
    rows, cols = cost.shape
    n_remaining = cols
    for it in range(cols):  # reverse order: a constant matrix gets the identity (SciPy #11602)
        remaining[it] = cols - it - 1
    for r in range(rows):
        in_rows[r] = False
    for j in range(cols):
        in_cols[j] = False
        shortest[j] = np.inf
    min_val = 0.0
    sink = -1
    while sink == -1:
        index = -1
        lowest = np.inf
        in_rows[i] = True
        for it in range(n_remaining):
            j = remaining[it]
            r = min_val + cost[i, j] - u[i] - v[j]
            if r < shortest[j]:
                path[j] = i
                shortest[j] = r
            # among equally cheap columns prefer a new sink (matters for small integer costs)
            if shortest[j] < lowest or (shortest[j] == lowest and row_of[j] == -1):
                lowest = shortest[j]
                index = it
        min_val = lowest
        j = remaining[index]
        if row_of[j] == -1:
            sink = j
        else:
            i = row_of[j]
        in_cols[j] = True
        n_remaining -= 1
        remaining[index] = remaining[n_remaining]
    return min_val, sink


def linear_sum_assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` as ``scipy.optimize.linear_sum_assignment(cost)`` (finite costs)."""
    cost = np.ascontiguousarray(cost, dtype=np.float64)
    if cost.ndim != 2:
        raise ValueError("cost must be a 2-D matrix")
    col4row = np.empty(cost.shape[0], dtype=np.int64)
    assign(cost, col4row)
    rows = np.flatnonzero(col4row >= 0)
    return rows, col4row[rows]
