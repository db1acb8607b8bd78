"""Compiled learning steps of MOFQL (Algorithm 1) and FQL (eq. 4 to 10).

One call per environment step: the kernel fires the rules at the new state, computes the global
Q-functions there, updates the rules that fired at the previous state, and (unless the episode
is over) chooses the rules' actions at the new state and writes the controller's output. Python
only steps the environment in between.

The Q-sets of MOFQL live in ``q_sets`` of shape (rules, actions, K_max, objectives), the first
``counts[l, a]`` rows of ``q_sets[l, a]`` being q(l, a). With two objectives every set, and
every G*_l, is kept sorted by ascending objective 1 (see the fast paths of
:mod:`mofql.pareto.kernels`), so an update's result does not depend on the order in which its
candidates were generated. Two-objective updates and G*_l work in the float and integer
workspaces ``fw``, ``iw`` (rows named in :mod:`mofql.pareto.kernels`). An update first tries
the clusters' edges (:func:`cluster_edges_xy`), then the candidates written row by row, then
the H sorted runs merged; G*_l sweeps the heads of the rule's sorted action sets. Scalar
parameters travel in two small arrays (``fparams``, ``iparams``) whose slots are named below;
the per-step scratch buffers are allocated once by the caller. Random draws come from
``uniforms``, a buffer that the agent fills from its ``numpy.random.Generator`` (``upos`` is the
next position): the same stream as drawing from the Generator one value at a time, without
passing the Generator into every call (which costs numba several microseconds).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mofql.fuzzy.kernels import fire
from mofql.pareto.kernels import (
    N_FWORK,
    N_IWORK,
    W_AO,
    W_AX,
    W_AY,
    W_BO,
    W_BX,
    W_BY,
    W_CHOSEN,
    W_FO,
    W_FX,
    W_FY,
    W_NEXT,
    W_RUNS,
    choose_by_angle,
    choose_by_angle_xy,
    choose_by_weights,
    crowding_xy,
    hypervolume,
    hypervolume_sorted_2d,
    nondominated_mask,
    nondominated_sorted_2d,
    nondominated_xy,
    prune_grouped_xy,
    prune_mask,
    prune_sorted_2d,
    prune_xy,
    reverse_xyo,
    sort_runs_xy,
)
from mofql.selection import normalize_hypervolumes_kernel, softmax_kernel

# Selector codes.
HV_SOFTMAX = 0
EPSILON_HV = 1
CARDINALITY = 2
PARETO = 3
# FQL selector codes.
FQL_SOFTMAX = 0
FQL_EPSILON = 1
# TD pairing codes.
PAIR_ROW = 0
PAIR_LITERAL = 1

# Slots of fparams.
F_GAMMA = 0
F_TAU = 1
F_EPSILON = 2
F_ALPHA = 3
N_FPARAMS = 4
# Slots of iparams.
I_SELECTOR = 0
I_PAIRING = 1
I_KMAX = 2
I_FIXED_REF = 3
I_DISCRETE = 4
N_IPARAMS = 5


def not_yet_compiled(kernel: object) -> bool:
    """Whether ``kernel`` has no compiled version in this process yet: its first call will
    compile it, or load it from numba's on-disk cache (False with ``NUMBA_DISABLE_JIT``)."""
    return not getattr(kernel, "signatures", True)


# ---------------------------------------------------------------------------------------------
# Shared pieces
# ---------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def next_uniform(uniforms, upos):
    """The next draw of the agent's uniform stream (filled from its numpy Generator)."""
    u = uniforms[upos[0]]
    upos[0] += 1
    return u


@njit(cache=True)
def sample_index(probs, n, uniforms, upos):
    """Draw an index from the first ``n`` probabilities."""
    u = next_uniform(uniforms, upos)
    acc = 0.0
    for i in range(n):
        acc += probs[i]
        if u < acc:
            return i
    return n - 1


@njit(cache=True)
def argmax_random_tie(values, n, uniforms, upos):
    """Index of the largest of the first ``n`` values, uniform among ties."""
    best = values[0]
    for i in range(1, n):
        if values[i] > best:
            best = values[i]
    ties = 0
    for i in range(n):
        if values[i] == best:
            ties += 1
    pick = min(int(next_uniform(uniforms, upos) * ties), ties - 1)
    for i in range(n):
        if values[i] == best:
            if pick == 0:
                return i
            pick -= 1
    return n - 1


