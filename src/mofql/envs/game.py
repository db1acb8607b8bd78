"""The reach-avoid game's dynamics as compiled code (equations (11)-(13)): the one step that
:class:`~mofql.envs.reach_avoid.ReachAvoidEnv` and the compiled training episode both run."""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np
from numba import njit

from mofql.kernels.dynamics import RUNNING, TERMINATED, TRUNCATED, compiled_move

_TWO_PI = 2.0 * math.pi


#: The game's constants as the compiled dynamics read them; ``has_pit`` says whether
#: ``pit_radius`` ends episodes.
GameSpec = namedtuple(
    "GameSpec",
    ["speed", "axle_length", "dt", "field_size", "target_x", "target_y", "pit_x", "pit_y",
     "capture_radius", "has_pit", "pit_radius", "max_steps", "steering_limit"],
)  # fmt: skip


@njit(cache=True, error_model="numpy")
def wrap(angle: float) -> float:
    """:func:`wrap_angle` for compiled code, bit for bit: the remainder by ``fmod`` (exact)
    moved into (-pi, pi] by one exact addition of 2 pi (Sterbenz), as ``math.remainder``
    is not available."""
    r = float(np.fmod(angle, _TWO_PI))
    if r > math.pi:
        r -= _TWO_PI
    elif r <= -math.pi:
        r += _TWO_PI
    return r


@njit(cache=True, error_model="numpy")
def arc_step(
    x: float, y: float, theta: float, steer: float, speed: float, axle: float, dt: float
) -> tuple[float, float, float]:
    """Integrate the dynamics (11) exactly over one step with the steering angle held fixed.

    The robot turns at the constant rate omega = steer * speed / axle, so it runs along a circular
    arc (a straight line when steer == 0). The chord of the arc has length
    speed * dt * sin(h) / h with h = omega * dt / 2, and points along theta + h; this form has no
    cancellation for small turns and reduces to the straight line at h = 0.

    Returns:
        The new (x, y, theta), theta not wrapped.
    """
    h = 0.5 * steer * speed / axle * dt
    chord = speed * dt * (math.sin(h) / h if h != 0.0 else 1.0)
    mid = theta + h
    return x + chord * math.cos(mid), y + chord * math.sin(mid), theta + 2.0 * h


@njit(cache=True, error_model="numpy", inline="always")
def _length(dx: float, dy: float) -> float:
    # IEEE products, sum and square root, with no call into the platform's libm (whose hypot
    # differs between systems): the same bits on every machine. Within 1 ulp or so of the
    # exact length; no overflow or underflow at the field's scale.
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, error_model="numpy")
def game_distances(game: Any, pose: Any) -> tuple[float, float]:
    """(d_AT, d_AP) at ``pose`` (x, y, theta)."""
    x = pose[0]
    y = pose[1]
    return _length(game.target_x - x, game.target_y - y), _length(game.pit_x - x, game.pit_y - y)


@njit(cache=True, error_model="numpy")
def game_observe(game: Any, pose: Any, d_target: float, obs: Any) -> None:
    """The observation (12) at ``pose``, whose distance to the target is ``d_target``."""
    x = pose[0]
    y = pose[1]
    theta = pose[2]
    obs[0] = wrap(math.atan2(game.pit_y - y, game.pit_x - x) - theta)
    obs[1] = wrap(math.atan2(game.target_y - y, game.target_x - x) - theta)
    obs[2] = d_target


@njit(cache=True, error_model="numpy")
def game_move(game: Any, pose: Any, steer: float, obs: Any, reward: Any) -> tuple[float, float]:
    """One step of the game with the steering angle ``steer`` (finite; clipped here to the
    action bounds): ``pose`` moves in place, the new observation goes to ``obs`` and the reward
    vector (13) to ``reward``. Returns the new (d_AT, d_AP)."""
    steer = min(max(steer, -game.steering_limit), game.steering_limit)
    d_target, d_pit = game_distances(game, pose)
    x, y, theta = arc_step(pose[0], pose[1], pose[2], steer, game.speed, game.axle_length,
                           game.dt)  # fmt: skip
    pose[0] = min(max(x, 0.0), game.field_size)
    pose[1] = min(max(y, 0.0), game.field_size)
    pose[2] = wrap(theta)
    new_target, new_pit = game_distances(game, pose)
    reward[0] = d_target - new_target
    reward[1] = new_pit - d_pit
    game_observe(game, pose, new_target, obs)
    return new_target, new_pit


@njit(cache=True, error_model="numpy")
def game_outcome(game: Any, d_target: float, d_pit: float) -> tuple[bool, bool]:
    """(reached the target, fallen in a pit that ends episodes) at these distances."""
    return d_target < game.capture_radius, game.has_pit and d_pit < game.pit_radius


@njit(cache=True, error_model="numpy")
def game_ends(game: Any, d_target: float, d_pit: float) -> bool:
    """Whether the episode terminates at these distances (either of :func:`game_outcome`)."""
    reached, fallen = game_outcome(game, d_target, d_pit)
    return reached or fallen


#: The game's state as the compiled dynamics move it: the pose, the steps since the reset, and
#: the distances to the target and the pit at the pose.
X, Y, THETA, STEPS_TAKEN, D_TARGET, D_PIT = range(6)


@compiled_move(GameSpec)
@njit(cache=True, error_model="numpy")
def game_step(game: Any, state: Any, action: Any, obs: Any, reward: Any) -> int:
    """One step of the game from ``state`` (:data:`X` ... :data:`D_PIT`, moved in place) with
    the steering angle ``action[0]`` (finite): the observation to ``obs``, the reward to
    ``reward``. Returns whether the episode goes on, terminated or was truncated (the status
    codes of :mod:`mofql.kernels.dynamics`)."""
    d_target, d_pit = game_move(game, state, action[0], obs, reward)
    state[STEPS_TAKEN] += 1.0
    state[D_TARGET] = d_target
    state[D_PIT] = d_pit
    if game_ends(game, d_target, d_pit):
        return TERMINATED
    if state[STEPS_TAKEN] >= game.max_steps:
        return TRUNCATED
    return RUNNING
