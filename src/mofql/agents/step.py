"""The compiled learning steps of MOFQL (Algorithm 1) and FQL (eq. 4 to 10), and the output of a
fixed fuzzy policy.

One call per environment step: the kernel fires the rules at the new state, computes the global
Q-functions there, updates the rules that fired at the previous state, and (unless the episode
is over) chooses the rules' actions at the new state and writes the controller's output (2).
Python only steps the environment in between. Each step takes the transition and one
:class:`~mofql.agents.state.StepState`, whose bundles (:mod:`mofql.agents.state`) name
everything the step reads and writes.
"""

from __future__ import annotations

from numba import njit

from mofql.agents.qtable import global_q_star
from mofql.agents.selectors import fql_select, select_actions
from mofql.agents.update import update_rule
from mofql.fuzzy.kernels import blend, fire, vote


def not_yet_compiled(kernel: object) -> bool:
    """Whether ``kernel`` has no compiled version in this process yet: its first call will
    compile it, or load it from numba's on-disk cache (False with ``NUMBA_DISABLE_JIT``)."""
    return not getattr(kernel, "signatures", True)


@njit(cache=True)
def controller_output(strength, count, choice, action_values, discrete, out):
    """The FLC output (2) of the fired rules' chosen actions, or their vote for a discrete
    action space (the action index goes to ``out[0]``)."""
    if discrete:
        out[0] = vote(strength, count, choice, action_values.shape[0])
    else:
        blend(strength, count, choice, action_values, out)


@njit(cache=True)
def policy_output(x, grid, rule_actions, action_values, discrete, index, strength, out):
    """A deterministic fuzzy policy: fire at ``x`` and apply each rule's fixed action."""
    count = fire(x, grid.centres, grid.offsets, grid.kinds, grid.strides, index, strength)
    choice = rule_actions[index[:count]]
    controller_output(strength, count, choice, action_values, discrete, out)


@njit(cache=True)
def _fire_next(grid, x, firing):
    return fire(x, grid.centres, grid.offsets, grid.kinds, grid.strides, firing.next_index,
                firing.next_strength)  # fmt: skip


@njit(cache=True)
def advance(firing, n_next):
    """The next state's rules become the current ones."""
    firing.count[0] = n_next
    for e in range(n_next):
        firing.index[e] = firing.next_index[e]
        firing.strength[e] = firing.next_strength[e]


# ---------------------------------------------------------------------------------------------
# MOFQL
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def choose_and_output(state, count):
    """Choose each of the first ``count`` fired rules' action, then write the output (2)."""
    firing = state.firing
    params = state.params
    select_actions(state.q, firing, count, params, state.draws, state.scratch)
    controller_output(firing.strength, count, firing.choice, params.action_values,
                      params.discrete, state.out)  # fmt: skip


@njit(cache=True)
def mofql_begin(x, state):
    """Start an episode at state ``x``: fire, choose the rules' actions, write the output."""
    grid = state.grid
    firing = state.firing
    n = fire(x, grid.centres, grid.offsets, grid.kinds, grid.strides, firing.index,
             firing.strength)  # fmt: skip
    firing.count[0] = n
    choose_and_output(state, n)


@njit(cache=True)
def mofql_step(x_next, reward, terminated, done, state):
    """One step of Algorithm 1 after the environment moved to ``x_next`` with ``reward``."""
    q = state.q
    firing = state.firing
    params = state.params
    scratch = state.scratch
    n_next = _fire_next(state.grid, x_next, firing)
    if terminated:
        scratch.q_star[:, :] = 0.0
    else:
        global_q_star(q, firing.next_index, firing.next_strength, n_next, params, scratch)
    for e in range(firing.count[0]):
        update_rule(q, firing.index[e], firing.choice[e], firing.strength[e], reward,
                    scratch.q_star, params, scratch.candidates, scratch.work)  # fmt: skip
    advance(firing, n_next)
    if not done:
        choose_and_output(state, n_next)


# ---------------------------------------------------------------------------------------------
# FQL
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def fql_choose_and_output(state, count):
    firing = state.firing
    params = state.params
    fql_select(state.q, firing, count, params, state.draws, state.scratch)
    controller_output(firing.strength, count, firing.choice, params.action_values,
                      params.discrete, state.out)  # fmt: skip


@njit(cache=True)
def fql_begin(x, state):
    """Start an FQL episode at state ``x``."""
    grid = state.grid
    firing = state.firing
    n = fire(x, grid.centres, grid.offsets, grid.kinds, grid.strides, firing.index,
             firing.strength)  # fmt: skip
    firing.count[0] = n
    fql_choose_and_output(state, n)


@njit(cache=True)
def fql_step(x_next, reward, terminated, done, state):
    """One FQL step: TD (9) with Q_t (7) and Q*_t (8), update (10)."""
    q = state.q
    firing = state.firing
    q_t = 0.0
    for e in range(firing.count[0]):
        q_t += firing.strength[e] * q[firing.index[e], firing.choice[e]]
    n_next = _fire_next(state.grid, x_next, firing)
    q_star = 0.0
    if not terminated:
        for e in range(n_next):
            q_star += firing.next_strength[e] * q[firing.next_index[e]].max()
    td_error = reward + state.params.gamma * q_star - q_t
    for e in range(firing.count[0]):
        q[firing.index[e], firing.choice[e]] += state.params.alpha * td_error * firing.strength[e]
    advance(firing, n_next)
    if not done:
        fql_choose_and_output(state, n_next)
