"""Pruning a sorted two-objective front to K_max vectors by crowding distance (the rule of
docs/paper-notes.md, Conventions), on sets in structure-of-arrays form.

The same rows as :func:`mofql.pareto.crowding.prune_mask` keeps, tie for tie, by faster routes:
replaying the removals with block minima, one local pass and a selection, or pruning only the
edges of the clusters the learning step's candidates come in. The kept rows are returned as
the linked list ``prune(work).nxt`` from row 0, in the workspace's
:func:`~mofql.pareto.workspace.prune` views.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mofql.pareto import workspace as ws
from mofql.pareto.crowding import PRUNE_BLOCK, argmin_last, rescan_block
from mofql.pareto.workspace import new_workspace


@njit(cache=True, error_model="numpy", inline="always")
def crowding_xy(x, y, p, n, spread_x, spread_y):
    # The same expression, term order and sum as the general crowding distance.
    total = 0.0
    total += (x[n] - x[p]) / spread_x
    total += (y[p] - y[n]) / spread_y
    return total


@njit(cache=True, error_model="numpy")
def rth_largest(v, lo, hi, r, buf):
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


@njit(cache=True, error_model="numpy")
def prune_blocks_xy(x, y, m, k_max, work):
    """:func:`prune_xy` by removing the global minimum each time (for k_max >= 2 < m).

    Distances are kept in blocks of PRUNE_BLOCK rows with each block's minimum. A removal only
    raises its neighbours' distances, so a neighbour's block is rescanned only if that
    neighbour was the block's minimum. Costs about a block scan per removal: cheaper than the
    local pass when few rows go.
    """
    pw = ws.prune(work)
    prev = pw.prev
    nxt = pw.nxt
    for i in range(m):
        prev[i] = i - 1
        nxt[i] = i + 1
    dist = pw.dist
    block_d = pw.block_min
    block_i = pw.block_at
    spread_x = x[m - 1] - x[0]
    spread_y = y[0] - y[m - 1]
    # The ends keep infinity and are never removed (k_max >= 2 and an interior row is left).
    dist[0] = np.inf
    dist[m - 1] = np.inf
    for i in range(1, m - 1):
        dist[i] = crowding_xy(x, y, i - 1, i + 1, spread_x, spread_y)
    n_blocks = (m + PRUNE_BLOCK - 1) // PRUNE_BLOCK
    for block in range(n_blocks):
        rescan_block(dist, block_d, block_i, block, m)
    remaining = m
    while remaining > k_max:
        _, block = argmin_last(block_d, 0, n_blocks)  # later blocks win ties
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
        rescan_block(dist, block_d, block_i, block, m)
        block_a = a // PRUNE_BLOCK
        if block_a != block and block_i[block_a] == a:
            rescan_block(dist, block_d, block_i, block_a, m)
        block_b = b // PRUNE_BLOCK
        if block_b != block and block_i[block_b] == b:
            rescan_block(dist, block_d, block_i, block_b, m)
    return remaining


@njit(cache=True, error_model="numpy")
def prune_local_xy(x, y, m, k_max, work):
    """:func:`prune_xy` (for k_max >= 2 < m) without replaying the removals in their order:

    - Order rows by the key (distance, then the later row first). A removal raises only its
      two neighbours' distances, so the removed keys rise from one removal to the next, and a
      row that is a local minimum of the key (below both neighbours) stays one, with the same
      key, until it is removed. Hence removing local minima in *any* order, down to the two
      ends, removes every row with the same key as removing the global minimum each time does
      (the removals of two local minima commute).
    - One left-to-right pass does that: the rows still in the list have falling keys from the
      left end to a cursor, so the row before the cursor is removed while its key is below the
      cursor's. Each row's distance is left in ``pw.dist`` as it was at its removal.
    - The global order would remove rows by increasing key, so the kept rows are the two ends
      and the ``k_max - 2`` interior rows of largest key.
    """
    pw = ws.prune(work)
    prev = pw.prev
    nxt = pw.nxt
    dist = pw.dist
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
        theta = rth_largest(dist, 1, m - 1, wanted, pw.select)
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


@njit(cache=True, error_model="numpy", inline="always")
def prune_xy(x, y, m, k_max, work):
    """Prune a sorted 2-D non-dominated set (rows [0, m) of ``x``, ``y``) to ``k_max`` rows.

    The same rows as :func:`prune_mask` keeps: the most crowded row goes first, of equal
    distances the later row. Two exact ways to find them: replaying the removals in their
    global order (:func:`prune_blocks_xy`, a block scan per removal) when few rows go, and
    one local pass over all rows (:func:`prune_local_xy`) when most do.

    Works in the workspace's :func:`~mofql.pareto.workspace.prune` views. The kept rows are
    left as the linked list ``prune(work).nxt`` from row 0 (ends at ``m``);
    returns their count.
    """
    nxt = ws.prune_next(work)
    if m <= k_max:
        for i in range(m):
            nxt[i] = i + 1
        return m
    if k_max == 1:
        # Interior rows go first; of the two ends (both infinite) the last goes.
        nxt[0] = m
        return 1
    if 2 * (m - k_max) <= m + 20:
        return prune_blocks_xy(x, y, m, k_max, work)
    return prune_local_xy(x, y, m, k_max, work)


@njit(cache=True, error_model="numpy")
def prune_grouped_xy(x, y, group, m, k_max, work):
    """:func:`prune_xy` for a front whose rows come in groups (runs of equal ``group``).

    The learning step's candidates come in tight clusters, one per row of the set being
    updated. Within a group of three or more rows, an inner row's distance is at most the
    group's width (the distance between the group's first and last rows: its neighbours lie
    between them), and a row at a group's edge has a distance of at least the gap across that
    edge (its neighbours lie beyond it). So if every width is below every gap, the global order
    removes all inner rows before any edge row, and from then on it is the pruning of the edge
    rows alone. When that holds and at least ``k_max`` edge rows remain, only the edge rows are
    pruned (a few dozen instead of a few hundred); otherwise all rows are. Same result, same
    output as :func:`prune_xy` (the kept rows as the linked list ``ws.prune(work).nxt`` from
    row 0). The edges go to ``ws.edges(work)``, so ``x`` and ``y`` must be other arrays.
    """
    if m <= k_max or k_max < 2:
        return prune_xy(x, y, m, k_max, work)
    spread_x = x[m - 1] - x[0]
    spread_y = y[0] - y[m - 1]
    # One scan: the groups' widths and gaps, and their edge rows, in order, into ws.edges(work)
    # (rows[e] is edge e's row).
    edges = ws.edges(work)
    ex = edges.x
    ey = edges.y
    rows = edges.tag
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
        return prune_xy(x, y, m, k_max, work)
    kept = prune_xy(ex, ey, n_edges, k_max, work)
    # Relink the kept edges by their rows (collected first: the list is rewritten in place).
    nxt = ws.prune_next(work)
    kept_rows = ws.kept_rows(work)
    i = 0
    for t in range(kept):
        kept_rows[t] = rows[i]
        i = nxt[i]
    for t in range(kept - 1):
        nxt[kept_rows[t]] = kept_rows[t + 1]
    nxt[kept_rows[kept - 1]] = m
    return kept


@njit(cache=True, error_model="numpy")
def prune_sorted_2d(points, m, k_max, keep):
    """:func:`prune_mask` for a 2-D non-dominated set sorted by ascending objective 1.

    Among equal crowding distances the row that comes last (largest objective 1) is removed.
    Writes ``keep[:m]``; returns the count. (The learning step calls :func:`prune_xy` on its
    workspace directly.)
    """
    work = new_workspace(m)
    front = ws.front(work)
    x = front.x
    y = front.y
    for i in range(m):
        x[i] = points[i, 0]
        y[i] = points[i, 1]
        keep[i] = False
    kept = prune_xy(x, y, m, k_max, work)
    nxt = ws.prune_next(work)
    i = 0
    for _ in range(kept):
        keep[i] = True
        i = nxt[i]
    return kept
