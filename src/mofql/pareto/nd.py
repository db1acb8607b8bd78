"""General n-objective Pareto sets as rows of an (m, n) array: the non-dominated filter, the set
operators of (23) and the exact hypervolume (numba, nopython mode, cached).

The kernels do no input checking: the validated public functions live in :mod:`mofql.pareto`.
Every objective is maximised.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# --------------------------------------------------------------------------------------------
# Ordering and the non-dominated filter
# --------------------------------------------------------------------------------------------


#: Rows sorted by insertion before lex_descending_order merges them.
LEX_RUN = 16


@njit(cache=True, error_model="numpy", inline="always")
def _lex_before(points, i, j):
    """Whether row i comes before row j: lexicographically larger, or equal and earlier."""
    for d in range(points.shape[1]):
        a = points[i, d]
        b = points[j, d]
        if a != b:
            return a > b
    return i < j


@njit(cache=True, error_model="numpy")
def lex_descending_order(points):
    """Indices that sort the rows lexicographically, largest first; ties keep input order.

    One merge sort (runs of LEX_RUN rows sorted by insertion, then merged pairwise) whose
    comparison reads the objectives in turn, where a stable sort per objective would sort the
    whole set once for each objective (2 to 4 times slower on a few hundred rows of three).
    Ties are broken by the row index, so the order is the same. For values without NaN (the
    callers' inputs are validated).
    """
    m = points.shape[0]
    order = np.empty(m, dtype=np.int64)
    for i in range(m):
        order[i] = i
    for lo in range(0, m, LEX_RUN):
        hi = min(lo + LEX_RUN, m)
        for t in range(lo + 1, hi):
            i = order[t]
            u = t
            while u > lo and _lex_before(points, i, order[u - 1]):
                order[u] = order[u - 1]
                u -= 1
            order[u] = i
    other = np.empty(m, dtype=np.int64)
    width = LEX_RUN
    while width < m:
        for lo in range(0, m, 2 * width):
            mid = min(lo + width, m)
            hi = min(lo + 2 * width, m)
            a = lo
            b = mid
            for t in range(lo, hi):
                if a < mid and (b >= hi or not _lex_before(points, order[b], order[a])):
                    other[t] = order[a]
                    a += 1
                else:
                    other[t] = order[b]
                    b += 1
        order, other = other, order
        width *= 2
    return order


@njit(cache=True, error_model="numpy")
def _staircase_insert(sx, sy, size, px, py):
    """Add (px, py) to a 2-D staircase, unless a vector already there is at least as good.

    The staircase (rows [0, size) of ``sx``, ``sy``) is the non-dominated set of what was
    added, x strictly descending and y strictly ascending. Returns the new size, or -1 if
    (px, py) was covered (weakly dominated) and nothing changed.
    """
    # k = the number of rows with x > px (bisection on the descending x).
    lo = 0
    hi = size
    while lo < hi:
        mid = (lo + hi) // 2
        if sx[mid] > px:
            lo = mid + 1
        else:
            hi = mid
    k = lo
    if k > 0 and sy[k - 1] >= py:
        return -1
    if k < size and sx[k] == px and sy[k] >= py:
        return -1
    # Rows from k on have x <= px; those with y <= py are dominated by (px, py).
    j = k
    while j < size and sy[j] <= py:
        j += 1
    removed = j - k
    if removed == 0:
        for t in range(size, k, -1):
            sx[t] = sx[t - 1]
            sy[t] = sy[t - 1]
    elif removed > 1:
        for t in range(j, size):
            sx[t - removed + 1] = sx[t]
            sy[t - removed + 1] = sy[t]
    sx[k] = px
    sy[k] = py
    return size - removed + 1


@njit(cache=True, error_model="numpy")
def nondominated_mask_2d(points):
    """:func:`nondominated_mask` of a two-objective set (compiled apart, so that a
    two-objective run does not compile the n-objective filter)."""
    m = points.shape[0]
    mask = np.zeros(m, dtype=np.bool_)
    if m == 0:
        return mask
    order = lex_descending_order(points)
    best_second = -np.inf
    for t in range(m):
        i = order[t]
        if points[i, 1] > best_second:
            mask[i] = True
            best_second = points[i, 1]
    return mask


@njit(cache=True, error_model="numpy")
def nondominated_mask(points):
    """Boolean mask of the non-dominated rows; of identical rows only the first is kept.

    Rows are visited in descending lexicographic order, in which no row can be dominated by a
    later one. In two objectives a running maximum of the second objective then decides each row
    in O(1) (O(m log m) in all); beyond two, each row is compared with the rows kept so far.
    """
    m, n = points.shape
    if n == 2:
        return nondominated_mask_2d(points)
    mask = np.zeros(m, dtype=np.bool_)
    if m == 0:
        return mask
    order = lex_descending_order(points)
    if n == 3:
        # Earlier rows have x at least as large, so a kept row covers row i iff its (y, z)
        # covers (y_i, z_i): a staircase of the kept rows' (y, z) answers that.
        sy = np.empty(m)
        sz = np.empty(m)
        size = np.int64(0)  # typed int64 from the start: no second compile for a literal 0
        for t in range(m):
            i = order[t]
            grown = _staircase_insert(sy, sz, size, points[i, 1], points[i, 2])
            if grown >= 0:
                mask[i] = True
                size = grown
        return mask
    kept = np.empty(m, dtype=np.int64)
    n_kept = 0
    for t in range(m):
        i = order[t]
        covered = False
        for s in range(n_kept):
            k = kept[s]
            at_least = True
            for d in range(n):
                if points[k, d] < points[i, d]:
                    at_least = False
                    break
            if at_least:  # k dominates i, or k is identical to i and came first
                covered = True
                break
        if not covered:
            mask[i] = True
            kept[n_kept] = i
            n_kept += 1
    return mask


@njit(cache=True, error_model="numpy")
def _pairwise(V, W, sign):
    """Row i*h + j is V[i] + sign * W[j] (sign is +1 or -1, so the sum is exact as written)."""
    m, n = V.shape
    h = W.shape[0]
    out = np.empty((m * h, n))
    for i in range(m):
        for j in range(h):
            for d in range(n):
                out[i * h + j, d] = V[i, d] + sign * W[j, d]
    return out


@njit(cache=True, error_model="numpy")
def set_add(V, W):
    """V ⊕ W of (23): row i*h + j is V[i] + W[j]."""
    return _pairwise(V, W, 1.0)


@njit(cache=True, error_model="numpy")
def set_sub(V, W):
    """V ⊖ W of (23): row i*h + j is V[i] - W[j]."""
    return _pairwise(V, W, -1.0)


# --------------------------------------------------------------------------------------------
# Hypervolume
# --------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _strictly_above(points, ref):
    m, n = points.shape
    keep = np.zeros(m, dtype=np.bool_)
    count = 0
    for i in range(m):
        ok = True
        for d in range(n):
            if not points[i, d] > ref[d]:
                ok = False
                break
        keep[i] = ok
        if ok:
            count += 1
    out = np.empty((count, n))
    c = 0
    for i in range(m):
        if keep[i]:
            # Element by element: a row slice copy compiles numba's shape-error message (2 s).
            for d in range(n):
                out[c, d] = points[i, d]
            c += 1
    return out


@njit(cache=True, error_model="numpy")
def _hv2d_above(points, ref):
    """2-D hypervolume of rows that are all strictly above ``ref`` (first two columns)."""
    m = points.shape[0]
    if m == 0:
        return 0.0
    keys = np.empty(m)
    for i in range(m):
        keys[i] = -points[i, 0]
    order = np.argsort(keys, kind="mergesort")
    area = 0.0
    top = ref[1]
    for t in range(m):
        i = order[t]
        y = points[i, 1]
        if y > top:
            area += (points[i, 0] - ref[0]) * (y - top)
            top = y
    return area


@njit(cache=True, error_model="numpy")
def _hv3d_above(points, ref):
    """3-D hypervolume of rows strictly above ``ref``: the dimension sweep of
    :func:`_hv_sweep` with the slab's 2-D front kept as a staircase instead of refiltered.

    The slab areas are the same sums over the same vectors in the same order (descending
    objective 1), so the result is the general sweep's, bit for bit.
    """
    m = points.shape[0]
    keys = np.empty(m)
    for i in range(m):
        keys[i] = -points[i, 2]
    order = np.argsort(keys, kind="mergesort")
    sx = np.empty(m)
    sy = np.empty(m)
    size = np.int64(0)  # typed int64 from the start: no second compile for a literal 0
    volume = 0.0
    for t in range(m):
        i = order[t]
        grown = _staircase_insert(sx, sy, size, points[i, 0], points[i, 1])
        if grown >= 0:
            size = grown
        low = ref[2] if t == m - 1 else points[order[t + 1], 2]
        thickness = points[i, 2] - low
        if thickness > 0.0:
            area = 0.0
            top = ref[1]
            for s in range(size):
                area += (sx[s] - ref[0]) * (sy[s] - top)
                top = sy[s]
            volume += thickness * area
    return volume


@njit(cache=True, error_model="numpy")
def _hv_sweep(points, ref, n):
    """Hypervolume of the first ``n`` columns of rows strictly above ``ref``.

    Dimension sweep: slice along objective n-1 from the top down; each slab's volume is its
    thickness times the (n-1)-dimensional hypervolume of the rows that reach it.
    """
    m = points.shape[0]
    if m == 0:
        return 0.0
    if n == 1:
        best = ref[0]
        for i in range(m):
            if points[i, 0] > best:
                best = points[i, 0]
        return best - ref[0]
    if n == 2:
        return _hv2d_above(points, ref)
    if n == 3:
        return _hv3d_above(points, ref)
    keys = np.empty(m)
    for i in range(m):
        keys[i] = -points[i, n - 1]
    order = np.argsort(keys, kind="mergesort")
    volume = 0.0
    reached = np.empty((m, n - 1))
    for t in range(m):
        i = order[t]
        for d in range(n - 1):
            reached[t, d] = points[i, d]
        low = ref[n - 1] if t == m - 1 else points[order[t + 1], n - 1]
        thickness = points[i, n - 1] - low
        if thickness > 0.0:
            slab = reached[: t + 1]
            front = slab[nondominated_mask(slab)]
            volume += thickness * _hv_sweep(front, ref, n - 1)
    return volume


@njit(cache=True, error_model="numpy")
def hypervolume_2d(points, ref):
    """:func:`hypervolume` of a two-objective set (compiled apart from the n-objective one)."""
    above = _strictly_above(points, ref)
    if above.shape[0] == 0:
        return 0.0
    return _hv2d_above(above, ref)


@njit(cache=True, error_model="numpy")
def hypervolume(points, ref):
    """Exact hypervolume dominated by ``points`` above ``ref`` (maximisation).

    Rows not strictly above ``ref`` in every objective contribute nothing.
    """
    n = points.shape[1]
    if n == 2:
        return hypervolume_2d(points, ref)
    above = _strictly_above(points, ref)
    if above.shape[0] == 0:
        return 0.0
    front = above[nondominated_mask(above)]
    return _hv_sweep(front, ref, n)
