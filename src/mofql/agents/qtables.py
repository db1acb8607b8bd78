"""Q-table layouts, the Python side: how an agent's Q-sets are allocated, saved and named.

MOFQL's Q-table holds, for every rule l and action a, the set q(l, a) of at most K_max vectors
(Section 4.2). A layout decides where those sets live: it makes the arrays of one
:class:`~mofql.kernels.bundles.QTable` (rows of sets, and the map from rules to rows that the
compiled step reads, :mod:`mofql.kernels.layouts`), saves and restores them. A layout class
takes ``(n_rules, n_actions, k_max, n_objectives)`` and offers the face of
:class:`QTableLayout`; :data:`QTABLE_LAYOUTS` names the classes (``MOFQL(..., q_table=name)``,
and the name a model file records).

- ``dense``: a row per rule, all allocated at once (the paper's table): rule l is row l.
- ``sparse``: rows allocated as rules are first updated, found through a hashed map, the pool
  of rows doubled as it fills (:class:`SparseQTable`): for crisp tables of more states than
  :data:`DENSE_MEMORY` holds, whose memory grows with the states visited alone.
- ``auto`` (what MOFQL asks for by default): :func:`auto_layout`.

To add a layout: a module with its class, and its name here (docs/extending.md). Every layout
runs the same compiled step, which is why the map is data and not a kernel of its own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np

from mofql._validation import FloatArray, IntArray
from mofql.kernels.bundles import QTable
from mofql.kernels.layouts import EMPTY, q_row, store_pairs
from mofql.pareto.workspace import workspace_bytes

__all__ = [
    "DENSE_MEMORY",
    "FUZZY_K_MAX",
    "QTABLE_LAYOUTS",
    "SET_MEMORY",
    "DenseQTable",
    "QTableLayout",
    "SparseQTable",
    "auto_k_max",
    "auto_layout",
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
    grows: bool  # whether reserve() may replace the arrays (then no compiled episodes)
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

    def memory_bytes(self) -> int:
        """Bytes the table's arrays take."""
        ...

    def reserve(self, rows: int) -> bool:
        """Make room for ``rows`` more rows before an update (the rules that fire at one state);
        True when that replaced the arrays, whose new :attr:`bundle` the agent then takes."""
        ...


class DenseQTable:
    """A row per rule, allocated at once: rule l's sets are ``sets[l]``. Every set starts as
    {0} (one zero vector)."""

    name = "dense"
    grows = False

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

    def memory_bytes(self) -> int:
        return int(self.sets.nbytes + self.counts.nbytes + self.visits.nbytes)

    def reserve(self, rows: int) -> bool:
        return False  # every rule has its row from the start


#: A sparse table's rows at first, beside row 0 (the pool doubles as it fills).
FIRST_ROWS = 1024
#: The most rules for which a sparse table lists a row per rule (:meth:`SparseQTable.rows`).
LISTED_RULES = 10_000_000


