"""Reading MOFQL's Q-table: a rule's union of Q-sets, its front G*_l (20) and the global
Q-functions (22) at a state (numba, cached).

The Q-table is a :class:`~mofql.kernels.bundles.QTable`. With two objectives every Q-set and every
G*_l is kept sorted by objective 1 (docs/paper-notes.md, Order inside a set), and G*_l is swept
from the sorted sets without copying them (:func:`mofql.pareto.front2d.global_front_2d`);
beyond two objectives the sets keep the order in which they were formed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from mofql.kernels.layouts import q_row
from mofql.kernels.update import nd_pruned
from mofql.kernels.update2d import store_kept_2d
from mofql.kernels.variants import StepVariants, by_variants
from mofql.options import MOFQL_OPTIONS
from mofql.pareto import workspace as ws
from mofql.pareto.directions import choose_by_weights
from mofql.pareto.front2d import choose_by_angle_xy, global_front_2d, sorted_front_xy
from mofql.pareto.nd import nondominated_mask, set_add
from mofql.pareto.prune2d import prune_xy
from mofql.pareto.workspace import new_workspace


@njit(cache=True, error_model="numpy")
def rule_union(q, rule, union, owner):
    """Stack q(rule, a) for every action a (action-major) into ``union``, each row's action into
    ``owner``; return the row count."""
    c = 0
    row = q_row(q, rule, False)
    for a in range(q.counts.shape[1]):
        for k in range(q.counts[row, a]):
            for d in range(union.shape[1]):  # not a slice copy (numba's shape-error message)
                union[c, d] = q.sets[row, a, k, d]
            owner[c] = a
            c += 1
    return c


@njit(cache=True, error_model="numpy")
def nearest_action(q, rule, target):
    """The action whose q(rule, a) holds the vector nearest ``target`` (squared distance; on
    ties the lower action): the choice policy tracking makes at each step."""
    row = q_row(q, rule, False)
    best = 0
    best_gap = np.inf
    for a in range(q.counts.shape[1]):
        for k in range(q.counts[row, a]):
            gap = 0.0
            for d in range(target.shape[0]):
                diff = q.sets[row, a, k, d] - target[d]
                gap += diff * diff
            if gap < best_gap:
                best = a
                best_gap = gap
    return best


@njit(cache=True, error_model="numpy")
def rule_global_set_2d(q, rule):
    """G*_l of (20) with two objectives: the rule's non-dominated union sorted by ascending
    objective 1, computed by :func:`~mofql.pareto.front2d.global_front_2d` as in the learning
    step, and the (lowest) action owning each vector. Returns new arrays."""
    work = new_workspace(q.sets.shape[1] * q.sets.shape[2])
    rows = ws.front(work)
    k = global_front_2d(q.sets, q.counts, q_row(q, rule, False), work)
    front = np.empty((k, 2))
    for i in range(k):  # not a slice copy, which compiles numba's shape-error message
        front[i, 0] = rows.x[i]
        front[i, 1] = rows.y[i]
    return front, rows.tag[:k].copy()


@njit(cache=True, error_model="numpy")
def rule_global_set_nd(q, rule, union, owner):
    """G*_l of (20) beyond two objectives, in the union's order (``union`` and ``owner`` are
    buffers for it), and the action owning each vector. Returns new arrays."""
    c = rule_union(q, rule, union, owner)
    mask = nondominated_mask(union[:c])
    return union[:c][mask], owner[:c][mask]


@njit(cache=True, error_model="numpy")
def _rule_global_set_2d(q, rule, union, owner):
    return rule_global_set_2d(q, rule)


#: rule_global_set(variants, q, rule, union, owner): G*_l of (20) and the action owning each
#: vector, for compiled code (:func:`global_set` from Python).
rule_global_set = by_variants(
    "rule_global_set",
    lambda r: _rule_global_set_2d if r.two_objectives else rule_global_set_nd,
    pass_variants=False,
)


def global_set(q: Any, rule: int, union: Any, owner: Any) -> Any:
    """G*_l of (20) and the (lowest) action owning each vector, from Python: sorted by
    ascending objective 1 with two objectives, in the union's order beyond (``union``,
    ``owner``: buffers of the agent's scratch). Returns new arrays."""
    if q.sets.shape[3] == 2:
        return rule_global_set_2d(q, rule)
    return rule_global_set_nd(q, rule, union, owner)


@njit(cache=True, error_model="numpy")
def _global_q_star_2d(variants, q, index, strength, count, params, scratch):
    q_star = scratch.q_star
    q_star[:, :] = 0.0
    # The views and arrays are taken once: in numba every read of a bundle's field updates a
    # reference count.
    work = scratch.work
    sets = q.sets
    counts = q.counts
    front = ws.front(work)
    angles = params.angles
    chosen = ws.angles(work).chosen
    fx = front.x
    fy = front.y
    for e in range(count):
        k = global_front_2d(sets, counts, q_row(q, index[e], False), work)
        choose_by_angle_xy(fx, fy, k, angles, work)
        for j in range(q_star.shape[0]):
            q_star[j, 0] += strength[e] * fx[chosen[j]]
            q_star[j, 1] += strength[e] * fy[chosen[j]]
    return q_star.shape[0]