@njit(cache=True)
def controller_output(index, strength, count, choice, action_values, discrete, out):
    """The FLC output (2) for the chosen actions, or the vote for a discrete action space."""
    n_act, d = action_values.shape
    if discrete:
        totals = np.zeros(n_act)
        for e in range(count):
            totals[choice[e]] += strength[e]
        best = 0
        for a in range(1, n_act):
            if totals[a] > totals[best]:
                best = a
        out[0] = best
        return
    for k in range(d):
        out[k] = 0.0
    for e in range(count):
        for k in range(d):
            out[k] += strength[e] * action_values[choice[e], k]


@njit(cache=True)
def policy_output(
    x, centres, offsets, kinds, strides, rule_actions, action_values, discrete, index, strength, out
):
    """A deterministic fuzzy policy: fire at ``x`` and apply each rule's fixed action."""
    count = fire(x, centres, offsets, kinds, strides, index, strength)
    choice = np.empty(count, dtype=np.int64)
    for e in range(count):
        choice[e] = rule_actions[index[e]]
    controller_output(index, strength, count, choice, action_values, discrete, out)


# ---------------------------------------------------------------------------------------------
# MOFQL
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def rule_union(q_sets, counts, rule, union, owner):
    """Stack q(rule, a) for every action a (action-major); return the row count."""
    c = 0
    for a in range(counts.shape[1]):
        for k in range(counts[rule, a]):
            union[c, :] = q_sets[rule, a, k, :]
            owner[c] = a
            c += 1
    return c


@njit(cache=True)
def rule_global_set(q_sets, counts, rule, union, owner):
    """G*_l of (20): ND of the rule's union, and the (lowest) action owning each vector.

    Two objectives: sorted by ascending objective 1, computed by :func:`global_front_2d` as in
    the learning step; more: in the union's order.
    """
    if union.shape[1] == 2:
        width = union.shape[0] + 1
        fw = np.empty((N_FWORK, width))
        iw = np.empty((N_IWORK, width), dtype=np.int64)
        k = global_front_2d(q_sets, counts, rule, fw, iw)
        front = np.empty((k, 2))
        front[:, 0] = fw[W_FX, :k]
        front[:, 1] = fw[W_FY, :k]
        return front, iw[W_FO, :k].copy()
    c = rule_union(q_sets, counts, rule, union, owner)
    mask = nondominated_mask(union[:c])
    return union[:c][mask], owner[:c][mask]


@njit(cache=True)
def choose_directions(front, angles, weights):
    """Indices into ``front`` of the vector chosen for each direction (SPEC 5.4)."""
    if front.shape[1] == 2:
        return choose_by_angle(front, angles)
    return choose_by_weights(front, weights)


@njit(cache=True)
def cardinalities(union, owner, c, n_actions, out):
    """How many of each action's vectors lie in ND of the union (as a set)."""
    for a in range(n_actions):
        out[a] = 0.0
    pts = union[:c]
    mask = nondominated_mask(pts)
    n = pts.shape[1]
    for i in range(c):
        inside = mask[i]
        if not inside:
            # A duplicate of a kept vector is in the set too.
            for k in range(c):
                if mask[k]:
                    same = True
                    for d in range(n):
                        if pts[k, d] != pts[i, d]:
                            same = False
                            break
                    if same:
                        inside = True
                        break
        if inside:
            out[owner[i]] += 1.0


