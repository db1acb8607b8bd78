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
# How far (radians) past a tie the sorted direction choice scans: far above the rounding of
# the angles, far below any gap between them that matters.
ANGLE_MARGIN = 1e-9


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
    if n == 3:
        # Earlier rows have x at least as large, so a kept row covers row i iff its (y, z)
        # covers (y_i, z_i): a staircase of the kept rows' (y, z) answers that.
        sy = np.empty(m)
        sz = np.empty(m)
        size = 0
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
    size = 0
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
def _crowding_terms(points, k, order, contrib):
    """Objective k's crowding terms into ``contrib[:, k]``, ``order`` sorting that objective."""
    m = points.shape[0]
    spread = points[order[m - 1], k] - points[order[0], k]
    if spread == 0.0:
        for i in range(m):
            contrib[i, k] = 0.0
        return
    contrib[order[0], k] = np.inf
    contrib[order[m - 1], k] = np.inf
    for t in range(1, m - 1):
        contrib[order[t], k] = (points[order[t + 1], k] - points[order[t - 1], k]) / spread


@njit(cache=True)
def _crowding_contributions(points):
    """Per-objective crowding terms, shape (m, n); the distance is their sum over objectives."""
    m, n = points.shape
    contrib = np.zeros((m, n))
    if m == 0:
        return contrib
    for k in range(n):
        _crowding_terms(points, k, np.argsort(points[:, k], kind="mergesort"), contrib)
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


@njit(cache=True)
def prune_mask(points, k_max):
    """Rows kept when the most crowded row is removed until ``k_max`` remain.

    Each objective's sorted order is kept as a doubly linked list. Removing an interior row
    changes the crowding terms of its neighbours only, and only upwards; removing an end
    changes the objective's spread, and then every term of that objective is recomputed. The
    distances are always the same sums, in the same order, as a full recomputation, so ties
    break identically: among equal distances the row that comes last in ``points`` is
    removed. The distances are kept in blocks of PRUNE_BLOCK rows with each block's minimum: a
    removal rescans the victim's block, and a neighbour's block only if that neighbour was its
    minimum (a removal only raises its neighbours' distances).
    """
    m, n = points.shape
    alive = np.ones(m, dtype=np.bool_)
    if m <= k_max:
        return alive
    prev = np.empty((n, m), dtype=np.int64)
    nxt = np.empty((n, m), dtype=np.int64)
    head = np.empty(n, dtype=np.int64)
    tail = np.empty(n, dtype=np.int64)
    contrib = np.empty((m, n))
    for k in range(n):
        order = np.argsort(points[:, k], kind="mergesort")
        head[k] = order[0]
        tail[k] = order[m - 1]
        for t in range(m):
            prev[k, order[t]] = order[t - 1] if t > 0 else -1
            nxt[k, order[t]] = order[t + 1] if t < m - 1 else -1
        _crowding_terms(points, k, order, contrib)
    dist = np.empty(m)
    for i in range(m):
        dist[i] = _sum_row(contrib, i)
    n_blocks = (m + PRUNE_BLOCK - 1) // PRUNE_BLOCK
    block_d = np.empty(n_blocks)
    block_i = np.empty(n_blocks, dtype=np.int64)
    for block in range(n_blocks):
        _rescan_block(dist, block_d, block_i, block, m)
    changed = np.empty(2 * n, dtype=np.int64)

    remaining = m
    while remaining > k_max:
        best, block = _argmin_last(block_d, 0, n_blocks)
        victim = block_i[block]
        if best == np.inf:
            # Every row left is infinitely far (ends): the last one goes.
            victim = m - 1
            while not alive[victim]:
                victim -= 1
            block = victim // PRUNE_BLOCK
        alive[victim] = False
        remaining -= 1
        dist[victim] = np.inf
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
            # Terms may have fallen: recompute every distance and block.
            for i in range(m):
                if alive[i]:
                    dist[i] = _sum_row(contrib, i)
            for b in range(n_blocks):
                _rescan_block(dist, block_d, block_i, b, m)
            continue
        # Only the victim's neighbours (its own links are left as they were) changed, upwards.
        n_changed = 0
        for k in range(n):
            for i in (prev[k, victim], nxt[k, victim]):
                if i >= 0 and alive[i]:
                    d = _sum_row(contrib, i)
                    if d != dist[i]:
                        dist[i] = d
                        changed[n_changed] = i
                        n_changed += 1
        _rescan_block(dist, block_d, block_i, block, m)
        for c in range(n_changed):
            b = changed[c] // PRUNE_BLOCK
            if b != block and block_i[b] == changed[c]:
                _rescan_block(dist, block_d, block_i, b, m)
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
        # The angle is exact only where it can matter: a row whose angle is within ANGLE_TIE
        # of the smallest has a cosine within ANGLE_TIE of the largest (|d acos| >= |d cos|),
        # so rows whose cosine falls short by more (with ANGLE_MARGIN for rounding) are out.
        best_dot = -np.inf
        for i in range(m):
            dot = 0.0
            for d in range(n):
                dot += direction[i, d] * w_unit[d]
            gaps[i] = dot
            best_dot = max(best_dot, dot)
        for i in range(m):
            if gaps[i] < best_dot - ANGLE_TIE - ANGLE_MARGIN:
                gaps[i] = np.inf
                continue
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


