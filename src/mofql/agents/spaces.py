"""From Gymnasium spaces to a fuzzy rule base and a discrete action set (Section 3.1)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mofql._validation import FloatArray
from mofql.agents.ranges import bounds_with_ranges
from mofql.fuzzy import CrispPartition, Partition, RuleBase, TriangularPartition
from mofql.fuzzy.placed import Placed
from mofql.fuzzy.rulebases import RuleBaseKind
from mofql.options import ArgumentNeededError

# How the Python API takes what a refusal asks for (the command line says it its own way).
PARTITIONS = "partitions=..."
ACTIONS = "the action set explicitly (actions=...)"

#: The most states an integer observation space may have to get crisp partitions by default:
#: each state is a rule, numbered by an int64 (a large table is sparse, its rows allocated as
#: states are visited: :func:`mofql.agents.qtables.auto_layout`).
CRISP_MAX_RULES = 2**62
#: The most values all its dimensions may have together (each value is a crisp set, kept).
CRISP_MAX_VALUES = 1_000_000


#: The most rules of a default grid of triangles: beyond, an observation gets rules placed where
#: the agent goes (:mod:`mofql.fuzzy.placed`), whose firing is bounded (docs/paper-notes.md).
PLACED_BEYOND = 10_000


def placed_by_default(grid: RuleBase) -> bool:
    """Whether a default grid is too large: more than :data:`PLACED_BEYOND` rules, some input
    continuous (a table of crisp states stays a table, sparse where it is large)."""
    continuous = any(isinstance(p, TriangularPartition) for p in grid.partitions)
    return continuous and grid.n_rules > PLACED_BEYOND


def crisp_sizes(space: gym.Space[Any]) -> list[int] | None:
    """The number of values per dimension of an integer space whose values are 0 to n - 1
    (MultiDiscrete, or a one-dimensional integer Box with low 0), else None."""
    if isinstance(space, spaces.MultiDiscrete):
        if space.nvec.ndim != 1 or np.any(getattr(space, "start", 0) != 0):
            return None
        return [int(n) for n in space.nvec]
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        return None
    if not np.issubdtype(space.dtype, np.integer):
        return None
    # An integer Box's bounds are finite, and Gymnasium keeps high >= low.
    if np.any(space.low != 0):
        return None
    return [int(h) + 1 for h in space.high]


def agent_rule_base(
    observation_space: gym.Space[Any],
    n_memberships: int,
    partitions: Sequence[Partition] | RuleBase | RuleBaseKind | Placed | None,
    ranges: Mapping[int, Sequence[float]] | None = None,
) -> RuleBaseKind:
    """An agent's rule base: a given rule base kind (checked to have one input per observation
    dimension); rules placed where the agent goes over the space's ranges, where ``partitions``
    is a :class:`~mofql.fuzzy.placed.Placed` request, or where none is given and the grid of
    triangles would have more than :data:`PLACED_BEYOND` rules; else :func:`build_rule_base` of
    the space, the partitions and the ranges."""
    if isinstance(partitions, Placed):
        # The grid of two triangles per input gives the ranges (bounds, or the ones found).
        return partitions.over(build_rule_base(observation_space, 2, None, ranges))
    if not isinstance(partitions, RuleBaseKind):
        grid = build_rule_base(observation_space, n_memberships, partitions, ranges)
        if partitions is None and placed_by_default(grid):
            return Placed().over(grid)
        return grid
    n_obs = (
        1
        if isinstance(observation_space, spaces.Discrete)
        else int(np.prod(observation_space.shape or (1,)))
    )
    if partitions.n_inputs != n_obs:
        raise ValueError(f"the rule base has {partitions.n_inputs} inputs, the observation {n_obs}")
    return partitions


def build_rule_base(
    observation_space: gym.Space[Any],
    n_memberships: int,
    partitions: Sequence[Partition] | None = None,
    ranges: Mapping[int, Sequence[float]] | None = None,
) -> RuleBase:
    """The rule base for an observation space.

    A Discrete space gets the crisp partition (one rule per state). So do a MultiDiscrete space
    and an integer Box whose values are 0 to n - 1 in each dimension, one crisp partition per
    dimension, when they have at most :data:`CRISP_MAX_RULES` states in all and
    :data:`CRISP_MAX_VALUES` values over the dimensions (a grid world: the triangles'
    interpolation between cells would only blur it). Any other Box gets
    ``n_memberships`` evenly spaced triangular functions per dimension, from its low to its high
    bound, or over ``ranges[i]`` (``[low, high]``) for a dimension i with an infinite bound
    (:mod:`mofql.agents.ranges` finds them). Given ``partitions`` (one per observation
    dimension) are used as they are.
    """
    if isinstance(observation_space, spaces.Discrete):
        if partitions is not None:
            raise ValueError("a Discrete observation space takes no partitions (it is crisp)")
        if int(observation_space.start) != 0:
            raise ValueError("a Discrete observation space must start at 0")
        return RuleBase([CrispPartition(int(observation_space.n))])
    sizes = crisp_sizes(observation_space)
    if (
        partitions is None
        and sizes is not None
        and math.prod(sizes) <= CRISP_MAX_RULES
        and sum(sizes) <= CRISP_MAX_VALUES
    ):
        return RuleBase([CrispPartition(n) for n in sizes])
    if isinstance(observation_space, spaces.MultiDiscrete):
        if partitions is not None:
            return RuleBase(_checked(partitions, len(observation_space.nvec)))
        if sizes is None:
            raise ArgumentNeededError(
                "partitions", "partitions",
                "the MultiDiscrete observation space is not one row of dimensions counting from "
                f"0 (nvec {observation_space.nvec.tolist()}, start "
                f"{observation_space.start.tolist()}): give {{arg}}", PARTITIONS,
            )  # fmt: skip
        raise ArgumentNeededError(
            "partitions", "partitions",
            f"the MultiDiscrete observation space has {math.prod(sizes):,} states in "
            f"{sum(sizes):,} values, more than the {CRISP_MAX_RULES:,} crisp rules or "
            f"{CRISP_MAX_VALUES:,} values made by default: give {{arg}}", PARTITIONS,
        )  # fmt: skip
    if not isinstance(observation_space, spaces.Box):
        kind = type(observation_space).__name__
        raise ValueError(
            f"the observation space must be a Box, Discrete or MultiDiscrete, got {kind}"
        )
    if len(observation_space.shape) != 1:
        raise ValueError(
            f"the observation Box must be one-dimensional, got shape {observation_space.shape}"
        )
    n_inputs = observation_space.shape[0]
    if partitions is not None:
        return RuleBase(_checked(partitions, n_inputs))
    built: list[Partition] = []
    lows, highs = bounds_with_ranges(observation_space.low, observation_space.high, ranges)
    for i in range(n_inputs):
        low, high = float(lows[i]), float(highs[i])
        if not (math.isfinite(low) and math.isfinite(high)):
            raise ArgumentNeededError(
                "partitions", "range",
                f"observation dimension {i} has an infinite bound ({low}, {high}): give its "
                "membership centres explicitly ({arg})", PARTITIONS,
            )  # fmt: skip
        if n_memberships >= 2 and not high > low:
            raise ValueError(f"observation dimension {i} has an empty range [{low}, {high}]")
        built.append(TriangularPartition.from_range(low, high, n_memberships))
    return RuleBase(built)


def _checked(partitions: Sequence[Partition], n_inputs: int) -> list[Partition]:
    parts = list(partitions)
    if len(parts) != n_inputs:
        raise ValueError(f"got {len(parts)} partitions for an observation of {n_inputs} dimensions")
    return parts


#: The most values of a Box action that get a default grid (3 per value, 81 actions).
MAX_GRID_ACTION_VALUES = 4


def build_actions(
    action_space: gym.Space[Any],
    n_actions: int,
    actions: Any = None,
    ranges: Mapping[int, Sequence[float]] | None = None,
) -> tuple[FloatArray, bool]:
    """The discrete action set A and whether the space is Discrete.

    Returns:
        (values, discrete): values of shape (|A|, d). A Box action space of one value gets
        ``n_actions`` evenly spaced values from low to high; of d values, up to
        :data:`MAX_GRID_ACTION_VALUES`, the 3^d combinations of each value's low bound, middle
        and high bound; or the given ``actions`` (each within the bounds). A value with an
        infinite bound takes ``ranges[i]`` (``[low, high]``) as its bounds where given
        (:mod:`mofql.agents.ranges` finds them). A Discrete space's actions are its indices,
        combined by vote.
    """
    if isinstance(action_space, spaces.Discrete):
        if actions is not None:
            raise ValueError("a Discrete action space takes no action values")
        return np.arange(int(action_space.n), dtype=np.float64).reshape(-1, 1), True
    if not isinstance(action_space, spaces.Box):
        raise ValueError(
            f"the action space must be a Box or Discrete, got {type(action_space).__name__}"
        )
    d = int(np.prod(action_space.shape))
    low = np.asarray(action_space.low, dtype=np.float64).reshape(-1)
    high = np.asarray(action_space.high, dtype=np.float64).reshape(-1)
    if actions is not None:
        values = np.asarray(actions, dtype=np.float64)
        if values.ndim == 1 and d == 1:
            values = values.reshape(-1, 1)
        if values.ndim != 2 or values.shape[1] != d or values.shape[0] < 1:
            raise ValueError(
                f"actions must have shape (n, {d}) (or (n,) for a one-value action), "
                f"got {values.shape}"
            )
        if not np.all(np.isfinite(values)):
            raise ValueError("actions must be finite")
        if np.any(values < low) or np.any(values > high):
            raise ValueError(f"actions must lie within the action space bounds [{low}, {high}]")
        return np.ascontiguousarray(values), False
    if d > MAX_GRID_ACTION_VALUES:
        raise ArgumentNeededError(
            "actions", "set",
            f"the action Box has {d} values: give {{arg}}; a grid of values is made only for "
            f"up to {MAX_GRID_ACTION_VALUES} (3^{MAX_GRID_ACTION_VALUES} actions)", ACTIONS,
        )  # fmt: skip
    low, high = bounds_with_ranges(low, high, ranges)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ArgumentNeededError(
            "actions", "values", "the action Box has an infinite bound: give {arg}", ACTIONS
        )
    if d == 1:
        return np.linspace(low[0], high[0], n_actions).reshape(-1, 1), False
    # Several values: each at its low bound, middle and high bound, every combination (the
    # first value varying slowest); n_actions per value would multiply to n_actions^d.
    axes = [np.linspace(lo, hi, 3) for lo, hi in zip(low, high, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
    return np.ascontiguousarray(grid), False


def reward_space(env: gym.Env[Any, Any]) -> Any:
    """The env's ``reward_space`` (MO-Gymnasium), or None if it declares none.

    The outermost wrapper that declares one wins (Gymnasium's lookup, which ends at the base
    environment), so a wrapper that adds or drops objectives is respected.
    """
    try:
        return env.get_wrapper_attr("reward_space")
    except AttributeError:
        return None


def reward_dimension(env: gym.Env[Any, Any]) -> int:
    """The number of objectives: the length of the env's :func:`reward_space`."""
    space = reward_space(env)
    if space is None or len(getattr(space, "shape", ()) or ()) != 1:
        raise ValueError(
            "the environment has no one-dimensional reward_space: a multi-objective environment "
            "(MO-Gymnasium's contract) is needed"
        )
    return int(space.shape[0])