@njit(cache=True)
def select_actions(
    q_sets,
    counts,
    index,
    count,
    choice,
    fparams,
    iparams,
    fixed_ref,
    uniforms,
    upos,
    union,
    owner,
    scores,
    probs,
):
    """Choose an action for every fired rule with the configured selector (SPEC 5.1)."""
    n_act = counts.shape[1]
    n_obj = q_sets.shape[3]
    selector = iparams[I_SELECTOR]
    tau = fparams[F_TAU]
    epsilon = fparams[F_EPSILON]
    ref = np.empty(n_obj)
    lo = np.empty(n_obj)
    hi = np.empty(n_obj)
    for e in range(count):
        rule = index[e]
        if selector in (HV_SOFTMAX, EPSILON_HV):
            if iparams[I_FIXED_REF]:
                ref[:] = fixed_ref
            else:
                # ref_l = lo - 0.1 (hi - lo) over the union of the rule's sets.
                lo[:] = np.inf
                hi[:] = -np.inf
                for a in range(n_act):
                    c = counts[rule, a]
                    if n_obj == 2:
                        # Sorted by objective 1, so objective 2 descends: the ends suffice.
                        lo[0] = min(lo[0], q_sets[rule, a, 0, 0])
                        hi[0] = max(hi[0], q_sets[rule, a, c - 1, 0])
                        lo[1] = min(lo[1], q_sets[rule, a, c - 1, 1])
                        hi[1] = max(hi[1], q_sets[rule, a, 0, 1])
                    else:
                        for i in range(c):
                            for d in range(n_obj):
                                lo[d] = min(lo[d], q_sets[rule, a, i, d])
                                hi[d] = max(hi[d], q_sets[rule, a, i, d])
                for d in range(n_obj):
                    ref[d] = lo[d] - 0.1 * (hi[d] - lo[d])
            for a in range(n_act):
                if n_obj == 2:
                    scores[a] = hypervolume_sorted_2d(q_sets[rule, a], counts[rule, a], ref)
                else:
                    scores[a] = hypervolume(q_sets[rule, a, : counts[rule, a]], ref)
            if selector == HV_SOFTMAX:
                # (19) into probs, then (18) back into scores: no allocation.
                normalize_hypervolumes_kernel(scores[:n_act], probs[:n_act])
                softmax_kernel(probs[:n_act], tau, scores[:n_act])
                choice[e] = sample_index(scores, n_act, uniforms, upos)
                continue
        else:
            c = rule_union(q_sets, counts, rule, union, owner)
            cardinalities(union, owner, c, n_act, scores)
        if next_uniform(uniforms, upos) < epsilon:
            choice[e] = min(int(next_uniform(uniforms, upos) * n_act), n_act - 1)
        elif selector == PARETO:
            for a in range(n_act):
                scores[a] = 1.0 if scores[a] > 0.0 else 0.0
            choice[e] = argmax_random_tie(scores, n_act, uniforms, upos)
        else:
            choice[e] = argmax_random_tie(scores, n_act, uniforms, upos)


@njit(cache=True)
def sorted_front_xy(fw, iw, m, n_runs):
    """ND of the ``n_runs`` nearly sorted runs in rows [0, m) of the A workspace rows.

    The front, ascending in objective 1, goes to the F rows; returns its size.
    """
    if sort_runs_xy(fw, iw, m, n_runs) == 0:
        return nondominated_xy(fw[W_AX], fw[W_AY], iw[W_AO], m, fw[W_FX], fw[W_FY], iw[W_FO])
    return nondominated_xy(fw[W_BX], fw[W_BY], iw[W_BO], m, fw[W_FX], fw[W_FY], iw[W_FO])


@njit(cache=True)
def global_front_2d(q_sets, counts, rule, fw, iw):
    """G*_l of (20) for two objectives, into the F workspace rows; returns its size.

    The rule's sets are each sorted already, so their union is swept from the largest
    objective 1 down by always taking the largest of the sets' heads (of equal objective 1 the
    larger objective 2, then the lower action), keeping a vector when it beats every
    objective 2 kept so far. A set's head is moved past everything the kept front dominates at
    once. The owners (iw[W_FO]) are the lowest actions holding each vector, as in
    :func:`rule_global_set`.
    """
    n_act = counts.shape[1]
    head_x = fw[W_BX]
    head_y = fw[W_BY]
    at = iw[W_BO]
    for a in range(n_act):
        at[a] = counts[rule, a] - 1
        head_x[a] = q_sets[rule, a, at[a], 0] if at[a] >= 0 else -np.inf
        head_y[a] = q_sets[rule, a, at[a], 1] if at[a] >= 0 else -np.inf
    fx = fw[W_FX]
    fy = fw[W_FY]
    fo = iw[W_FO]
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
        while k >= 0 and q_sets[rule, take, k, 1] <= best:
            k -= 1
        at[take] = k
        head_x[take] = q_sets[rule, take, k, 0] if k >= 0 else -np.inf
        head_y[take] = q_sets[rule, take, k, 1] if k >= 0 else -np.inf
    reverse_xyo(fx, fy, fo, count)
    return count