PRUNE_BLOCK = 16  # rows per block of the pruning's two-level minimum


@njit(cache=True)
def prune_sorted_2d(points, m, k_max, keep):
    """:func:`prune_mask` for a 2-D non-dominated set sorted by ascending objective 1.

    Among equal crowding distances the row that comes last (largest objective 1) is removed.
    Writes ``keep[:m]``; returns the count. (The learning step calls :func:`prune_xy` on its
    workspaces directly.)
    """
    width = max(m, 1) + 1
    fw = np.empty((N_FWORK, width))
    iw = np.empty((N_IWORK, width), dtype=np.int64)
    x = fw[W_FX]
    y = fw[W_FY]
    for i in range(m):
        x[i] = points[i, 0]
        y[i] = points[i, 1]
        keep[i] = False
    kept = prune_xy(x, y, m, k_max, fw, iw)
    nxt = iw[W_NEXT]
    i = 0
    for _ in range(kept):
        keep[i] = True
        i = nxt[i]
    return kept


# --------------------------------------------------------------------------------------------
# Two-objective sets in structure-of-arrays form (the learning step's workspaces)
# --------------------------------------------------------------------------------------------
#
# The learning step keeps a set's first and second objectives in separate rows of a workspace
# (``x``, ``y``), so that merging and pruning move plain float arrays. The results are the
# same sets, bit for bit, as the row-wise kernels above: a sorted non-dominated set of distinct
# vectors has only one order, and the pruning keeps the same rows.

# Rows of the float workspace ``fw`` and the integer workspace ``iw``.
W_AX = 0
W_AY = 1
W_BX = 2
W_BY = 3
W_FX = 4
W_FY = 5
W_DIST = 6
W_AUX = 7  # the pruning's selection; angles of the direction choice
N_FWORK = 8
W_PREV = 0
W_NEXT = 1
W_BLOCK = 2  # the direction choice's computed-angle flags
W_AO = 3
W_BO = 4
W_FO = 5
W_RUNS = 6  # start of each sorted run
W_CHOSEN = 7  # the direction choice's rows
N_IWORK = 8


def workspace_width(n_rows: int) -> int:
    """Columns of a workspace that holds sets of up to ``n_rows`` vectors."""
    return max(int(n_rows), 1) + 1