class SparseQTable:
    """Rows allocated as rules are first updated: row 0 holds the initial {0} of every rule
    not yet updated and is never written; a rule's row is found through a hashed map
    (:func:`~mofql.kernels.layouts.hashed_row`), which the compiled update extends. The pool of
    rows doubles when an update might not find a free one (:meth:`reserve`), so the memory
    grows with the rules updated, not with the rule base. :attr:`sets`, :attr:`counts` and
    :attr:`visits` are the rows in use."""

    name = "sparse"
    grows = True

    def __init__(self, n_rules: int, n_actions: int, k_max: int, n_objectives: int) -> None:
        self.n_rules = n_rules
        self._set_shape = (n_actions, k_max, n_objectives)
        self._used = np.array([1, 0], dtype=np.int64)  # rows taken (row 0 too), rules stored
        self._allocate(1 + FIRST_ROWS, np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64))

    def _allocate(self, capacity: int, rules: IntArray, table_rows: IntArray) -> None:
        # New arrays of ``capacity`` rows, every set {0}, and a map with at least twice as many
        # slots as rows (so that it never fills and its probes stay short) holding the pairs.
        self._sets = np.zeros((capacity, *self._set_shape))
        self._counts = np.ones((capacity, self._set_shape[0]), dtype=np.int64)
        self._visits = np.zeros((capacity, self._set_shape[0]))
        slots = 1 << max(4, (2 * capacity - 1).bit_length())
        self._map = np.full(2 * slots, EMPTY, dtype=np.int64)
        store_pairs(self._map, rules, table_rows)
        self.bundle = QTable(self._sets, self._counts, self._visits, self._map, self._used)

    def _keep(self, sets: FloatArray, counts: IntArray, visits: FloatArray) -> None:
        # The rows in use, written into the new arrays.
        used = sets.shape[0]
        self._sets[:used] = sets
        self._counts[:used] = counts
        self._visits[:used] = visits

    @property
    def sets(self) -> FloatArray:
        return self._sets[: self._used[0]]

    @property
    def counts(self) -> IntArray:
        return self._counts[: self._used[0]]

    @property
    def visits(self) -> FloatArray:
        return self._visits[: self._used[0]]

    @property
    def capacity(self) -> int:
        """Rows allocated (row 0 included)."""
        return int(self._sets.shape[0])

    def memory_bytes(self) -> int:
        """Bytes the table's arrays take (the rows allocated and the map)."""
        return int(self._sets.nbytes + self._counts.nbytes + self._visits.nbytes
                   + self._map.nbytes)  # fmt: skip

    def stored(self) -> tuple[IntArray, IntArray]:
        """The rules given a row and their rows, in the order the rows were taken."""
        keys, values = self._map[0::2], self._map[1::2]
        taken = keys != EMPTY
        order = np.argsort(values[taken], kind="stable")
        return keys[taken][order], values[taken][order]

    def reserve(self, rows: int) -> bool:
        needed = int(self._used[0]) + rows
        if needed <= self.capacity:
            return False
        in_use = self.sets, self.counts, self.visits  # views of the arrays being replaced
        self._allocate(max(2 * self.capacity, needed), *self.stored())
        self._keep(*in_use)
        return True

    def row(self, rule: int) -> int:
        return int(q_row(self.bundle, rule, False))

    def rows(self) -> IntArray:
        if self.n_rules > LISTED_RULES:
            raise ValueError(
                f"a sparse Q-table of {self.n_rules:,} rules lists no row per rule (more than "
                f"{LISTED_RULES:,}); it holds the {int(self._used[1]):,} rules updated"
            )
        out = np.zeros(self.n_rules, dtype=np.int64)
        rules, table_rows = self.stored()
        out[rules] = table_rows
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        rules, table_rows = self.stored()
        return {"q_sets": self.sets, "counts": self.counts, "visits": self.visits,
                "rules": rules, "rule_rows": table_rows}  # fmt: skip

    def restore(self, arrays: dict[str, np.ndarray], path: str | Path) -> None:
        names = ("q_sets", "counts", "visits", "rules", "rule_rows")
        if any(name not in arrays for name in names):
            raise ValueError(f"{path}: a sparse Q-table needs the arrays {', '.join(names)}")
        sets, counts, visits = arrays["q_sets"], arrays["counts"], arrays["visits"]
        rules, table_rows = arrays["rules"], arrays["rule_rows"]
        used = sets.shape[0]
        if (
            sets.shape[1:] != self._set_shape
            or counts.shape != (used, self._set_shape[0])
            or visits.shape != counts.shape
            or rules.shape != (used - 1,)
            or not np.array_equal(table_rows, np.arange(1, used))
            or len(np.unique(rules)) != rules.shape[0]
            or (rules.shape[0] and not 0 <= int(rules.min()) <= int(rules.max()) < self.n_rules)
        ):
            raise ValueError(f"{path}: the sparse Q-table's arrays do not fit together")
        self._allocate(max(1 + FIRST_ROWS, used), rules.astype(np.int64),
                       table_rows.astype(np.int64))  # fmt: skip
        self._keep(sets, counts, visits)
        self._used[:] = (used, used - 1)


#: A dense table's sets may take at most this many bytes where the layout is ``auto``.
DENSE_MEMORY = 256 * 2**20


def auto_layout(n_rules: int, n_actions: int, k_max: int, n_objectives: int, crisp: bool) -> str:
    """The layout ``auto`` stands for: dense where its sets fit in :data:`DENSE_MEMORY` or the
    table is fuzzy (where a state fires many rules and most rules are met), else sparse."""
    dense = 8 * n_rules * n_actions * k_max * n_objectives
    return "dense" if dense <= DENSE_MEMORY or not crisp else "sparse"


#: The layouts by name: name -> a class taking (n_rules, n_actions, k_max, n_objectives).
QTABLE_LAYOUTS: dict[str, Any] = {"dense": DenseQTable, "sparse": SparseQTable}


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
    try:
        table: QTableLayout = QTABLE_LAYOUTS[name](n_rules, n_actions, k_max, n_objectives)
    except MemoryError:
        gib = 8 * n_rules * n_actions * k_max * n_objectives / 2**30
        raise ValueError(
            f"the {name} Q-table of {n_rules:,} rules, {n_actions} actions and K_max {k_max} "
            f"would take {gib:,.1f} GiB: fewer rules (fewer memberships per input, "
            "--partition) or a smaller K_max (--kmax) make it fit"
        ) from None
    return table
