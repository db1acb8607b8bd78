"""The direction choice of (21) for n-objective sets as rows of an array: for each line (an angle
with two objectives, a weight vector beyond), the vector nearest to it after normalisation.

Ties and normalisation as docs/paper-notes.md (Direction choice) says.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

QUARTER_PI = math.pi / 4.0
# Angle gaps (radians) closer than this are ties in the direction choice, so that rounding in
# the last place of an angle never decides between two vectors.
ANGLE_TIE = 1e-12
# How far (radians) past a tie the sorted direction choice scans: far above the rounding of
# the angles, far below any gap between them that matters.
ANGLE_MARGIN = 1e-9


@njit(cache=True, error_model="numpy")
def _normalise(points):
    """Scale each objective to [0, 1] by its own min and max (no spread maps to 0)."""
    m, n = points.shape
    out = np.zeros((m, n))
    for d in range(n):
        lo = points[0, d]
        hi = points[0, d]
        for i in range(1, m):
            v = points[i, d]
            if v < lo:
                lo = v
            if v > hi:
                hi = v
        spread = hi - lo
        if spread > 0.0:
            for i in range(m):
                out[i, d] = (points[i, d] - lo) / spread
    return out


@njit(cache=True, error_model="numpy")
def choose_by_angle(points, angles):
    """For each angle, the index of the row whose normalised angle is nearest (21).

    Ties (gaps within ANGLE_TIE) go to the larger normalised norm, then to the lower index.
    """
    m = points.shape[0]
    unit = _normalise(points)
    phi = np.empty(m)
    norm = np.empty(m)
    for i in range(m):
        x = unit[i, 0]
        y = unit[i, 1]
        phi[i] = QUARTER_PI if (x == 0.0 and y == 0.0) else math.atan2(y, x)
        norm[i] = math.hypot(x, y)
    h = angles.shape[0]
    chosen = np.empty(h, dtype=np.int64)
    gaps = np.empty(m)
    for j in range(h):
        for i in range(m):
            gaps[i] = abs(phi[i] - angles[j])
        chosen[j] = _nearest(gaps, norm)
    return chosen


@njit(cache=True, error_model="numpy")
def _nearest(gaps, norm):
    """The row of smallest gap; gaps within ANGLE_TIE of the smallest tie, and ties go to the
    larger norm, then to the lower index."""
    smallest = gaps.min()
    best = -1
    for i in range(gaps.shape[0]):
        if gaps[i] <= smallest + ANGLE_TIE and (best < 0 or norm[i] > norm[best]):
            best = i
    return best


@njit(cache=True, error_model="numpy")
def choose_by_weights(points, weights):
    """For each weight vector, the index of the row of largest cosine similarity.

    Largest cosine is smallest angle: rows are normalised as in :func:`choose_by_angle` (a row
    normalised to the origin points along (1, ..., 1)) and the row at the smallest angle to the
    weight is chosen; ties (within ANGLE_TIE) go to the larger normalised norm, then the lower
    index. With two objectives the angle rule itself is applied at each weight's angle, so the
    choice is identical to :func:`choose_by_angle`.
    """
    m, n = points.shape
    h = weights.shape[0]
    if n == 2:
        angles = np.empty(h)
        for j in range(h):
            angles[j] = math.atan2(weights[j, 1], weights[j, 0])
        return choose_by_angle(points, angles)
    unit = _normalise(points)
    norm = np.empty(m)
    direction = np.empty((m, n))
    for i in range(m):
        # Scale by the largest entry first, so that tiny entries cannot underflow to 0.
        top = unit[i].max()
        if top == 0.0:
            norm[i] = 0.0
            direction[i, :] = 1.0 / math.sqrt(n)
            continue
        s = 0.0
        for d in range(n):
            s += (unit[i, d] / top) ** 2
        root = math.sqrt(s)
        norm[i] = top * root
        for d in range(n):
            direction[i, d] = unit[i, d] / top / root
    chosen = np.empty(h, dtype=np.int64)
    gaps = np.empty(m)
    w_unit = np.empty(n)
    for j in range(h):
        w_top = weights[j].max()
        w_sq = 0.0
        for d in range(n):
            w_sq += (weights[j, d] / w_top) ** 2
        w_root = math.sqrt(w_sq)
        for d in range(n):
            w_unit[d] = weights[j, d] / w_top / w_root
        # The angle is exact only where it can matter: a row whose angle is within ANGLE_TIE
        # of the smallest has a cosine within ANGLE_TIE of the largest (|d acos| >= |d cos|),
        # so rows whose cosine falls short by more (with ANGLE_MARGIN for rounding) are out.
        best_dot = -np.inf
        for i in range(m):
            dot = 0.0
            for d in range(n):
                dot += direction[i, d] * w_unit[d]
            gaps[i] = dot
            best_dot = max(best_dot, dot)
        for i in range(m):
            if gaps[i] < best_dot - ANGLE_TIE - ANGLE_MARGIN:
                gaps[i] = np.inf
                continue
            # The angle between unit vectors a and b as 2 atan2(|a - b|, |a + b|): accurate at
            # every angle, unlike acos of the dot product near 0.
            diff = 0.0
            summ = 0.0
            for d in range(n):
                diff += (direction[i, d] - w_unit[d]) ** 2
                summ += (direction[i, d] + w_unit[d]) ** 2
            gaps[i] = 2.0 * math.atan2(math.sqrt(diff), math.sqrt(summ))
        chosen[j] = _nearest(gaps, norm)
    return chosen


@njit(cache=True, error_model="numpy")
def choose_by_weighted_sum(points, angles, weights):
    """For each weight vector, the index of the row of largest weighted sum, the rows scaled per
    objective by their own min and max as in :func:`choose_by_angle`. Sums within ANGLE_TIE of
    the largest tie (so that the rounding of cos and sin never decides), and ties go to the
    lowest index.

    With two objectives the weights are (cos a, sin a) of the ``angles``. Unlike the direction
    choice, this never picks a vector below the convex hull of the set (linear scalarisation).
    """
    m, n = points.shape
    unit = _normalise(points)
    if n == 2:
        w = np.empty((angles.shape[0], 2))
        for j in range(angles.shape[0]):
            w[j, 0] = math.cos(angles[j])
            w[j, 1] = math.sin(angles[j])
    else:
        w = weights
    chosen = np.empty(w.shape[0], dtype=np.int64)
    values = np.empty(m)
    for j in range(w.shape[0]):
        for i in range(m):
            value = 0.0
            for d in range(n):
                value += w[j, d] * unit[i, d]
            values[i] = value
        top = values.max()
        for i in range(m):
            if values[i] >= top - ANGLE_TIE:
                chosen[j] = i
                break
    return chosen
