"""The TD update of one Q-set, (25)-(26), then ND and pruning to K_max: the pairings and
prunings and their tables (numba, cached).

:data:`PAIRING_CODES` names how a Q-vector is paired with the TD targets (the names
``MOFQLConfig.pairing`` takes) and :data:`PRUNING_CODES` how a front is cut to K_max; each maps
a name to the code the update dispatches on (carried by the step's
:class:`~mofql.kernels.variants.StepVariants`, so that only the path a run takes is compiled).
Any pairing and pruning runs on the general path (every candidate, the non-dominated filter,
the pruning's keep mask). With two objectives, row pairing and crowding pruning, the fast path
of :mod:`mofql.kernels.update2d` gives the same sets bit for bit with far less work
(:data:`update_set` chooses).

To add a pruning or pairing: a function that writes the candidates (pairing, a branch of
:func:`pair_candidates`) or a keep mask (pruning, chosen by :data:`keep_mask`), and its name in
the options registry (:mod:`mofql.options`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mofql.kernels.assignment import assigned_rows
from mofql.kernels.bundles import ALPHA
from mofql.kernels.layouts import q_row
from mofql.kernels.update2d import prune_row_front_2d, row_front_2d, store_kept_2d
from mofql.kernels.variants import StepVariants, by_variants
from mofql.options import MOFQL_OPTIONS, ONE_PER_TARGET_PAIRINGS
from mofql.pareto import workspace as ws
from mofql.pareto.crowding import prune_mask
from mofql.pareto.front2d import nondominated_sorted_2d, sorted_front_xy
from mofql.pareto.nd import nondominated_mask
from mofql.pareto.prune2d import prune_sorted_2d, prune_xy

# Pairings: which Q-vector each TD error moves (docs/paper-notes.md, The TD pairing); the
# codes come from the options registry.
_PAIRING = MOFQL_OPTIONS["pairing"]
PAIR_ROW = _PAIRING.code("row")  # q_i + alpha Phi (y_j - q_i): each vector with its own error
PAIR_LITERAL = _PAIRING.code("literal")  # q_i + alpha Phi (y_j - q_k) for every k, as (26)
PAIR_MATCHED = _PAIRING.code("matched")  # q_i(j), the vector nearest y_j, moves: no mixing
PAIR_RANK = _PAIRING.code("rank")  # as matched, q_i(j) of y_j's relative rank on the front
PAIR_ASSIGNMENT = _PAIRING.code("assignment")  # as matched, the q_i(j) shared out at least cost
PAIRING_CODES = _PAIRING.codes
#: The codes of the pairings that pair each target with one vector of the set (the blended TD
#: error needs one): :data:`target_rows`.
ONE_PER_TARGET = tuple(_PAIRING.code(name) for name in ONE_PER_TARGET_PAIRINGS)

# TD errors: what a target is compared with.
_TD_ERROR = MOFQL_OPTIONS["td_error"]
ERROR_OWN = _TD_ERROR.code("own")  # the rule's own paired vector, (25): as if it fired alone
ERROR_BLENDED = _TD_ERROR.code("blended")  # the fired rules' vectors blended, as FQL's (9)
TD_ERROR_CODES = _TD_ERROR.codes

# Prunings: how a front is cut to K_max vectors.
PRUNE_CROWDING = MOFQL_OPTIONS["pruning"].code("crowding")  # the most crowded goes first
PRUNING_CODES = MOFQL_OPTIONS["pruning"].codes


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
    a terminal state) moves the row nearest it. (Assignment pairing's rows are
    :func:`~mofql.kernels.assignment.assigned_rows`; :data:`target_rows` chooses.)
    """
    h = y.shape[0]
    if pairing == PAIR_RANK and h >= 2:
        keys = np.empty(h)  # contiguous, as the other sorts' keys: one compiled sort
        for j in range(h):
            keys[j] = y[j, 0]
        order = np.argsort(keys, kind="mergesort")
        for r in range(h):
            rows[order[r]] = (2 * r * (c - 1) + (h - 1)) // (2 * (h - 1))
        return
    for j in range(h):
        rows[j] = nearest_row(q, c, y[j])


