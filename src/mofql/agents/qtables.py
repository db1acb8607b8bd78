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

Either layout can widen its sets (:meth:`QTableLayout.widen`): where K_max is "auto" and the
sets are exact (a crisp table with deterministic transitions), MOFQL starts them at
:data:`FUZZY_K_MAX` vectors and doubles K_max whenever a set fills (:func:`widened_k_max`).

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
    "FUZZY_K_MAX_BY_OBJECTIVES",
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
    "widened_k_max",
    "workspace_rows",
]

#: K_max "auto" on a crisp table: where the transitions are noisy a set is a learned
#: approximation, and 30 vectors cover the fronts benchmarked (docs/benchmarks.md); where the
#: sets are exact they start with room for 30 and widen as they fill (:func:`widened_k_max`).
#: On a fuzzy table with two objectives, 30 too.
FUZZY_K_MAX = 30
#: K_max "auto" on a fuzzy table, by the number of objectives (the last entry holds for more).
#: Each step sums the fired rules' fronts and cuts the sum back to K_max; the sum of a K_max
#: set and a rule's front of up to |A| K_max vectors is cut by crowding, whose cost grows with
#: K_max and much faster with the objectives (docs/performance.md, "Sets of more than two
#: objectives"), so the sets get smaller as the objectives grow.
FUZZY_K_MAX_BY_OBJECTIVES = {2: FUZZY_K_MAX, 3: 15, 4: 10}


def auto_k_max(n_objectives: int, crisp: bool) -> int:
    """K_max "auto" where the sets do not grow, and where growing sets start: on a crisp table
    :data:`FUZZY_K_MAX` (one rule fires per step, so the set size costs little), on a fuzzy
    table :data:`FUZZY_K_MAX_BY_OBJECTIVES`."""
    if crisp:
        return FUZZY_K_MAX
    table = FUZZY_K_MAX_BY_OBJECTIVES
    return table[min(max(n_objectives, min(table)), max(table))]


#: K_max "auto" on a crisp table with deterministic transitions: every non-dominated vector is
#: kept (the sets are exact), K_max doubling as sets fill, up to the largest K_max whose sets
#: (of the rows allocated) and update scratch (:func:`set_bytes`) fit in this many bytes. The
#: scratch, which grows as K_max squared times the actions, binds first: about 500 vectors for
#: one action, 360 for two, 260 for four.
SET_MEMORY = 64 * 2**20


class QTableLayout(Protocol):
    """What an agent uses of a Q-table layout."""

    name: str  # its key in QTABLE_LAYOUTS, recorded in model files
    grows: bool  # whether reserve() may replace the arrays (then no compiled episodes)
    bundle: Any  # the namedtuple the compiled step takes
    sets: FloatArray  # (rows, actions, K_max, objectives)
    counts: IntArray  # (rows, actions): how many vectors of each set are used
    visits: FloatArray  # (rows, actions): summed firing strengths of the updates
    capacity: int  # the rows allocated (each K_max vectors of every action)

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

    def widen(self, k_max: int) -> None:
        """Replace the sets by arrays of room for ``k_max`` vectors (more than now), every set
        kept as it is; the agent then takes the new :attr:`bundle`."""
        ...

    def mean_count(self) -> float:
        """The mean number of vectors over the sets of every rule and action (a rule never
        updated has {0}), the same for every layout holding the same sets."""
        ...


