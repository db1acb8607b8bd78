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


@njit(cache=True)
def set_add(V, W):
    """V ⊕ W of (23): row i*h + j is V[i] + W[j]."""
    return _pairwise(V, W, 1.0)


@njit(cache=True)
def set_sub(V, W):
    """V ⊖ W of (23): row i*h + j is V[i] - W[j]."""
    return _pairwise(V, W, -1.0)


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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _heap_less(dist_a, idx_a, dist_b, idx_b):
    """Pruning order: smaller distance first; among equal distances the later row first."""
    return dist_a < dist_b or (dist_a == dist_b and idx_a > idx_b)


@njit(cache=True, inline="always")
def _sift_down(h_dist, h_idx, pos, size):
    while True:
        left = 2 * pos + 1
        if left >= size:
            return
        child = left
        if left + 1 < size and _heap_less(
            h_dist[left + 1], h_idx[left + 1], h_dist[left], h_idx[left]
        ):
            child = left + 1
        if not _heap_less(h_dist[child], h_idx[child], h_dist[pos], h_idx[pos]):
            return
        h_dist[pos], h_dist[child] = h_dist[child], h_dist[pos]
        h_idx[pos], h_idx[child] = h_idx[child], h_idx[pos]
        pos = child


@njit(cache=True, inline="always")
def _heap_push(h_dist, h_idx, size, dist, idx):
    """Add an entry; return the new size. Entries go stale, not away: see prune_mask."""
    pos = size
    h_dist[pos] = dist
    h_idx[pos] = idx
    while pos > 0:
        parent = (pos - 1) // 2
        if not _heap_less(h_dist[pos], h_idx[pos], h_dist[parent], h_idx[parent]):
            break
        h_dist[pos], h_dist[parent] = h_dist[parent], h_dist[pos]
        h_idx[pos], h_idx[parent] = h_idx[parent], h_idx[pos]
        pos = parent
    return size + 1


@njit(cache=True, inline="always")
def _heap_pop(h_dist, h_idx, size):
    """Remove the root (read it before the call); return the new size."""
    size -= 1
    h_dist[0] = h_dist[size]
    h_idx[0] = h_idx[size]
    _sift_down(h_dist, h_idx, 0, size)
    return size


