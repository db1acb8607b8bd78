"""Front quality measures for comparing algorithms: IGD and convex-hull support.

Objectives are maximised, as everywhere in mofql. The hypervolume is :func:`mofql.hypervolume`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mofql._validation import BoolArray, as_points
from mofql.pareto import nondominated_mask


def igd(front: Any, reference_front: Any) -> float:
    """Inverted generational distance: the mean, over the reference front's points, of the
    Euclidean distance to the nearest point of ``front``.

    0 when ``front`` contains every reference point; grows as reference points are missed.

    Args:
        front: the approximation, shape (m, n), m >= 1.
        reference_front: the known front, shape (r, n), r >= 1.
    """
    approx = as_points(front, "front", allow_empty=False)
    ref = as_points(reference_front, "reference_front", allow_empty=False)
    if approx.shape[1] != ref.shape[1]:
        raise ValueError(
            f"front and reference_front must have the same number of objectives, got "
            f"{approx.shape[1]} and {ref.shape[1]}"
        )
    gaps = np.sqrt(((ref[:, None, :] - approx[None, :, :]) ** 2).sum(axis=2))
    return float(gaps.min(axis=1).mean())


def convex_hull_supported(points: Any) -> BoolArray:
    """Which points of a two-objective set some weighted sum with w >= 0 can select.

    A point is supported when it maximises w . p for some non-negative, non-zero weights, that
    is when it lies on the upper-right convex hull of the set (points on a hull edge count: they
    tie with its ends). Dominated points and the points of non-convex (concave) parts of a front
    are not supported: no weighted-sum scalarisation can find them.

    Returns:
        Boolean mask of shape (m,).
    """
    pts = as_points(points, allow_empty=True)
    if pts.shape[1] != 2:
        raise ValueError(f"convex_hull_supported needs two objectives, got {pts.shape[1]}")
    supported = np.zeros(len(pts), dtype=bool)
    if len(pts) == 0:
        return supported
    nd = np.flatnonzero(nondominated_mask(pts))
    order = nd[np.argsort(pts[nd, 0])]  # ascending objective 1, descending objective 2
    hull: list[int] = []
    for i in order:
        # Keep a concave chain: drop the last point while it lies strictly below the chord.
        while len(hull) >= 2:
            a, b = pts[hull[-2]], pts[hull[-1]]
            cross = (b[0] - a[0]) * (pts[i, 1] - a[1]) - (b[1] - a[1]) * (pts[i, 0] - a[0])
            if cross > 0:  # b is strictly inside the hull
                hull.pop()
            else:
                break
        hull.append(int(i))
    supported[hull] = True
    # Duplicates of supported points are supported too.
    for i in range(len(pts)):
        if not supported[i] and any(np.array_equal(pts[i], pts[j]) for j in hull):
            supported[i] = True
    return supported
