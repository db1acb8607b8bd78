"""Action selection for the fired rules: the selectors and their table (numba, cached).

A selection rule chooses rule l's action from its Q-sets. :data:`SELECTOR_CODES` names every
MOFQL rule (the names ``MOFQLConfig.selector`` takes) and gives its code, which picks the
kernel of :func:`select_actions` that runs it (the code is fixed when the step is compiled:
:mod:`mofql.kernels.variants`); :data:`FQL_SELECTOR_CODES` does the same for FQL's scalar
q-values. Random draws come from the agent's :class:`~mofql.kernels.bundles.Draws`.

To add a selection rule: write its kernel here (the loop over the fired rules, as the others),
give it a code and a name in the table and its kernel in :data:`SELECTION_KERNELS`
(docs/extending.md shows one).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mofql.kernels.bundles import EPSILON
from mofql.kernels.layouts import q_row
from mofql.kernels.qtable import rule_global_set_nd, rule_union
from mofql.kernels.variants import StepVariants, by_variants
from mofql.options import FQL_OPTIONS, MOFQL_OPTIONS
from mofql.pareto import workspace as ws
from mofql.pareto.directions import choose_by_weights
from mofql.pareto.front2d import choose_by_angle_xy, global_front_2d, hypervolume_sorted_2d
from mofql.pareto.nd import hypervolume, nondominated_mask
from mofql.selection import normalize_hypervolumes_kernel, softmax_kernel

# MOFQL's selectors, their codes from the options registry (docs/paper-notes.md, The other
# selectors, says what each does).
_SELECTOR = MOFQL_OPTIONS["selector"]
HV_SOFTMAX = _SELECTOR.code("hypervolume-softmax")
EPSILON_HV = _SELECTOR.code("epsilon-greedy")
CARDINALITY = _SELECTOR.code("cardinality")
PARETO = _SELECTOR.code("pareto")
DIRECTION_GREEDY = _SELECTOR.code("direction-greedy")
SELECTOR_CODES = _SELECTOR.codes

# FQL's selectors (eq. 4 and 5).
FQL_SOFTMAX = FQL_OPTIONS["selector"].code("softmax")
FQL_EPSILON = FQL_OPTIONS["selector"].code("epsilon-greedy")
FQL_SELECTOR_CODES = FQL_OPTIONS["selector"].codes


@njit(cache=True, error_model="numpy", inline="always")
def next_uniform(draws):
    """The next draw of the agent's uniform stream (filled from its numpy Generator)."""
    u = draws.uniforms[draws.position[0]]
    draws.position[0] += 1
    return u


@njit(cache=True, error_model="numpy")
def sample_index(probs, n, draws):
    """Draw an index from the first ``n`` probabilities."""
    u = next_uniform(draws)
    acc = 0.0
    for i in range(n):
        acc += probs[i]
        if u < acc:
            return i
    return n - 1


@njit(cache=True, error_model="numpy")
def argmax_random_tie(values, n, draws):
    """Index of the largest of the first ``n`` values, uniform among ties."""
    best = values[0]
    for i in range(1, n):
        if values[i] > best:
            best = values[i]
    ties = 0
    for i in range(n):
        if values[i] == best:
            ties += 1
    pick = min(int(next_uniform(draws) * ties), ties - 1)
    for i in range(n):
        if values[i] == best:
            if pick == 0:
                return i
            pick -= 1
    return n - 1


@njit(cache=True, error_model="numpy", inline="always")
def epsilon_greedy(scores, n, epsilon, draws):
    """A uniform action with probability ``epsilon``, else the best score (ties uniform)."""
    if next_uniform(draws) < epsilon:
        return min(int(next_uniform(draws) * n), n - 1)
    return argmax_random_tie(scores, n, draws)


@njit(cache=True, error_model="numpy", inline="always")
def selection_ref(sets, counts, row, ref, lo, hi):
    """ref_l = lo - 0.1 (hi - lo) over the union of a rule's Q-sets, the table's ``row``
    (docs/paper-notes.md)."""
    n_obj = sets.shape[3]
    lo[:] = np.inf
    hi[:] = -np.inf
    for a in range(counts.shape[1]):
        c = counts[row, a]
        if n_obj == 2:
            # Sorted by objective 1, so objective 2 descends: the ends suffice.
            lo[0] = min(lo[0], sets[row, a, 0, 0])
            hi[0] = max(hi[0], sets[row, a, c - 1, 0])
            lo[1] = min(lo[1], sets[row, a, c - 1, 1])
            hi[1] = max(hi[1], sets[row, a, 0, 1])
        else:
            for i in range(c):
                for d in range(n_obj):
                    lo[d] = min(lo[d], sets[row, a, i, d])
                    hi[d] = max(hi[d], sets[row, a, i, d])
    for d in range(n_obj):
        ref[d] = lo[d] - 0.1 * (hi[d] - lo[d])


@njit(cache=True, error_model="numpy")
def _hypervolume_scores_2d(variants, sets, counts, row, ref, scores):
    for a in range(counts.shape[1]):
        scores[a] = hypervolume_sorted_2d(sets[row, a], counts[row, a], ref)