@njit(cache=True, inline="always")
def _merge_xyo(ax, ay, ao, lo, mid, hi, bx, by, bo):
    """Merge the ascending runs [lo, mid) and [mid, hi) of (ax, ay, ao) into (bx, by, bo)."""
    i = lo
    j = mid
    k = lo
    while i < mid and j < hi:
        if ax[j] < ax[i]:
            bx[k] = ax[j]
            by[k] = ay[j]
            bo[k] = ao[j]
            j += 1
        else:
            bx[k] = ax[i]
            by[k] = ay[i]
            bo[k] = ao[i]
            i += 1
        k += 1
    # One run is used up: the rest of the other follows in order.
    rest = i if i < mid else j
    for t in range(k, hi):
        bx[t] = ax[rest]
        by[t] = ay[rest]
        bo[t] = ao[rest]
        rest += 1


@njit(cache=True)
def sort_runs_xy(fw, iw, m, n_runs):
    """Sort rows [0, m) of (fw[W_AX], fw[W_AY], iw[W_AO]) by x, given as ``n_runs`` runs.

    Run r starts at ``iw[W_RUNS, r]``. Each run is first made ascending by an insertion sort
    (linear on a run that is sorted already, as the candidates' copies nearly always are), then
    runs are merged pairwise. Returns 0 if the result is in the A rows, 1 if in the B rows.
    """
    ax = fw[W_AX]
    ay = fw[W_AY]
    ao = iw[W_AO]
    starts = iw[W_RUNS]
    starts[n_runs] = m
    for r in range(n_runs):
        s = starts[r]
        for i in range(s + 1, starts[r + 1]):
            if ax[i] < ax[i - 1]:
                vx = ax[i]
                vy = ay[i]
                vo = ao[i]
                j = i - 1
                while j >= s and ax[j] > vx:
                    ax[j + 1] = ax[j]
                    ay[j + 1] = ay[j]
                    ao[j + 1] = ao[j]
                    j -= 1
                ax[j + 1] = vx
                ay[j + 1] = vy
                ao[j + 1] = vo
    src = 0
    runs = n_runs
    while runs > 1:
        if src == 0:
            sx, sy, so, dx, dy, do = fw[W_AX], fw[W_AY], iw[W_AO], fw[W_BX], fw[W_BY], iw[W_BO]
        else:
            sx, sy, so, dx, dy, do = fw[W_BX], fw[W_BY], iw[W_BO], fw[W_AX], fw[W_AY], iw[W_AO]
        merged = 0
        for r in range(0, runs, 2):
            lo = starts[r]
            if r + 1 < runs:
                _merge_xyo(sx, sy, so, lo, starts[r + 1], starts[r + 2], dx, dy, do)
            else:
                for i in range(lo, starts[r + 1]):
                    dx[i] = sx[i]
                    dy[i] = sy[i]
                    do[i] = so[i]
            starts[merged] = lo
            merged += 1
        starts[merged] = m
        runs = merged
        src = 1 - src
    return src


@njit(cache=True)
def nondominated_xy(x, y, o, m, fx, fy, fo):
    """ND of rows [0, m) sorted ascending by x, into (fx, fy, fo) ascending; returns the count.

    Of rows with equal x the largest y competes, and of equal vectors the lowest ``o``: the
    same choice as :func:`nondominated_sorted_2d`.
    """
    count = 0
    best = -np.inf
    t = m - 1
    while t >= 0:
        xv = x[t]
        yb = y[t]
        ob = o[t]
        while t >= 1 and x[t - 1] == xv:
            t -= 1
            if y[t] > yb or (y[t] == yb and o[t] < ob):
                yb = y[t]
                ob = o[t]
        if yb > best:
            fx[count] = xv
            fy[count] = yb
            fo[count] = ob
            count += 1
            best = yb
        t -= 1
    reverse_xyo(fx, fy, fo, count)
    return count