@njit(cache=True, error_model="numpy")
def _nearest_or_ranked_rows(variants, q, c, y, rows):
    paired_rows(q, c, y, variants.pairing, rows)


@njit(cache=True, error_model="numpy")
def _assigned_rows(variants, q, c, y, rows):
    assigned_rows(q, c, y, rows)


def _rows_path(variants: StepVariants) -> object:
    return _assigned_rows if variants.pairing == PAIR_ASSIGNMENT else _nearest_or_ranked_rows


#: target_rows(variants, q, c, y, rows): for the one-per-target pairings, the row of ``q[:c]``
#: each target ``y[j]`` moves, into ``rows[j]``; a choice by the variants, so that the
#: assignment solver is compiled only into the steps that pair by assignment.
target_rows = by_variants("target_rows", _rows_path)


@njit(cache=True, error_model="numpy")
def pair_candidates(variants, q, c, reward, gamma, step, q_star, candidates):
    """The TD candidates of the set ``q[:c]`` by the pairing rule ``variants.pairing`` (a code
    of :data:`PAIRING_CODES`), target by target, into ``candidates``; returns their count."""
    pairing = variants.pairing
    h, n = q_star.shape
    m = 0
    if pairing in ONE_PER_TARGET:
        # Each target moves one current vector (paired_rows) and no other: one candidate per
        # target. The targets are written into their candidate rows first, then moved toward.
        for j in range(h):
            for d in range(n):
                candidates[j, d] = reward[d] + gamma * q_star[j, d]
        rows = np.empty(h, dtype=np.int64)
        target_rows(variants, q, c, candidates[:h], rows)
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
def _keep_crowding_2d(front, k_max):
    keep = np.empty(front.shape[0], dtype=np.bool_)
    prune_sorted_2d(front, front.shape[0], k_max, keep)
    return keep