@njit(cache=True, error_model="numpy")
def _hypervolume_scores_nd(variants, sets, counts, row, ref, scores):
    for a in range(counts.shape[1]):
        scores[a] = hypervolume(sets[row, a, : counts[row, a]], ref)


#: hypervolume_scores(variants, sets, counts, row, ref, scores): HV(q(l, a), ref) of every
#: action a of the rule whose sets are the table's ``row``, into ``scores`` (the Q-table's
#: arrays; sorted sets with two objectives).
hypervolume_scores = by_variants(
    "hypervolume_scores",
    lambda r: _hypervolume_scores_2d if r.two_objectives else _hypervolume_scores_nd,
)


@njit(cache=True, error_model="numpy")
def cardinalities(union, owner, c, n_actions, out):
    """How many of each action's vectors lie in ND of the union (as a set), into ``out``."""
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


@njit(cache=True, error_model="numpy")
def rule_cardinalities(q, rule, union, owner, n_actions, out):
    """:func:`cardinalities` of the rule's union."""
    c = rule_union(q, rule, union, owner)
    cardinalities(union, owner, c, n_actions, out)


@njit(cache=True, error_model="numpy")
def _no_direction(variants, params, draws, scratch):
    """The other rules' stand-in for :func:`_draw_direction`: they draw no direction."""


@njit(cache=True, error_model="numpy")
def _draw_direction(variants, params, draws, scratch):
    """The direction-greedy selector's direction for an episode: a uniform angle in [0, pi/2]
    with two objectives, a uniform point of the simplex (normalised exponentials) beyond."""
    weight = scratch.direction_weight
    n = weight.shape[1]
    if n == 2:
        scratch.direction_angle[0] = next_uniform(draws) * (np.pi / 2)
        return
    total = 0.0
    for d in range(n):
        weight[0, d] = -np.log(1.0 - next_uniform(draws))
        total += weight[0, d]
    for d in range(n):
        weight[0, d] /= total


#: draw_direction(variants, params, draws, scratch): the episode's direction, for the
#: direction-greedy rule (the other rules draw none, and do not compile it).
draw_direction = by_variants(
    "draw_direction",
    lambda r: _draw_direction if r.selector == DIRECTION_GREEDY else _no_direction,
)


@njit(cache=True, error_model="numpy", inline="always")
def _holder_choice(q, rule, vx, vy, v, scratch, draws):
    """A uniform one of the actions whose sets hold the vector (vx, vy) (two objectives) or
    ``v`` (beyond)."""
    scores = scratch.scores
    n_act = q.counts.shape[1]
    n_obj = q.sets.shape[3]
    row = q_row(q, rule, False)
    for a in range(n_act):
        scores[a] = 0.0
        for i in range(q.counts[row, a]):
            if n_obj == 2:
                same = q.sets[row, a, i, 0] == vx and q.sets[row, a, i, 1] == vy
            else:
                same = True
                for d in range(n_obj):
                    if q.sets[row, a, i, d] != v[d]:
                        same = False
                        break
            if same:
                scores[a] = 1.0
                break
    return argmax_random_tie(scores, n_act, draws)


# The direction choices are inlined into their one caller each: a kernel of its own would be one
# more library that numba optimises and emits with everything it calls.
@njit(cache=True, error_model="numpy", inline="always")
def _direction_choice_2d(q, rule, scratch, draws):
    # G*_l sorted in the scratch's workspace, and the sorted direction choice (the full scan's
    # choice: tests/kernels/test_pareto.py), without allocating.
    work = scratch.work
    front = ws.front(work)
    k = global_front_2d(q.sets, q.counts, q_row(q, rule, False), work)
    choose_by_angle_xy(front.x, front.y, k, scratch.direction_angle, work)
    row = ws.angles(work).chosen[0]
    return _holder_choice(q, rule, front.x[row], front.y[row], front.x, scratch, draws)


@njit(cache=True, error_model="numpy", inline="always")
def _direction_choice_nd(q, rule, scratch, draws):
    front, _ = rule_global_set_nd(q, rule, scratch.union, scratch.owner)
    v = front[choose_by_weights(front, scratch.direction_weight)[0]]
    return _holder_choice(q, rule, 0.0, 0.0, v, scratch, draws)


@njit(cache=True, error_model="numpy")
def _softmax_choice(variants, scores, probs, n_act, params, draws):
    """The hypervolume softmax: (19) into ``probs``, then (18) back into ``scores``, drawn."""
    normalize_hypervolumes_kernel(scores[:n_act], probs[:n_act])
    softmax_kernel(probs[:n_act], params.tau, scores[:n_act])
    return sample_index(scores, n_act, draws)


@njit(cache=True, error_model="numpy")
def _greedy_choice(variants, scores, probs, n_act, params, draws):
    return epsilon_greedy(scores, n_act, params.rates[EPSILON], draws)


#: hypervolume_choice(variants, scores, probs, n_act, params, draws): the action chosen from the
#: actions' hypervolumes in ``scores``, by the softmax or epsilon-greedy (only one compiled).
hypervolume_choice = by_variants(
    "hypervolume_choice",
    lambda r: _softmax_choice if r.selector == HV_SOFTMAX else _greedy_choice,
)


