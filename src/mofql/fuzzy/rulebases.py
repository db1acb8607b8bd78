"""Rule bases as a kind: what an agent needs of one, and the registry of kinds.

A rule base maps a state to the rules it fires and their strengths (3). The paper's is the
grid of :class:`~mofql.fuzzy.RuleBase` (triangular and crisp inputs); another kind (rules
placed where the agent goes, a sparse table, the k strongest grid rules) is a class with the
same face (:class:`RuleBaseKind`) and a compiled firing for its bundle:

- ``grid``: a namedtuple of arrays describing it to compiled code; its firing kernel
  ``fire(grid, x, index, strength) -> count`` is registered for the namedtuple's class with
  :func:`compiled_firing`, so that the learning step (which calls :func:`fire_rules`) finds it
  by type and stays cacheable;
- ``to_dict()`` with a ``"kind"`` entry naming it in :data:`RULE_BASE_KINDS`, whose class
  method ``from_dict`` makes it again when a model is loaded (the grid writes no ``"kind"``).

To add a kind: a module with the class and its firing kernel, and one entry here
(docs/extending.md).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from numba import njit
from numba.extending import overload

from mofql._typed import registered, registrar
from mofql.fuzzy import RuleBase
from mofql.fuzzy.kernels import RuleGrid, fire

__all__ = [
    "RULE_BASE_KINDS",
    "RuleBaseKind",
    "compiled_firing",
    "fire_rules",
    "rule_base_from_dict",
]


@runtime_checkable
class RuleBaseKind(Protocol):
    """What the agents use of a rule base."""

    n_inputs: int  # the observation's length
    n_rules: int  # rules, numbered 0 to n_rules - 1 (the Q-table's rows)
    max_fired: int  # the most rules one state fires (the firing buffers' size)
    grid: Any  # its namedtuple bundle for compiled code

    def fire(self, x: Any) -> tuple[Any, Any]:
        """(indices, strengths) of the rules fired at ``x``, the strengths summing to 1."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready, with a ``"kind"`` entry of :data:`RULE_BASE_KINDS` (the grid's: none)."""
        ...


#: The kinds by the name their to_dict() writes: name -> the class (its from_dict reads it).
RULE_BASE_KINDS: dict[str, Any] = {"grid": RuleBase}

# The firing kernels, by the class of their bundle.
_FIRINGS: dict[type, Any] = {}


def compiled_firing(bundle_class: type) -> Callable[[Any], Any]:
    """Register an ``@njit`` firing ``fire(grid, x, index, strength) -> count`` for rule bases
    whose bundle is a ``bundle_class`` (a namedtuple class). Use as a decorator above ``@njit``."""
    return registrar(_FIRINGS, bundle_class, "bundle")


@compiled_firing(RuleGrid)
@njit(cache=True, error_model="numpy")
def fire_grid(grid, x, index, strength):  # type: ignore[no-untyped-def]
    """The grid's sparse firing (:func:`~mofql.fuzzy.kernels.fire`)."""
    return fire(x, grid.centres, grid.offsets, grid.kinds, grid.strides, index, strength)


def fire_rules(grid: Any, x: Any, index: Any, strength: Any) -> int:
    """The rules fired at ``x`` into ``index`` and ``strength``, their count: the firing
    registered for ``grid``'s class (compiled code only)."""
    raise TypeError("fire_rules runs inside compiled code only (the firing of the grid's kind)")


# The typing function's parameters carry no annotations: numba compares its signature with the
# implementation's, annotations included.
@overload(fire_rules, jit_options={"error_model": "numpy"})
def _fire_rules(grid, x, index, strength):  # type: ignore[no-untyped-def]
    kernel = registered(_FIRINGS, grid)
    if kernel is None:
        return None

    def call(grid, x, index, strength):  # type: ignore[no-untyped-def]
        return kernel(grid, x, index, strength)

    return call


def rule_base_from_dict(data: dict[str, Any]) -> Any:
    """The rule base a ``to_dict()`` describes, of the kind it names (the grid by default)."""
    kind = data.get("kind", "grid")
    if kind not in RULE_BASE_KINDS:
        raise ValueError(
            f"unknown rule base kind {kind!r}; the kinds are {', '.join(RULE_BASE_KINDS)}"
        )
    return RULE_BASE_KINDS[kind].from_dict(data)