@njit(cache=True)
def global_q_star(
    q_sets, counts, index, strength, count, angles, weights, union, owner, q_star, fw, iw
):
    """The H global Q-functions (22) at a state: sum over fired rules of Phi_l G*_l,theta_j."""
    q_star[:, :] = 0.0
    if q_star.shape[1] == 2:
        chosen = iw[W_CHOSEN]
        fx = fw[W_FX]
        fy = fw[W_FY]
        for e in range(count):
            k = global_front_2d(q_sets, counts, index[e], fw, iw)
            choose_by_angle_xy(fx, fy, k, angles, chosen, fw, iw)
            for j in range(q_star.shape[0]):
                q_star[j, 0] += strength[e] * fx[chosen[j]]
                q_star[j, 1] += strength[e] * fy[chosen[j]]
        return
    for e in range(count):
        front, _ = rule_global_set(q_sets, counts, index[e], union, owner)
        chosen = choose_directions(front, angles, weights)
        for j in range(q_star.shape[0]):
            for d in range(q_star.shape[1]):
                q_star[j, d] += strength[e] * front[chosen[j], d]


@njit(cache=True)
def sorted_targets_xy(reward, gamma, q_star, fw, iw):
    """The TD targets r + gamma Q*_j into ``fw[W_BX]``, ``fw[W_BY]``, and ``iw[W_BO]`` ordering
    them by ascending objective 1 (an insertion sort: H is small)."""
    tx = fw[W_BX]
    ty = fw[W_BY]
    order = iw[W_BO]
    for j in range(q_star.shape[0]):
        tx[j] = reward[0] + gamma * q_star[j, 0]
        ty[j] = reward[1] + gamma * q_star[j, 1]
        t = j
        while t > 0 and tx[order[t - 1]] > tx[j]:
            order[t] = order[t - 1]
            t -= 1
        order[t] = j


@njit(cache=True)
def row_candidates_xy(q, c, reward, gamma, step, q_star, fw, iw):
    """The row-wise TD candidates of a sorted 2-D set ``q[:c]``, into the A workspace rows.

    Candidate (i, j) = q_i + step (target_j - q_i). For one row i the candidates' objective 1
    rises with target_j's (each operation rounds monotonically), so with the targets sorted
    once, row i's H candidates come out in order; while the clusters of consecutive rows do
    not overlap (nearly always: the step is small against the gaps of a pruned set) the
    row-major list is sorted as it is written. Otherwise the candidates are written as the H
    copies of the set, one per target: sorted runs, to be merged (their starts in
    ``iw[W_RUNS]``). The owners ``iw[W_AO]`` are the rows in the first case (the groups of
    :func:`prune_grouped_xy`), 0 in the second. Returns the count and whether the list is
    sorted.
    """
    h = q_star.shape[0]
    ax = fw[W_AX]
    ay = fw[W_AY]
    ao = iw[W_AO]
    sorted_targets_xy(reward, gamma, q_star, fw, iw)
    tx = fw[W_BX]
    ty = fw[W_BY]
    order = iw[W_BO]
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
    starts = iw[W_RUNS]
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


@njit(cache=True)
def candidates_front_xy(fw, iw, m, in_order, n_runs):
    """ND of the candidates written by :func:`row_candidates_xy`, into the F rows.

    The non-dominated filter sees them in ascending objective 1 either way, and its result does
    not depend on the order of equal values. Returns the front's size.
    """
    if in_order:
        return nondominated_xy(fw[W_AX], fw[W_AY], iw[W_AO], m, fw[W_FX], fw[W_FY], iw[W_FO])
    return sorted_front_xy(fw, iw, m, n_runs)


