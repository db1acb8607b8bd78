"""The TD update of one Q-set, (25)-(26), then ND and pruning to K_max: the update rules and
their tables (numba, cached).

:data:`PAIRING_CODES` names how a Q-vector is paired with the TD targets (the names
``MOFQLConfig.pairing`` takes) and :data:`PRUNING_CODES` how a front is cut to K_max; each maps
a name to the code the update dispatches on (carried by the step's
:class:`~mofql.kernels.variants.StepVariants`, so that only the path a run takes is compiled). Any
pairing and pruning rule runs on the general path (every candidate, the non-dominated filter,
the pruning rule's keep mask). With two objectives, row pairing and crowding pruning, the fast
path below gives the same sets bit for bit with far less work (:data:`update_set` chooses).

**The fast path.** The candidates q_i + step (t_j - q_i) of a sorted set are H copies of it,
each moved a small step towards one target. For one row i they rise in objective 1 with the
target's (every operation rounds monotonically), so the list written row by row is sorted as
long as consecutive rows' clusters do not overlap. The update first tries the clusters' edges
alone (:func:`cluster_edges_xy`), then the candidates written row by row, then the H sorted
runs merged. Its stages are :func:`row_front_2d` (the front before pruning, and which of the
three paths made it), :func:`prune_row_front_2d` and :func:`store_kept_2d`.

To add a pruning or pairing rule: a function that writes the candidates (pairing, a branch of
:func:`pair_candidates`) or a keep mask (pruning, chosen by :data:`keep_mask`), a code and a
name in the table.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mofql.kernels.bundles import ALPHA
from mofql.kernels.variants import StepVariants, by_variants
from mofql.options import MOFQL_OPTIONS
from mofql.pareto import workspace as ws
from mofql.pareto.crowding import prune_mask
from mofql.pareto.front2d import nondominated_sorted_2d, nondominated_xy, sorted_front_xy
from mofql.pareto.nd import nondominated_mask
from mofql.pareto.prune2d import crowding_xy, prune_grouped_xy, prune_sorted_2d, prune_xy

# Pairings: which Q-vector each TD error moves (docs/paper-notes.md, The TD pairing); the
# codes come from the options registry.
_PAIRING = MOFQL_OPTIONS["pairing"]
PAIR_ROW = _PAIRING.code("row")  # q_i + alpha Phi (y_j - q_i): each vector with its own error
PAIR_LITERAL = _PAIRING.code("literal")  # q_i + alpha Phi (y_j - q_k) for every k, as (26)
PAIR_MATCHED = _PAIRING.code("matched")  # q_i(j), the vector nearest y_j, moves: no mixing
PAIR_RANK = _PAIRING.code("rank")  # as matched, q_i(j) of y_j's relative rank on the front
PAIRING_CODES = _PAIRING.codes
#: The pairings that pair each target with one vector of the set (the blended TD error needs
#: one): :func:`paired_rows`.
ONE_PER_TARGET = (PAIR_MATCHED, PAIR_RANK)

# TD errors: what a target is compared with.
_TD_ERROR = MOFQL_OPTIONS["td_error"]
ERROR_OWN = _TD_ERROR.code("own")  # the rule's own paired vector, (25): as if it fired alone
ERROR_BLENDED = _TD_ERROR.code("blended")  # the fired rules' vectors blended, as FQL's (9)
TD_ERROR_CODES = _TD_ERROR.codes

# Prunings: how a front is cut to K_max vectors.
PRUNE_CROWDING = MOFQL_OPTIONS["pruning"].code("crowding")  # the most crowded goes first
PRUNING_CODES = MOFQL_OPTIONS["pruning"].codes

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


@njit(cache=True, error_model="numpy")
def nearest_row(q, c, target):
    """The row of ``q[:c]`` nearest ``target`` (squared distance; the lowest row on ties)."""
    n = target.shape[0]
    best = 0
    best_gap = np.inf
    for i in range(c):
        gap = 0.0
        for d in range(n):
            diff = target[d] - q[i, d]
            gap += diff * diff
        if gap < best_gap:
            best = i
            best_gap = gap
    return best


@njit(cache=True, error_model="numpy")
def paired_rows(q, c, y, pairing, rows):
    """For one-per-target pairings (:data:`ONE_PER_TARGET`): the row of ``q[:c]`` each TD
    target ``y[j]`` moves, into ``rows[j]``.

    Matched: the row nearest the target. Rank (two objectives; ``q`` sorted by objective 1):
    the targets are ranked by objective 1 (equal values by their order) and the target of rank
    r of h >= 2 moves row round(r (c - 1) / (h - 1)), halves rounded up: the vectors keep
    their order along the front, however noisy the targets; a lone target (h = 1, e.g. past
    a terminal state) moves the row nearest it.
    """
    h = y.shape[0]
    if pairing == PAIR_RANK and h >= 2:
        order = np.argsort(y[:, 0], kind="mergesort")
        for r in range(h):
            rows[order[r]] = (2 * r * (c - 1) + (h - 1)) // (2 * (h - 1))
        return
    for j in range(h):
        rows[j] = nearest_row(q, c, y[j])


@njit(cache=True, error_model="numpy")
def pair_candidates(q, c, reward, gamma, step, q_star, pairing, candidates):
    """The TD candidates of the set ``q[:c]`` by the pairing rule ``pairing`` (a code of
    :data:`PAIRING_CODES`), target by target, into ``candidates``; returns their count."""
    h, n = q_star.shape
    m = 0
    if pairing in ONE_PER_TARGET:
        # Each target moves one current vector (paired_rows) and no other: one candidate per
        # target. The targets are written into their candidate rows first, then moved toward.
        for j in range(h):
            for d in range(n):
                candidates[j, d] = reward[d] + gamma * q_star[j, d]
        rows = np.empty(h, dtype=np.int64)
        paired_rows(q, c, candidates[:h], pairing, rows)
        for j in range(h):
            i = rows[j]
            for d in range(n):
                candidates[j, d] = q[i, d] + step * (candidates[j, d] - q[i, d])
        return h
    for j in range(h):
        for i in range(c):
            if pairing == PAIR_ROW:
                for d in range(n):
                    td_target = reward[d] + gamma * q_star[j, d]
                    candidates[m, d] = q[i, d] + step * (td_target - q[i, d])
                m += 1
            else:
                for k in range(c):
                    for d in range(n):
                        td_target = reward[d] + gamma * q_star[j, d]
                        candidates[m, d] = q[i, d] + step * (td_target - q[k, d])
                    m += 1
    return m


@njit(cache=True, error_model="numpy")
def _keep_crowding_2d(variants, front, k_max):
    keep = np.empty(front.shape[0], dtype=np.bool_)
    prune_sorted_2d(front, front.shape[0], k_max, keep)
    return keep


@njit(cache=True, error_model="numpy")
def _keep_crowding_nd(variants, front, k_max):
    return prune_mask(front, k_max)


#: keep_mask(variants, front, k_max): which rows of a non-dominated ``front`` the pruning rule
#: keeps, at most ``k_max`` (a two-objective front is sorted by objective 1). PRUNE_CROWDING
#: is the only rule so far: the sorted two-objective pruning, or the n-objective one.
keep_mask = by_variants(
    "keep_mask", lambda r: _keep_crowding_2d if r.two_objectives else _keep_crowding_nd
)


@njit(cache=True, error_model="numpy")
def _candidates_front_2d(variants, candidates, m):
    index = np.empty(m, dtype=np.int64)
    k = nondominated_sorted_2d(candidates, m, np.zeros(m, dtype=np.int64), index)
    return candidates[index[:k]]


@njit(cache=True, error_model="numpy")
def _candidates_front_nd(variants, candidates, m):
    pts = candidates[:m]
    return pts[nondominated_mask(pts)]


#: candidates_front(variants, candidates, m): ND of the first ``m`` candidates (sorted by
#: objective 1 with two objectives, in their order beyond).
candidates_front = by_variants(
    "candidates_front",
    lambda r: _candidates_front_2d if r.two_objectives else _candidates_front_nd,
)


@njit(cache=True, error_model="numpy")
def nd_pruned(variants, points, m, k_max):
    """ND of the first ``m`` rows of ``points`` cut to ``k_max`` by the rules' pruning (sorted
    by objective 1 with two objectives, in the input's order beyond): new arrays."""
    front = candidates_front(variants, points, m)
    return front[keep_mask(variants, front, k_max)]


