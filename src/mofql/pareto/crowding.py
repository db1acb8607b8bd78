"""Crowding distance (NSGA-II) and pruning by it, for n-objective sets as rows of an array.

Also the block minimum that the two-objective pruning of :mod:`mofql.pareto.prune2d` shares:
distances kept in blocks of PRUNE_BLOCK rows with each block's smallest (the last on ties).
"""

from __future__ import annotations

import numpy as np
from numba import njit

PRUNE_BLOCK = 16  # rows per block of the pruning's two-level minimum


#: From this many rows on, :func:`column_order` sorts by radix (below it numba's merge sort
#: is faster).
RADIX_MIN = 512
RADIX_BITS = 11  # bits of the key per radix pass


@njit(cache=True, error_model="numpy")
def _radix_order(points, k):
    # An LSD radix sort of objective k's IEEE bits, made monotone (sign bit flipped for
    # positives, every bit for negatives); -0.0 is keyed as 0.0, so that it ties with it as in
    # a comparison sort. Each pass is stable, so equal values keep their input order.
    m = points.shape[0]
    values = np.empty(m)
    for i in range(m):
        v = points[i, k]
        values[i] = 0.0 if v == 0.0 else v
    bits = values.view(np.uint64)
    top = np.uint64(1) << np.uint64(63)
    keys = np.empty(m, dtype=np.uint64)
    for i in range(m):
        b = bits[i]
        keys[i] = ~b if b & top else b | top
    order = np.empty(m, dtype=np.int64)
    for i in range(m):
        order[i] = i
    other = np.empty(m, dtype=np.int64)
    n_bins = 1 << RADIX_BITS
    digit_mask = np.uint64(n_bins - 1)
    count = np.empty(n_bins, dtype=np.int64)
    for shift in range(0, 64, RADIX_BITS):
        sh = np.uint64(shift)
        for d in range(n_bins):
            count[d] = 0
        for i in range(m):
            count[(keys[i] >> sh) & digit_mask] += 1
        if count[(keys[0] >> sh) & digit_mask] == m:
            continue  # every key has this digit: the pass would move nothing
        total = 0
        for d in range(n_bins):
            c = count[d]
            count[d] = total
            total += c
        for t in range(m):
            i = order[t]
            d = (keys[i] >> sh) & digit_mask
            other[count[d]] = i
            count[d] += 1
        order, other = other, order
    return order


@njit(cache=True, error_model="numpy")
def column_order(points, k):
    """Indices sorting the rows by objective ``k``, ascending, equal values in input order:
    numba's stable ``np.argsort``, or from RADIX_MIN rows a radix sort giving the same order
    for values without NaN, infinities included (2 to 3.5 times faster on the 1,000 to 3,000
    rows of an n-objective front target's sum)."""
    m = points.shape[0]
    if m >= RADIX_MIN:
        return _radix_order(points, k)
    # The column copied out, so that the sort is compiled for the contiguous keys the
    # hypervolume sweeps sort too (a column view is another array type: a second compile).
    keys = np.empty(m)
    for i in range(m):
        keys[i] = points[i, k]
    return np.argsort(keys, kind="mergesort")


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def _crowding_contributions(points):
    """Per-objective crowding terms, shape (m, n); the distance is their sum over objectives."""
    m, n = points.shape
    contrib = np.zeros((m, n))
    if m == 0:
        return contrib
    for k in range(n):
        _crowding_terms(points, k, column_order(points, k), contrib)
    return contrib


@njit(cache=True, error_model="numpy", inline="always")
def _sum_row(contrib, i):
    total = 0.0
    for k in range(contrib.shape[1]):
        total += contrib[i, k]
    return total


@njit(cache=True, error_model="numpy")
def crowding_distance(points):
    """NSGA-II crowding distance of every row (docs/paper-notes.md, Conventions)."""
    contrib = _crowding_contributions(points)
    m = points.shape[0]
    out = np.empty(m)
    for i in range(m):
        out[i] = _sum_row(contrib, i)
    return out


@njit(cache=True, error_model="numpy")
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
        order = column_order(points, k)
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
        rescan_block(dist, block_d, block_i, block, m)
    changed = np.empty(2 * n, dtype=np.int64)

    remaining = m
    while remaining > k_max:
        best, block = argmin_last(block_d, 0, n_blocks)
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
                rescan_block(dist, block_d, block_i, b, m)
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
        rescan_block(dist, block_d, block_i, block, m)
        for c in range(n_changed):
            b = changed[c] // PRUNE_BLOCK
            if b != block and block_i[b] == changed[c]:
                rescan_block(dist, block_d, block_i, b, m)
    return alive


@njit(cache=True, error_model="numpy", inline="always")
def pick_later(b0, i0, b1, i1):
    take = (b1 < b0) | ((b1 == b0) & (i1 > i0))
    return (b1 if take else b0), (i1 if take else i0)


@njit(cache=True, error_model="numpy", inline="always")
def argmin_last(v, lo, hi):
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
    b0, i0 = pick_later(b0, i0, b1, i1)
    b2, i2 = pick_later(b2, i2, b3, i3)
    return pick_later(b0, i0, b2, i2)


# Not inlined: inlined at its call sites it costs compile time and gains no speed
# (docs/performance.md).
@njit(cache=True, error_model="numpy")
def rescan_block(dist, block_d, block_i, block, m):
    lo = block * PRUNE_BLOCK
    best, at = argmin_last(dist, lo, min(lo + PRUNE_BLOCK, m))
    block_d[block] = best
    block_i[block] = at
