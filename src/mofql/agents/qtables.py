"""Q-table layouts, the Python side: how an agent's Q-sets are allocated, saved and named.

MOFQL's Q-table holds, for every rule l and action a, the set q(l, a) of at most K_max vectors
(Section 4.2). A layout decides where those sets live: it makes the arrays of one
:class:`~mofql.kernels.bundles.QTable` (rows of sets, and the map from rules to rows that the
compiled step reads, :mod:`mofql.kernels.layouts`), saves and restores them. A layout class
takes ``(n_rules, n_actions, k_max, n_objectives)`` and offers the face of
:class:`QTableLayout`; :data:`QTABLE_LAYOUTS` names the classes (``MOFQL(..., q_table=name)``,
and the name a model file records).

- ``dense``: a row per rule, all allocated at once (the paper's table): rule l is row l.

To add a layout: a module with its class, and its name here (docs/extending.md). Every layout
runs the same compiled step, which is why the map is data and not a kernel of its own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np

from mofql._validation import FloatArray, IntArray
from mofql.kernels.bundles import QTable
from mofql.pareto.workspace import workspace_bytes

__all__ = [
    "FUZZY_K_MAX",
    "QTABLE_LAYOUTS",
    "SET_MEMORY",
    "DenseQTable",
    "QTableLayout",
    "auto_k_max",
    "make_q_table",
    "scratch_shapes",
    "set_bytes",
    "workspace_rows",
]

#: K_max "auto" where the table is fuzzy or the transitions are noisy: a set is then a
#: learned approximation, and 30 vectors cover the fronts benchmarked (docs/benchmarks.md).
FUZZY_K_MAX = 30
#: K_max "auto" on a crisp table with deterministic transitions: every non-dominated vector is
#: kept (the sets are exact) up to the largest K_max, at most 1000, whose sets and update
#: scratch (:func:`set_bytes`) fit in this many bytes.
SET_MEMORY = 64 * 2**20
_CRISP_K_MAX_CAP = 1000


class QTableLayout(Protocol):
    """What an agent uses of a Q-table layout."""

    name: str  # its key in QTABLE_LAYOUTS, recorded in model files
    bundle: Any  # the namedtuple the compiled step takes
    sets: FloatArray  # (rows, actions, K_max, objectives)
    counts: IntArray  # (rows, actions): how many vectors of each set are used
    visits: FloatArray  # (rows, actions): summed firing strengths of the updates

    def row(self, rule: int) -> int:
        """The row holding rule ``rule``'s sets (a row of the initial {0} if never updated)."""
        ...

    def rows(self) -> IntArray:
        """:meth:`row` of every rule, shape (n_rules,)."""
        ...

    def arrays(self) -> dict[str, np.ndarray]:
        """What a model file keeps of the table (restored by :meth:`restore`)."""
        ...

    def restore(self, arrays: dict[str, np.ndarray], path: str | Path) -> None:
        """Take the table back from a model's arrays, checking their shapes."""
        ...


class DenseQTable:
    """A row per rule, allocated at once: rule l's sets are ``sets[l]``. Every set starts as
    {0} (one zero vector)."""

    name = "dense"

    def __init__(self, n_rules: int, n_actions: int, k_max: int, n_objectives: int) -> None:
        self.sets = np.zeros((n_rules, n_actions, k_max, n_objectives))
        self.counts = np.ones((n_rules, n_actions), dtype=np.int64)
        self.visits = np.zeros((n_rules, n_actions))
        self.bundle = QTable(self.sets, self.counts, self.visits, np.empty(0, dtype=np.int64),
                             np.zeros(1, dtype=np.int64))  # fmt: skip

    def row(self, rule: int) -> int:
        return int(rule)

    def rows(self) -> IntArray:
        return np.arange(self.counts.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        return {"q_sets": self.sets, "counts": self.counts, "visits": self.visits}

    def restore(self, arrays: dict[str, np.ndarray], path: str | Path) -> None:
        for name, mine in (("q_sets", self.sets), ("counts", self.counts)):
            if name not in arrays or arrays[name].shape != mine.shape:
                raise ValueError(f"{path}: array {name!r} is missing or has the wrong shape")
        self.sets[...] = arrays["q_sets"]
        self.counts[...] = arrays["counts"]
        visits = arrays.get("visits")  # older models have none: no visits counted
        if visits is not None:
            if visits.shape != self.visits.shape:
                raise ValueError(f"{path}: array 'visits' has the wrong shape")
            self.visits[...] = visits


#: The layouts by name: name -> a class taking (n_rules, n_actions, k_max, n_objectives).
QTABLE_LAYOUTS: dict[str, Any] = {"dense": DenseQTable}


def scratch_shapes(
    k_max: int, h: int, per_row: int, n_actions: int, n_objectives: int
) -> dict[str, tuple[int, ...]]:
    """The shapes of MOFQL's update scratch arrays that grow with K_max: ``h`` targets per update
    (K_max for front targets, else the H lines), ``per_row`` candidates per vector and target
    (K_max for literal pairing, else 1). The workspace is apart: :func:`workspace_rows`."""
    return {
        "union": (n_actions * k_max, n_objectives),
        "owner": (n_actions * k_max,),
        "q_star": (h, n_objectives),
        "candidates": (k_max * per_row * h, n_objectives),
    }


def workspace_rows(k_max: int, h: int, n_actions: int, front: bool) -> int:
    """The rows of MOFQL's update workspace: room for the h x K_max candidates or a rule's union
    (front targets: the sums of K_max vectors and a union's front, which holds up to |A| K_max)."""
    return k_max * max(h * (n_actions if front else 1), n_actions)


def set_bytes(n_rules: int, n_actions: int, k_max: int, n_objectives: int) -> int:
    """Bytes of a dense table's sets at ``k_max`` and of the update's scratch for front
    targets (:func:`scratch_shapes` and :func:`workspace_rows`, the largest part)."""
    floats = n_rules * n_actions * k_max * n_objectives
    for shape in scratch_shapes(k_max, k_max, 1, n_actions, n_objectives).values():
        floats += int(np.prod(shape))
    return 8 * floats + workspace_bytes(workspace_rows(k_max, k_max, n_actions, True))


def auto_k_max(n_rules: int, n_actions: int, n_objectives: int, exact: bool) -> int:
    """K_max "auto": :data:`FUZZY_K_MAX` unless the sets are ``exact`` (a crisp table with
    deterministic transitions), then the largest K_max up to 1000 whose :func:`set_bytes`
    fit in :data:`SET_MEMORY` (never below :data:`FUZZY_K_MAX`)."""
    if not exact:
        return FUZZY_K_MAX
    low, high = FUZZY_K_MAX, _CRISP_K_MAX_CAP
    while low < high:  # the largest k in [low, high] that fits (set_bytes grows with k)
        mid = (low + high + 1) // 2
        if set_bytes(n_rules, n_actions, mid, n_objectives) <= SET_MEMORY:
            low = mid
        else:
            high = mid - 1
    return low


def make_q_table(
    name: str, n_rules: int, n_actions: int, k_max: int, n_objectives: int
) -> QTableLayout:
    """A new table of the layout ``name``; ValueError naming the layouts for an unknown one."""
    if name not in QTABLE_LAYOUTS:
        raise ValueError(
            f"unknown Q-table layout {name!r}; the layouts are {', '.join(QTABLE_LAYOUTS)}"
        )
    table: QTableLayout = QTABLE_LAYOUTS[name](n_rules, n_actions, k_max, n_objectives)
    return table