@njit(cache=True, inline="always")
def _heapify(h_dist, h_idx, size):
    for pos in range(size // 2 - 1, -1, -1):
        _sift_down(h_dist, h_idx, pos, size)


@njit(cache=True)
def prune_mask(points, k_max):
    """Rows kept when the most crowded row is removed until ``k_max`` remain.

    Each objective's sorted order is kept as a doubly linked list and the distances in a binary
    heap with lazy deletion: an entry is current while its row is alive and its distance is the
    row's distance (a row's distance only grows as its neighbours go). Removing an interior row
    changes the crowding terms of its two neighbours only; removing an end changes the
    objective's spread, and that objective's terms are recomputed. The distances are always the
    same sums, in the same order, as a full recomputation, so ties break identically: among
    equal distances the row that comes last in ``points`` is removed. O(m n log m) when ends
    are rarely removed.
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
    capacity = m * (2 * n + 1) + 1
    h_dist = np.empty(capacity)
    h_idx = np.empty(capacity, dtype=np.int64)
    for i in range(m):
        dist[i] = _sum_row(contrib, i)
        h_dist[i] = dist[i]
        h_idx[i] = i
    size = m
    _heapify(h_dist, h_idx, size)

    remaining = m
    while remaining > k_max:
        victim = h_idx[0]
        stale = not alive[victim] or h_dist[0] != dist[victim]
        size = _heap_pop(h_dist, h_idx, size)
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
                    h_dist[size] = dist[i]
                    h_idx[size] = i
                    size += 1
            _heapify(h_dist, h_idx, size)
        else:
            # Only the victim's neighbours (its own links are left as they were) changed.
            for k in range(n):
                for i in (prev[k, victim], nxt[k, victim]):
                    if i >= 0 and alive[i]:
                        d = _sum_row(contrib, i)
                        if d != dist[i]:
                            dist[i] = d
                            size = _heap_push(h_dist, h_idx, size, d, i)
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


# --------------------------------------------------------------------------------------------
# Two-objective fast paths: sets kept sorted by the first objective
# --------------------------------------------------------------------------------------------
#
# A two-objective non-dominated set without duplicates has strictly increasing first and
# strictly decreasing second objective once sorted by the first. The learning loop keeps every
# Q-set in that order, which makes the hypervolume a single sweep, the crowding order the same
# list in both objectives, and the result of an update independent of the candidates' order.


@njit(cache=True)
def nondominated_sorted_2d(points, m, owner, out_index):
    """ND of the first ``m`` rows, as row indices in ascending order of objective 1.

    Of identical non-dominated rows the one with the lowest ``owner`` (then the lowest row) is
    returned. Writes into ``out_index`` and returns the count.
    """
    if m == 0:
        return 0
    order = np.argsort(points[:m, 0])
    count = 0
    best_second = -np.inf
    t = m - 1
    while t >= 0:
        x = points[order[t], 0]
        # The run of rows sharing this first objective: its best second objective competes.
        top = t
        pick = order[t]
        while t - 1 >= 0 and points[order[t - 1], 0] == x:
            t -= 1
        for u in range(t, top + 1):
            i = order[u]
            y = points[i, 1]
            if y > points[pick, 1] or (
                y == points[pick, 1]
                and (owner[i] < owner[pick] or (owner[i] == owner[pick] and i < pick))
            ):
                pick = i
        if points[pick, 1] > best_second:
            out_index[count] = pick
            count += 1
            best_second = points[pick, 1]
        t -= 1
    # Collected in descending order of objective 1: reverse.
    for k in range(count // 2):
        out_index[k], out_index[count - 1 - k] = out_index[count - 1 - k], out_index[k]
    return count


@njit(cache=True)
def hypervolume_sorted_2d(points, m, ref):
    """Hypervolume of a 2-D non-dominated set sorted by ascending objective 1 (no sorting)."""
    area = 0.0
    top = ref[1]
    for t in range(m - 1, -1, -1):
        x = points[t, 0]
        y = points[t, 1]
        if x > ref[0] and y > top:
            area += (x - ref[0]) * (y - top)
            top = y
    return area


@njit(cache=True, inline="always")
def _crowding_sorted_2d(points, i, prev, nxt, spread_x, spread_y):
    # The same expression, term order and sum as the general crowding distance.
    total = 0.0
    total += (points[nxt[i], 0] - points[prev[i], 0]) / spread_x
    total += (points[prev[i], 1] - points[nxt[i], 1]) / spread_y
    return total


PRUNE_BLOCK = 16  # rows per block of the pruning's two-level minimum


@njit(cache=True, inline="always")
def _block_minimum(dist, block_d, block_i, block, m):
    """Smallest distance of one block of rows, and its row (the later one among ties)."""
    lo = block * PRUNE_BLOCK
    hi = min(lo + PRUNE_BLOCK, m)
    best_d = np.inf
    best_i = -1
    for i in range(lo, hi):
        if dist[i] <= best_d:
            best_d = dist[i]
            best_i = i
    block_d[block] = best_d
    block_i[block] = best_i


@njit(cache=True)
def prune_sorted_2d(points, m, k_max, keep):
    """:func:`prune_mask` for a 2-D non-dominated set sorted by ascending objective 1.

    The order of the rows is the order of the set: among equal crowding distances the row
    that comes last (largest objective 1) is removed. The distances are kept in blocks of
    PRUNE_BLOCK rows with each block's minimum: the next row to go is found by scanning the
    block minima, and a removal rescans only the blocks of the row and of its two neighbours
    (O(sqrt m) per removal, with short branch-predictable loops). Writes ``keep[:m]``; returns
    the count.
    """
    for i in range(m):
        keep[i] = True
    if m <= k_max:
        return m
    if k_max == 1:
        # Interior rows go first; of the two ends (both infinite) the last goes.
        for i in range(1, m):
            keep[i] = False
        return 1
    spread_x = points[m - 1, 0] - points[0, 0]
    spread_y = points[0, 1] - points[m - 1, 1]
    prev = np.empty(m, dtype=np.int64)
    nxt = np.empty(m, dtype=np.int64)
    dist = np.empty(m)
    for i in range(m):
        prev[i] = i - 1
        nxt[i] = i + 1
    # The ends keep infinity and are never removed (k_max >= 2 and an interior row is left).
    dist[0] = np.inf
    dist[m - 1] = np.inf
    for i in range(1, m - 1):
        dist[i] = _crowding_sorted_2d(points, i, prev, nxt, spread_x, spread_y)
    n_blocks = (m + PRUNE_BLOCK - 1) // PRUNE_BLOCK
    block_d = np.empty(n_blocks)
    block_i = np.empty(n_blocks, dtype=np.int64)
    for block in range(n_blocks):
        _block_minimum(dist, block_d, block_i, block, m)
    remaining = m
    while remaining > k_max:
        best = np.inf
        victim = -1
        for block in range(n_blocks):  # later blocks win ties: the later row goes
            if block_d[block] <= best:
                best = block_d[block]
                victim = block_i[block]
        keep[victim] = False
        remaining -= 1
        dist[victim] = np.inf
        a = prev[victim]
        b = nxt[victim]
        nxt[a] = b
        prev[b] = a
        if a > 0:
            dist[a] = _crowding_sorted_2d(points, a, prev, nxt, spread_x, spread_y)
        if b < m - 1:
            dist[b] = _crowding_sorted_2d(points, b, prev, nxt, spread_x, spread_y)
        block_a = a // PRUNE_BLOCK
        block_v = victim // PRUNE_BLOCK
        block_b = b // PRUNE_BLOCK
        _block_minimum(dist, block_d, block_i, block_a, m)
        if block_v != block_a:
            _block_minimum(dist, block_d, block_i, block_v, m)
        if block_b != block_v:
            _block_minimum(dist, block_d, block_i, block_b, m)
    return remaining
