"""Two-objective sets kept sorted by objective 1: non-dominated filter, hypervolume, the union's
front G*_l of (20) and the direction choice of (21), without sorting.

A two-objective non-dominated set without duplicates has strictly increasing objective 1 and
strictly decreasing objective 2 once sorted by objective 1. The learning step keeps every
Q-set in that order, which makes the hypervolume one sweep, the crowding order one list for
both objectives, and an update's result independent of the order of its candidates. Two forms
of set: rows of an (m, 2) array (the Q-sets), and structure of arrays (:class:`Rows` of the
learning step's :class:`~mofql.pareto.workspace.Workspace`), where merging moves plain arrays.
Both give the same sets bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mofql.pareto import workspace as ws
from mofql.pareto.directions import ANGLE_MARGIN, ANGLE_TIE, QUARTER_PI


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy", inline="always")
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


@njit(cache=True, error_model="numpy")
def sort_runs_xy(work, m, n_runs):
    """Sort rows [0, m) of ``ws.cand(work)`` by x, given as ``n_runs`` runs.

    Run r starts at ``ws.runs(work)[r]``. Each run is first made ascending by an insertion sort
    (linear on a run that is sorted already, as the candidates' copies nearly always are), then
    runs are merged pairwise, back and forth between ``ws.cand(work)`` and
    ``ws.merge(work)``. Returns 0 if the result is in ``ws.cand(work)``, 1 if in
    ``ws.merge(work)``.
    """
    cand = ws.cand(work)
    ax = cand.x
    ay = cand.y
    ao = cand.tag
    starts = ws.runs(work)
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
            src_set, dst_set = ws.cand(work), ws.merge(work)
        else:
            src_set, dst_set = ws.merge(work), ws.cand(work)
        sx, sy, so = src_set.x, src_set.y, src_set.tag
        dx, dy, do = dst_set.x, dst_set.y, dst_set.tag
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy", inline="always")
def reverse_xyo(fx, fy, fo, count):
    """Reverse rows [0, count) of a set held as (fx, fy, fo)."""
    for k in range(count // 2):
        j = count - 1 - k
        fx[k], fx[j] = fx[j], fx[k]
        fy[k], fy[j] = fy[j], fy[k]
        fo[k], fo[j] = fo[j], fo[k]


@njit(cache=True, error_model="numpy")
def sorted_front_xy(work, m, n_runs):
    """ND of the ``n_runs`` nearly sorted runs in rows [0, m) of ``ws.cand(work)``.

    The front, ascending in objective 1, goes to ``ws.front(work)``; returns its size.
    """
    s = ws.cand(work) if sort_runs_xy(work, m, n_runs) == 0 else ws.merge(work)
    f = ws.front(work)
    return nondominated_xy(s.x, s.y, s.tag, m, f.x, f.y, f.tag)


@njit(cache=True, error_model="numpy")
def global_front_2d(sets, counts, row, work):
    """G*_l of (20) for two objectives, into ``ws.front(work)``; returns its size.

    The rule's sets are each sorted already, so their union is swept from the largest
    objective 1 down by always taking the largest of the sets' heads (of equal objective 1 the
    larger objective 2, then the lower action), keeping a vector when it beats every
    objective 2 kept so far. A set's head is moved past everything the kept front dominates at
    once. The owners (``ws.front(work).tag``) are the lowest actions holding each vector, as in
    :func:`mofql.kernels.qtable.rule_global_set`. ``sets`` and ``counts`` are the Q-table's
    arrays and ``row`` the rule's row in them (:mod:`mofql.kernels.layouts`).
    """
    q_sets = sets
    n_act = counts.shape[1]
    heads = ws.heads(work)
    front = ws.front(work)
    head_x = heads.x
    head_y = heads.y
    at = heads.tag
    for a in range(n_act):
        at[a] = counts[row, a] - 1
        head_x[a] = q_sets[row, a, at[a], 0] if at[a] >= 0 else -np.inf
        head_y[a] = q_sets[row, a, at[a], 1] if at[a] >= 0 else -np.inf
    fx = front.x
    fy = front.y
    fo = front.tag
    count = 0
    best = -np.inf
    while True:
        take = 0
        bx = head_x[0]
        by = head_y[0]
        for a in range(1, n_act):
            if head_x[a] > bx or (head_x[a] == bx and head_y[a] > by):
                take = a
                bx = head_x[a]
                by = head_y[a]
        if bx == -np.inf:
            break
        if by > best:
            fx[count] = bx
            fy[count] = by
            fo[count] = take
            count += 1
            best = by
        # Along a sorted set objective 2 rises as objective 1 falls: skip the dominated part.
        k = at[take] - 1
        while k >= 0 and q_sets[row, take, k, 1] <= best:
            k -= 1
        at[take] = k
        head_x[take] = q_sets[row, take, k, 0] if k >= 0 else -np.inf
        head_y[take] = q_sets[row, take, k, 1] if k >= 0 else -np.inf
    reverse_xyo(fx, fy, fo, count)
    return count


@njit(cache=True, error_model="numpy", inline="always")
def _unit_angle(x, y, lo_x, spread_x, lo_y, spread_y):
    """The angle of (x, y) scaled to the unit square, as :func:`choose_by_angle` computes it."""
    ux = (x - lo_x) / spread_x
    uy = (y - lo_y) / spread_y
    return QUARTER_PI if (ux == 0.0 and uy == 0.0) else math.atan2(uy, ux)


@njit(cache=True, error_model="numpy")
def choose_by_angle_xy(fx, fy, k, angles, work):
    """:func:`choose_by_angle` for a sorted 2-D non-dominated set in rows [0, k) of fx, fy.

    Works in the workspace's :func:`~mofql.pareto.workspace.angles` views; the chosen rows go
    to ``angles(work).chosen``.

    Along such a set the normalised angle falls from pi/2 to 0, so each direction's nearest
    row is found by bisection, computing angles only where they are looked at; the rows around
    it are then scanned outwards until their gaps exceed the smallest one by more than
    ANGLE_TIE + ANGLE_MARGIN (a non-monotone step of an ulp cannot hide a nearer row). The
    choice is that of the full scan: ties within ANGLE_TIE go to the larger normalised norm,
    then the lower row. (Helpers here take scalars only: numba's calls with array arguments
    cost more than the arithmetic.)
    """
    h = angles.shape[0]
    aw = ws.angles(work)
    chosen = aw.chosen
    if k == 1:
        for j in range(h):
            chosen[j] = 0
        return
    phi = aw.angle
    known = aw.known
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


def choose_sorted_by_angle(front: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """:func:`~mofql.pareto.directions.choose_by_angle` for a non-dominated 2-D set sorted by
    ascending objective 1 (the same rows), from Python: through :func:`choose_by_angle_xy`, the
    learning step's kernel, so that a run that compiled its step compiles nothing more here."""
    m = front.shape[0]
    angles = np.ascontiguousarray(angles, dtype=np.float64)
    work = ws.new_workspace(max(m, angles.shape[0]))
    x, y = ws.front_rows(work)
    x[:m] = front[:, 0]
    y[:m] = front[:, 1]
    choose_by_angle_xy(x, y, m, angles, work)
    return ws.chosen_rows(work, angles.shape[0])