@njit(cache=True)
def cluster_edges_xy(q, c, reward, gamma, step, q_star, k_max, fw, iw):
    """The edges of the row-wise candidates' clusters, when pruning them is the update.

    For a sorted 2-D set ``q[:c]``: if the conditions below hold, the update's result is
    :func:`prune_xy` of the 2c edges this writes to the F rows, in order, and their count is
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
    sorted_targets_xy(reward, gamma, q_star, fw, iw)
    tx = fw[W_BX]
    ty = fw[W_BY]
    order = iw[W_BO]
    star = iw[W_RUNS]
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
    ex = fw[W_FX]
    ey = fw[W_FY]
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


@njit(cache=True)
def row_update_edges_xy(q, c, reward, gamma, step, q_star, k_max, fw, iw):
    """The whole update from the clusters' edges (:func:`cluster_edges_xy`) when it applies.

    The kept vectors go to the F rows, linked by ``iw[W_NEXT]`` from 0, and their count is
    returned; -1 if the shortcut does not apply.
    """
    m = cluster_edges_xy(q, c, reward, gamma, step, q_star, k_max, fw, iw)
    if m < 0:
        return -1
    return prune_xy(fw[W_FX], fw[W_FY], m, k_max, fw, iw)


@njit(cache=True)
def update_rule(
    q_sets, counts, rule, action, phi, reward, q_star, fparams, iparams, candidates, fw, iw
):
    """TD update (25)-(26) of q(rule, action), then ND and pruning to K_max."""
    gamma = fparams[F_GAMMA]
    step = fparams[F_ALPHA] * phi
    c = counts[rule, action]
    h, n = q_star.shape
    q = q_sets[rule, action]
    if n == 2 and iparams[I_PAIRING] == PAIR_ROW:
        k_max = iparams[I_KMAX]
        fx = fw[W_FX]
        fy = fw[W_FY]
        kept = row_update_edges_xy(q, c, reward, gamma, step, q_star, k_max, fw, iw)
        if kept < 0:
            m, in_order = row_candidates_xy(q, c, reward, gamma, step, q_star, fw, iw)
            k = candidates_front_xy(fw, iw, m, in_order, h)
            if in_order:
                kept = prune_grouped_xy(fx, fy, iw[W_FO], k, k_max, fw, iw)
            else:
                kept = prune_xy(fx, fy, k, k_max, fw, iw)
        nxt = iw[W_NEXT]
        i = 0
        for t in range(kept):
            q[t, 0] = fx[i]
            q[t, 1] = fy[i]
            i = nxt[i]
        counts[rule, action] = kept
        return
    m = 0
    for j in range(h):
        for i in range(c):
            if iparams[I_PAIRING] == PAIR_ROW:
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
    if n == 2:
        index = np.empty(m, dtype=np.int64)
        k = nondominated_sorted_2d(candidates, m, np.zeros(m, dtype=np.int64), index)
        front = candidates[index[:k]]
        keep = np.empty(k, dtype=np.bool_)
        prune_sorted_2d(front, k, iparams[I_KMAX], keep)
        kept = front[keep]
    else:
        pts = candidates[:m]
        front = pts[nondominated_mask(pts)]
        kept = front[prune_mask(front, iparams[I_KMAX])]
    counts[rule, action] = kept.shape[0]
    q[: kept.shape[0], :] = kept


@njit(cache=True)
def choose_and_output(
    q_sets, counts, index, strength, count, choice, fparams, iparams, fixed_ref, action_values,
    uniforms, upos, union, owner, scores, probs, out,
):  # fmt: skip
    """Choose every fired rule's action (SPEC 5.1), then write the controller's output (2)."""
    select_actions(
        q_sets, counts, index, count, choice, fparams, iparams, fixed_ref, uniforms, upos,
        union, owner, scores, probs,
    )  # fmt: skip
    controller_output(index, strength, count, choice, action_values, iparams[I_DISCRETE], out)


@njit(cache=True)
def mofql_begin(
    x,
    q_sets,
    counts,
    centres,
    offsets,
    kinds,
    strides,
    cur_index,
    cur_strength,
    cur_choice,
    cur_count,
    fparams,
    iparams,
    fixed_ref,
    action_values,
    uniforms,
    upos,
    union,
    owner,
    scores,
    probs,
    out,
):
    """Start an episode at state ``x``: fire, choose the rules' actions, write the output."""
    n = fire(x, centres, offsets, kinds, strides, cur_index, cur_strength)
    cur_count[0] = n
    choose_and_output(
        q_sets, counts, cur_index, cur_strength, n, cur_choice, fparams, iparams, fixed_ref,
        action_values, uniforms, upos, union, owner, scores, probs, out,
    )  # fmt: skip