# One kernel per kind of selection rule, so that a step compiles only its own. The bundles'
# arrays are taken out once, before the loop over the fired rules (in numba every read of a
# bundle's field updates a reference count).


@njit(cache=True, error_model="numpy")
def _select_hypervolume(variants, q, firing, count, params, draws, scratch):
    """The hypervolume softmax (18)-(19), or epsilon-greedy on the hypervolume."""
    sets = q.sets
    counts = q.counts
    index = firing.index
    choice = firing.choice
    scores = scratch.scores
    probs = scratch.probs
    n_act = counts.shape[1]
    n_obj = sets.shape[3]
    ref = np.empty(n_obj)
    lo = np.empty(n_obj)
    hi = np.empty(n_obj)
    for e in range(count):
        row = q_row(q, index[e], False)
        if params.use_fixed_ref:
            # An element loop: a slice copy would compile numba's shape-error message.
            for d in range(n_obj):
                ref[d] = params.fixed_ref[d]
        else:
            selection_ref(sets, counts, row, ref, lo, hi)
        hypervolume_scores(variants, sets, counts, row, ref, scores)
        choice[e] = hypervolume_choice(variants, scores, probs, n_act, params, draws)


@njit(cache=True, error_model="numpy")
def _select_cardinality(variants, q, firing, count, params, draws, scratch):
    """Epsilon-greedy on the cardinality, or (the pareto rule) on whether an action has a
    vector in ND of the rule's union at all."""
    counts = q.counts
    index = firing.index
    choice = firing.choice
    scores = scratch.scores
    union = scratch.union
    owner = scratch.owner
    n_act = counts.shape[1]
    for e in range(count):
        rule = index[e]
        rule_cardinalities(q, rule, union, owner, n_act, scores)
        if variants.selector == PARETO:
            for a in range(n_act):
                scores[a] = 1.0 if scores[a] > 0.0 else 0.0
        choice[e] = epsilon_greedy(scores, n_act, params.rates[EPSILON], draws)


@njit(cache=True, error_model="numpy", inline="always")
def _explored(params, n_act, draws):
    """With probability epsilon a uniform action, else -1 (follow the direction)."""
    if next_uniform(draws) < params.rates[EPSILON]:
        return min(int(next_uniform(draws) * n_act), n_act - 1)
    return -1


# The direction-greedy rule (21), one kernel per number of objectives: a uniform action with
# probability epsilon, else the action owning the vector of G*_l chosen for the episode's
# direction (among actions whose sets hold that very vector, a uniform one).


@njit(cache=True, error_model="numpy")
def _select_direction_greedy_2d(variants, q, firing, count, params, draws, scratch):
    index = firing.index
    choice = firing.choice
    n_act = q.counts.shape[1]
    for e in range(count):
        a = _explored(params, n_act, draws)
        choice[e] = a if a >= 0 else _direction_choice_2d(q, index[e], scratch, draws)


@njit(cache=True, error_model="numpy")
def _select_direction_greedy_nd(variants, q, firing, count, params, draws, scratch):
    index = firing.index
    choice = firing.choice
    n_act = q.counts.shape[1]
    for e in range(count):
        a = _explored(params, n_act, draws)
        choice[e] = a if a >= 0 else _direction_choice_nd(q, index[e], scratch, draws)


#: Each selection rule's kernel, by its code (the direction-greedy rule's: with two objectives
#: and beyond).
SELECTION_KERNELS = {
    HV_SOFTMAX: _select_hypervolume,
    EPSILON_HV: _select_hypervolume,
    CARDINALITY: _select_cardinality,
    PARETO: _select_cardinality,
    DIRECTION_GREEDY: (_select_direction_greedy_2d, _select_direction_greedy_nd),
}


def _selection_kernel(variants: StepVariants) -> object:
    kernel = SELECTION_KERNELS[variants.selector]
    if isinstance(kernel, tuple):
        return kernel[0] if variants.two_objectives else kernel[1]
    return kernel


#: select_actions(variants, q, firing, count, params, draws, scratch): choose an action for each
#: of the first ``count`` rules of ``firing.index``, into ``firing.choice``, by the selection
#: rule ``variants.selector`` (a code of :data:`SELECTOR_CODES`, fixed when the step is compiled:
#: only that rule's kernel of :data:`SELECTION_KERNELS` is compiled).
select_actions = by_variants("select_actions", _selection_kernel)


@njit(cache=True, error_model="numpy")
def fql_select(q, firing, count, params, draws, probs):
    """FQL: softmax (4) or epsilon-greedy (5) over each fired rule's q-values."""
    n_act = q.shape[1]
    for e in range(count):
        rule = firing.index[e]
        if params.selector == FQL_SOFTMAX:
            softmax_kernel(q[rule], params.tau, probs[:n_act])
            firing.choice[e] = sample_index(probs, n_act, draws)
        else:
            firing.choice[e] = epsilon_greedy(q[rule], n_act, params.rates[EPSILON], draws)
