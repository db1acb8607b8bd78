"""Rules placed where the agent goes: a rule base whose cost does not grow with the inputs.

The grid of :class:`~mofql.fuzzy.RuleBase` has K^n rules and fires 2^n of them at every state,
which stops being usable at about five continuous inputs. This kind, ``placed``, keeps a pool
of rules whose centres are states the agent has met, as evolving Takagi-Sugeno systems do
(docs/paper-notes.md, "Rules placed where the agent goes", says what was chosen and why):

- inputs are read in units of their ranges, u_i = (x_i - low_i) / (high_i - low_i), and the
  distance between two states is the root mean square of the differences,
  d(u, c) = sqrt(mean_i (u_i - c_i)^2), so that one ``radius`` means the same at any number of
  inputs;
- while the agent learns, a state farther than ``radius`` from every rule becomes the centre
  of a new rule (until the pool of ``max_rules`` is full); the pool starts with one rule at
  the middle of the ranges, so that every state fires at least one rule;
- a state fires its ``fired`` nearest rules (fewer while fewer are placed), with the strengths
  of Gaussian memberships of width ``radius``, exp(-d^2 / (2 radius^2)), normalised to sum 1
  as in (3). The nearest ties go to the lower rule number.

Rule l is row l of the Q-table (a rule placed later starts from the initial set, as any rule
not yet visited does). Reading a policy, tracking or evaluating places no rule: only the
episodes of ``learn()`` do (:meth:`PlacedRules.placing`).
"""

from __future__ import annotations

import contextlib
import math
from collections import namedtuple
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from mofql._validation import FloatArray, IntArray
from mofql.fuzzy import CrispPartition, RuleBase, TriangularPartition
from mofql.fuzzy.rulebases import RULE_BASE_KINDS, compiled_firing

__all__ = [
    "DEFAULT_FIRED",
    "DEFAULT_MAX_RULES",
    "DEFAULT_RADIUS",
    "MAX_RULES",
    "Placed",
    "PlacedRules",
]

#: The defaults of :class:`Placed` (docs/paper-notes.md says how they were chosen).
DEFAULT_RADIUS = 0.1
DEFAULT_FIRED = 4
DEFAULT_MAX_RULES = 10_000
#: The largest pool asked for (its table, a row of sets per rule, is checked against memory too).
MAX_RULES = 100_000_000

#: The compiled description: the inputs' ``low`` and ``scale`` (1 / (high - low)), the pool of
#: ``centres`` (max_rules x inputs, in range units) and how many are placed (``count``, one
#: entry), ``radius2`` (radius squared), ``spread`` (1 / (2 radius^2)), ``fired``, ``placing``
#: (one entry, 1 while learning places rules) and ``u`` (scratch for the state in range units).
PlacedGrid = namedtuple(
    "PlacedGrid",
    ["low", "scale", "centres", "count", "radius2", "spread", "fired", "placing", "u"],
)


@compiled_firing(PlacedGrid)
@njit(cache=True, error_model="numpy")
def fire_placed(grid, x, index, strength):  # type: ignore[no-untyped-def]
    """The ``fired`` nearest rules of ``x`` and their normalised Gaussian strengths, nearest
    first; a new rule at ``x`` first where placing is on, the pool has room and no rule is
    within the radius. Returns how many rules fired."""
    centres = grid.centres
    n_inputs = centres.shape[1]
    u = grid.u
    for i in range(n_inputs):
        u[i] = (x[i] - grid.low[i]) * grid.scale[i]
    placed = grid.count[0]
    k = grid.fired
    m = 0
    # Insertion into the k nearest so far, kept in ascending squared distance (in strength).
    for rule in range(placed):
        s = 0.0
        for i in range(n_inputs):
            g = u[i] - centres[rule, i]
            s += g * g
        s /= n_inputs
        if m < k:
            pos = m
            m += 1
        elif s < strength[m - 1]:
            pos = m - 1
        else:
            continue
        while pos > 0 and strength[pos - 1] > s:
            strength[pos] = strength[pos - 1]
            index[pos] = index[pos - 1]
            pos -= 1
        strength[pos] = s
        index[pos] = rule
    if grid.placing[0] != 0 and placed < centres.shape[0] and strength[0] > grid.radius2:
        for i in range(n_inputs):
            centres[placed, i] = u[i]
        grid.count[0] = placed + 1
        if m < k:
            m += 1
        for pos in range(m - 1, 0, -1):
            strength[pos] = strength[pos - 1]
            index[pos] = index[pos - 1]
        strength[0] = 0.0
        index[0] = placed
    # Relative to the nearest, so that a state far from every rule does not underflow to 0.
    nearest = strength[0]
    total = 0.0
    for e in range(m):
        w = math.exp((nearest - strength[e]) * grid.spread)
        strength[e] = w
        total += w
    for e in range(m):
        strength[e] /= total
    return m


