"""Environments: the paper's reach-avoid game, registered with Gymnasium.

``gymnasium.make("mofql/reach-avoid-v0")`` works once ``mofql`` is imported; in a fresh
interpreter, ``gymnasium.make("mofql:mofql/reach-avoid-v0")`` imports it first (Gymnasium 1.x no
longer loads plugin entry points by itself). ``mo_gymnasium.make`` takes the same ids.
"""

from __future__ import annotations

import gymnasium

from mofql.envs.reach_avoid import ReachAvoidEnv

__all__ = ["REACH_AVOID_ID", "ReachAvoidEnv", "register_envs"]

REACH_AVOID_ID = "mofql/reach-avoid-v0"


def register_envs() -> None:
    """Register the package's environments with Gymnasium (idempotent)."""
    if REACH_AVOID_ID not in gymnasium.registry:
        # The reward is a vector, which Gymnasium's scalar-reward passive checker would flag.
        gymnasium.register(
            id=REACH_AVOID_ID,
            entry_point="mofql.envs.reach_avoid:ReachAvoidEnv",
            disable_env_checker=True,
        )
