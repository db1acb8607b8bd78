"""Ranges of unbounded Box spaces, found by trying the environment.

A Box dimension with an infinite bound gives no interval to lay membership functions or action
values over. Where the caller gives none (partitions, actions), mofql tries the environment on
copies of it (the caller's environment is not touched), at a small stated cost, and the run's
record says what was found and how (:class:`FoundRanges`, summary.json's ``ranges_found``):

- **An action dimension** ends where the environment stops responding to it. From a few states
  (resets under :data:`PROBE_SEEDS`, then :data:`PROBE_STATE_STEPS` random steps from each),
  values at doubling distances from the finite bound (from 0 where both are infinite, each
  side on its own) are tried on copies of the environment brought to that state by replaying
  its reset and actions, so that every copy draws the same random numbers: the first value
  from which on every larger one gives the same step (observation, reward, ends) is where the
  environment clips it. Bisection then narrows it to 1/:data:`BISECTIONS` of its last
  doubling. The range ends at the largest such value over the states; an environment that
  responds to every value tried (up to 2^:data:`MAX_DOUBLING` from the bound), or to none, has
  no range found, and the caller must give the actions.
- **An observation dimension** spans the values it takes over :data:`PROBE_RANGE_STEPS`
  steps of actions drawn uniformly from the agent's action set, episode after episode; a finite
  bound is kept. Values beyond the range fire its end membership (the shoulders), so a
  state that random actions never reached is read as the nearest one they did.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mofql._validation import FloatArray

#: Resets the states are taken from, one episode each.
PROBE_SEEDS = tuple(range(8))
#: States tried per reset: the start and the states after this many random steps less one.
PROBE_STATE_STEPS = 4
#: Values tried at 2^k from the bound, k from -MIN_DOUBLING to MAX_DOUBLING.
MIN_DOUBLING = 10
MAX_DOUBLING = 20
#: The saturation found by doubling is narrowed to 1/BISECTIONS of its last doubling.
BISECTIONS = 64
#: Random steps whose observations give an unbounded observation dimension its range.
PROBE_RANGE_STEPS = 2000


@dataclass
class FoundRanges:
    """What trying the environment gave: per unbounded dimension ``[low, high]``, by index."""

    observation: dict[int, list[float]] = field(default_factory=dict)
    action: dict[int, list[float]] = field(default_factory=dict)
    #: The time trying took.
    seconds: float = 0.0

    def record(self) -> dict[str, Any]:
        """JSON-ready: the ranges, how each kind was found and the seconds it took (empty where
        nothing was tried)."""
        out: dict[str, Any] = {"seconds": self.seconds} if self.action or self.observation else {}
        if self.action:
            out["action"] = {
                "ranges": {str(k): v for k, v in self.action.items()},
                "how": "where larger values stop changing the step, tried on copies of the "
                "environment from the states of a few seeded resets",
            }
        if self.observation:
            out["observation"] = {
                "ranges": {str(k): v for k, v in self.observation.items()},
                "how": f"the values taken over {PROBE_RANGE_STEPS} steps of uniform random "
                "actions (a finite bound kept)",
            }
        return out


def unbounded_dimensions(space: gym.Space[Any]) -> list[int]:
    """The values of a Box (flattened) with an infinite bound (none for other spaces)."""
    if not isinstance(space, spaces.Box):
        return []
    low = np.asarray(space.low, dtype=np.float64).reshape(-1)
    high = np.asarray(space.high, dtype=np.float64).reshape(-1)
    return [i for i in range(low.size) if not (np.isfinite(low[i]) and np.isfinite(high[i]))]


def bounds_with_ranges(
    low: Any, high: Any, found: Mapping[int, Sequence[float]] | None
) -> tuple[FloatArray, FloatArray]:
    """Copies of the bounds ``low`` and ``high`` (flattened), with ``found[i]`` (``[low, high]``)
    in place of dimension i's where either of its bounds is infinite."""
    lo = np.array(low, dtype=np.float64).reshape(-1)
    hi = np.array(high, dtype=np.float64).reshape(-1)
    for i, (a, b) in (found or {}).items():
        if not (np.isfinite(lo[i]) and np.isfinite(hi[i])):
            lo[i], hi[i] = a, b
    return lo, hi


def _outcome(result: tuple[Any, ...]) -> tuple[bytes, ...]:
    obs, reward, terminated, truncated = result[:4]
    return (np.asarray(obs, dtype=np.float64).tobytes(),
            np.asarray(reward, dtype=np.float64).tobytes(), bytes([bool(terminated)]),
            bytes([bool(truncated)]))  # fmt: skip


@dataclass(frozen=True)
class _State:
    """A state of the environment, as a seeded reset and the actions taken since (copies of
    some environments are made from their constructor's arguments, not their state, so a
    state is reached again by replaying; the random stream replays with it)."""

    env: Any
    seed: int
    actions: tuple[Any, ...] = ()

    def step(self, action: Any) -> Any:
        trial = copy.deepcopy(self.env)
        trial.reset(seed=self.seed)
        for a in self.actions:
            trial.step(a)
        return trial.step(action)

    def then(self, action: Any) -> _State:
        return _State(self.env, self.seed, (*self.actions, action))


