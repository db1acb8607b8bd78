"""The scratch memory of the two-objective set algorithms: named views, allocated once.

The learning step updates and reads sorted two-objective sets thousands of times a second, so
it works in memory allocated once per agent: a :class:`Workspace`. Every view of it has one
meaning and its own memory (no two meanings share a row), so the result of a kernel never
depends on which kernel ran before it. The kernels take the workspace whole and ask for the
views they use by name (:func:`front`, :func:`prune`, ...), once per call: passing the
workspace costs numba two reference-count updates, passing its thirty views thirty.

Sets in it are held in structure-of-arrays form, :class:`Rows`: objective 1 in ``x``,
objective 2 in ``y`` and one integer per row in ``tag``, so that merging and pruning move
plain arrays. Every view has room for ``n_rows + 1`` entries, ``n_rows`` being the most vectors
a set handled in the workspace may hold (the H x K_max candidates of an update, or a rule's
union).

The views: ``cand``, an update's candidates (``tag``: the row of the set they come from);
``merge``, the other half of the candidates' merge sort; ``front``, a non-dominated result
(G*_l with its owning actions, or an update's front before pruning); ``targets``, the TD
targets r + gamma Q*_j (``tag``: their order by objective 1); ``heads``, the sweep over a
rule's sorted action sets (``tag``: each set's current row); ``edges``, the clusters' edge rows
of the grouped pruning (``tag``: the row of ``front`` each is); ``kept_rows``, the grouped
pruning's kept rows; ``runs``, the start of each sorted run of candidates; ``star``, the
non-dominated targets; :func:`prune` and :func:`angles`, as their docstrings say.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

#: The workspace: a float and an integer array, one named row per view (rows below).
Workspace = namedtuple("Workspace", ["floats", "ints"])

#: A two-objective set in structure-of-arrays form: rows [0, m) of ``x`` (objective 1), ``y``
#: (objective 2) and ``tag`` (an integer per row: its owner, its source row or an order).
Rows = namedtuple("Rows", ["x", "y", "tag"])

#: What the two-objective pruning (:mod:`mofql.pareto.prune2d`) works in: the sorted order as a
#: doubly linked list (``prev``, ``nxt``; the kept rows are left as the list ``nxt`` from row 0),
#: the crowding distances (``dist``), the block minima of the distances (``block_min``, at row
#: ``block_at``) and the selection buffer of the one-pass pruning (``select``).
PruneWork = namedtuple("PruneWork", ["prev", "nxt", "dist", "block_min", "block_at", "select"])

#: What the sorted direction choice (:func:`mofql.pareto.front2d.choose_by_angle_xy`) works in:
#: the normalised angle of each row (``angle``), whether it was computed yet (``known``), and
#: the row chosen for each direction (``chosen``).
AngleWork = namedtuple("AngleWork", ["angle", "known", "chosen"])

# Rows of ``floats``; private to this module: kernels use the views.
_CAND_X, _CAND_Y, _MERGE_X, _MERGE_Y, _FRONT_X, _FRONT_Y, _TARGET_X, _TARGET_Y = range(8)
_HEAD_X, _HEAD_Y, _EDGE_X, _EDGE_Y, _DIST, _BLOCK_MIN, _SELECT, _ANGLE = range(8, 16)
_N_FLOATS = 16
# Rows of ``ints``.
_CAND_TAG, _MERGE_TAG, _FRONT_TAG, _TARGET_ORDER, _HEAD_AT, _EDGE_ROW, _KEPT_ROWS = range(7)
_RUNS, _STAR, _PREV, _NXT, _BLOCK_AT, _KNOWN, _CHOSEN = range(7, 14)
_N_INTS = 14


@njit(cache=True, error_model="numpy")
def new_workspace(n_rows):
    """A :class:`Workspace` for sets of up to ``n_rows`` vectors (callable from compiled code)."""
    width = max(n_rows, 1) + 1
    return Workspace(np.zeros((_N_FLOATS, width)), np.zeros((_N_INTS, width), dtype=np.int64))


def workspace_bytes(n_rows: int) -> int:
    """The bytes of :func:`new_workspace`'s arrays for ``n_rows`` (from Python: what a
    workspace will take before it is made)."""
    return 8 * (_N_FLOATS + _N_INTS) * (max(n_rows, 1) + 1)


@njit(cache=True, error_model="numpy", inline="always")
def cand(w):
    return Rows(w.floats[_CAND_X], w.floats[_CAND_Y], w.ints[_CAND_TAG])


@njit(cache=True, error_model="numpy", inline="always")
def merge(w):
    return Rows(w.floats[_MERGE_X], w.floats[_MERGE_Y], w.ints[_MERGE_TAG])


@njit(cache=True, error_model="numpy", inline="always")
def front(w):
    return Rows(w.floats[_FRONT_X], w.floats[_FRONT_Y], w.ints[_FRONT_TAG])


@njit(cache=True, error_model="numpy", inline="always")
def targets(w):
    return Rows(w.floats[_TARGET_X], w.floats[_TARGET_Y], w.ints[_TARGET_ORDER])


@njit(cache=True, error_model="numpy", inline="always")
def heads(w):
    return Rows(w.floats[_HEAD_X], w.floats[_HEAD_Y], w.ints[_HEAD_AT])


@njit(cache=True, error_model="numpy", inline="always")
def edges(w):
    return Rows(w.floats[_EDGE_X], w.floats[_EDGE_Y], w.ints[_EDGE_ROW])


@njit(cache=True, error_model="numpy", inline="always")
def kept_rows(w):
    return w.ints[_KEPT_ROWS]


@njit(cache=True, error_model="numpy", inline="always")
def runs(w):
    return w.ints[_RUNS]


@njit(cache=True, error_model="numpy", inline="always")
def star(w):
    return w.ints[_STAR]


@njit(cache=True, error_model="numpy", inline="always")
def prune(w):
    """The pruning's views (:class:`PruneWork`)."""
    return PruneWork(w.ints[_PREV], w.ints[_NXT], w.floats[_DIST], w.floats[_BLOCK_MIN],
                     w.ints[_BLOCK_AT], w.floats[_SELECT])  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def prune_next(w):
    """The pruning's list of kept rows alone (``prune(w).nxt``, without the other views)."""
    return w.ints[_NXT]


@njit(cache=True, error_model="numpy", inline="always")
def angles(w):
    """The direction choice's views (:class:`AngleWork`)."""
    return AngleWork(w.floats[_ANGLE], w.ints[_KNOWN], w.ints[_CHOSEN])


# From Python (plain functions: a Python call of a compiled view would compile it again).


def front_rows(w: Workspace) -> tuple[np.ndarray, np.ndarray]:
    """The ``front`` view's ``x`` and ``y``."""
    return w.floats[_FRONT_X], w.floats[_FRONT_Y]


def chosen_rows(w: Workspace, h: int) -> np.ndarray:
    """A copy of the first ``h`` rows the direction choice chose (``angles(w).chosen``)."""
    chosen: np.ndarray = w.ints[_CHOSEN, :h].copy()
    return chosen