@njit(cache=True)
def mofql_step(
    x_next,
    reward,
    terminated,
    done,
    q_sets,
    counts,
    centres,
    offsets,
    kinds,
    strides,
    cur_index,
    cur_strength,
    cur_choice,
    cur_count,
    next_index,
    next_strength,
    fparams,
    iparams,
    fixed_ref,
    angles,
    weights,
    action_values,
    uniforms,
    upos,
    union,
    owner,
    scores,
    probs,
    q_star,
    candidates,
    fw,
    iw,
    out,
):
    """One step of Algorithm 1 after the environment moved to ``x_next`` with ``reward``.

    ``fw`` and ``iw`` are the float and integer workspaces of the two-objective paths (rows
    named in :mod:`mofql.pareto.kernels`).
    """
    n_next = fire(x_next, centres, offsets, kinds, strides, next_index, next_strength)
    if terminated:
        q_star[:, :] = 0.0
    else:
        global_q_star(
            q_sets, counts, next_index, next_strength, n_next, angles, weights, union, owner,
            q_star, fw, iw,
        )  # fmt: skip
    for e in range(cur_count[0]):
        update_rule(
            q_sets, counts, cur_index[e], cur_choice[e], cur_strength[e], reward, q_star,
            fparams, iparams, candidates, fw, iw,
        )  # fmt: skip
    cur_count[0] = n_next
    for e in range(n_next):
        cur_index[e] = next_index[e]
        cur_strength[e] = next_strength[e]
    if not done:
        choose_and_output(
            q_sets, counts, cur_index, cur_strength, n_next, cur_choice, fparams, iparams,
            fixed_ref, action_values, uniforms, upos, union, owner, scores, probs, out,
        )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# FQL
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def fql_select(q, index, count, choice, fparams, iparams, uniforms, upos, probs):
    """Softmax (4) or epsilon-greedy (5) over each fired rule's q-values."""
    n_act = q.shape[1]
    for e in range(count):
        rule = index[e]
        if iparams[I_SELECTOR] == FQL_SOFTMAX:
            softmax_kernel(q[rule], fparams[F_TAU], probs[:n_act])
            choice[e] = sample_index(probs, n_act, uniforms, upos)
        elif next_uniform(uniforms, upos) < fparams[F_EPSILON]:
            choice[e] = min(int(next_uniform(uniforms, upos) * n_act), n_act - 1)
        else:
            choice[e] = argmax_random_tie(q[rule], n_act, uniforms, upos)


@njit(cache=True)
def fql_begin(
    x,
    q,
    centres,
    offsets,
    kinds,
    strides,
    cur_index,
    cur_strength,
    cur_choice,
    cur_count,
    fparams,
    iparams,
    action_values,
    uniforms,
    upos,
    probs,
    out,
):
    n = fire(x, centres, offsets, kinds, strides, cur_index, cur_strength)
    cur_count[0] = n
    fql_select(q, cur_index, n, cur_choice, fparams, iparams, uniforms, upos, probs)
    controller_output(
        cur_index, cur_strength, n, cur_choice, action_values, iparams[I_DISCRETE], out
    )


@njit(cache=True)
def fql_step(
    x_next,
    reward,
    terminated,
    done,
    q,
    centres,
    offsets,
    kinds,
    strides,
    cur_index,
    cur_strength,
    cur_choice,
    cur_count,
    next_index,
    next_strength,
    fparams,
    iparams,
    action_values,
    uniforms,
    upos,
    probs,
    out,
):
    """One FQL step: TD (9) with Q_t (7) and Q*_t (8), update (10)."""
    q_t = 0.0
    for e in range(cur_count[0]):
        q_t += cur_strength[e] * q[cur_index[e], cur_choice[e]]
    n_next = fire(x_next, centres, offsets, kinds, strides, next_index, next_strength)
    q_star = 0.0
    if not terminated:
        for e in range(n_next):
            q_star += next_strength[e] * q[next_index[e]].max()
    td_error = reward + fparams[F_GAMMA] * q_star - q_t
    for e in range(cur_count[0]):
        q[cur_index[e], cur_choice[e]] += fparams[F_ALPHA] * td_error * cur_strength[e]
    cur_count[0] = n_next
    for e in range(n_next):
        cur_index[e] = next_index[e]
        cur_strength[e] = next_strength[e]
    if not done:
        fql_select(q, cur_index, n_next, cur_choice, fparams, iparams, uniforms, upos, probs)
        controller_output(
            cur_index, cur_strength, n_next, cur_choice, action_values, iparams[I_DISCRETE], out
        )
