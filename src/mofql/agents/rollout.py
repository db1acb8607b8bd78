"""One episode through an environment's Python ``step``: the rollout that learning, evaluation
and tracking share.

Whoever runs an episode says how to act and what to do with each transition; the rollout
steps the environment and keeps the episode's books in one place: the undiscounted and
discounted returns (sum_t gamma^t r_{t+1}), the step count, and when the episode is over
(terminated, truncated, or a step budget spent). The compiled training episode of
:mod:`mofql.kernels.episode` keeps the same books in compiled code, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from mofql._validation import FloatArray
from mofql.agents.spaces import reward_vector

#: act(obs) -> the action to give the environment's ``step``.
Act = Callable[[Any], Any]
#: observe(obs, reward, terminated, done): called after every step with the new observation
#: and the reward vector; ``done`` says the episode ends here (for any reason).
Observe = Callable[[Any, FloatArray, bool, bool], None]


@dataclass(frozen=True)
class Episode:
    """What one rollout gave.

    Attributes:
        steps: environment steps run.
        returns: the undiscounted return vector (the rewards summed).
        discounted: the discounted return vector, sum_t gamma^t r_{t+1}.
        terminated: whether the episode ended by termination (not truncation or a budget).
    """

    steps: int
    returns: FloatArray
    discounted: FloatArray
    terminated: bool


def rollout(
    env: gym.Env[Any, Any],
    act: Act,
    gamma: float,
    *,
    obs: Any = None,
    seed: int | None = None,
    max_steps: int | None = None,
    observe: Observe | None = None,
) -> Episode:
    """Run one episode of ``env``, acting by ``act``, until it ends or ``max_steps`` are run.

    Args:
        env: the environment; reset here with ``seed`` unless ``obs`` is given.
        act: the action for an observation.
        gamma: the discount of the discounted return.
        obs: the first observation of an episode the caller has reset already.
        seed: the seed of the reset (when ``obs`` is None).
        max_steps: a step budget (None: until the episode ends by itself); >= 1.
        observe: called after every step (see :data:`Observe`).
    """
    if max_steps is not None and max_steps < 1:
        raise ValueError(f"max_steps must be >= 1, got {max_steps}")
    if obs is None:
        obs, _ = env.reset(seed=seed)
    steps = 0
    discount = 1.0
    ret: FloatArray | None = None
    disc: FloatArray | None = None
    while True:
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        r = reward_vector(reward)
        if ret is None or disc is None:
            ret = r.copy()
            disc = r.copy()  # discount 1 at the first step
        else:
            ret += r
            disc += discount * r
        discount *= gamma
        steps += 1
        done = bool(terminated or truncated) or steps == max_steps
        if observe is not None:
            observe(obs, r, bool(terminated), done)
        if done:
            return Episode(steps, ret, disc, bool(terminated))
