"""Reading MOFQL's Q-table: a rule's union of Q-sets, its front G*_l (20) and the global
Q-functions (22) at a state (numba, cached).

The Q-table is a :class:`~mofql.agents.state.QTable`. With two objectives every Q-set and every
G*_l is kept sorted by objective 1 (docs/paper-notes.md, Order inside a set), and G*_l is swept
from the sorted sets without copying them (:func:`mofql.pareto.front2d.global_front_2d`);
beyond two objectives the sets keep the order in which they were formed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mofql.pareto import workspace as ws
from mofql.pareto.directions import choose_directions
from mofql.pareto.front2d import choose_by_angle_xy, global_front_2d
from mofql.pareto.nd import nondominated_mask
from mofql.pareto.workspace import new_workspace


@njit(cache=True)
def rule_union(q, rule, union, owner):
    """Stack q(rule, a) for every action a (action-major) into ``union``, each row's action into
    ``owner``; return the row count."""
    c = 0
    for a in range(q.counts.shape[1]):
        for k in range(q.counts[rule, a]):
            union[c, :] = q.sets[rule, a, k, :]
            owner[c] = a
            c += 1
    return c


@njit(cache=True)
def rule_global_set(q, rule, union, owner):
    """G*_l of (20): ND of the rule's union, and the (lowest) action owning each vector.

    Two objectives: sorted by ascending objective 1, computed by
    :func:`~mofql.pareto.front2d.global_front_2d` as in the learning step; more: in the union's
    order. Returns new arrays.
    """
    if union.shape[1] == 2:
        work = new_workspace(union.shape[0])
        rows = ws.front(work)
        k = global_front_2d(q.sets, q.counts, rule, work)
        front = np.empty((k, 2))
        front[:, 0] = rows.x[:k]
        front[:, 1] = rows.y[:k]
        return front, rows.tag[:k].copy()
    c = rule_union(q, rule, union, owner)
    mask = nondominated_mask(union[:c])
    return union[:c][mask], owner[:c][mask]


@njit(cache=True)
def global_q_star(q, index, strength, count, params, scratch):
    """The H global Q-functions (22) at a state, into ``scratch.q_star``: the sum over the fired
    rules (``index``, ``strength``, ``count``) of Phi_l G*_l,theta_j, the vector of G*_l chosen
    for line j by (21)."""
    q_star = scratch.q_star
    q_star[:, :] = 0.0
    if q_star.shape[1] == 2:
        # The views and arrays are taken once: in numba every read of a bundle's field
        # updates a reference count.
        work = scratch.work
        sets = q.sets
        counts = q.counts
        front = ws.front(work)
        angles = params.angles
        chosen = ws.angles(work).chosen
        fx = front.x
        fy = front.y
        for e in range(count):
            k = global_front_2d(sets, counts, index[e], work)
            choose_by_angle_xy(fx, fy, k, angles, work)
            for j in range(q_star.shape[0]):
                q_star[j, 0] += strength[e] * fx[chosen[j]]
                q_star[j, 1] += strength[e] * fy[chosen[j]]
        return
    for e in range(count):
        front, _ = rule_global_set(q, index[e], scratch.union, scratch.owner)
        chosen = choose_directions(front, params.angles, params.weights)
        for j in range(q_star.shape[0]):
            for d in range(q_star.shape[1]):
                q_star[j, d] += strength[e] * front[chosen[j], d]