@njit(cache=True, error_model="numpy")
def _global_q_star_nd(variants, q, index, strength, count, params, scratch):
    q_star = scratch.q_star
    q_star[:, :] = 0.0
    for e in range(count):
        front, _ = rule_global_set_nd(q, index[e], scratch.union, scratch.owner)
        chosen = choose_by_weights(front, params.weights)
        for j in range(q_star.shape[0]):
            for d in range(q_star.shape[1]):
                q_star[j, d] += strength[e] * front[chosen[j], d]
    return q_star.shape[0]


#: global_q_star(variants, q, index, strength, count, params, scratch): the H global Q-functions
#: (22) at a state, into ``scratch.q_star`` (returns H): the sum over the fired rules (``index``,
#: ``strength``, ``count``) of Phi_l G*_l,theta_j, the vector of G*_l chosen for line j by
#: (21) (the sorted two-objective sweep, or the n-objective choice).
global_q_star = by_variants(
    "global_q_star", lambda r: _global_q_star_2d if r.two_objectives else _global_q_star_nd
)


# The TD targets at the next state (StepVariants.targets): the H global Q-functions of (22), or
# the whole front (docs/paper-notes.md, TD targets from the whole successor front).
TARGETS_ANGLE = MOFQL_OPTIONS["targets"].code("angle")
TARGETS_FRONT = MOFQL_OPTIONS["targets"].code("front")
TARGET_CODES = MOFQL_OPTIONS["targets"].codes


@njit(cache=True, error_model="numpy")
def front_targets_general(variants, q, index, strength, count, params, scratch):
    """:func:`front_targets_2d`'s targets by the general set kernels (any number of
    objectives)."""
    k_max = params.k_max
    out = scratch.q_star
    total = np.zeros((1, out.shape[1]))
    for e in range(count):
        front, _ = rule_global_set(variants.for_sets, q, index[e], scratch.union, scratch.owner)
        weighted = strength[e] * front
        points = set_add(total, weighted) if e > 0 else weighted
        # variants.for_targets carries the default pruning, crowding (docs/paper-notes.md).
        total = nd_pruned(variants.for_pruning, points, points.shape[0], k_max)
    m = total.shape[0]
    for i in range(m):  # not a slice copy (numba's shape-error message)
        for d in range(out.shape[1]):
            out[i, d] = total[i, d]
    return m


@njit(cache=True, error_model="numpy")
def front_targets_2d(variants, q, index, strength, count, params, scratch):
    """The whole-front targets of :data:`next_targets` for two objectives, in the scratch
    workspace without allocating:
    the same sums (row i of the total plus the weighted row j of G*_l, as V ⊕ W forms them),
    the same non-dominated set, ascending in objective 1, and the same crowding pruning, so
    the same rows as :func:`front_targets_general` (tests/kernels/test_front_targets.py). Each
    row of the total gives one run of sums, sorted already, which the merge sort takes as such.

    The workspace must hold k_max x |A| k_max rows (the total's rows times the largest G*_l).
    """
    k_max = params.k_max
    out = scratch.q_star
    work = scratch.work
    sets = q.sets
    counts = q.counts
    front = ws.front(work)
    fx = front.x
    fy = front.y
    cand = ws.cand(work)
    cx = cand.x
    cy = cand.y
    ct = cand.tag
    starts = ws.runs(work)
    nxt = ws.prune_next(work)
    m = 0
    for e in range(count):
        k = global_front_2d(sets, counts, q_row(q, index[e], False), work)
        s = strength[e]
        n = 0
        if e == 0:
            starts[0] = 0
            for j in range(k):
                cx[n] = s * fx[j]
                cy[n] = s * fy[j]
                ct[n] = 0
                n += 1
            runs = 1
        else:
            for i in range(m):
                starts[i] = n
                for j in range(k):
                    cx[n] = out[i, 0] + s * fx[j]
                    cy[n] = out[i, 1] + s * fy[j]
                    ct[n] = 0
                    n += 1
            runs = m
        f = sorted_front_xy(work, n, runs)
        m = prune_xy(fx, fy, f, k_max, work)
        store_kept_2d(out, m, front, nxt)
    return m


def _next_targets_path(variants: StepVariants) -> object:
    if variants.targets == TARGETS_FRONT:
        return front_targets_2d if variants.two_objectives else front_targets_general
    return _global_q_star_2d if variants.two_objectives else _global_q_star_nd


#: next_targets(variants, q, index, strength, count, params, scratch): the TD targets' Q-parts
#: at a (non-terminal) next state by the targets rule (:data:`TARGET_CODES`), into
#: ``scratch.q_star``; returns how many rows they take.
#:
#: Angle targets: the H global Q-functions (22) of :data:`global_q_star`. Whole-front targets
#: (docs/paper-notes.md): with one fired rule (a crisp state) its G*_l of (20), cut to
#: ``k_max`` by crowding; with several, the firing-weighted sum of their fronts, sum_l Phi_l
#: G*_l as a set (every choice of one vector per rule), taken rule by rule and cut back to ND
#: and ``k_max`` after each, so that it stays at most ``k_max`` vectors. With one rule of
#: strength 1 the targets are G*_l exactly (Pareto Q-learning's backup).
next_targets = by_variants("next_targets", _next_targets_path)
