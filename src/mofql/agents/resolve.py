"""A config with every "auto" option resolved for an environment (:mod:`mofql.options`)."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym

from mofql.agents.config import MOFQLConfig
from mofql.agents.environment import has_fixed_start, is_deterministic
from mofql.agents.spaces import reward_dimension
from mofql.options import AUTO, MOFQL_OPTIONS, EnvFacts, OptionError


def env_facts(env: gym.Env[Any, Any]) -> EnvFacts:
    """What "auto" options resolve from: ``env``'s declared properties and objectives."""
    return EnvFacts(
        deterministic=is_deterministic(env),
        fixed_start=has_fixed_start(env),
        n_objectives=reward_dimension(env),
    )


def resolve(config: MOFQLConfig, env: gym.Env[Any, Any]) -> MOFQLConfig:
    """``config`` with each "auto" option replaced by its value for ``env``, and the options
    ``env`` cannot take refused (:class:`~mofql.options.OptionError` naming the field): rank
    pairing beyond two objectives, the tracking readout without a fixed start and
    deterministic transitions."""
    facts = env_facts(env)
    values: dict[str, Any] = {name: str(getattr(config, name)) for name in MOFQL_OPTIONS}
    for name, option in MOFQL_OPTIONS.items():
        values[name] = option.resolve(values[name], facts, values)
    if values["pairing"] == "rank" and facts.n_objectives != 2:
        raise OptionError(
            "pairing",
            "pairing 'rank' orders the vectors along a two-objective front; the "
            f"environment has {facts.n_objectives} objectives: use pairing 'matched'",
        )
    if values["readout"] == "tracking" and not (facts.fixed_start and facts.deterministic):
        raise OptionError(
            "readout",
            "readout 'tracking' needs an environment with a fixed start and deterministic "
            f"transitions (see mofql.agents.environment); use readout 'angle' or '{AUTO}'",
        )
    return dataclasses.replace(config, **values)
