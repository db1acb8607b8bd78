"""Composite observations (Dict, Tuple, MultiBinary) as the one vector a rule base takes.

A rule base has one input per observation dimension (:mod:`mofql.agents.spaces`), so an
environment whose observations are a Dict, a Tuple or a MultiBinary array, nested or not, is
seen through :class:`FlatObservation`: its components laid end to end in the space's own order
(a Dict's keys as Gymnasium orders them). Every discrete component becomes one crisp dimension
counting from 0: a Discrete(n, start) its value minus ``start``, a MultiBinary each bit, a
MultiDiscrete each entry minus its start, an integer Box each entry minus its low bound.
A MultiBinary entry is a flag: an environment that writes a count into one (any value but 0
and 1) has it read as the flag "nonzero", with one warning, and
:attr:`FlatObservation.flags_coerced` counts such observations. Any other discrete part
outside its space is refused by name, since it would index past the rules. When
every component is discrete the observation space is a MultiDiscrete (so the grid is crisp,
one rule per state, as for any integer space); a real-valued Box among them makes it a Box of
float64, each discrete dimension spanning [0, n - 1].

Gymnasium's own ``flatten`` writes a Discrete as a one-hot vector, n inputs of which one is
1: as fuzzy inputs that multiplies the rules by 2^n for nothing, hence this flattening.
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mofql._validation import FloatArray

__all__ = ["FlatObservation", "flat_observations"]

_COMPOSITE = (spaces.Dict, spaces.Tuple, spaces.MultiBinary)
#: The MultiBinary components already warned of as holding counts.
_WARNED: set[str] = set()


def _parts(space: gym.Space[Any], where: str) -> list[tuple[float, float, bool]]:
    """(low, high, discrete) of every dimension ``space`` flattens to."""
    if isinstance(space, spaces.Dict):
        return [p for key, sub in space.spaces.items() for p in _parts(sub, f"{where}[{key!r}]")]
    if isinstance(space, spaces.Tuple):
        return [p for i, sub in enumerate(space.spaces) for p in _parts(sub, f"{where}[{i}]")]
    if isinstance(space, spaces.Discrete):
        return [(0.0, float(space.n - 1), True)]
    if isinstance(space, spaces.MultiBinary):
        return [(0.0, 1.0, True)] * int(np.prod(space.shape))
    if isinstance(space, spaces.MultiDiscrete):
        return [(0.0, float(n - 1), True) for n in np.asarray(space.nvec).reshape(-1)]
    if isinstance(space, spaces.Box):
        low = np.asarray(space.low, dtype=np.float64).reshape(-1)
        high = np.asarray(space.high, dtype=np.float64).reshape(-1)
        if np.issubdtype(space.dtype, np.integer):
            return [(0.0, float(h - lo), True) for lo, h in zip(low, high, strict=True)]
        return [(float(lo), float(h), False) for lo, h in zip(low, high, strict=True)]
    raise ValueError(
        f"the observation {where or 'space'} is a {type(space).__name__}, which mofql cannot "
        "read as fuzzy inputs (Box, Discrete, MultiDiscrete, MultiBinary, and Dict or Tuple "
        "of those)"
    )


def _values(space: gym.Space[Any], obs: Any, out: list[float],
            coerced: list[tuple[str, list[Any]]], where: str = "") -> None:  # fmt: skip
    """Append the flat values of ``obs`` to ``out``; add to ``coerced`` (where, values) of each
    MultiBinary part that held something other than 0 and 1 (read as nonzero flags)."""
    if isinstance(space, spaces.Dict):
        for key, sub in space.spaces.items():
            _values(sub, obs[key], out, coerced, f"{where}[{key!r}]")
        return
    if isinstance(space, spaces.Tuple):
        for i, (sub, part) in enumerate(zip(space.spaces, obs, strict=True)):
            _values(sub, part, out, coerced, f"{where}[{i}]")
        return
    if isinstance(space, spaces.MultiBinary):
        bits = np.asarray(obs).reshape(-1)
        if bits.shape[0] != int(np.prod(space.shape)):
            raise ValueError(
                f"the environment's observation{where} has {bits.shape[0]} entries, its "
                f"declared space {space} {int(np.prod(space.shape))}"
            )
        flags = bits != 0
        if np.any(flags != bits):
            coerced.append((where, bits.tolist()))
        out.extend(flags.astype(np.float64).tolist())
        return
    # A discrete part outside its space would index past the rules: refuse it by name.
    discrete = not isinstance(space, spaces.Box) or np.issubdtype(space.dtype, np.integer)
    if discrete and not space.contains(np.asarray(obs, dtype=space.dtype)):
        raise ValueError(
            f"the environment's observation{where} is {np.asarray(obs).tolist()}, outside "
            f"its declared space {space}: the environment breaks its observation space"
        )
    if isinstance(space, spaces.Discrete):
        out.append(float(int(obs) - int(space.start)))
    elif isinstance(space, spaces.MultiDiscrete):
        start = np.asarray(getattr(space, "start", 0)).reshape(-1)
        out.extend((np.asarray(obs).reshape(-1) - start).astype(np.float64).tolist())
    elif isinstance(space, spaces.Box) and np.issubdtype(space.dtype, np.integer):
        low = np.asarray(space.low).reshape(-1)
        out.extend((np.asarray(obs).reshape(-1) - low).astype(np.float64).tolist())
    else:  # a real Box
        out.extend(np.asarray(obs, dtype=np.float64).reshape(-1).tolist())


class FlatObservation(gym.ObservationWrapper[Any, Any, Any]):
    """``env`` with its composite observations as one vector (see the module's docstring).

    Attributes:
        flags_coerced: how many observations had a MultiBinary entry other than 0 and 1,
            read as the flag "nonzero" (the first of each component warned of, once per
            process).
    """

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self._inner_space = env.observation_space
        self.flags_coerced = 0
        parts = _parts(env.observation_space, "")
        if all(discrete for _, _, discrete in parts):
            self.observation_space = spaces.MultiDiscrete([int(h) + 1 for _, h, _ in parts])
        else:
            self.observation_space = spaces.Box(
                np.array([lo for lo, _, _ in parts]), np.array([h for _, h, _ in parts]),
                dtype=np.float64,
            )  # fmt: skip

    def observation(self, observation: Any) -> FloatArray:
        out: list[float] = []
        coerced: list[tuple[str, list[Any]]] = []
        _values(self._inner_space, observation, out, coerced)
        if coerced:
            where, bits = coerced[0]
            if where not in _WARNED:  # once per process and component: copies share it
                _WARNED.add(where)
                warnings.warn(
                    f"the environment's observation{where} = {bits} is not 0 or 1 in a "
                    "MultiBinary space: "
                    "mofql reads each nonzero entry as the flag 1 (summary.json counts such "
                    "observations)",
                    stacklevel=2,
                )
            self.flags_coerced += 1
        values = np.array(out, dtype=np.float64)
        if isinstance(self.observation_space, spaces.MultiDiscrete):
            return values.astype(np.int64)
        return values


def flat_observations(env: gym.Env[Any, Any]) -> gym.Env[Any, Any]:
    """``env`` itself, or, where its observations are composite (a Dict, a Tuple or a
    MultiBinary), ``env`` seen through :class:`FlatObservation`."""
    if isinstance(env.observation_space, _COMPOSITE):
        return FlatObservation(env)
    return env