def check_set_arrays(where: str | Path, sets: Any, counts: Any, visits: Any | None) -> None:
    """Refuse a model's Q-set arrays that no training writes, naming the file and the array:
    sets not of floats, counts not of integers or outside [1, K_max] (every set holds at
    least its initial vector), a vector in use that is not finite, visits negative or not
    finite. Learning from such a table, or reading it out, would index outside the sets or
    compare NaNs."""
    if not np.issubdtype(sets.dtype, np.floating):
        raise ValueError(f"{where}: array 'q_sets' holds {sets.dtype}, not floats")
    if not np.issubdtype(counts.dtype, np.integer):
        raise ValueError(f"{where}: array 'counts' holds {counts.dtype}, not integers")
    k_max = sets.shape[2]
    if counts.size and (int(counts.min()) < 1 or int(counts.max()) > k_max):
        raise ValueError(
            f"{where}: array 'counts' has values from {int(counts.min())} to "
            f"{int(counts.max())}; a set holds 1 to {k_max} vectors"
        )
    in_use = np.arange(k_max) < counts[..., None]
    if not np.isfinite(sets[in_use]).all():
        raise ValueError(f"{where}: array 'q_sets' holds a vector that is not finite")
    if visits is not None:
        if not np.issubdtype(visits.dtype, np.floating) and not np.issubdtype(
            visits.dtype, np.integer
        ):
            raise ValueError(f"{where}: array 'visits' holds {visits.dtype}, not numbers")
        if not (np.isfinite(visits).all() and (visits >= 0).all()):
            raise ValueError(f"{where}: array 'visits' has a negative or non-finite value")


class DenseQTable:
    """A row per rule, allocated at once: rule l's sets are ``sets[l]``. Every set starts as
    {0} (one zero vector)."""

    name = "dense"
    grows = False

    def __init__(self, n_rules: int, n_actions: int, k_max: int, n_objectives: int) -> None:
        self.sets = np.zeros((n_rules, n_actions, k_max, n_objectives))
        self.counts = np.ones((n_rules, n_actions), dtype=np.int64)
        self.visits = np.zeros((n_rules, n_actions))
        self._bind()

    def _bind(self) -> None:
        self.bundle = QTable(self.sets, self.counts, self.visits, np.empty(0, dtype=np.int64),
                             np.zeros(1, dtype=np.int64))  # fmt: skip

    @property
    def capacity(self) -> int:
        return int(self.sets.shape[0])

    def widen(self, k_max: int) -> None:
        self.sets = _widened(self.sets, k_max)
        self._bind()

    def mean_count(self) -> float:
        # The integer sum over the count is numpy's mean to the bit (sums of integers below
        # 2^53 are exact in any order).
        return int(self.counts.sum()) / self.counts.size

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
        visits = arrays.get("visits")  # older models have none: no visits counted
        if visits is not None and visits.shape != self.visits.shape:
            raise ValueError(f"{path}: array 'visits' has the wrong shape")
        check_set_arrays(path, arrays["q_sets"], arrays["counts"], visits)
        self.sets[...] = arrays["q_sets"]
        self.counts[...] = arrays["counts"]
        if visits is not None:
            self.visits[...] = visits

    def memory_bytes(self) -> int:
        return int(self.sets.nbytes + self.counts.nbytes + self.visits.nbytes)

    def reserve(self, rows: int) -> bool:
        return False  # every rule has its row from the start


def _widened(sets: FloatArray, k_max: int) -> FloatArray:
    # The same sets in arrays of room for k_max vectors each.
    if k_max <= sets.shape[2]:
        raise ValueError(f"widen needs more than the {sets.shape[2]} vectors a set has room for")
    out = np.zeros((*sets.shape[:2], k_max, sets.shape[3]))
    out[:, :, : sets.shape[2]] = sets
    return out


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
        self._bind()

    def _bind(self) -> None:
        self.bundle = QTable(self._sets, self._counts, self._visits, self._map, self._used)

    def widen(self, k_max: int) -> None:
        self._sets = _widened(self._sets, k_max)
        self._set_shape = (self._set_shape[0], k_max, self._set_shape[2])
        self._bind()

    def mean_count(self) -> float:
        # Python integers: a sparse table may have more than 2^63 sets.
        sets = self.n_rules * self._set_shape[0]
        never = (self.n_rules - int(self._used[1])) * self._set_shape[0]  # each {0}
        return (int(self.counts[1:].sum()) + never) / sets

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
        check_set_arrays(path, sets, counts, visits)
        self._allocate(max(1 + FIRST_ROWS, used), rules.astype(np.int64),
                       table_rows.astype(np.int64))  # fmt: skip
        self._keep(sets, counts, visits)
        self._used[:] = (used, used - 1)


