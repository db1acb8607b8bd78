"""Whether the learned Q-vectors stayed inside the returns the environment can give.

With a bounded reward space, every discounted return of objective i lies in
[min(low_i, 0) / (1 - gamma), max(high_i, 0) / (1 - gamma)], and so does every true Q-vector
(the 0 because every set starts as {0} and the targets past a terminal state are 0). The own TD
error (25) moves a vector to a convex combination of itself and a target r + gamma q*, whose q*
blends vectors of that range (the firing strengths sum to 1 and the step phi alpha is at most
1), so it never leaves the range; so do the pairings that move each vector towards a target (all
but the literal one, whose q_i + phi alpha (target - q_k) is no such combination). The blended
TD error (FQL's error (9), per objective) moves each fired rule's vector by the error of the
rules' blended vector, which is no such combination either. A rule's vector is then not a return
on its own (the blend of the fired rules' vectors is the prediction), and it may lie a little
outside the range; where the updates diverge, the values run far past it. A vector farther
outside than the range is wide (:data:`DIVERGED`) is taken for divergence (docs/paper-notes.md,
"Values outside the possible returns").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from mofql._validation import FloatArray
from mofql.agents.spaces import reward_space

__all__ = ["DIVERGED", "ValueCheck", "check_values", "return_range"]


@dataclass(frozen=True)
class ValueCheck:
    """The learned Q-vectors against the range of possible returns.

    Attributes:
        low: the lowest possible discounted return of each objective.
        high: the highest.
        vectors: the Q-vectors in use (every vector of every set).
        outside: how many of them lie outside [low, high] in some objective.
        worst: the largest distance outside, as a multiple of the objective's range width.
    """

    low: FloatArray
    high: FloatArray
    vectors: int
    outside: int
    worst: float

    @property
    def diverged(self) -> bool:
        """Whether some vector lies more than :data:`DIVERGED` range widths outside."""
        return self.worst > DIVERGED

    def to_dict(self) -> dict[str, Any]:
        """The check as summary.json records it."""
        return {"vectors": self.vectors, "outside": self.outside, "worst": self.worst,
                "diverged": self.diverged, "low": self.low.tolist(),
                "high": self.high.tolist()}  # fmt: skip


def return_range(env: gym.Env[Any, Any], gamma: float) -> tuple[FloatArray, FloatArray] | None:
    """The range of possible discounted returns, (low, high) per objective, or None where the
    reward space is not bounded on both sides in every objective or gamma is 1."""
    space = reward_space(env)
    if space is None or not 0.0 <= gamma < 1.0:
        return None
    low = np.asarray(space.low, dtype=np.float64).reshape(-1)
    high = np.asarray(space.high, dtype=np.float64).reshape(-1)
    if not (np.isfinite(low).all() and np.isfinite(high).all()):
        return None
    return np.minimum(low, 0.0) / (1.0 - gamma), np.maximum(high, 0.0) / (1.0 - gamma)


#: A vector counts as outside when it passes the range by more than this share of the
#: range's width (so that rounding at a bound is not counted).
TOLERANCE = 1e-9
#: A vector this many range widths outside means the updates diverged. The blended TD error's
#: own excursions stay well below it where it learns (docs/benchmarks.md has the figures).
DIVERGED = 1.0


def check_values(agent: Any) -> ValueCheck | None:
    """Check every Q-vector of a MOFQL agent's table against :func:`return_range` of its
    environment; None where that range is not known."""
    bounds = return_range(agent.env, float(agent.config.gamma))
    if bounds is None:
        return None
    low, high = bounds
    sets = np.asarray(agent.table.sets, dtype=np.float64)
    counts = np.asarray(agent.table.counts)
    in_use = np.arange(sets.shape[2]) < counts[..., None]
    vectors = sets[in_use]
    width = np.maximum(high - low, np.finfo(np.float64).tiny)
    with np.errstate(invalid="ignore", over="ignore"):
        beyond = np.maximum(low - vectors, vectors - high) / width
    beyond = np.where(np.isnan(beyond), np.inf, beyond)  # a NaN vector is not a return either
    outside = beyond > TOLERANCE
    worst = float(beyond.max()) if beyond.size else 0.0
    return ValueCheck(low, high, len(vectors), int(outside.any(axis=1).sum()),
                      max(worst, 0.0))  # fmt: skip
