"""The least-cost assignment of TD targets to Q-vectors, for assignment pairing (numba, cached).

Assignment pairing (docs/paper-notes.md, "Assignment pairing") moves, for each of the h TD
targets, one vector of the set being updated, as matched pairing does, but chooses the
vectors together: each of the c vectors takes at most ceil(h / c) targets, and among such
choices the one of least summed squared distance is taken. Matched pairing lets every target
take the vector nearest it, so noisy targets that all lie nearest one vector pull the whole set
onto it; here they are spread over the set.

The solver is the shortest-augmenting-path form of the Hungarian method (Kuhn-Munkres with
row and column potentials), O(h^2 m) for h rows and m >= h columns: each vector is one column
repeated ceil(h / c) times.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def least_cost_assignment(cost, col_of_row):
    """The assignment of every row of ``cost`` (h x m, h <= m) to a distinct column of least
    summed cost, into ``col_of_row[:h]``.

    Rows are added one at a time, each by the shortest augmenting path in the reduced costs;
    scans run in column order and take the first strict minimum, so the result is a
    deterministic function of ``cost`` (on ties, lower columns are preferred).
    """
    h, m = cost.shape
    if h > m:  # no such assignment: the search below would never end
        raise ValueError("an assignment needs at least as many columns as rows")
    # Index 0 of the column arrays is the virtual column a new row starts from.
    u = np.zeros(h + 1)  # row potentials (row i at i + 1)
    v = np.zeros(m + 1)  # column potentials
    row_of_col = np.zeros(m + 1, dtype=np.int64)  # 1-based row held by each column, 0: free
    way = np.zeros(m + 1, dtype=np.int64)  # the previous column on the augmenting path
    min_reduced = np.empty(m + 1)
    used = np.empty(m + 1, dtype=np.bool_)
    for i in range(1, h + 1):
        row_of_col[0] = i
        col = 0
        min_reduced[:] = np.inf
        used[:] = False
        while True:
            used[col] = True
            row = row_of_col[col]
            delta = np.inf
            next_col = 0
            for j in range(1, m + 1):
                if not used[j]:
                    reduced = cost[row - 1, j - 1] - u[row] - v[j]
                    if reduced < min_reduced[j]:
                        min_reduced[j] = reduced
                        way[j] = col
                    if min_reduced[j] < delta:
                        delta = min_reduced[j]
                        next_col = j
            for j in range(m + 1):
                if used[j]:
                    u[row_of_col[j]] += delta
                    v[j] -= delta
                else:
                    min_reduced[j] -= delta
            col = next_col
            if row_of_col[col] == 0:
                break
        while col != 0:  # flip the path: each column on it takes the row before it
            previous = way[col]
            row_of_col[col] = row_of_col[previous]
            col = previous
    for j in range(1, m + 1):
        if row_of_col[j] != 0:
            col_of_row[row_of_col[j] - 1] = j - 1


@njit(cache=True, error_model="numpy")
def assigned_rows(q, c, y, rows):
    """For each target ``y[j]`` the row of ``q[:c]`` it moves, into ``rows[j]``: each row takes
    at most ceil(h / c) of the h targets, the summed squared distance least (squared distance
    in the objectives' own units, as matched pairing's)."""
    h, n = y.shape
    repeats = (h + c - 1) // c
    cost = np.empty((h, c * repeats))
    for j in range(h):
        for i in range(c):
            gap = 0.0
            for d in range(n):
                diff = y[j, d] - q[i, d]
                gap += diff * diff
            for r in range(repeats):  # row i's copies side by side: ties go to the lower row
                cost[j, i * repeats + r] = gap
    cols = np.empty(h, dtype=np.int64)
    least_cost_assignment(cost, cols)
    for j in range(h):
        rows[j] = cols[j] // repeats
