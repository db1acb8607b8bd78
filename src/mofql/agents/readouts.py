"""Readouts: how a trained MOFQL agent's front is read out as policies and their returns.

A readout is a function ``readout(agent, env, *, ref, episodes) -> Evaluation``; the config's
``readout`` names one (:data:`mofql.options.MOFQL_OPTIONS`, which also says how "auto"
chooses). :data:`READOUTS` maps each name to its function:

- ``angle``: the paper's global policies, one fuzzy controller per extraction direction
  (Section 4.5), each evaluated by rollouts (:func:`mofql.agents.policy.evaluate_policies`);
- ``tracking``: one episode per vector of the start state's G*, following it
  (:mod:`mofql.agents.tracking`);
- ``monte-carlo``: for noisy transitions, the tracking policies and the angle ones each
  measured by the mean of seeded episodes, the distinct non-dominated ones kept
  (:func:`mofql.agents.tracking.evaluate_monte_carlo`).

To add a readout: write the function (in a module of its own), then :func:`register` it with
a line of documentation, which names it in the options registry too.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import gymnasium as gym

from mofql.agents.policy import Evaluation, TrainedAgent, evaluate_policies
from mofql.agents.tracking import evaluate_monte_carlo, evaluate_tracking
from mofql.options import MOFQL_OPTIONS

#: readout(agent, env, *, ref, episodes) -> Evaluation; ``env`` is never None here.
Readout = Callable[..., Evaluation]


def angle_readout(
    agent: TrainedAgent, env: gym.Env[Any, Any], *, ref: Any = None, episodes: int | None = None
) -> Evaluation:
    """The global policies of the config's extraction directions, evaluated by rollouts."""
    return evaluate_policies(
        env, agent.global_policies(), float(agent.config.gamma), ref=ref, episodes=episodes
    )


def tracking_readout(
    agent: TrainedAgent, env: gym.Env[Any, Any], *, ref: Any = None, episodes: int | None = None
) -> Evaluation:
    """One tracking episode per vector of the start state's G* (``episodes`` is 1: tracking
    applies to deterministic environments with a fixed start)."""
    return evaluate_tracking(agent, env, ref=ref)


#: The readouts by name (the values of the ``readout`` option).
READOUTS: dict[str, Readout] = {
    "angle": angle_readout,
    "tracking": tracking_readout,
    "monte-carlo": evaluate_monte_carlo,  # a readout's signature already
}


def register(name: str, doc: str, readout: Readout) -> None:
    """Add a readout: ``readout`` under ``name`` here and in the options registry, so that a
    config may name it (``MOFQLConfig(readout=name)``; "auto" still chooses among the
    built-in ones)."""
    option = MOFQL_OPTIONS["readout"]
    if name in option.choices:
        raise ValueError(f"readout {name!r} exists already")
    READOUTS[name] = readout
    MOFQL_OPTIONS["readout"] = dataclasses.replace(option, docs={**option.docs, name: doc})


def unregister(name: str) -> None:
    """Remove a readout added by :func:`register`."""
    if name in ("angle", "tracking", "monte-carlo") or name not in READOUTS:
        raise ValueError(f"no added readout {name!r}")
    del READOUTS[name]
    option = MOFQL_OPTIONS["readout"]
    docs = {k: v for k, v in option.docs.items() if k != name}
    MOFQL_OPTIONS["readout"] = dataclasses.replace(option, docs=docs)
