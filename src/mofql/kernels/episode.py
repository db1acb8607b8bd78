"""A training episode as one compiled loop, over an environment's compiled dynamics.

Where the environment offers its step as a compiled move (:mod:`mofql.kernels.dynamics`; the
built-in game does), the per-step round trip through Python (the Gymnasium ``step``, its arrays
and checks, then the call into the compiled learning step) costs more than the learning itself
at small H. Here the move and MOFQL's step (:func:`~mofql.kernels.step.mofql_step`) run in one
loop, entered from Python once per episode: the same transitions, rewards, random draws and
updates as the Python loop of :meth:`~mofql.agents.base.FuzzyAgent.learn`, bit for bit
(tests/agents/test_episode.py).

The loop returns to Python early when the uniform buffer runs low, so that Python tops it up
exactly where the Python loop would (the step's draws, and the Generator's state afterwards,
stay the same); when the controller's output is not finite, which no move is given; and when
the trace of visited states is full, so that Python hands it to the environment.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np
from numba import njit

from mofql.kernels.dynamics import RUNNING, TERMINATED, env_move
from mofql.kernels.step import mofql_step, start_episode

#: What the loop reports: the episode ended (or reached its step budget), the uniform buffer
#: needs topping up before the next step, the controller's output is not finite, or the trace
#: is full.
ENDED, NEEDS_DRAWS, BAD_ACTION, TRACE_FULL = 0, 1, 2, 3

#: Rows of the trace of visited states between two returns to Python.
TRACE_ROWS = 1024

#: One episode's running record, shared by the loop's entries: ``counters`` holds the steps
#: run in the episode, the step budget (-1: none), the draws one step may read and whether the
#: episode is still to begin (at ``obs``); ``ret`` and ``disc`` the undiscounted and discounted
#: return, ``discount`` (1,) gamma^t; ``trace`` the environment's states after each step since
#: the loop was entered, with ``obs`` and ``reward`` the step's buffers.
EpisodeTally = namedtuple(
    "EpisodeTally", ["counters", "ret", "disc", "discount", "trace", "obs", "reward"]
)
STEPS, LIMIT, DRAWS_PER_STEP, TO_BEGIN = 0, 1, 2, 3


def new_tally(env_state: Any, n_objectives: int, limit: int, draws_per_step: int, x: Any) -> Any:
    """A fresh :data:`EpisodeTally` for one episode (the environment reset just before, its
    state ``env_state``), to begin at the observation vector ``x``."""
    return EpisodeTally(
        counters=np.array([0, limit, draws_per_step, 1], dtype=np.int64),
        ret=np.zeros(n_objectives),
        disc=np.zeros(n_objectives),
        discount=np.ones(1),
        trace=np.zeros((TRACE_ROWS, env_state.shape[0])),
        obs=np.array(x, dtype=np.float64),
        reward=np.zeros(n_objectives),
    )


@njit(cache=True, error_model="numpy")
def mofql_env_episode(spec: Any, env_state: Any, state: Any, tally: Any) -> tuple[int, int]:
    """Run MOFQL on the environment of ``spec`` from its ``env_state`` until the episode ends,
    its step budget is spent, or the loop must return to Python (see the module); the first
    entry begins the episode at ``tally.obs`` (:func:`~mofql.kernels.step.start_episode`).
    Returns the status and how many rows of ``tally.trace`` it wrote."""
    counters = tally.counters
    ret = tally.ret
    disc = tally.disc
    trace = tally.trace
    obs = tally.obs
    reward = tally.reward
    uniforms = state.draws.uniforms
    position = state.draws.position
    out = state.out
    gamma = state.params.gamma
    limit = counters[LIMIT]
    per_step = counters[DRAWS_PER_STEP]
    steps = counters[STEPS]
    discount = tally.discount[0]
    status = ENDED
    rows = 0
    # The step runs at the loop's top, once in the code (each copy is compiled): on the first
    # entry it starts the episode at obs (the draws are there: Python topped them up before,
    # as before _begin); on a later entry it ran before the loop returned to Python.
    stepping = counters[TO_BEGIN] != 0
    if stepping:
        counters[TO_BEGIN] = 0
        start_episode(state.firing)
    terminated = False
    done = False
    while True:
        if stepping:
            mofql_step(obs, reward, terminated, done, state)
            if done:
                break
        stepping = True
        if uniforms.shape[0] - position[0] < per_step:
            status = NEEDS_DRAWS
            break
        finite = True
        for d in range(out.shape[0]):
            finite = finite and math.isfinite(out[d])
        if not finite:
            status = BAD_ACTION
            break
        if rows == trace.shape[0]:
            status = TRACE_FULL
            break
        moved = env_move(spec, env_state, out, obs, reward)
        for d in range(env_state.shape[0]):
            trace[rows, d] = env_state[d]
        rows += 1
        for k in range(reward.shape[0]):
            if steps == 0:
                ret[k] = reward[k]
                disc[k] = reward[k]
            else:
                ret[k] += reward[k]
                disc[k] += discount * reward[k]
        discount *= gamma
        steps += 1
        terminated = moved == TERMINATED
        done = moved != RUNNING or steps == limit
    counters[STEPS] = steps
    tally.discount[0] = discount
    return status, rows
