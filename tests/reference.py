"""Reference implementations and data generators for the tests.

The references are written straight from the conventions of docs/paper-notes.md in plain
Python, independent of the kernels.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp


def point_sets(
    min_rows: int = 0, max_rows: int = 25, min_obj: int = 2, max_obj: int = 4, coarse: bool = True
) -> st.SearchStrategy[np.ndarray]:
    """Sets of vectors; ``coarse`` draws small integers so ties and duplicates are common."""
    elements = (
        st.integers(-4, 4).map(float)
        if coarse
        else st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False, width=64)
    )

    @st.composite
    def draw(data: st.DrawFn) -> np.ndarray:
        n = data(st.integers(min_obj, max_obj))
        m = data(st.integers(min_rows, max_rows))
        return data(hnp.arrays(np.float64, (m, n), elements=elements))

    return draw()


def mixed_point_sets(**kwargs: int) -> st.SearchStrategy[np.ndarray]:
    return st.one_of(point_sets(coarse=True, **kwargs), point_sets(coarse=False, **kwargs))


def brute_nondominated_mask(points: np.ndarray) -> np.ndarray:
    """O(m^2) reference: keep a row unless another dominates it or an identical one came first."""
    m = points.shape[0]
    keep = np.ones(m, dtype=bool)
    for i in range(m):
        for j in range(m):
            if i == j:
                continue
            ge = np.all(points[j] >= points[i])
            if (ge and np.any(points[j] > points[i])) or (
                j < i and np.array_equal(points[j], points[i])
            ):
                keep[i] = False
                break
    return keep


def reference_crowding(points: np.ndarray) -> np.ndarray:
    """Crowding distance written straight from docs/paper-notes.md, in plain Python."""
    m, n = points.shape
    terms = np.zeros((m, n))
    for k in range(n):
        order = sorted(range(m), key=lambda i: points[i, k])  # Python's sort is stable
        if m == 0 or points[order[-1], k] == points[order[0], k]:
            continue
        spread = points[order[-1], k] - points[order[0], k]
        terms[order[0], k] = np.inf
        terms[order[-1], k] = np.inf
        for t in range(1, m - 1):
            terms[order[t], k] = (points[order[t + 1], k] - points[order[t - 1], k]) / spread
    out = np.zeros(m)
    for k in range(n):
        out = out + terms[:, k]
    return out


def reference_prune(points: np.ndarray, k: int) -> np.ndarray:
    """Remove the smallest crowding distance (the last one on ties), recomputing each time."""
    idx = list(range(points.shape[0]))
    while len(idx) > k:
        d = reference_crowding(points[idx])
        worst = max(i for i in range(len(idx)) if d[i] == d.min())
        del idx[worst]
    return points[idx]