@njit(cache=True)
def reverse_xyo(fx, fy, fo, count):
    """Reverse rows [0, count) of a set held as (fx, fy, fo)."""
    for k in range(count // 2):
        j = count - 1 - k
        fx[k], fx[j] = fx[j], fx[k]
        fy[k], fy[j] = fy[j], fy[k]
        fo[k], fo[j] = fo[j], fo[k]


@njit(cache=True, inline="always")
def crowding_xy(x, y, p, n, spread_x, spread_y):
    # The same expression, term order and sum as the general crowding distance.
    total = 0.0
    total += (x[n] - x[p]) / spread_x
    total += (y[p] - y[n]) / spread_y
    return total


@njit(cache=True, inline="always")
def _pick_later(b0, i0, b1, i1):
    take = (b1 < b0) | ((b1 == b0) & (i1 > i0))
    return (b1 if take else b0), (i1 if take else i0)


@njit(cache=True, inline="always")
def _argmin_last(v, lo, hi):
    """The smallest of v[lo:hi] and its last index, in four independent branch-free chains."""
    b0 = np.inf
    b1 = np.inf
    b2 = np.inf
    b3 = np.inf
    i0 = hi - 1
    i1 = hi - 1
    i2 = hi - 1
    i3 = hi - 1
    i = lo
    while i + 4 <= hi:
        t = v[i]
        c = t <= b0
        b0 = t if c else b0
        i0 = i if c else i0
        t = v[i + 1]
        c = t <= b1
        b1 = t if c else b1
        i1 = i + 1 if c else i1
        t = v[i + 2]
        c = t <= b2
        b2 = t if c else b2
        i2 = i + 2 if c else i2
        t = v[i + 3]
        c = t <= b3
        b3 = t if c else b3
        i3 = i + 3 if c else i3
        i += 4
    while i < hi:
        t = v[i]
        c = t <= b0
        b0 = t if c else b0
        i0 = i if c else i0
        i += 1
    b0, i0 = _pick_later(b0, i0, b1, i1)
    b2, i2 = _pick_later(b2, i2, b3, i3)
    return _pick_later(b0, i0, b2, i2)


@njit(cache=True, inline="always")
def _rescan_block(dist, block_d, block_i, block, m):
    lo = block * PRUNE_BLOCK
    best, at = _argmin_last(dist, lo, min(lo + PRUNE_BLOCK, m))
    block_d[block] = best
    block_i[block] = at


@njit(cache=True)
def _rth_largest(v, lo, hi, r, buf):
    """The r-th largest of ``v[lo:hi]`` (1 <= r <= hi - lo), by quickselect in ``buf``.

    Each round moves the values above a median-of-three pivot to the front, then those equal
    to it, with branch-free swaps (Lomuto's scheme), and keeps the part holding rank r.
    """
    for i in range(hi - lo):
        buf[i] = v[lo + i]
    start = 0
    stop = hi - lo
    want = r - 1
    while stop - start > 1:
        a = buf[start]
        b = buf[(start + stop) >> 1]
        c = buf[stop - 1]
        pivot = max(min(a, b), min(max(a, b), c))
        above = start
        for i in range(start, stop):
            t = buf[i]
            buf[i] = buf[above]
            buf[above] = t
            above += 1 if t > pivot else 0
        if want < above:
            stop = above
            continue
        equal = above
        for i in range(above, stop):
            t = buf[i]
            buf[i] = buf[equal]
            buf[equal] = t
            equal += 1 if t == pivot else 0
        if want < equal:
            return pivot
        start = equal
    return buf[start]


@njit(cache=True)
def _prune_blocks_xy(x, y, m, k_max, fw, iw):
    """:func:`prune_xy` by removing the global minimum each time (for k_max >= 2 < m).

    Distances are kept in blocks of PRUNE_BLOCK rows with each block's minimum. A removal only
    raises its neighbours' distances, so a neighbour's block is rescanned only if that
    neighbour was the block's minimum. Costs about a block scan per removal: cheaper than the
    local pass when few rows go.
    """
    prev = iw[W_PREV]
    nxt = iw[W_NEXT]
    for i in range(m):
        prev[i] = i - 1
        nxt[i] = i + 1
    dist = fw[W_DIST]
    block_d = fw[W_AUX]
    block_i = iw[W_BLOCK]
    spread_x = x[m - 1] - x[0]
    spread_y = y[0] - y[m - 1]
    # The ends keep infinity and are never removed (k_max >= 2 and an interior row is left).
    dist[0] = np.inf
    dist[m - 1] = np.inf
    for i in range(1, m - 1):
        dist[i] = crowding_xy(x, y, i - 1, i + 1, spread_x, spread_y)
    n_blocks = (m + PRUNE_BLOCK - 1) // PRUNE_BLOCK
    for block in range(n_blocks):
        _rescan_block(dist, block_d, block_i, block, m)
    remaining = m
    while remaining > k_max:
        _, block = _argmin_last(block_d, 0, n_blocks)  # later blocks win ties
        victim = block_i[block]
        remaining -= 1
        dist[victim] = np.inf
        a = prev[victim]
        b = nxt[victim]
        nxt[a] = b
        prev[b] = a
        if a > 0:
            dist[a] = crowding_xy(x, y, prev[a], b, spread_x, spread_y)
        if b < m - 1:
            dist[b] = crowding_xy(x, y, a, nxt[b], spread_x, spread_y)
        _rescan_block(dist, block_d, block_i, block, m)
        block_a = a // PRUNE_BLOCK
        if block_a != block and block_i[block_a] == a:
            _rescan_block(dist, block_d, block_i, block_a, m)
        block_b = b // PRUNE_BLOCK
        if block_b != block and block_i[block_b] == b:
            _rescan_block(dist, block_d, block_i, block_b, m)
    return remaining


@njit(cache=True)
def _prune_local_xy(x, y, m, k_max, fw, iw):
    """:func:`prune_xy` (for k_max >= 2 < m) without replaying the removals in their order:

    - Order rows by the key (distance, then the later row first). A removal raises only its
      two neighbours' distances, so the removed keys rise from one removal to the next, and a
      row that is a local minimum of the key (below both neighbours) stays one, with the same
      key, until it is removed. Hence removing local minima in *any* order, down to the two
      ends, removes every row with the same key as removing the global minimum each time does
      (the removals of two local minima commute).
    - One left-to-right pass does that: the rows still in the list have falling keys from the
      left end to a cursor, so the row before the cursor is removed while its key is below the
      cursor's. Each row's distance is left in ``fw[W_DIST]`` as it was at its removal.
    - The global order would remove rows by increasing key, so the kept rows are the two ends
      and the ``k_max - 2`` interior rows of largest key.
    """
    prev = iw[W_PREV]
    nxt = iw[W_NEXT]
    dist = fw[W_DIST]
    spread_x = x[m - 1] - x[0]
    spread_y = y[0] - y[m - 1]
    dist[0] = np.inf
    dist[m - 1] = np.inf
    prev[0] = -1
    top = 0  # the last row in the list; its distance waits for its right neighbour
    for c in range(1, m):
        nxt[top] = c
        prev[c] = top
        if top == 0 and c < m - 1:
            top = c
            continue
        if top > 0:
            dist[top] = crowding_xy(x, y, prev[top], c, spread_x, spread_y)
        # Keys fall from the left end up to prev[cur]; check the rows up to ``last``.
        last = top if c < m - 1 else c
        cur = top if top > 0 else c
        while True:
            u = prev[cur]
            if dist[u] >= dist[cur]:  # u (left of cur) has the larger key: in order
                if cur == last:
                    break
                cur = nxt[cur]
                continue
            # u is below both neighbours: remove it; its neighbours' distances rise.
            a = prev[u]
            nxt[a] = cur
            prev[cur] = a
            if a > 0:
                dist[a] = crowding_xy(x, y, prev[a], cur, spread_x, spread_y)
                if cur < m - 1:
                    dist[cur] = crowding_xy(x, y, a, nxt[cur], spread_x, spread_y)
                cur = a
            elif cur < m - 1:
                dist[cur] = crowding_xy(x, y, a, nxt[cur], spread_x, spread_y)
        top = c
    # Keep the ends and the k_max - 2 interior rows of largest key: largest distance, and of
    # equal distances the earlier row.
    wanted = k_max - 2
    theta = np.inf
    if wanted > 0:
        theta = _rth_largest(dist, 1, m - 1, wanted, fw[W_AUX])
    ties = wanted
    for i in range(1, m - 1):
        if dist[i] > theta:
            ties -= 1
    last = 0
    for i in range(1, m - 1):
        t = dist[i]
        keep = t > theta
        if t == theta and ties > 0:
            keep = True
            ties -= 1
        if keep:
            nxt[last] = i
            last = i
    nxt[last] = m - 1
    nxt[m - 1] = m
    return k_max


@njit(cache=True)
def prune_xy(x, y, m, k_max, fw, iw):
    """Prune a sorted 2-D non-dominated set (rows [0, m) of ``x``, ``y``) to ``k_max`` rows.

    The same rows as :func:`prune_mask` keeps: the most crowded row goes first, of equal
    distances the later row. Two exact ways to find them: replaying the removals in their
    global order (:func:`_prune_blocks_xy`, a block scan per removal) when few rows go, and
    one local pass over all rows (:func:`_prune_local_xy`) when most do.

    The kept rows are left as the linked list ``iw[W_NEXT]`` from row 0 (ends at ``m``);
    returns their count.
    """
    nxt = iw[W_NEXT]
    if m <= k_max:
        for i in range(m):
            nxt[i] = i + 1
        return m
    if k_max == 1:
        # Interior rows go first; of the two ends (both infinite) the last goes.
        nxt[0] = m
        return 1
    if 2 * (m - k_max) <= m + 20:
        return _prune_blocks_xy(x, y, m, k_max, fw, iw)
    return _prune_local_xy(x, y, m, k_max, fw, iw)


@njit(cache=True)
def prune_grouped_xy(x, y, group, m, k_max, fw, iw):
    """:func:`prune_xy` for a front whose rows come in groups (runs of equal ``group``).

    The learning step's candidates come in tight clusters, one per row of the set being
    updated. Within a group of three or more rows, an inner row's distance is at most the
    group's width (the distance between the group's first and last rows: its neighbours lie
    between them), and a row at a group's edge has a distance of at least the gap across that
    edge (its neighbours lie beyond it). So if every width is below every gap, the global order
    removes all inner rows before any edge row, and from then on it is the pruning of the edge
    rows alone. When that holds and at least ``k_max`` edge rows remain, only the edge rows are
    pruned (a few dozen instead of a few hundred); otherwise all rows are. Same result, same
    output as :func:`prune_xy` (the kept rows as the linked list ``iw[W_NEXT]`` from row 0).
    Uses the A rows of ``fw`` for the edges, so ``x`` and ``y`` must be other rows.
    """
    if m <= k_max or k_max < 2:
        return prune_xy(x, y, m, k_max, fw, iw)
    spread_x = x[m - 1] - x[0]
    spread_y = y[0] - y[m - 1]
    # One scan: the groups' widths and gaps, and their edge rows, in order, into the A rows
    # (rows[e] is edge e's row).
    ex = fw[W_AX]
    ey = fw[W_AY]
    rows = iw[W_BO]
    n_edges = 0
    widest = -np.inf
    narrowest = np.inf
    start = 0
    while start < m:
        stop = start + 1
        while stop < m and group[stop] == group[start]:
            stop += 1
        ex[n_edges] = x[start]
        ey[n_edges] = y[start]
        rows[n_edges] = start
        n_edges += 1
        if stop - start >= 2:
            ex[n_edges] = x[stop - 1]
            ey[n_edges] = y[stop - 1]
            rows[n_edges] = stop - 1
            n_edges += 1
        if stop - start >= 3:
            widest = max(widest, crowding_xy(x, y, start, stop - 1, spread_x, spread_y))
        if stop < m:
            narrowest = min(narrowest, crowding_xy(x, y, stop - 1, stop, spread_x, spread_y))
        start = stop
    if n_edges == m or n_edges < k_max or not widest < narrowest:
        return prune_xy(x, y, m, k_max, fw, iw)
    kept = prune_xy(ex, ey, n_edges, k_max, fw, iw)
    # Relink the kept edges by their rows (collected first: the list is rewritten in place).
    nxt = iw[W_NEXT]
    kept_rows = iw[W_PREV]
    i = 0
    for t in range(kept):
        kept_rows[t] = rows[i]
        i = nxt[i]
    for t in range(kept - 1):
        nxt[kept_rows[t]] = kept_rows[t + 1]
    nxt[kept_rows[kept - 1]] = m
    return kept


@njit(cache=True, inline="always")
def _unit_angle(x, y, lo_x, spread_x, lo_y, spread_y):
    """The angle of (x, y) scaled to the unit square, as :func:`choose_by_angle` computes it."""
    ux = (x - lo_x) / spread_x
    uy = (y - lo_y) / spread_y
    return QUARTER_PI if (ux == 0.0 and uy == 0.0) else math.atan2(uy, ux)


@njit(cache=True)
def choose_by_angle_xy(fx, fy, k, angles, chosen, fw, iw):
    """:func:`choose_by_angle` for a sorted 2-D non-dominated set in rows [0, k) of fx, fy.

    Along such a set the normalised angle falls from pi/2 to 0, so each direction's nearest
    row is found by bisection, computing angles only where they are looked at; the rows around
    it are then scanned outwards until their gaps exceed the smallest one by more than
    ANGLE_TIE + ANGLE_MARGIN (a non-monotone step of an ulp cannot hide a nearer row). The
    choice is that of the full scan: ties within ANGLE_TIE go to the larger normalised norm,
    then the lower row. (Helpers here take scalars only: numba's calls with array arguments
    cost more than the arithmetic.)
    """
    h = angles.shape[0]
    if k == 1:
        for j in range(h):
            chosen[j] = 0
        return
    phi = fw[W_AUX]
    known = iw[W_BLOCK]
    for i in range(k):
        known[i] = 0
    lo_x = fx[0]
    spread_x = fx[k - 1] - lo_x
    lo_y = fy[k - 1]
    spread_y = fy[0] - lo_y
    for j in range(h):
        theta = angles[j]
        # First row whose angle is <= theta (k if none).
        left = 0
        right = k
        while left < right:
            mid = (left + right) // 2
            if not known[mid]:
                phi[mid] = _unit_angle(fx[mid], fy[mid], lo_x, spread_x, lo_y, spread_y)
                known[mid] = 1
            if phi[mid] <= theta:
                right = mid
            else:
                left = mid + 1
        # Outwards from the crossing, first up then down.
        smallest = np.inf
        start = left - 1 if left > 0 else 0
        lo = start
        hi = start
        for direction in (1, -1):
            i = start if direction == 1 else start - 1
            while 0 <= i < k:
                if not known[i]:
                    phi[i] = _unit_angle(fx[i], fy[i], lo_x, spread_x, lo_y, spread_y)
                    known[i] = 1
                gap = abs(phi[i] - theta)
                if gap > smallest + ANGLE_TIE + ANGLE_MARGIN:
                    break
                smallest = min(smallest, gap)
                i += direction
            if direction == 1:
                hi = i
            else:
                lo = i + 1
        best = -1
        ties = 0
        for i in range(lo, hi):
            if abs(phi[i] - theta) <= smallest + ANGLE_TIE:
                ties += 1
                if best < 0:
                    best = i
        if ties > 1:
            # Ties within ANGLE_TIE: the larger normalised norm, then the lower row.
            best = -1
            best_norm = -1.0
            for i in range(lo, hi):
                if abs(phi[i] - theta) <= smallest + ANGLE_TIE:
                    norm = math.hypot((fx[i] - lo_x) / spread_x, (fy[i] - lo_y) / spread_y)
                    if best < 0 or norm > best_norm:
                        best = i
                        best_norm = norm
        chosen[j] = best
