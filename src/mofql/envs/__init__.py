"""Environments: the paper's reach-avoid game, registered with Gymnasium.

``gymnasium.make("mofql/reach-avoid-v0")`` works once ``mofql`` is imported; in a fresh
interpreter, ``gymnasium.make("mofql:mofql/reach-avoid-v0")`` imports it first (Gymnasium 1.x no
longer loads plugin entry points by itself). ``mo_gymnasium.make`` takes the same ids.

What an environment may declare for the agents (a fixed start, deterministic transitions, the
extraction range, how to make it again, its compiled dynamics) is read by
:mod:`mofql.agents.environment`; its functions are also importable from here.
"""

from __future__ import annotations

import gymnasium

from mofql.agents.environment import (
    extraction_angle_max,
    give_properties,
    has_fixed_start,
    is_deterministic,
    make_env,
    remake_record,
)
from mofql.envs.reach_avoid import REACH_AVOID_ID, ReachAvoidEnv

__all__ = [
    "REACH_AVOID_ID",
    "ReachAvoidEnv",
    "extraction_angle_max",
    "give_properties",
    "has_fixed_start",
    "is_deterministic",
    "make_env",
    "register_envs",
    "remake_record",
]


def register_envs() -> None:
    """Register the package's environments with Gymnasium (idempotent)."""
    if REACH_AVOID_ID not in gymnasium.registry:
        # The reward is a vector, which Gymnasium's scalar-reward passive checker would flag.
        gymnasium.register(
            id=REACH_AVOID_ID,
            entry_point="mofql.envs.reach_avoid:ReachAvoidEnv",
            disable_env_checker=True,
        )