@dataclass(frozen=True)
class Placed:
    """A request for rules placed where the agent goes (``MOFQL(env, partitions=Placed())``):
    the agent makes the :class:`PlacedRules` over the observation's ranges (its bounds, or the
    ranges found by trying the environment for an unbounded dimension).

    Args:
        radius: the distance, in units of the inputs' ranges, beyond which a state gets a rule
            of its own; also the width of the memberships. In (0, 1].
        fired: the most rules one state fires (k >= 1).
        max_rules: the pool's size: no rule is placed once it is full.
    """

    radius: float = DEFAULT_RADIUS
    fired: int = DEFAULT_FIRED
    max_rules: int = DEFAULT_MAX_RULES

    def __post_init__(self) -> None:
        radius = self.radius
        if isinstance(radius, bool) or not isinstance(radius, int | float) or not 0 < radius <= 1:
            raise ValueError(f"radius must be a number in (0, 1], got {radius!r}")
        for name, low in (("fired", 1), ("max_rules", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
        if self.max_rules > MAX_RULES:
            raise ValueError(f"max_rules must be at most {MAX_RULES:,}, got {self.max_rules:,}")
        if self.fired > self.max_rules:
            raise ValueError(f"fired ({self.fired}) must be at most max_rules ({self.max_rules})")

    def over(self, grid: RuleBase) -> PlacedRules:
        """The placed rules over the ranges of ``grid``'s inputs (its end centres; a crisp
        input's states 0 to n - 1)."""
        low, high = grid_bounds(grid)
        return PlacedRules(low, high, self.radius, self.fired, self.max_rules)


def grid_bounds(grid: RuleBase) -> tuple[FloatArray, FloatArray]:
    """Each input's range in a grid: its first and last centres (a crisp input's states)."""
    lows, highs = [], []
    for part in grid.partitions:
        if isinstance(part, CrispPartition):
            lows.append(0.0)
            highs.append(float(part.size - 1))
        else:
            assert isinstance(part, TriangularPartition)
            lows.append(part.centres[0])
            highs.append(part.centres[-1])
    return np.array(lows), np.array(highs)


class PlacedRules:
    """Rules placed where the agent goes (the module docstring says how).

    Args:
        low: each input's lowest value.
        high: each input's highest value (above ``low`` where finite; an input of one value,
            ``high`` equal to ``low``, is read as 0).
        radius: as in :class:`Placed`.
        fired: as in :class:`Placed`.
        max_rules: as in :class:`Placed`.
        centres: the rules placed so far, in range units (a loaded model's); default one rule
            at the middle of the ranges.
    """

    kind = "placed"

    def __init__(
        self,
        low: Any,
        high: Any,
        radius: float = DEFAULT_RADIUS,
        fired: int = DEFAULT_FIRED,
        max_rules: int = DEFAULT_MAX_RULES,
        centres: Any = None,
    ) -> None:
        spec = Placed(radius, fired, max_rules)  # checks them
        lo = np.asarray(low, dtype=np.float64).reshape(-1)
        hi = np.asarray(high, dtype=np.float64).reshape(-1)
        if lo.shape != hi.shape or lo.size == 0:
            raise ValueError(f"low and high must be two vectors of one length, got {lo}, {hi}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any(hi < lo):
            raise ValueError(f"the ranges must be finite with high >= low, got {lo}, {hi}")
        n = lo.size
        width = hi - lo
        scale = np.divide(1.0, width, out=np.zeros(n), where=width > 0)
        pool = np.zeros((spec.max_rules, n))
        if centres is None:
            start = np.full((1, n), 0.5)
        else:
            start = np.asarray(centres, dtype=np.float64)
            if start.ndim != 2 or start.shape[1] != n or not 1 <= len(start) <= spec.max_rules:
                raise ValueError(
                    f"centres must be 1 to {spec.max_rules} rows of {n} values, got shape "
                    f"{start.shape}"
                )
            if not np.all(np.isfinite(start)):
                raise ValueError("centres must be finite")
        pool[: len(start)] = start
        self.radius, self.fired, self.max_rules = float(spec.radius), spec.fired, spec.max_rules
        self.low, self.high = lo, hi
        self.n_inputs = n
        self.n_rules = spec.max_rules  # the Q-table has a row for every rule the pool can hold
        self.max_fired = spec.fired
        self.grid = PlacedGrid(
            lo, scale, pool, np.array([len(start)], dtype=np.int64), self.radius**2,
            1.0 / (2.0 * self.radius**2), self.fired, np.zeros(1, dtype=np.int64), np.zeros(n),
        )  # fmt: skip
        # The same arrays, never placing: the firing of fire() and of the readouts.
        self._reading = self.grid._replace(placing=np.zeros(1, dtype=np.int64), u=np.zeros(n))

    @property
    def placed(self) -> int:
        """How many rules are placed."""
        return int(self.grid.count[0])

    @property
    def centres(self) -> FloatArray:
        """The placed rules' centres, in the inputs' own units (a copy)."""
        return self._in_units(self.grid.centres[: self.placed])

    def centre(self, rule: int) -> FloatArray:
        """Rule ``rule``'s centre, in the inputs' own units (without the others')."""
        return self._in_units(self.grid.centres[rule])

    def _in_units(self, points: FloatArray) -> FloatArray:
        converted: FloatArray = self.low + points * (self.high - self.low)
        return converted

    @contextlib.contextmanager
    def placing(self) -> Iterator[None]:
        """Within the block, the compiled firing places rules (learn() runs each episode so)."""
        self.grid.placing[0] = 1
        try:
            yield
        finally:
            self.grid.placing[0] = 0

    def fire(self, x: Any) -> tuple[IntArray, FloatArray]:
        """(indices, strengths) of the rules fired at ``x``, nearest first; places no rule."""
        index = np.zeros(self.fired, dtype=np.int64)
        strength = np.zeros(self.fired)
        v = np.asarray(x, dtype=np.float64).reshape(-1)
        if v.size != self.n_inputs:
            raise ValueError(f"expected {self.n_inputs} inputs, got {v.size}")
        m = fire_placed(self._reading, v, index, strength)
        return index[:m], strength[:m]

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind, "low": self.low.tolist(), "high": self.high.tolist(),
            "radius": self.radius, "fired": self.fired, "max_rules": self.max_rules,
            "centres": self.grid.centres[: self.placed].tolist(),
        }  # fmt: skip

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlacedRules:
        return cls(
            data["low"], data["high"], data["radius"], data["fired"], data["max_rules"],
            centres=data["centres"],
        )  # fmt: skip

    def __repr__(self) -> str:
        return (
            f"PlacedRules(inputs={self.n_inputs}, placed={self.placed}, "
            f"max_rules={self.max_rules}, radius={self.radius:g}, fired={self.fired})"
        )


RULE_BASE_KINDS[PlacedRules.kind] = PlacedRules


def placing(rule_base: Any) -> contextlib.AbstractContextManager[None]:
    """The context in which a learning episode runs: placing rules for a rule base that places
    them, nothing for any other."""
    method = getattr(rule_base, "placing", None)
    return method() if method is not None else contextlib.nullcontext()
