"""The compiled learning steps of MOFQL (Algorithm 1) and FQL (eq. 4 to 10), and the output of a
fixed fuzzy policy.

One call per environment step: the kernel fires the rules at the new state, computes the global
Q-functions there, updates the rules that fired at the previous state, and (unless the episode
is over) chooses the rules' actions at the new state and writes the controller's output (2).
Python only steps the environment in between (on the built-in game, the compiled episode of
:mod:`mofql.kernels.episode` calls the step in a loop instead). Each step takes the transition
and one :class:`~mofql.kernels.bundles.StepState`, whose bundles (:mod:`mofql.kernels.bundles`) name
everything the step reads and writes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mofql.fuzzy.kernels import blend, vote
from mofql.fuzzy.rulebases import fire_rules
from mofql.kernels.bundles import ALPHA
from mofql.kernels.qtable import TARGETS_FRONT, next_targets
from mofql.kernels.selectors import draw_direction, fql_select, select_actions
from mofql.kernels.update import update_blended, update_rule


def not_yet_compiled(kernel: object) -> bool:
    """Whether ``kernel`` has no compiled version in this process yet: its first call will
    compile it, or load it from numba's on-disk cache (False with ``NUMBA_DISABLE_JIT``)."""
    return not getattr(kernel, "signatures", True)


@njit(cache=True, error_model="numpy")
def controller_output(strength, count, choice, action_values, discrete, out):
    """The FLC output (2) of the fired rules' chosen actions, or their vote for a discrete
    action space (the action index goes to ``out[0]``)."""
    if discrete:
        out[0] = vote(strength, count, choice, action_values.shape[0])
    else:
        blend(strength, count, choice, action_values, out)


@njit(cache=True, error_model="numpy")
def policy_output(x, grid, rule_actions, action_values, discrete, index, strength, out):
    """A deterministic fuzzy policy: fire at ``x`` and apply each rule's fixed action."""
    count = fire_rules(grid, x, index, strength)
    choice = np.empty(count, dtype=np.int64)
    for e in range(count):  # not rule_actions[index[:count]], which compiles numba's take
        choice[e] = rule_actions[index[e]]
    controller_output(strength, count, choice, action_values, discrete, out)


@njit(cache=True, error_model="numpy", inline="always")
def advance(firing, n_next):
    """The next state's rules become the current ones."""
    firing.count[0] = n_next
    for e in range(n_next):
        firing.index[e] = firing.next_index[e]
        firing.strength[e] = firing.next_strength[e]


# ---------------------------------------------------------------------------------------------
# MOFQL
# ---------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy", inline="always")
def terminal_targets(whole_front, q_star):
    """The targets' Q-parts past a terminal state, all 0 (r + gamma 0): one row for the
    whole-front targets, the H rows of the angle targets."""
    q_star[:, :] = 0.0
    return 1 if whole_front else q_star.shape[0]


#: ``firing.count[0]`` before an episode's first state: no rule has fired yet, so the next
#: step only starts the episode (:func:`start_episode`).
NOT_STARTED = -1


@njit(cache=True, error_model="numpy", inline="always")
def start_episode(firing):
    """Mark the episode as not started: the next :func:`mofql_step` (or :func:`fql_step`) fires
    the rules at its state, chooses their actions and writes the output, learning nothing."""
    firing.count[0] = NOT_STARTED


@njit(cache=True, error_model="numpy", inline="always")
def mofql_step(x_next, reward, terminated, done, state):
    """One step of Algorithm 1 after the environment moved to ``x_next`` with ``reward``; at
    an episode's first state (after :func:`start_episode`) the start alone: fire, draw the
    episode's direction, choose the actions, write the output (``reward`` is not read).

    The start is this function rather than one of its own so that each variant compiles one
    entry, not two. The bundles and their arrays are taken out of ``state`` once: in numba
    every read of a bundle's field updates the reference counts of the arrays in it.
    """
    grid = state.grid
    q = state.q
    firing = state.firing
    params = state.params
    variants = state.variants
    scratch = state.scratch
    index = firing.index
    strength = firing.strength
    choice = firing.choice
    candidates = scratch.candidates
    work = scratch.work
    n_next = fire_rules(grid, x_next, firing.next_index, firing.next_strength)
    if firing.count[0] == NOT_STARTED:
        draw_direction(variants.for_selection, params, state.draws, scratch)
    else:
        if terminated:
            n_targets = terminal_targets(variants.targets == TARGETS_FRONT, scratch.q_star)
        else:
            n_targets = next_targets(variants.for_targets, q, firing.next_index,
                                     firing.next_strength, n_next, params, scratch)  # fmt: skip
        targets = scratch.q_star[:n_targets]
        if variants.blended:
            update_blended(variants.for_update, q, firing, reward, targets, params, candidates,
                           work)  # fmt: skip
        else:
            for e in range(firing.count[0]):
                update_rule(variants.for_update, q, index[e], choice[e], strength[e], reward,
                            targets, params, candidates, work)  # fmt: skip
    advance(firing, n_next)
    if not done:
        select_actions(variants.for_selection, q, firing, n_next, params, state.draws, scratch)
        controller_output(strength, n_next, choice, params.action_values, params.discrete,
                          state.out)  # fmt: skip


# ---------------------------------------------------------------------------------------------
# FQL
# ---------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def fql_step(x_next, reward, terminated, done, state):
    """One FQL step: TD (9) with Q_t (7) and Q*_t (8), update (10); at an episode's first
    state (after :func:`start_episode`) the start alone, as in :func:`mofql_step`."""
    grid = state.grid
    q = state.q
    firing = state.firing
    params = state.params
    index = firing.index
    strength = firing.strength
    choice = firing.choice
    next_index = firing.next_index
    next_strength = firing.next_strength
    n_next = fire_rules(grid, x_next, next_index, next_strength)
    if firing.count[0] != NOT_STARTED:
        q_t = 0.0
        for e in range(firing.count[0]):
            q_t += strength[e] * q[index[e], choice[e]]
        q_star = 0.0
        if not terminated:
            for e in range(n_next):
                q_star += next_strength[e] * q[next_index[e]].max()
        td_error = reward + params.gamma * q_star - q_t
        for e in range(firing.count[0]):
            q[index[e], choice[e]] += params.rates[ALPHA] * td_error * strength[e]
    advance(firing, n_next)
    if not done:
        fql_select(q, firing, n_next, params, state.draws, state.scratch)
        controller_output(strength, n_next, choice, params.action_values, params.discrete,
                          state.out)  # fmt: skip