@njit(cache=True, error_model="numpy")
def _store_pruned_2d(variants, candidates, m, k_max, s, work):
    # The candidates as one run of the workspace's merge sort (an insertion sort: they come
    # nearly in order), swept for ND and pruned there: the rows nd_pruned gives.
    cand = ws.cand(work)
    cx = cand.x
    cy = cand.y
    ct = cand.tag
    for i in range(m):
        cx[i] = candidates[i, 0]
        cy[i] = candidates[i, 1]
        ct[i] = 0
    ws.runs(work)[0] = 0
    k = sorted_front_xy(work, m, 1)
    front = ws.front(work)
    kept = prune_xy(front.x, front.y, k, k_max, work)
    store_kept_2d(s, kept, front, ws.prune_next(work))
    return kept


@njit(cache=True, error_model="numpy")
def _store_pruned_general(variants, candidates, m, k_max, s, work):
    kept = nd_pruned(variants, candidates, m, k_max)
    for i in range(kept.shape[0]):  # not a slice copy (numba's shape-error message)
        for d in range(kept.shape[1]):
            s[i, d] = kept[i, d]
    return kept.shape[0]


def _store_path(variants: StepVariants) -> object:
    # The workspace holds one candidate per target (not literal pairing's c^2 H).
    in_work = (
        variants.two_objectives
        and variants.pruning == PRUNE_CROWDING
        and variants.pairing in ONE_PER_TARGET
    )
    return _store_pruned_2d if in_work else _store_pruned_general


#: store_pruned(variants, candidates, m, k_max, s, work): :func:`nd_pruned` of the first ``m``
#: candidates written into the set ``s`` (rows [0, kept)); returns ``kept``. With two objectives
#: and one candidate per target, in the workspace ``work`` without allocating.
store_pruned = by_variants("store_pruned", _store_path)


