"""Pareto-set math: dominance, the set operators of (23), hypervolume, crowding, directions.

Every objective is maximised. A set of vectors is a float array of shape (m, n_objectives).
The functions here check their input once and then call the compiled kernels, which the
learning loop uses directly. One module per representation: :mod:`~mofql.pareto.nd` (general
n-objective sets as rows: the filter, (23), hypervolume), :mod:`~mofql.pareto.crowding`
(crowding distance and pruning), :mod:`~mofql.pareto.directions` (the direction choice of
(21)), :mod:`~mofql.pareto.front2d` and :mod:`~mofql.pareto.prune2d` (two-objective sets kept
sorted, as the learning step holds them) and :mod:`~mofql.pareto.workspace` (the named scratch
arrays of those).
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import Any

import numpy as np

from mofql._validation import (
    BoolArray,
    FloatArray,
    IntArray,
    as_count,
    as_points,
    as_vector,
)
from mofql.pareto import crowding, directions, front2d, nd

__all__ = [
    "choose_by_angle",
    "choose_by_weights",
    "crowding_distance",
    "direction_angles",
    "hypervolume",
    "nondominated",
    "nondominated_mask",
    "prune",
    "set_add",
    "set_sub",
    "simplex_lattice",
    "unit_vectors",
]


def _mask(arr: FloatArray) -> BoolArray:
    """The ND filter for the set's number of objectives: numpy for two (the same mask as the
    compiled :func:`~mofql.pareto.nd.nondominated_mask_2d`, without compiling it and numba's
    merge sort for a caller outside the compiled step), the compiled kernel beyond."""
    if arr.shape[1] == 2:
        return _mask_2d(arr)
    out: BoolArray = nd.nondominated_mask(arr)
    return out


def _mask_2d(arr: FloatArray) -> BoolArray:
    """The kernel's rule in numpy: rows in descending lexicographic order (a stable sort, ties
    in input order), each kept when its second objective beats every earlier row's."""
    m = arr.shape[0]
    mask = np.zeros(m, dtype=np.bool_)
    if m == 0:
        return mask
    order = np.lexsort((-arr[:, 1], -arr[:, 0]))
    second = arr[order, 1]
    best_before = np.empty(m)
    best_before[0] = -np.inf
    np.maximum.accumulate(second[:-1], out=best_before[1:])
    mask[order] = second > best_before
    return mask


def nondominated_mask(points: Any) -> BoolArray:
    """Mark the non-dominated vectors of a set.

    Args:
        points: array of shape (m, n).

    Returns:
        Boolean array of shape (m,), True for the rows of ND(points). Of several identical
        non-dominated rows only the first is marked.

    Notes:
        u dominates v when u >= v in every objective and u != v. Two objectives take
        O(m log m) (a sort and one sweep); more take O(m log m + m * k * n) for k kept rows.
    """
    out: BoolArray = _mask(as_points(points))
    return out


def nondominated(points: Any) -> FloatArray:
    """ND(points): the non-dominated rows, in their input order, duplicates kept once.

    Examples:
        >>> nondominated([[1, 2], [2, 1], [1, 1], [2, 1]])
        array([[1., 2.],
               [2., 1.]])
    """
    arr = as_points(points)
    mask: BoolArray = _mask(arr)
    return arr[mask]


def _pair(V: Any, W: Any) -> tuple[FloatArray, FloatArray]:
    v = as_points(V, "V")
    w = as_points(W, "W")
    if v.shape[1] != w.shape[1]:
        raise ValueError(
            f"V and W must have the same number of objectives, got {v.shape[1]} and {w.shape[1]}"
        )
    return v, w


def set_add(V: Any, W: Any) -> FloatArray:
    """V ⊕ W of (23): every row of V plus every row of W.

    Returns:
        Array of shape (m*h, n); row ``i*h + j`` is ``V[i] + W[j]`` ("for each row of V, for
        each row of W"), the row order of the paper's example (24).

    Examples:
        The paper's example (24):

        >>> set_add([[2, 3], [4, 6]], [[1, 2], [4, 3], [6, 1]])
        array([[ 3.,  5.],
               [ 6.,  6.],
               [ 8.,  4.],
               [ 5.,  8.],
               [ 8.,  9.],
               [10.,  7.]])
    """
    v, w = _pair(V, W)
    out: FloatArray = nd.set_add(v, w)
    return out