def observation_vector(obs: Any, size: int) -> FloatArray:
    """An observation as a float64 vector of ``size`` finite entries."""
    arr = np.asarray(obs, dtype=np.float64).reshape(-1)
    if arr.shape[0] != size:
        raise ValueError(f"expected an observation of {size} values, got {arr.shape[0]}")
    if not all_finite(arr):
        raise ValueError(f"the environment returned a non-finite observation {arr.tolist()}")
    return arr


def reward_vector(reward: Any) -> FloatArray:
    """A reward as a float64 vector of finite entries (a NaN would spread through the Q-sets
    the update touches, silently)."""
    arr = np.asarray(reward, dtype=np.float64).reshape(-1)
    if not all_finite(arr):
        raise ValueError(f"the environment returned a non-finite reward {arr.tolist()}")
    return arr


def all_finite(arr: FloatArray) -> bool:
    """Whether every entry of a short vector is finite (a fifth of np.isfinite's time on the
    few values of an observation or a reward: this runs twice per step)."""
    return all(map(math.isfinite, arr.tolist()))


def env_action(values: FloatArray, action_space: gym.Space[Any], discrete: bool) -> Any:
    """The controller output as the environment expects it."""
    if discrete:
        return int(values[0])
    box = cast(spaces.Box, action_space)
    return values.astype(box.dtype).reshape(box.shape)
