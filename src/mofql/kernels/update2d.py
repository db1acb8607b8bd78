"""The fast two-objective path of the TD update (row pairing, crowding pruning), bit for bit
the general path of :mod:`mofql.kernels.update`.

The candidates q_i + step (t_j - q_i) of a sorted set are H copies of it, each moved a small
step towards one target. For one row i they rise in objective 1 with the target's (every
operation rounds monotonically), so the list written row by row is sorted as long as
consecutive rows' clusters do not overlap. The update first tries the clusters' edges alone
(:func:`cluster_edges_xy`), then the candidates written row by row, then the H sorted runs
merged. Its stages are :func:`row_front_2d` (the front before pruning, and which of the three
paths made it), :func:`prune_row_front_2d` and :func:`store_kept_2d`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mofql.pareto import workspace as ws
from mofql.pareto.front2d import nondominated_xy, sorted_front_xy
from mofql.pareto.prune2d import crowding_xy, prune_grouped_xy, prune_xy

# The paths of the fast two-objective update (:func:`row_front_2d`).
PATH_EDGES = 0  # the clusters' edges decide the update
PATH_GROUPED = 1  # the candidates came sorted, in groups: grouped pruning
PATH_MERGED = 2  # the clusters overlap: the H sorted runs were merged


@njit(cache=True, error_model="numpy", inline="always")
def sorted_targets_xy(reward, gamma, q_star, targets):
    """The TD targets r + gamma Q*_j into ``targets.x``, ``targets.y``, and ``targets.tag``
    ordering them by ascending objective 1 (an insertion sort: H is small)."""
    tx = targets.x
    ty = targets.y
    order = targets.tag
    for j in range(q_star.shape[0]):
        tx[j] = reward[0] + gamma * q_star[j, 0]
        ty[j] = reward[1] + gamma * q_star[j, 1]
        t = j
        while t > 0 and tx[order[t - 1]] > tx[j]:
            order[t] = order[t - 1]
            t -= 1
        order[t] = j


@njit(cache=True, error_model="numpy")
def row_candidates_xy(q, c, reward, gamma, step, q_star, work):
    """The row-wise TD candidates of a sorted 2-D set ``q[:c]``, into ``ws.cand(work)``.

    Candidate (i, j) = q_i + step (target_j - q_i). For one row i the candidates' objective 1
    rises with target_j's (each operation rounds monotonically), so with the targets sorted
    once, row i's H candidates come out in order; while the clusters of consecutive rows do
    not overlap (nearly always: the step is small against the gaps of a pruned set) the
    row-major list is sorted as it is written. Otherwise the candidates are written as the H
    copies of the set, one per target: sorted runs, to be merged (their starts in
    ``ws.runs(work)``). The tags ``ws.cand(work).tag`` are the rows in the first case (the
    groups of :func:`prune_grouped_xy`), 0 in the second. Returns the count and whether the
    list is sorted.
    """
    h = q_star.shape[0]
    cand = ws.cand(work)
    ax = cand.x
    ay = cand.y
    ao = cand.tag
    targets = ws.targets(work)
    sorted_targets_xy(reward, gamma, q_star, targets)
    tx = targets.x
    ty = targets.y
    order = targets.tag
    m = 0
    previous = -np.inf
    for i in range(c):
        qx = q[i, 0]
        qy = q[i, 1]
        if qx + step * (tx[order[0]] - qx) < previous:
            m = -1  # row i's cluster overlaps the one before
            break
        for t in range(h):
            j = order[t]
            ax[m] = qx + step * (tx[j] - qx)
            ay[m] = qy + step * (ty[j] - qy)
            ao[m] = i  # the row: of equal vectors the filter keeps one, whichever row
            m += 1
        previous = ax[m - 1]
    if m >= 0:
        return m, True
    starts = ws.runs(work)
    m = 0
    for j in range(h):
        starts[j] = m
        target_x = reward[0] + gamma * q_star[j, 0]
        target_y = reward[1] + gamma * q_star[j, 1]
        for i in range(c):
            ax[m] = q[i, 0] + step * (target_x - q[i, 0])
            ay[m] = q[i, 1] + step * (target_y - q[i, 1])
            ao[m] = 0
            m += 1
    return m, False


@njit(cache=True, error_model="numpy")
def candidates_front_xy(work, m, in_order, n_runs):
    """ND of the candidates written by :func:`row_candidates_xy`, into ``ws.front(work)``.

    The non-dominated filter sees them in ascending objective 1 either way, and its result does
    not depend on the order of equal values. Returns the front's size.
    """
    if in_order:
        a = ws.cand(work)
        f = ws.front(work)
        return nondominated_xy(a.x, a.y, a.tag, m, f.x, f.y, f.tag)
    return sorted_front_xy(work, m, n_runs)


@njit(cache=True, error_model="numpy")
def cluster_edges_xy(q, c, reward, gamma, step, q_star, k_max, work):
    """The edges of the row-wise candidates' clusters, when pruning them is the update.

    For a sorted 2-D set ``q[:c]``: if the conditions below hold, the update's result is
    :func:`prune_xy` of the 2c edges this writes to ``ws.front(work)``, in order, and their
    count is
    returned, without writing the H x c candidates; otherwise -1 (nothing is decided, the
    caller does the full update).

    Let T* be the non-dominated targets in ascending objective 1 (at least three): first F,
    second S, second-to-last P and last L. Every row i's candidates are weakly dominated by
    its T* ones (rounding is monotone), which run from (i, F) to (i, L) with objective 1
    rising and 2 falling. If (i, F) beats (i, S) in objective 2 and (i, L) beats (i, P) in
    objective 1, both are on the front and every other candidate of row i that is lies between
    them. If moreover row i's edge (i, L) is left of and above row i + 1's edge (i + 1, F),
    the rows do not interleave or dominate each other: the front is made of one group per row,
    with these edges. Then, as in :func:`prune_grouped_xy`, if every group's width is below
    every gap and there are at least ``k_max`` edges, pruning the front is pruning its edges.
    """
    h = q_star.shape[0]
    if k_max < 2 or h < 3 or 2 * c < k_max:
        return -1
    targets = ws.targets(work)
    star = ws.star(work)
    front = ws.front(work)
    sorted_targets_xy(reward, gamma, q_star, targets)
    tx = targets.x
    ty = targets.y
    order = targets.tag
    # T*, swept from the largest objective 1 down (of equal ones the largest objective 2).
    n_star = 0
    best = -np.inf
    t = h - 1
    while t >= 0:
        jb = order[t]
        while t >= 1 and tx[order[t - 1]] == tx[jb]:
            t -= 1
            if ty[order[t]] > ty[jb]:
                jb = order[t]
        if ty[jb] > best:
            star[n_star] = jb
            n_star += 1
            best = ty[jb]
        t -= 1
    if n_star < 3:
        return -1
    j_last = star[0]
    j_prev = star[1]
    j_second = star[n_star - 2]
    j_first = star[n_star - 1]
    ex = front.x
    ey = front.y
    for i in range(c):
        qx = q[i, 0]
        qy = q[i, 1]
        first_x = qx + step * (tx[j_first] - qx)
        first_y = qy + step * (ty[j_first] - qy)
        last_x = qx + step * (tx[j_last] - qx)
        last_y = qy + step * (ty[j_last] - qy)
        if not first_y > qy + step * (ty[j_second] - qy):
            return -1
        if not last_x > qx + step * (tx[j_prev] - qx):
            return -1
        if i > 0 and not (ex[2 * i - 1] < first_x and ey[2 * i - 1] > first_y):
            return -1
        ex[2 * i] = first_x
        ey[2 * i] = first_y
        ex[2 * i + 1] = last_x
        ey[2 * i + 1] = last_y
    m = 2 * c
    spread_x = ex[m - 1] - ex[0]
    spread_y = ey[0] - ey[m - 1]
    widest = -np.inf
    narrowest = np.inf
    for i in range(c):
        widest = max(widest, crowding_xy(ex, ey, 2 * i, 2 * i + 1, spread_x, spread_y))
        if i + 1 < c:
            gap = crowding_xy(ex, ey, 2 * i + 1, 2 * i + 2, spread_x, spread_y)
            narrowest = min(narrowest, gap)
    if not widest < narrowest:
        return -1
    return m


@njit(cache=True, error_model="numpy", inline="always")
def row_front_2d(q, c, reward, gamma, step, q_star, k_max, work, front):
    """Stage 1 of the fast path: the update's front before pruning, in ``front`` (the
    workspace's :func:`~mofql.pareto.workspace.front` view).

    Returns its size and the path that made it: the clusters' edges (:data:`PATH_EDGES`), the
    candidates written in order (:data:`PATH_GROUPED`) or merged (:data:`PATH_MERGED`).
    """
    k = cluster_edges_xy(q, c, reward, gamma, step, q_star, k_max, work)
    if k >= 0:
        return k, PATH_EDGES
    m, in_order = row_candidates_xy(q, c, reward, gamma, step, q_star, work)
    k = candidates_front_xy(work, m, in_order, q_star.shape[0])
    return k, (PATH_GROUPED if in_order else PATH_MERGED)


@njit(cache=True, error_model="numpy", inline="always")
def prune_row_front_2d(k, path, k_max, work, front):
    """Stage 2: prune the front of :func:`row_front_2d` to ``k_max`` by crowding distance; the
    kept rows are linked by ``ws.prune(work).nxt`` from row 0. Returns their count."""
    if path == PATH_GROUPED:
        return prune_grouped_xy(front.x, front.y, front.tag, k, k_max, work)
    return prune_xy(front.x, front.y, k, k_max, work)


@njit(cache=True, error_model="numpy", inline="always")
def store_kept_2d(q, kept, front, nxt):
    """Stage 3: write the ``kept`` rows of ``front`` linked by ``nxt`` from row 0 into the set
    ``q`` (rows [0, kept))."""
    fx = front.x
    fy = front.y
    i = 0
    for t in range(kept):
        q[t, 0] = fx[i]
        q[t, 1] = fy[i]
        i = nxt[i]
