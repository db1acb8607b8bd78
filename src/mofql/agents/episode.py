"""The reach-avoid game's training episode as one compiled loop.

On the built-in game (:class:`~mofql.envs.ReachAvoidEnv`) the per-step round trip through
Python (the Gymnasium ``step``, its arrays and checks, then the call into the compiled learning
step) costs more than the learning itself at small H. Here the game's compiled dynamics
(:func:`~mofql.envs.reach_avoid.game_move`, the very function ``ReachAvoidEnv.step`` calls) and
MOFQL's step (:func:`~mofql.agents.step.mofql_step`) run in one loop, entered from Python once
per episode: the same transitions, rewards, random draws and updates as the Python loop of
:meth:`~mofql.agents.base.FuzzyAgent.learn`, bit for bit (tests/test_episode.py).

The loop returns to Python early when the uniform buffer runs low, so that Python tops it up
exactly where the Python loop would (the step's draws, and the Generator's state afterwards,
stay the same), and when the controller's output is not finite, which ``ReachAvoidEnv.step``
refuses with a ValueError.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker
from numba import njit

from mofql.agents.step import mofql_begin, mofql_step
from mofql.envs.reach_avoid import ReachAvoidEnv, game_ends, game_move

#: What the loop reports: the episode ended (or reached its step budget), the uniform buffer
#: needs topping up before the next step, or the controller's output is not finite.
ENDED, NEEDS_DRAWS, BAD_ACTION = 0, 1, 2

#: One episode's running record, shared by the loop's entries: ``counters`` holds the steps
#: run in the episode, the game's steps since its reset, the step budget (-1: none), the
#: draws one step may read and whether the episode is still to begin (at ``obs``); ``ret`` and
#: ``disc`` the undiscounted and discounted return, ``discount`` (1,) gamma^t; ``path`` the
#: positions visited since the loop was entered, with ``obs`` and ``reward`` the step's
#: buffers.
EpisodeTally = namedtuple(
    "EpisodeTally", ["counters", "ret", "disc", "discount", "path", "obs", "reward"]
)
STEPS, GAME_STEPS, LIMIT, DRAWS_PER_STEP, TO_BEGIN = 0, 1, 2, 3, 4

# Wrappers of gymnasium.make that change nothing a training episode sees.
_TRANSPARENT_WRAPPERS = (OrderEnforcing, PassiveEnvChecker)


def compiled_game(env: gym.Env[Any, Any]) -> ReachAvoidEnv | None:
    """The :class:`ReachAvoidEnv` under ``env`` if the compiled episode may run it: the game
    itself (not a subclass, which may step differently), wrapped by nothing but
    ``gymnasium.make``'s order and passive checks; else None."""
    inner: Any = env
    while isinstance(inner, gym.Wrapper):
        if type(inner) not in _TRANSPARENT_WRAPPERS:
            return None
        inner = inner.env
    return inner if type(inner) is ReachAvoidEnv else None


def new_tally(game: ReachAvoidEnv, limit: int, draws_per_step: int, x: Any) -> Any:
    """A fresh :data:`EpisodeTally` for one episode of ``game`` (reset just before), to begin
    at observation ``x``."""
    return EpisodeTally(
        counters=np.array([0, game.steps_taken, limit, draws_per_step, 1], dtype=np.int64),
        ret=np.zeros(2),
        disc=np.zeros(2),
        discount=np.ones(1),
        path=np.zeros((game.max_steps, 2)),
        obs=np.array(x, dtype=np.float64).reshape(3),
        reward=np.zeros(2),
    )


@njit(cache=True, error_model="numpy")
def mofql_game_episode(game: Any, pose: Any, state: Any, tally: Any) -> tuple[int, int]:
    """Run MOFQL on the game from the current ``pose`` until the episode ends, its step budget
    is spent, or the loop must return to Python (see the module); the first entry begins the
    episode at ``tally.obs`` (:func:`~mofql.agents.step.mofql_begin`). Returns the status and
    how many rows of ``tally.path`` it wrote."""
    counters = tally.counters
    ret = tally.ret
    disc = tally.disc
    path = tally.path
    obs = tally.obs
    reward = tally.reward
    uniforms = state.draws.uniforms
    position = state.draws.position
    out = state.out
    gamma = state.params.gamma
    limit = counters[LIMIT]
    per_step = counters[DRAWS_PER_STEP]
    steps = counters[STEPS]
    game_steps = counters[GAME_STEPS]
    discount = tally.discount[0]
    status = ENDED
    rows = 0
    if counters[TO_BEGIN]:
        # The draws are there: Python topped them up before the first entry, as before _begin.
        counters[TO_BEGIN] = 0
        mofql_begin(obs, state)
    while True:
        if uniforms.shape[0] - position[0] < per_step:
            status = NEEDS_DRAWS
            break
        if not math.isfinite(out[0]):
            status = BAD_ACTION
            break
        d_target, d_pit = game_move(game, pose, out[0], obs, reward)
        path[rows, 0] = pose[0]
        path[rows, 1] = pose[1]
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
        game_steps += 1
        terminated = game_ends(game, d_target, d_pit)
        truncated = not terminated and game_steps >= game.max_steps
        done = terminated or truncated or steps == limit
        mofql_step(obs, reward, terminated, done, state)
        if done:
            break
    counters[STEPS] = steps
    counters[GAME_STEPS] = game_steps
    tally.discount[0] = discount
    return status, rows
