"""A config with every "auto" option resolved for an environment (:mod:`mofql.options`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from mofql.agents.config import MOFQLConfig
from mofql.agents.environment import has_fixed_start, is_deterministic
from mofql.agents.qtables import auto_k_max
from mofql.agents.spaces import reward_dimension
from mofql.options import AUTO, MOFQL_OPTIONS, EnvFacts, OptionError


def env_facts(env: gym.Env[Any, Any], *, crisp: bool = False, placed: bool = False) -> EnvFacts:
    """What "auto" options resolve from: ``env``'s declared properties and objectives, and
    whether the rule base is a crisp table (``crisp``) or of rules placed where the agent goes
    (``placed``)."""
    return EnvFacts(
        deterministic=is_deterministic(env),
        fixed_start=has_fixed_start(env),
        n_objectives=reward_dimension(env),
        crisp=crisp,
        placed=placed,
    )


def resolve(
    config: MOFQLConfig,
    env: gym.Env[Any, Any],
    recorded: Mapping[str, Any] | None = None,
    *,
    crisp: bool = False,
    placed: bool = False,
) -> MOFQLConfig:
    """``config`` with each "auto" option replaced by its value for ``env`` (and a rule base
    that is a crisp table where ``crisp``, of placed rules where ``placed``; K_max "auto" is
    :func:`~mofql.agents.qtables.auto_k_max`, by the number of objectives on a fuzzy table,
    where the sets start if they grow, :func:`sets_grow`), and the options ``env`` cannot
    take refused (:class:`~mofql.options.OptionError` naming the field): rank pairing beyond two
    objectives, the tracking readout without a fixed start and deterministic transitions.

    ``recorded`` (what a saved model records, :func:`resolution`) gives the options' values
    instead: a loaded agent keeps the choices it was trained with, whatever a new look at the
    environment would say. A recorded value that is not a choice of its option, is "auto", or
    differs from an option the config fixes is refused.
    """
    values: dict[str, Any] = {name: str(getattr(config, name)) for name in MOFQL_OPTIONS}
    if recorded is not None:
        for name, option in MOFQL_OPTIONS.items():
            value = recorded.get(name, values[name])
            option.check(value)
            if value == AUTO or values[name] not in (AUTO, value):
                raise ValueError(
                    f"the recorded {name} {value!r} does not resolve the config's {values[name]!r}"
                )
            values[name] = value
        k_max = recorded.get("K_max", config.K_max)
        if k_max == AUTO or config.K_max not in (AUTO, k_max):
            raise ValueError(f"the recorded K_max {k_max!r} does not resolve the config's "
                             f"{config.K_max!r}")  # fmt: skip
        facts = None
    else:
        facts = env_facts(env, crisp=crisp, placed=placed)
        for name, option in MOFQL_OPTIONS.items():
            values[name] = option.resolve(values[name], facts, values)
        k_max = config.K_max if config.K_max != AUTO else auto_k_max(facts.n_objectives, crisp)
    n_objectives = reward_dimension(env) if facts is None else facts.n_objectives
    if values["pairing"] == "rank" and n_objectives != 2:
        raise OptionError(
            "pairing",
            "pairing 'rank' orders the vectors along a two-objective front; the "
            f"environment has {n_objectives} objectives: use pairing 'matched'",
        )
    if (
        facts is not None
        and values["readout"] == "tracking"
        and not (facts.fixed_start and facts.deterministic)
    ):
        raise OptionError(
            "readout",
            "readout 'tracking' needs an environment with a fixed start and deterministic "
            f"transitions (see mofql.agents.environment); use readout 'angle' or '{AUTO}'",
        )
    if facts is not None and values["readout"] == "monte-carlo" and not facts.fixed_start:
        raise OptionError(
            "readout",
            "readout 'monte-carlo' tracks the vectors of the start state's G* and needs an "
            "environment with a fixed start (see mofql.agents.environment); use readout "
            f"'angle' or '{AUTO}'",
        )
    return dataclasses.replace(config, K_max=k_max, **values)


def sets_grow(
    config: MOFQLConfig,
    env: gym.Env[Any, Any],
    recorded: Mapping[str, Any] | None = None,
    *,
    crisp: bool = False,
) -> bool:
    """Whether the sets widen as they fill (K_max doubling from where :func:`resolve` starts
    it, :func:`~mofql.agents.qtables.widened_k_max`): where K_max is "auto" and the sets are
    exact, a crisp table (``crisp``) with deterministic transitions, so that they keep every
    non-dominated vector; or as ``recorded`` (:func:`resolution`) says."""
    if config.K_max != AUTO:
        return False
    if recorded is not None:
        grows = recorded.get("K_max_grows", False)  # models before growing sets: fixed
        if not isinstance(grows, bool):
            raise ValueError(f"the recorded K_max_grows must be true or false, got {grows!r}")
        return grows
    return crisp and is_deterministic(env)


def resolution(resolved: MOFQLConfig, grows: bool = False) -> dict[str, Any]:
    """What a model records of its resolved config: the value of every option, K_max (as far
    as it has grown) and whether it grows."""
    return {**{name: str(getattr(resolved, name)) for name in MOFQL_OPTIONS},
            "K_max": int(resolved.K_max), "K_max_grows": bool(grows)}  # fmt: skip
