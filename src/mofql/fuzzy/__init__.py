"""The Takagi-Sugeno fuzzy inference system of Section 3.1.

Inputs are partitioned by :class:`TriangularPartition` (continuous inputs) or
:class:`CrispPartition` (discrete ones). A :class:`RuleBase` is the Cartesian product of the
partitions: rule ``l`` fires with the normalised product of its memberships (3), and the
controller's output is the firing-weighted sum of the rules' output parameters (2).

Examples:
    >>> rb = RuleBase([TriangularPartition.from_range(0.0, 1.0, 3)] * 2)
    >>> idx, phi = rb.fire([0.25, 1.0])
    >>> idx.tolist(), phi.tolist()
    ([2, 5], [0.5, 0.5])
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mofql._validation import FloatArray, IntArray, as_count, as_float_array, as_real, as_vector
from mofql.fuzzy import kernels

__all__ = ["CrispPartition", "Partition", "RuleBase", "TriangularPartition", "crisp_inputs"]


@dataclass(frozen=True)
class TriangularPartition:
    """A strong triangular partition of one continuous input.

    Membership function ``j`` peaks (value 1) at ``centres[j]`` and falls linearly to 0 at the
    neighbouring centres; the first and last are shoulders, equal to 1 beyond the end centres.
    The memberships of any input value therefore sum to 1, and at most two are non-zero. A single
    centre gives one function that is 1 everywhere.

    Args:
        centres: strictly increasing, finite centres c_1 < ... < c_K.
    """

    centres: tuple[float, ...]

    def __init__(self, centres: Any) -> None:
        c = as_vector(centres, "centres")
        if np.any(np.diff(c) <= 0.0):
            raise ValueError(f"centres must be strictly increasing, got {c.tolist()}")
        object.__setattr__(self, "centres", tuple(float(v) for v in c))

    @classmethod
    def from_range(cls, low: Any, high: Any, count: Any) -> TriangularPartition:
        """``count`` evenly spaced centres from ``low`` to ``high`` inclusive."""
        lo = as_real(low, "low")
        hi = as_real(high, "high")
        k = as_count(count, "count")
        if k >= 2 and not hi > lo:
            raise ValueError(f"high must be greater than low, got low={lo}, high={hi}")
        if k == 1:
            return cls([(lo + hi) / 2.0])
        return cls(np.linspace(lo, hi, k))

    @property
    def size(self) -> int:
        """The number of membership functions K."""
        return len(self.centres)

    @property
    def kind(self) -> int:
        return kernels.TRIANGULAR

    def check(self, value: float, name: str) -> None:
        """Any finite value is a valid input (the shoulders cover the outside)."""

    def memberships(self, value: Any) -> FloatArray:
        """Dense memberships mu_1(x), ..., mu_K(x) of one input value."""
        x = as_real(value, "value")
        idx, mu = RuleBase([self]).fire([x])
        out = np.zeros(self.size)
        out[idx] = mu
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "triangular", "centres": list(self.centres)}


@dataclass(frozen=True)
class CrispPartition:
    """The partition of a discrete input with ``n_states`` values: one crisp set per state.

    State ``s`` has membership 1 in set ``s`` and 0 elsewhere; inputs must be the integers
    0, ..., n_states - 1.
    """

    n_states: int

    def __init__(self, n_states: Any) -> None:
        object.__setattr__(self, "n_states", as_count(n_states, "n_states"))

    @property
    def size(self) -> int:
        return self.n_states

    @property
    def kind(self) -> int:
        return kernels.CRISP

    @property
    def centres(self) -> tuple[float, ...]:
        """The states themselves, 0 to n_states - 1."""
        return tuple(float(s) for s in range(self.n_states))

    def holds(self, value: float) -> bool:
        """Whether ``value`` (finite) is one of the states."""
        return value == math.floor(value) and 0 <= value < self.n_states

    def check(self, value: float, name: str) -> None:
        if not self.holds(value):
            raise ValueError(
                f"{name} is a discrete input: it must be an integer in [0, {self.n_states - 1}], "
                f"got {value}"
            )

    def memberships(self, value: Any) -> FloatArray:
        x = as_real(value, "value")
        self.check(x, "value")
        out = np.zeros(self.n_states)
        out[int(x)] = 1.0
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "crisp", "n_states": self.n_states}


Partition = TriangularPartition | CrispPartition


def crisp_inputs(rule_base: Any) -> tuple[tuple[int, CrispPartition], ...]:
    """The crisp inputs of a grid rule base, with their partitions (none for other kinds)."""
    parts = getattr(rule_base, "partitions", ())
    return tuple((i, p) for i, p in enumerate(parts) if isinstance(p, CrispPartition))


def partition_from_dict(data: dict[str, Any]) -> Partition:
    """Inverse of ``to_dict`` of either partition."""
    kind = data.get("kind")
    if kind == "triangular":
        return TriangularPartition(data["centres"])
    if kind == "crisp":
        return CrispPartition(data["n_states"])
    raise ValueError(f"unknown partition kind {kind!r}; expected 'triangular' or 'crisp'")


class RuleBase:
    """The rule grid of a fuzzy inference system: one rule per combination of memberships.

    Rules are numbered in mixed radix with the first input most significant: the rule of
    membership indices (j_1, ..., j_n) is sum_i j_i * prod_{k > i} K_k.

    Args:
        partitions: one partition per input.

    Attributes:
        n_inputs: number of inputs n.
        sizes: K_1, ..., K_n.
        n_rules: M = K_1 * ... * K_n.
        max_fired: the most rules one input vector can fire (2 per triangular input with K >= 2,
            1 per crisp input), the size of the buffers of :func:`kernels.fire`.
        centres, offsets, kinds, strides: the flat description the compiled kernels take.
        grid: the same four as one :class:`~mofql.fuzzy.kernels.RuleGrid`.
    """

    def __init__(self, partitions: Sequence[Partition]) -> None:
        parts = tuple(partitions)
        if not parts:
            raise ValueError("a rule base needs at least one input partition")
        for i, p in enumerate(parts):
            if not isinstance(p, TriangularPartition | CrispPartition):
                raise ValueError(
                    f"partition {i} must be a TriangularPartition or CrispPartition, "
                    f"got {type(p).__name__}"
                )
        self.partitions = parts
        self.n_inputs = len(parts)
        self.sizes = tuple(p.size for p in parts)
        self.n_rules = math.prod(self.sizes)
        self.max_fired = math.prod(
            2 if (p.kind == kernels.TRIANGULAR and p.size >= 2) else 1 for p in parts
        )
        strides = [1] * self.n_inputs
        for i in range(self.n_inputs - 2, -1, -1):
            strides[i] = strides[i + 1] * self.sizes[i + 1]
        self.strides: IntArray = np.array(strides, dtype=np.int64)
        self.offsets: IntArray = np.concatenate([[0], np.cumsum(self.sizes)]).astype(np.int64)
        self.kinds: IntArray = np.array([p.kind for p in parts], dtype=np.int64)
        self.centres: FloatArray = np.array([c for p in parts for c in p.centres], dtype=np.float64)
        self.grid = kernels.RuleGrid(self.centres, self.offsets, self.kinds, self.strides)

    def __repr__(self) -> str:
        return f"RuleBase(sizes={self.sizes}, n_rules={self.n_rules})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, RuleBase) and self.partitions == other.partitions

    def __hash__(self) -> int:
        return hash(self.partitions)

    def to_dict(self) -> dict[str, Any]:
        return {"partitions": [p.to_dict() for p in self.partitions]}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RuleBase:
        return cls([partition_from_dict(p) for p in data["partitions"]])

    # ---- numbering ----------------------------------------------------------------------

    def rule_index(self, mf_indices: Sequence[int]) -> int:
        """The rule number of one membership function per input."""
        if len(mf_indices) != self.n_inputs:
            raise ValueError(f"expected {self.n_inputs} membership indices, got {len(mf_indices)}")
        rule = 0
        for i, (j, k) in enumerate(zip(mf_indices, self.sizes, strict=True)):
            if not 0 <= int(j) < k:
                raise ValueError(f"membership index {j} of input {i} is outside [0, {k - 1}]")
            rule += int(j) * int(self.strides[i])
        return rule

    def mf_indices(self, rule: int) -> tuple[int, ...]:
        """The membership function of each input in rule ``rule`` (inverse of rule_index)."""
        r = as_count(rule, "rule", minimum=0)
        if r >= self.n_rules:
            raise ValueError(f"rule must be in [0, {self.n_rules - 1}], got {r}")
        return tuple((r // int(s)) % k for s, k in zip(self.strides, self.sizes, strict=True))

    # ---- inference ----------------------------------------------------------------------

    def check_input(self, x: Any) -> FloatArray:
        """Validate one input vector and return it as float64."""
        arr = as_vector(x, "x", size=self.n_inputs)
        for i, p in enumerate(self.partitions):
            p.check(float(arr[i]), f"x[{i}]")
        return arr

    def fire(self, x: Any) -> tuple[IntArray, FloatArray]:
        """Firing strengths (3) of the rules that fire at ``x``.

        Returns:
            (indices, strengths): the fired rules in ascending order (at most ``max_fired``) and
            their strengths, all positive and summing to 1. Rules with zero strength are left out.
        """
        arr = self.check_input(x)
        index = np.empty(self.max_fired, dtype=np.int64)
        strength = np.empty(self.max_fired, dtype=np.float64)
        n = kernels.fire(arr, self.centres, self.offsets, self.kinds, self.strides, index, strength)
        return index[:n].copy(), strength[:n].copy()

    def firing_dense(self, x: Any) -> FloatArray:
        """The firing strengths of all M rules at ``x`` (mostly zeros; for inspection)."""
        idx, phi = self.fire(x)
        out = np.zeros(self.n_rules)
        out[idx] = phi
        return out

    def output(self, x: Any, rule_values: Any) -> FloatArray | float:
        """Takagi-Sugeno output (2): U(x) = sum_l Phi_l(x) a_l.

        Args:
            x: one input vector.
            rule_values: the output parameter of every rule, shape (M,) or (M, d).

        Returns:
            A float for (M,) parameters, an array of shape (d,) for (M, d).
        """
        values = as_float_array(rule_values, "rule_values")
        scalar = values.ndim == 1
        table = values[:, None] if scalar else values
        if table.ndim != 2 or table.shape[0] != self.n_rules:
            raise ValueError(
                f"rule_values must have shape ({self.n_rules},) or ({self.n_rules}, d), "
                f"got {values.shape}"
            )
        if not np.all(np.isfinite(table)):
            raise ValueError("rule_values must be finite (no NaN or infinity)")
        idx, phi = self.fire(x)
        out = np.empty(table.shape[1])
        kernels.blend(phi, idx.shape[0], idx, np.ascontiguousarray(table), out)
        return float(out[0]) if scalar else out

    def vote(self, x: Any, rule_actions: Any, n_actions: Any) -> int:
        """Discrete output: the action with the largest total strength, lowest on ties.

        Args:
            x: one input vector.
            rule_actions: the action index chosen by every rule, shape (M,).
            n_actions: the number of discrete actions.
        """
        n = as_count(n_actions, "n_actions")
        actions = np.asarray(rule_actions)
        if actions.shape != (self.n_rules,) or not np.issubdtype(actions.dtype, np.integer):
            raise ValueError(
                f"rule_actions must be an integer array of shape ({self.n_rules},), "
                f"got {actions.dtype} of shape {actions.shape}"
            )
        if actions.size and (actions.min() < 0 or actions.max() >= n):
            raise ValueError(f"rule_actions must lie in [0, {n - 1}]")
        idx, phi = self.fire(x)
        return int(kernels.vote(phi, idx.shape[0], actions.astype(np.int64)[idx], n))