def _set_floats(n_rules: int, n_actions: int, k_max: int, n_objectives: int) -> int:
    # The values of a table's sets with a row per rule (Python integers: no overflow).
    return n_rules * n_actions * k_max * n_objectives


#: A dense table's sets may take at most this many bytes where the layout is ``auto``.
DENSE_MEMORY = 256 * 2**20


def auto_layout(
    n_rules: int, n_actions: int, k_max: int, n_objectives: int, crisp: bool, grows: bool = False
) -> str:
    """The layout ``auto`` stands for: dense where the table is fuzzy (where a state fires many
    rules and most rules are met), or where its sets fit in :data:`DENSE_MEMORY` and do not
    grow; else sparse (the sets that grow then widen in the rows visited alone)."""
    dense = 8 * _set_floats(n_rules, n_actions, k_max, n_objectives)
    return "dense" if not crisp or (dense <= DENSE_MEMORY and not grows) else "sparse"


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
    floats = _set_floats(n_rules, n_actions, k_max, n_objectives)
    for shape in scratch_shapes(k_max, k_max, 1, n_actions, n_objectives).values():
        floats += int(np.prod(shape))
    return 8 * floats + workspace_bytes(workspace_rows(k_max, k_max, n_actions, True))


def _largest_fitting(rows: int, n_actions: int, n_objectives: int, low: int, high: int) -> int:
    # The largest k in [low, high] whose set_bytes fit in SET_MEMORY (low if none does);
    # set_bytes grows with k.
    while low < high:
        mid = (low + high + 1) // 2
        if set_bytes(rows, n_actions, mid, n_objectives) <= SET_MEMORY:
            low = mid
        else:
            high = mid - 1
    return low


def widened_k_max(k_max: int, rows: int, n_actions: int, n_objectives: int) -> int | None:
    """The K_max that exact sets grow to from ``k_max`` when one fills: twice as many vectors,
    or as many as fit (the sets of the ``rows`` allocated and the update's scratch in
    :data:`SET_MEMORY`); None where no larger K_max fits (the sets are then cut to ``k_max``,
    as any set is)."""
    if set_bytes(rows, n_actions, k_max + 1, n_objectives) > SET_MEMORY:
        return None
    return _largest_fitting(rows, n_actions, n_objectives, k_max + 1, 2 * k_max)


def make_q_table(
    name: str, n_rules: int, n_actions: int, k_max: int, n_objectives: int
) -> QTableLayout:
    """A new table of the layout ``name``; ValueError naming the layouts for an unknown one."""
    if name not in QTABLE_LAYOUTS:
        raise ValueError(
            f"unknown Q-table layout {name!r}; the layouts are {', '.join(QTABLE_LAYOUTS)}"
        )
    gib = 8 * _set_floats(n_rules, n_actions, k_max, n_objectives) / 2**30
    too_large = ValueError(
        f"the {name} Q-table of {n_rules:,} rules, {n_actions:,} actions and K_max {k_max:,} "
        f"would take {gib:,.1f} GiB: fewer rules (fewer memberships per input, or a smaller "
        "pool of placed rules: --partition) "
        "or a smaller K_max (--kmax) make it fit"
    )
    try:
        table: QTableLayout = QTABLE_LAYOUTS[name](n_rules, n_actions, k_max, n_objectives)
    except MemoryError:
        raise too_large from None
    except ValueError as exc:
        # numpy's words for a shape beyond any address space, which name no flag.
        if "Maximum allowed dimension" in str(exc) or "array is too big" in str(exc):
            raise too_large from None
        raise
    return table