def set_sub(V: Any, W: Any) -> FloatArray:
    """V ⊖ W of (23): row ``i*h + j`` is ``V[i] - W[j]``."""
    v, w = _pair(V, W)
    out: FloatArray = nd.set_sub(v, w)
    return out


def hypervolume(points: Any, ref: Any) -> float:
    """Exact hypervolume of a set with respect to a reference point (maximisation).

    Args:
        points: array of shape (m, n); m may be 0.
        ref: reference point of shape (n,).

    Returns:
        The Lebesgue measure of the union of the boxes [ref, p] over the rows p. A row that is
        not strictly above ``ref`` in every objective contributes nothing.

    Notes:
        Two objectives: one sort and a sweep, O(m log m). More: a dimension sweep along the
        last objective with the non-dominated filter at every level, exact in any dimension.

    Examples:
        Two boxes of volume 6 that share a box of volume 2:

        >>> hypervolume([[1, 2, 3], [3, 2, 1]], ref=[0, 0, 0])
        10.0
    """
    arr = as_points(points)
    r = as_vector(ref, "ref", size=arr.shape[1])
    if arr.shape[1] == 2:
        return _hypervolume_2d(arr, r)
    return float(nd.hypervolume(arr, r))


def _hypervolume_2d(arr: FloatArray, ref: FloatArray) -> float:
    """The compiled :func:`~mofql.pareto.nd.hypervolume_2d` in numpy, bit for bit: the rows
    strictly above ``ref`` by descending first objective (stably), each adding the strip its
    second objective gains over the best before it, summed in that order (``cumsum`` adds
    sequentially, as the kernel's loop does)."""
    above = arr[np.all(arr > ref, axis=1)]
    if above.shape[0] == 0:
        return 0.0
    order = np.argsort(-above[:, 0], kind="stable")
    first = above[order, 0]
    second = above[order, 1]
    top = np.empty_like(second)
    top[0] = ref[1]
    np.maximum.accumulate(second[:-1], out=top[1:])  # every row is above ref[1]
    gains = second > top
    strips = (first[gains] - ref[0]) * (second[gains] - top[gains])
    return float(np.cumsum(strips)[-1])


def crowding_distance(points: Any) -> FloatArray:
    """NSGA-II crowding distance of every vector.

    For each objective the vectors are sorted (stably: ties keep their input order); the first
    and the last get +inf and an interior vector gets (next - prev) / (max - min). The terms are
    summed over objectives; an objective with max == min adds 0 to every vector, ends included,
    so a single vector (or a set of identical ones) has distance 0.
    """
    out: FloatArray = crowding.crowding_distance(as_points(points))
    return out


def prune(points: Any, k: Any) -> FloatArray:
    """Reduce a set to ``k`` vectors by crowding distance (docs/paper-notes.md, Conventions).

    While more than ``k`` vectors remain, the one of smallest crowding distance is removed and
    the distances are updated; among equal distances the one that comes last is removed. The
    extreme vectors of each objective are therefore kept. The survivors keep their input order.
    """
    arr = as_points(points)
    k_max = as_count(k, "k")
    mask: BoolArray = crowding.prune_mask(arr, k_max)
    return arr[mask]


def _check_choice_points(points: Any) -> FloatArray:
    return as_points(points, allow_empty=False)


def choose_by_angle(points: Any, angles: Any) -> IntArray:
    """Choose, for each line angle, the vector nearest to it in angle (21), two objectives.

    Args:
        points: array of shape (m, 2), m >= 1.
        angles: line angles in radians in [0, pi/2]; 0 credits objective 1 alone.

    Returns:
        Integer array of shape (len(angles),) of row indices into ``points``.

    Notes:
        Each objective is scaled to [0, 1] by its own min and max (an objective with max == min
        maps to 0); a scaled vector's angle is atan2(y, x), the origin's pi/4. For each line the
        vector of smallest |angle - theta| is chosen, ties to the larger scaled norm, then to the
        lower index. This is the direction choice of (21) and of the policy extraction.
    """
    arr = _check_choice_points(points)
    if arr.shape[1] != 2:
        raise ValueError(
            f"choose_by_angle needs two objectives, got {arr.shape[1]}; "
            "use choose_by_weights for more"
        )
    a = as_vector(angles, "angles")
    if np.any(a < 0.0) or np.any(a > math.pi / 2):
        raise ValueError("angles must lie in [0, pi/2] radians")
    out: IntArray = directions.choose_by_angle(arr, a)
    return out


