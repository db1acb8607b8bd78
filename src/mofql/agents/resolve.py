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


def env_facts(env: gym.Env[Any, Any], *, crisp: bool = False) -> EnvFacts:
    """What "auto" options resolve from: ``env``'s declared properties and objectives, and
    whether the rule base is a crisp table (``crisp``)."""
    return EnvFacts(
        deterministic=is_deterministic(env),
        fixed_start=has_fixed_start(env),
        n_objectives=reward_dimension(env),
        crisp=crisp,
    )


def resolve(
    config: MOFQLConfig,
    env: gym.Env[Any, Any],
    recorded: Mapping[str, Any] | None = None,
    *,
    crisp: bool = False,
    table: tuple[int, int] | None = None,
) -> MOFQLConfig:
    """``config`` with each "auto" option replaced by its value for ``env`` (and a rule base
    that is a crisp table where ``crisp``; ``table`` is its (rules, actions), which K_max
    "auto" sizes the sets by, :func:`~mofql.agents.qtables.auto_k_max`), and the options
    ``env`` cannot take refused (:class:`~mofql.options.OptionError` naming the field): rank
    pairing beyond two objectives, the tracking readout without a fixed start and
    deterministic transitions.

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
        facts = env_facts(env, crisp=crisp)
        for name, option in MOFQL_OPTIONS.items():
            values[name] = option.resolve(values[name], facts, values)
        k_max = config.K_max
        exact = crisp and facts.deterministic
        if k_max == AUTO:
            if exact and table is None:  # exact sets are sized by the table they fill
                raise ValueError("resolve needs table=(rules, actions) to size K_max 'auto' "
                                 "on a crisp table")  # fmt: skip
            k_max = auto_k_max(*(table or (1, 1)), facts.n_objectives, exact)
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
    return dataclasses.replace(config, K_max=k_max, **values)


def resolution(resolved: MOFQLConfig) -> dict[str, Any]:
    """What a model records of its resolved config: the value of every option, and K_max."""
    return {**{name: str(getattr(resolved, name)) for name in MOFQL_OPTIONS},
            "K_max": int(resolved.K_max)}  # fmt: skip