@njit(cache=True, error_model="numpy")
def _update_fast_2d(variants, s, c, reward, step, q_star, params, candidates, work):
    """The fast path (two objectives, row pairing, crowding pruning); returns the kept count.
    The views are taken once per update (each take costs reference-count updates)."""
    front = ws.front(work)
    k, path = row_front_2d(s, c, reward, params.gamma, step, q_star, params.k_max, work, front)
    kept = prune_row_front_2d(k, path, params.k_max, work, front)
    store_kept_2d(s, kept, front, ws.prune_next(work))
    return kept


@njit(cache=True, error_model="numpy")
def _update_general(variants, s, c, reward, step, q_star, params, candidates, work):
    """The general path: every candidate of the pairing rule, ND, the pruning rule's mask;
    returns the kept count."""
    m = pair_candidates(s, c, reward, params.gamma, step, q_star, variants.pairing, candidates)
    return store_pruned(variants, candidates, m, params.k_max, s, work)


def _update_path(variants: StepVariants) -> object:
    """The fast path where it gives the general path's sets bit for bit, else the general."""
    fast = (
        variants.two_objectives
        and variants.pairing == PAIR_ROW
        and variants.pruning == PRUNE_CROWDING
    )
    return _update_fast_2d if fast else _update_general


update_set = by_variants("update_set", _update_path)


@njit(cache=True, error_model="numpy", inline="always")
def rule_step(q, rule, action, phi, params):
    """The step alpha Phi of an update of q(rule, action) with firing strength ``phi`` (with
    visit-count step sizes, alpha / n^p, n the firing strength summed over its updates, this
    one counted)."""
    alpha = params.rates[ALPHA]
    step = alpha * phi
    if params.visit_power > 0.0:
        visits = q.visits[rule, action] + phi
        q.visits[rule, action] = visits
        step = phi * max(params.alpha_floor, alpha / max(visits, 1.0) ** params.visit_power)
    return step


@njit(cache=True, error_model="numpy")
def update_rule(variants, q, rule, action, phi, reward, q_star, params, candidates, work):
    """TD update (25)-(26) of q(rule, action) with firing strength ``phi``, then ND and pruning
    to K_max (``q`` a :class:`~mofql.kernels.bundles.QTable`), by the ``variants``' pairing and
    pruning (:class:`~mofql.kernels.variants.StepVariants`)."""
    step = rule_step(q, rule, action, phi, params)
    c = q.counts[rule, action]
    q.counts[rule, action] = update_set(
        variants, q.sets[rule, action], c, reward, step, q_star, params, candidates, work
    )


@njit(cache=True, error_model="numpy")
def _update_blended(variants, q, firing, reward, q_star, params, candidates, work):
    """The fired rules' updates by the blended TD error (beyond the paper).

    Each target y_j = r + gamma Q*_j is paired with one vector of every fired rule's set
    (:func:`paired_rows`); the error is taken against those vectors blended by the firing
    strengths, y_j - sum_l Phi_l q_l(j), as FQL's (9) takes it against Q_t (7); and each
    rule's vector moves by its own step times that error: one candidate per target and rule,
    then ND and pruning as usual. All errors are taken before any set changes. In a crisp
    state (one rule, Phi = 1) this is the rule's own error.
    """
    index = firing.index
    strength = firing.strength
    choice = firing.choice
    count = firing.count[0]
    h, n = q_star.shape
    # The targets y_j; once every rule's rows are paired with them, the errors in place.
    error = np.empty((h, n))
    for j in range(h):
        for d in range(n):
            error[j, d] = reward[d] + params.gamma * q_star[j, d]
    rows = np.empty((count, h), dtype=np.int64)
    steps = np.empty(count)
    for e in range(count):
        rule = index[e]
        action = choice[e]
        steps[e] = rule_step(q, rule, action, strength[e], params)
        paired_rows(q.sets[rule, action], q.counts[rule, action], error, variants.pairing, rows[e])
    for e in range(count):
        s = q.sets[index[e], choice[e]]
        for j in range(h):
            for d in range(n):
                error[j, d] -= strength[e] * s[rows[e, j], d]
    for e in range(count):
        s = q.sets[index[e], choice[e]]
        for j in range(h):
            i = rows[e, j]
            for d in range(n):
                candidates[j, d] = s[i, d] + steps[e] * error[j, d]
        q.counts[index[e], choice[e]] = store_pruned(variants, candidates, h, params.k_max, s, work)


@njit(cache=True, error_model="numpy")
def _not_blended(variants, q, firing, reward, q_star, params, candidates, work):
    """Never called: the step's branch for the rules' own errors runs instead."""


#: update_blended(variants, q, firing, reward, q_star, params, candidates, work): the fired rules'
#: updates by the blended TD error (:data:`TD_ERROR_CODES`) where the rules ask for it; the step
#: branches on ``rules.blended``, and this keeps the other branch's code out of the paper's.
update_blended = by_variants(
    "update_blended", lambda r: _update_blended if r.blended else _not_blended
)