def choose_by_weights(points: Any, weights: Any) -> IntArray:
    """Choose, for each weight vector, the vector of largest cosine similarity to it.

    The n-objective form of :func:`choose_by_angle`: points are scaled per objective the same
    way; a vector scaled to the origin is taken to point along (1, ..., 1). Ties go to the larger
    scaled norm, then to the lower index. With two objectives the choice for the weight
    (cos theta, sin theta) is the choice of :func:`choose_by_angle` for theta.

    Args:
        points: array of shape (m, n), m >= 1.
        weights: array of shape (h, n) of non-negative, non-zero direction vectors, e.g. a
            :func:`simplex_lattice`.
    """
    arr = _check_choice_points(points)
    w = as_points(weights, "weights", allow_empty=False)
    if w.shape[1] != arr.shape[1]:
        raise ValueError(
            f"weights must have {arr.shape[1]} columns (one per objective), got {w.shape[1]}"
        )
    if np.any(w < 0.0):
        raise ValueError("weights must be non-negative")
    if np.any(np.all(w == 0.0, axis=1)):
        raise ValueError("every weight vector must have a non-zero entry")
    out: IntArray = directions.choose_by_weights(arr, w)
    return out


def direction_angles(H: Any) -> FloatArray:
    """The H line angles of (21): theta_j = j * (pi/2) / (H - 1); H = 1 gives pi/4 alone."""
    h = as_count(H, "H")
    if h == 1:
        return np.array([math.pi / 4])
    return np.array([j * (math.pi / 2) / (h - 1) for j in range(h)])


def unit_vectors(angles: Any) -> FloatArray:
    """(cos a, sin a) for each angle, shape (len(angles), 2), by the C library's cos and sin
    (as the compiled kernels use): numpy's may take a vectorised route on some CPUs, and the
    lines of (21), with the choices they make, would then differ in the last bits from one
    machine to another."""
    values = as_vector(angles, "angles").tolist()
    return np.array([[math.cos(a), math.sin(a)] for a in values], dtype=np.float64).reshape(-1, 2)


def simplex_lattice(n_objectives: Any, n_partitions: Any) -> FloatArray:
    """Das-Dennis weight vectors: entries are multiples of 1/p that sum to 1.

    Args:
        n_objectives: n >= 1.
        n_partitions: p >= 1.

    Returns:
        Array of shape (C(p + n - 1, n - 1), n), ordered from (1, 0, ..., 0) to (0, ..., 0, 1)
        (descending lexicographic order of the integer compositions).
    """
    n = as_count(n_objectives, "n_objectives")
    p = as_count(n_partitions, "n_partitions")
    rows = []
    # Compositions of p into n parts via "stars and bars": choose n-1 bar positions.
    for bars in combinations(range(p + n - 1), n - 1):
        parts = []
        last = -1
        for b in (*bars, p + n - 1):
            parts.append(b - last - 1)
            last = b
        rows.append(parts)
    lattice = np.array(rows, dtype=np.float64)
    order = np.lexsort(lattice.T[::-1])[::-1]  # descending lexicographic
    return np.ascontiguousarray(lattice[order] / p)


def choose_directions(front: Any, angles: Any, weights: Any) -> Any:
    """Indices into ``front`` of the vector chosen for each direction (21): by angle with two
    objectives, by weights beyond. A Python function: compiled code calls
    :func:`~mofql.pareto.directions.choose_by_angle` or
    :func:`~mofql.pareto.directions.choose_by_weights`, whichever its variants need, so that
    only that one is compiled. A sorted two-objective front (as G*_l is) goes to the learning
    step's sorted direction choice, the same rows (a readout then compiles nothing for it)."""
    if front.shape[1] == 2:
        x = front[:, 0]
        y = front[:, 1]
        if len(front) > 0 and bool(np.all(x[1:] > x[:-1]) and np.all(y[1:] < y[:-1])):
            return front2d.choose_sorted_by_angle(np.asarray(front, dtype=np.float64), angles)
        return directions.choose_by_angle(front, angles)
    return directions.choose_by_weights(front, weights)
