"""Command-line specs for the fuzzy partition, the action set and environments.

Partition spec, one item for every observation dimension (``;``-separated), or one item for
all of them:

- ``N``: N evenly spaced triangular functions between the dimension's bounds;
- ``LOW:HIGH:N``: N evenly spaced triangular functions between LOW and HIGH;
- ``crisp``: one crisp set per integer state, for a dimension whose bounds are 0 and n - 1;

or, as the whole spec, ``placed[:RADIUS[:FIRED[:MAX_RULES]]]``: rules placed where the agent
goes (:class:`mofql.fuzzy.placed.Placed`, whose defaults fill what is left out).

Action spec, for a one-value Box action space: ``K`` evenly spaced values between the bounds,
or an explicit list ``V1,V2,...``.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mofql.fuzzy import CrispPartition, Partition, TriangularPartition
from mofql.fuzzy.placed import Placed


def _count(text: str, what: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise ValueError(f"{what}: expected a whole number, got {text!r}") from None
    if n < 1:
        raise ValueError(f"{what}: the count must be >= 1, got {n}")
    return n


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{what}: expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{what}: expected a finite number, got {text!r}")
    return v


def parse_partition(
    spec: str, observation_space: gym.Space[Any]
) -> list[Partition] | Placed | None:
    """Partitions for a one-dimensional Box or MultiDiscrete observation space (a composite
    one as the agent reads it, :mod:`mofql.agents.flatten`) from a spec, or the request for
    placed rules (see the module docstring)."""
    if spec.strip().lower().split(":")[0] == "placed":
        return _placed(spec.strip())
    if isinstance(observation_space, spaces.MultiDiscrete) and observation_space.nvec.ndim == 1:
        start = np.asarray(getattr(observation_space, "start", 0), dtype=np.float64)
        low_bounds = np.broadcast_to(start, observation_space.nvec.shape)
        high_bounds = low_bounds + observation_space.nvec - 1
    elif isinstance(observation_space, spaces.Box) and len(observation_space.shape) == 1:
        low_bounds, high_bounds = observation_space.low, observation_space.high
    else:
        raise ValueError(
            "--partition needs a one-dimensional Box or MultiDiscrete observation space"
        )
    n = len(low_bounds)
    items = [s.strip() for s in spec.split(";")]
    if not spec.strip():
        raise ValueError("--partition is empty")
    if any(not item for item in items):
        raise ValueError(
            f"--partition {spec!r} has an empty item (one per dimension, ';'-separated)"
        )
    if len(items) == 1:
        items = items * n
    if len(items) != n:
        raise ValueError(f"--partition gives {len(items)} items for {n} observation dimensions")
    parts: list[Partition] = []
    for i, item in enumerate(items):
        what = f"--partition dimension {i} ({item!r})"
        low = float(low_bounds[i])
        high = float(high_bounds[i])
        if item.lower() == "crisp":
            if low != 0.0 or not math.isfinite(high) or high != math.floor(high):
                raise ValueError(
                    f"{what}: crisp needs integer bounds 0 to n - 1, got [{low}, {high}]"
                )
            parts.append(CrispPartition(int(high) + 1))
            continue
        fields = item.split(":")
        if len(fields) == 1:
            count = _count(fields[0], what)
            if not (math.isfinite(low) and math.isfinite(high)):
                raise ValueError(f"{what}: the dimension's bounds [{low}, {high}] are not finite; "
                                 "give LOW:HIGH:N")  # fmt: skip
            lo, hi = low, high
        elif len(fields) == 3:
            lo, hi = _number(fields[0], what), _number(fields[1], what)
            count = _count(fields[2], what)
            if count == 1:
                # One set covers the whole line with membership 1: the bounds would do nothing.
                raise ValueError(f"{what}: one set ignores LOW and HIGH; give N >= 2, or N "
                                 "alone for one set")  # fmt: skip
        else:
            raise ValueError(f"{what}: expected N, LOW:HIGH:N or crisp")
        try:
            parts.append(TriangularPartition.from_range(lo, hi, count))
        except ValueError as exc:
            raise ValueError(f"{what}: {exc}") from None
    return parts


def _placed(spec: str) -> Placed:
    fields = spec.split(":")[1:]
    if len(fields) > 3:
        raise ValueError(f"--partition {spec!r}: expected placed[:RADIUS[:FIRED[:MAX_RULES]]]")
    what = f"--partition {spec!r}"
    values: dict[str, Any] = {}
    if fields:
        values["radius"] = _number(fields[0], f"{what} RADIUS")
    if len(fields) > 1:
        values["fired"] = _count(fields[1], f"{what} FIRED")
    if len(fields) > 2:
        values["max_rules"] = _count(fields[2], f"{what} MAX_RULES")
    try:
        return Placed(**values)
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from None


def parse_actions(spec: str, action_space: gym.Space[Any]) -> np.ndarray:
    """The action set for a one-value Box action space from a spec."""
    if not isinstance(action_space, spaces.Box) or int(np.prod(action_space.shape)) != 1:
        raise ValueError("--actions applies to a one-value Box action space only")
    low = float(np.asarray(action_space.low).reshape(-1)[0])
    high = float(np.asarray(action_space.high).reshape(-1)[0])
    items = [s.strip() for s in spec.split(",")]
    if not spec.strip():
        raise ValueError("--actions is empty")
    if any(not item for item in items):
        raise ValueError(f"--actions {spec!r} has an empty item")
    if len(items) == 1:
        try:
            number = float(items[0])
        except ValueError:
            number = math.nan
        if not items[0].isdigit() and math.isfinite(number):
            # One value is read as a count K: a value alone would be a controller of one action.
            raise ValueError(
                f"--actions {spec!r}: one item is the count K of evenly spaced actions, a whole "
                "number >= 2 (or list two or more values, V1,V2,...)"
            )
    if len(items) == 1 and items[0].isdigit():
        count = int(items[0])
        if count < 2:
            raise ValueError(
                f"--actions {spec!r}: a controller needs at least 2 actions (K >= 2, or a list "
                "of two or more values)"
            )
        if not (math.isfinite(low) and math.isfinite(high)):
            raise ValueError(f"--actions {spec!r}: the action bounds [{low}, {high}] are not "
                             "finite; list the values, e.g. 0,10,20")  # fmt: skip
        return np.linspace(low, high, count)
    values = np.array([_number(s, f"--actions value {s!r}") for s in items])
    if len(values) < 2:
        raise ValueError(
            f"--actions {spec!r}: a controller needs at least 2 actions (K >= 2, or a list of "
            "two or more values)"
        )
    repeated = sorted({float(v) for v in values if np.sum(values == v) > 1})
    if repeated:
        raise ValueError(f"--actions {spec!r} repeats {', '.join(f'{v:g}' for v in repeated)}")
    outside = values[(values < low) | (values > high)]
    if len(outside):
        raise ValueError(
            f"--actions value {outside[0]:g} lies outside the action bounds [{low}, {high}]"
        )
    return values
