"""Compiled Pareto-set kernels (numba, nopython mode, cached).

These work on plain contiguous float64 arrays and do no input checking: the validated public
wrappers live in :mod:`mofql.pareto`, and the learning loop calls these directly. Every objective
is maximised.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

QUARTER_PI = math.pi / 4.0
# Angle gaps (radians) closer than this are ties in the direction choice, so that rounding in
# the last place of an angle never decides between two vectors.
ANGLE_TIE = 1e-12


# --------------------------------------------------------------------------------------------
# Ordering and the non-dominated filter
# --------------------------------------------------------------------------------------------


@njit(cache=True)
def lex_descending_order(points):
    """Indices that sort the rows lexicographically, largest first; ties keep input order."""
    m, n = points.shape
    order = np.arange(m)
    # Stable sorts from the least to the most significant key give the lexicographic order.
    for k in range(n - 1, -1, -1):
        keys = np.empty(m)
        for i in range(m):
            keys[i] = -points[order[i], k]
        order = order[np.argsort(keys, kind="mergesort")]
    return order


@njit(cache=True)
def nondominated_mask(points):
    """Boolean mask of the non-dominated rows; of identical rows only the first is kept.

    Rows are visited in descending lexicographic order, in which no row can be dominated by a
    later one. In two objectives a running maximum of the second objective then decides each row
    in O(1) (O(m log m) in all); beyond two, each row is compared with the rows kept so far.
    """
    m, n = points.shape
    mask = np.zeros(m, dtype=np.bool_)
    if m == 0:
        return mask
    order = lex_descending_order(points)
    if n == 2:
        best_second = -np.inf
        for t in range(m):
            i = order[t]
            if points[i, 1] > best_second:
                mask[i] = True
                best_second = points[i, 1]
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


@njit(cache=True)
def set_add(V, W):
    """V ⊕ W of (23): row i*h + j is V[i] + W[j]."""
    m, n = V.shape
    h = W.shape[0]
    out = np.empty((m * h, n))
    for i in range(m):
        for j in range(h):
            for d in range(n):
                out[i * h + j, d] = V[i, d] + W[j, d]
    return out


@njit(cache=True)
def set_sub(V, W):
    """V ⊖ W of (23): row i*h + j is V[i] - W[j]."""
    m, n = V.shape
    h = W.shape[0]
    out = np.empty((m * h, n))
    for i in range(m):
        for j in range(h):
            for d in range(n):
                out[i * h + j, d] = V[i, d] - W[j, d]
    return out


# --------------------------------------------------------------------------------------------
# Hypervolume
# --------------------------------------------------------------------------------------------


@njit(cache=True)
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
            out[c, :] = points[i, :]
            c += 1
    return out


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
def hypervolume(points, ref):
    """Exact hypervolume dominated by ``points`` above ``ref`` (maximisation).

    Rows not strictly above ``ref`` in every objective contribute nothing.
    """
    n = points.shape[1]
    above = _strictly_above(points, ref)
    if above.shape[0] == 0:
        return 0.0
    if n == 2:
        return _hv2d_above(above, ref)
    front = above[nondominated_mask(above)]
    return _hv_sweep(front, ref, n)


# --------------------------------------------------------------------------------------------
# Crowding distance and pruning
# --------------------------------------------------------------------------------------------


@njit(cache=True)
def _crowding_contributions(points):
    """Per-objective crowding terms, shape (m, n); the distance is their sum over objectives."""
    m, n = points.shape
    contrib = np.zeros((m, n))
    if m == 0:
        return contrib
    for k in range(n):
        order = np.argsort(points[:, k], kind="mergesort")
        spread = points[order[m - 1], k] - points[order[0], k]
        if spread == 0.0:
            continue
        contrib[order[0], k] = np.inf
        contrib[order[m - 1], k] = np.inf
        for t in range(1, m - 1):
            contrib[order[t], k] = (points[order[t + 1], k] - points[order[t - 1], k]) / spread
    return contrib


@njit(cache=True)
def _sum_row(contrib, i):
    total = 0.0
    for k in range(contrib.shape[1]):
        total += contrib[i, k]
    return total


@njit(cache=True)
def crowding_distance(points):
    """NSGA-II crowding distance of every row (SPEC 1)."""
    contrib = _crowding_contributions(points)
    m = points.shape[0]
    out = np.empty(m)
    for i in range(m):
        out[i] = _sum_row(contrib, i)
    return out


@njit(cache=True)
def _heap_less(dist_a, idx_a, dist_b, idx_b):
    """Pruning order: smaller distance first; among equal distances the later row first."""
    return dist_a < dist_b or (dist_a == dist_b and idx_a > idx_b)


@njit(cache=True)
def _heap_push(h_dist, h_idx, h_ver, size, dist, idx, ver):
    pos = size
    h_dist[pos] = dist
    h_idx[pos] = idx
    h_ver[pos] = ver
    while pos > 0:
        parent = (pos - 1) // 2
        if not _heap_less(h_dist[pos], h_idx[pos], h_dist[parent], h_idx[parent]):
            break
        h_dist[pos], h_dist[parent] = h_dist[parent], h_dist[pos]
        h_idx[pos], h_idx[parent] = h_idx[parent], h_idx[pos]
        h_ver[pos], h_ver[parent] = h_ver[parent], h_ver[pos]
        pos = parent
    return size + 1


@njit(cache=True)
def _heap_pop(h_dist, h_idx, h_ver, size):
    """Remove the root; return the new size (the root's fields are read before the call)."""
    size -= 1
    h_dist[0] = h_dist[size]
    h_idx[0] = h_idx[size]
    h_ver[0] = h_ver[size]
    pos = 0
    while True:
        left = 2 * pos + 1
        if left >= size:
            break
        child = left
        right = left + 1
        if right < size and _heap_less(h_dist[right], h_idx[right], h_dist[left], h_idx[left]):
            child = right
        if not _heap_less(h_dist[child], h_idx[child], h_dist[pos], h_idx[pos]):
            break
        h_dist[pos], h_dist[child] = h_dist[child], h_dist[pos]
        h_idx[pos], h_idx[child] = h_idx[child], h_idx[pos]
        h_ver[pos], h_ver[child] = h_ver[child], h_ver[pos]
        pos = child
    return size


@njit(cache=True)
def prune_mask(points, k_max):
    """Rows kept when the most crowded row is removed until ``k_max`` remain.

    Each objective's sorted order is kept as a doubly linked list and the distances in a binary
    heap with lazy deletion. Removing an interior row changes the crowding terms of its two
    neighbours only; removing an end changes the objective's spread, and that objective's terms
    are recomputed. The distances are always the same sums, in the same order, as a full
    recomputation, so ties break identically: among equal distances the row that comes last in
    ``points`` is removed. O(m n log m) when ends are rarely removed.
    """
    m, n = points.shape
    alive = np.ones(m, dtype=np.bool_)
    if m <= k_max:
        return alive
    prev = np.empty((n, m), dtype=np.int64)
    nxt = np.empty((n, m), dtype=np.int64)
    head = np.empty(n, dtype=np.int64)
    tail = np.empty(n, dtype=np.int64)
    for k in range(n):
        order = np.argsort(points[:, k], kind="mergesort")
        head[k] = order[0]
        tail[k] = order[m - 1]
        for t in range(m):
            prev[k, order[t]] = order[t - 1] if t > 0 else -1
            nxt[k, order[t]] = order[t + 1] if t < m - 1 else -1
    contrib = _crowding_contributions(points)
    dist = np.empty(m)
    version = np.zeros(m, dtype=np.int64)
    capacity = m * (2 * n + 1) + 1
    h_dist = np.empty(capacity)
    h_idx = np.empty(capacity, dtype=np.int64)
    h_ver = np.empty(capacity, dtype=np.int64)
    size = 0
    for i in range(m):
        dist[i] = _sum_row(contrib, i)
        size = _heap_push(h_dist, h_idx, h_ver, size, dist[i], i, 0)

    remaining = m
    while remaining > k_max:
        victim = h_idx[0]
        stale = h_ver[0] != version[victim] or not alive[victim]
        size = _heap_pop(h_dist, h_idx, h_ver, size)
        if stale:
            continue
        alive[victim] = False
        remaining -= 1
        end_removed = False
        for k in range(n):
            a = prev[k, victim]
            b = nxt[k, victim]
            if a >= 0:
                nxt[k, a] = b
            else:
                head[k] = b
            if b >= 0:
                prev[k, b] = a
            else:
                tail[k] = a
            spread = points[tail[k], k] - points[head[k], k]
            if a < 0 or b < 0:
                # An end left: the spread of objective k changed, recompute its terms.
                end_removed = True
                i = head[k]
                while i >= 0:
                    if spread == 0.0:
                        contrib[i, k] = 0.0
                    elif i == head[k] or i == tail[k]:
                        contrib[i, k] = np.inf
                    else:
                        contrib[i, k] = (points[nxt[k, i], k] - points[prev[k, i], k]) / spread
                    i = nxt[k, i]
            elif spread != 0.0:
                # The ends keep their inf (or 0 with no spread); interior neighbours change.
                for i in (a, b):
                    if i != head[k] and i != tail[k]:
                        contrib[i, k] = (points[nxt[k, i], k] - points[prev[k, i], k]) / spread
        if end_removed:
            # Rebuild the heap from the alive rows' new distances.
            size = 0
            for i in range(m):
                if alive[i]:
                    dist[i] = _sum_row(contrib, i)
                    version[i] += 1
                    size = _heap_push(h_dist, h_idx, h_ver, size, dist[i], i, version[i])
        else:
            # Only the victim's neighbours (its own links are left as they were) changed.
            for k in range(n):
                for i in (prev[k, victim], nxt[k, victim]):
                    if i >= 0 and alive[i]:
                        d = _sum_row(contrib, i)
                        if d != dist[i]:
                            dist[i] = d
                            version[i] += 1
                            size = _heap_push(h_dist, h_idx, h_ver, size, d, i, version[i])
    return alive


# --------------------------------------------------------------------------------------------
# Direction choice (SPEC 5.4)
# --------------------------------------------------------------------------------------------


@njit(cache=True)
def _normalise(points):
    """Scale each objective to [0, 1] by its own min and max (no spread maps to 0)."""
    m, n = points.shape
    out = np.zeros((m, n))
    for d in range(n):
        lo = points[0, d]
        hi = points[0, d]
        for i in range(1, m):
            v = points[i, d]
            if v < lo:
                lo = v
            if v > hi:
                hi = v
        spread = hi - lo
        if spread > 0.0:
            for i in range(m):
                out[i, d] = (points[i, d] - lo) / spread
    return out


@njit(cache=True)
def choose_by_angle(points, angles):
    """For each angle, the index of the row whose normalised angle is nearest (SPEC 5.4).

    Ties (gaps within ANGLE_TIE) go to the larger normalised norm, then to the lower index.
    """
    m = points.shape[0]
    unit = _normalise(points)
    phi = np.empty(m)
    norm = np.empty(m)
    for i in range(m):
        x = unit[i, 0]
        y = unit[i, 1]
        phi[i] = QUARTER_PI if (x == 0.0 and y == 0.0) else math.atan2(y, x)
        norm[i] = math.hypot(x, y)
    h = angles.shape[0]
    chosen = np.empty(h, dtype=np.int64)
    gaps = np.empty(m)
    for j in range(h):
        for i in range(m):
            gaps[i] = abs(phi[i] - angles[j])
        chosen[j] = _nearest(gaps, norm)
    return chosen


@njit(cache=True)
def _nearest(gaps, norm):
    """The row of smallest gap; gaps within ANGLE_TIE of the smallest tie, and ties go to the
    larger norm, then to the lower index."""
    smallest = gaps.min()
    best = -1
    for i in range(gaps.shape[0]):
        if gaps[i] <= smallest + ANGLE_TIE and (best < 0 or norm[i] > norm[best]):
            best = i
    return best


@njit(cache=True)
def choose_by_weights(points, weights):
    """For each weight vector, the index of the row of largest cosine similarity.

    Largest cosine is smallest angle: rows are normalised as in :func:`choose_by_angle` (a row
    normalised to the origin points along (1, ..., 1)) and the row at the smallest angle to the
    weight is chosen; ties (within ANGLE_TIE) go to the larger normalised norm, then the lower
    index. With two objectives the angle rule itself is applied at each weight's angle, so the
    choice is identical to :func:`choose_by_angle`.
    """
    m, n = points.shape
    h = weights.shape[0]
    if n == 2:
        angles = np.empty(h)
        for j in range(h):
            angles[j] = math.atan2(weights[j, 1], weights[j, 0])
        return choose_by_angle(points, angles)
    unit = _normalise(points)
    norm = np.empty(m)
    direction = np.empty((m, n))
    for i in range(m):
        # Scale by the largest entry first, so that tiny entries cannot underflow to 0.
        top = unit[i].max()
        if top == 0.0:
            norm[i] = 0.0
            direction[i, :] = 1.0 / math.sqrt(n)
            continue
        s = 0.0
        for d in range(n):
            s += (unit[i, d] / top) ** 2
        root = math.sqrt(s)
        norm[i] = top * root
        for d in range(n):
            direction[i, d] = unit[i, d] / top / root
    chosen = np.empty(h, dtype=np.int64)
    gaps = np.empty(m)
    w_unit = np.empty(n)
    for j in range(h):
        w_top = weights[j].max()
        w_sq = 0.0
        for d in range(n):
            w_sq += (weights[j, d] / w_top) ** 2
        w_root = math.sqrt(w_sq)
        for d in range(n):
            w_unit[d] = weights[j, d] / w_top / w_root
        for i in range(m):
            # The angle between unit vectors a and b as 2 atan2(|a - b|, |a + b|): accurate at
            # every angle, unlike acos of the dot product near 0.
            diff = 0.0
            summ = 0.0
            for d in range(n):
                diff += (direction[i, d] - w_unit[d]) ** 2
                summ += (direction[i, d] + w_unit[d]) ** 2
            gaps[i] = 2.0 * math.atan2(math.sqrt(diff), math.sqrt(summ))
        chosen[j] = _nearest(gaps, norm)
    return chosen