#: keep_mask(variants, front, k_max): which rows of a non-dominated ``front`` the pruning rule
#: keeps, at most ``k_max`` (a two-objective front is sorted by objective 1). PRUNE_CROWDING
#: is the only rule so far: the sorted two-objective pruning, or the n-objective one
#: (:func:`~mofql.pareto.crowding.prune_mask`).
keep_mask = by_variants(
    "keep_mask",
    lambda r: _keep_crowding_2d if r.two_objectives else prune_mask,
    pass_variants=False,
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


# Inlined: a kernel of its own would be one more library that numba optimises and emits
# with everything it calls, for two calls.
@njit(cache=True, error_model="numpy", inline="always")
def nd_pruned(variants, points, m, k_max):
    """ND of the first ``m`` rows of ``points`` cut to ``k_max`` by the rules' pruning (sorted
    by objective 1 with two objectives, in the input's order beyond): new arrays."""
    front = candidates_front(variants, points, m)
    return front[keep_mask(variants, front, k_max)]


# The two stores are inlined into the update paths that call them (a kernel of its own would
# be one more library that numba optimises and emits with everything it calls);
# :data:`store_pruned` chooses between them for the blended update.
@njit(cache=True, error_model="numpy", inline="always")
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


@njit(cache=True, error_model="numpy", inline="always")
def _store_pruned_general(variants, candidates, m, k_max, s, work):
    kept = nd_pruned(variants.for_pruning, candidates, m, k_max)
    for i in range(kept.shape[0]):  # not a slice copy (numba's shape-error message)
        for d in range(kept.shape[1]):
            s[i, d] = kept[i, d]
    return kept.shape[0]


def _stores_in_work(variants: StepVariants) -> bool:
    # The workspace holds one candidate per target (not literal pairing's c^2 H).
    return (
        variants.two_objectives
        and variants.pruning == PRUNE_CROWDING
        and variants.pairing in ONE_PER_TARGET
    )


def _store_path(variants: StepVariants) -> object:
    return _store_pruned_2d if _stores_in_work(variants) else _store_pruned_general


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
    m = pair_candidates(variants, s, c, reward, params.gamma, step, q_star, candidates)
    return _store_pruned_general(variants, candidates, m, params.k_max, s, work)


@njit(cache=True, error_model="numpy")
def _update_general_in_work(variants, s, c, reward, step, q_star, params, candidates, work):
    """The general path with two objectives and one candidate per target, stored through the
    workspace (:func:`_store_pruned_2d`); returns the kept count."""
    m = pair_candidates(variants, s, c, reward, params.gamma, step, q_star, candidates)
    return _store_pruned_2d(variants, candidates, m, params.k_max, s, work)


def _update_path(variants: StepVariants) -> object:
    """The fast path where it gives the general path's sets bit for bit, else the general."""
    fast = (
        variants.two_objectives
        and variants.pairing == PAIR_ROW
        and variants.pruning == PRUNE_CROWDING
    )
    if fast:
        return _update_fast_2d
    return _update_general_in_work if _stores_in_work(variants) else _update_general


update_set = by_variants("update_set", _update_path)


@njit(cache=True, error_model="numpy", inline="always")
def rule_step(q, row, action, phi, params):
    """The step alpha Phi of an update of q(rule, action) with firing strength ``phi`` (with
    visit-count step sizes, alpha / n^p, n the firing strength summed over its updates, this
    one counted)."""
    alpha = params.rates[ALPHA]
    step = alpha * phi
    if params.visit_power > 0.0:
        visits = q.visits[row, action] + phi
        q.visits[row, action] = visits
        step = phi * max(params.alpha_floor, alpha / max(visits, 1.0) ** params.visit_power)
    return step


# Inlined into the step: a few lines around :data:`update_set`, which as a kernel of its own
# would be one more library that numba optimises and emits with everything it calls.
@njit(cache=True, error_model="numpy", inline="always")
def update_rule(variants, q, rule, action, phi, reward, q_star, params, candidates, work):
    """TD update (25)-(26) of q(rule, action) with firing strength ``phi``, then ND and pruning
    to K_max (``q`` a :class:`~mofql.kernels.bundles.QTable`), by the ``variants``' pairing and
    pruning (:class:`~mofql.kernels.variants.StepVariants`)."""
    row = q_row(q, rule, True)
    step = rule_step(q, row, action, phi, params)
    c = q.counts[row, action]
    q.counts[row, action] = update_set(
        variants, q.sets[row, action], c, reward, step, q_star, params, candidates, work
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
    table_rows = np.empty(count, dtype=np.int64)
    for e in range(count):
        row = q_row(q, index[e], True)
        table_rows[e] = row
        action = choice[e]
        steps[e] = rule_step(q, row, action, strength[e], params)
        target_rows(variants, q.sets[row, action], q.counts[row, action], error, rows[e])
    for e in range(count):
        s = q.sets[table_rows[e], choice[e]]
        for j in range(h):
            for d in range(n):
                error[j, d] -= strength[e] * s[rows[e, j], d]
    for e in range(count):
        s = q.sets[table_rows[e], choice[e]]
        for j in range(h):
            i = rows[e, j]
            for d in range(n):
                candidates[j, d] = s[i, d] + steps[e] * error[j, d]
        q.counts[table_rows[e], choice[e]] = store_pruned(
            variants, candidates, h, params.k_max, s, work
        )


@njit(cache=True, error_model="numpy")
def _not_blended(variants, q, firing, reward, q_star, params, candidates, work):
    """Never called: the step's branch for the rules' own errors runs instead."""


#: update_blended(variants, q, firing, reward, q_star, params, candidates, work): the fired rules'
#: updates by the blended TD error (:data:`TD_ERROR_CODES`) where the rules ask for it; the step
#: branches on ``rules.blended``, and this keeps the other branch's code out of the paper's.
update_blended = by_variants(
    "update_blended", lambda r: _update_blended if r.blended else _not_blended
)