def _saturation(
    state: _State, act: Callable[[float], Any], base: float, sign: float
) -> float | None:
    """The value from which on larger ones (away from ``base`` in the direction ``sign``) give
    ``state`` the same step, or None where every value tried changes it. ``act(v)`` is the
    action with the dimension at ``v``."""

    def outcome(distance: float) -> tuple[bytes, ...]:
        return _outcome(state.step(act(base + sign * distance)))

    distances = [2.0**k for k in range(-MIN_DOUBLING, MAX_DOUBLING + 1)]
    outcomes = [outcome(d) for d in distances]
    last = len(distances) - 1
    first_same = last
    while first_same > 0 and outcomes[first_same - 1] == outcomes[last]:
        first_same -= 1
    if first_same == last:
        return None  # the largest value still changes the step
    if first_same == 0:
        return base  # the step ignores the value here
    lo, hi = distances[first_same - 1], distances[first_same]
    width = (hi - lo) / BISECTIONS
    while hi - lo > width:
        mid = 0.5 * (lo + hi)
        if outcome(mid) == outcomes[last]:
            hi = mid
        else:
            lo = mid
    return base + sign * hi


def _probe_states(env: gym.Env[Any, Any], draw: Callable[[], Any]) -> Any:
    """The states tried: each seeded reset, then the states after random steps (``draw()``
    gives the action), an episode's end ending its run."""
    for seed in PROBE_SEEDS:
        state = _State(env, seed)
        for _ in range(PROBE_STATE_STEPS):
            yield state
            action = draw()
            if any(state.step(action)[2:4]):
                break
            state = state.then(action)


def find_action_ranges(env: gym.Env[Any, Any]) -> dict[int, list[float]] | None:
    """``[low, high]`` of each unbounded action dimension of ``env`` (none: an empty dict), or
    None where one of them has none to be found (the environment responds to every value)."""
    space: Any = env.action_space  # a Box wherever it has unbounded dimensions
    dims = unbounded_dimensions(space)
    if not dims:
        return {}
    low = np.asarray(space.low, dtype=np.float64).reshape(-1)
    high = np.asarray(space.high, dtype=np.float64).reshape(-1)
    # The other dimensions sit at their middle, or a finite bound, or 0, while one is tried.
    rest = np.array([0.5 * (lo + hi) if np.isfinite(lo) and np.isfinite(hi)
                     else lo if np.isfinite(lo) else hi if np.isfinite(hi) else 0.0
                     for lo, hi in zip(low, high, strict=True)])  # fmt: skip
    sides = {
        i: [s for s, b in ((-1.0, low[i]), (1.0, high[i])) if not np.isfinite(b)] for i in dims
    }
    # Each unbounded side is searched from the finite bound across from it, or from 0; the
    # range starts there (nothing found yet) and grows to each state's clipping point.
    bases = {(i, sign): float(b) if np.isfinite(b := high[i] if sign < 0 else low[i]) else 0.0
             for i in dims for sign in sides[i]}  # fmt: skip
    found = {i: [float(low[i]), float(high[i])] for i in dims}
    for (i, sign), base in bases.items():
        found[i][0 if sign < 0 else 1] = base
    rng = np.random.default_rng(PROBE_SEEDS[0])

    def action(i: int, value: float) -> Any:
        a = rest.copy()
        a[i] = value
        return a.astype(space.dtype).reshape(space.shape)

    def draw() -> Any:
        # A random action within the ranges found so far (every state tried before a draw
        # has given each unbounded side its end).
        a = rest.copy()
        for i in dims:
            a[i] = rng.uniform(found[i][0], found[i][1])
        return a.astype(space.dtype).reshape(space.shape)

    for state in _probe_states(env, draw):
        for (i, sign), base in bases.items():
            end = _saturation(state, functools.partial(action, i), base, sign)
            if end is None:
                return None
            side = 0 if sign < 0 else 1
            found[i][side] = (min if sign < 0 else max)(found[i][side], end)
    for (i, sign), base in bases.items():
        if found[i][0 if sign < 0 else 1] == base:  # never responded: no range to lay values over
            return None
    return found


def find_observation_ranges(
    env: gym.Env[Any, Any], act: Callable[[np.random.Generator], Any]
) -> dict[int, list[float]]:
    """``[low, high]`` of each unbounded observation dimension of ``env`` (a one-dimensional Box;
    an empty dict where none is unbounded): the values taken over :data:`PROBE_RANGE_STEPS`
    steps of ``act(rng)`` actions, a finite bound kept, an empty span widened by 1 each way."""
    space: Any = env.observation_space
    dims = unbounded_dimensions(space)
    if not dims or len(space.shape) != 1:  # the rule base refuses other shapes
        return {}
    low = np.asarray(space.low, dtype=np.float64)
    high = np.asarray(space.high, dtype=np.float64)
    rng = np.random.default_rng(PROBE_SEEDS[0])
    seen: list[FloatArray] = []
    trial = copy.deepcopy(env)
    steps = episode = 0
    while steps < PROBE_RANGE_STEPS:
        obs, _ = trial.reset(seed=episode)
        episode += 1
        seen.append(np.asarray(obs, dtype=np.float64).reshape(-1))
        while steps < PROBE_RANGE_STEPS:
            obs, _, terminated, truncated, _ = trial.step(act(rng))
            steps += 1
            seen.append(np.asarray(obs, dtype=np.float64).reshape(-1))
            if terminated or truncated:
                break
    values = np.vstack(seen)
    out = {}
    for i in dims:
        column = values[:, i]
        if not np.all(np.isfinite(column)):
            raise ValueError(f"observation dimension {i} took a non-finite value while tried")
        lo = float(low[i]) if np.isfinite(low[i]) else float(column.min())
        hi = float(high[i]) if np.isfinite(high[i]) else float(column.max())
        if not hi > lo:  # one value seen: widened on its unbounded side(s)
            lo -= 0.0 if np.isfinite(low[i]) else 1.0
            hi += 0.0 if np.isfinite(high[i]) else 1.0
        out[i] = [lo, hi]
    return out
