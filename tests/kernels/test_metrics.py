"""Front metrics against known answers (Deep Sea Treasure) and hand computations."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from mofql import hypervolume
from mofql.metrics import convex_hull_supported, igd

mo_gym = pytest.importorskip("mo_gymnasium")


def true_front(env_id: str, gamma: float = 1.0) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = mo_gym.make(env_id)
    return np.array(env.unwrapped.pareto_front(gamma=gamma), dtype=float)


@pytest.mark.parametrize("env_id", ["deep-sea-treasure-v0", "deep-sea-treasure-concave-v0"])
def test_true_dst_fronts_score_igd_zero_and_their_hypervolume(env_id: str) -> None:
    front = true_front(env_id)
    assert igd(front, front) == 0.0
    # The staircase above the usual reference point (0, -50), summed by hand.
    pts = front[np.argsort(front[:, 0])[::-1]]
    area, top = 0.0, -50.0
    for x, y in pts:
        if y > top:
            area += x * (y - top)
            top = y
    assert hypervolume(front, [0.0, -50.0]) == pytest.approx(area)


def test_a_front_missing_one_treasure() -> None:
    # The concave DST front without the (24, -13) treasure: only that reference point has a
    # non-zero distance, to its nearest neighbour (16, -9): sqrt(8^2 + 4^2); IGD = that / 10.
    front = true_front("deep-sea-treasure-concave-v0")
    missing = front[~np.all(front == [24.0, -13.0], axis=1)]
    assert len(missing) == 9
    assert igd(missing, front) == pytest.approx(math.sqrt(8**2 + 4**2) / 10)
    # Its hypervolume loses the box only that treasure covered: (24 - 16) * (-13 - (-14)).
    ref = [0.0, -50.0]
    assert hypervolume(front, ref) - hypervolume(missing, ref) == pytest.approx(8.0 * 1.0)


def test_convex_hull_support() -> None:
    # A concave point (0.4, 0.4) lies below the chord from (1, 0) to (0, 1).
    pts = np.array([[1.0, 0.0], [0.0, 1.0], [0.4, 0.4], [0.6, 0.6], [0.5, 0.5]])
    # (0.6, 0.6) is on the hull; (0.5, 0.5) and (0.4, 0.4) are dominated by it.
    assert convex_hull_supported(pts).tolist() == [True, True, False, True, False]
    assert convex_hull_supported(pts[:3]).tolist() == [True, True, False]
    # A point on a hull edge ties with its ends: supported.
    assert convex_hull_supported([[1, 0], [0.5, 0.5], [0, 1]]).tolist() == [True, True, True]
    # The concave DST front: most treasures are off the convex hull.
    concave = true_front("deep-sea-treasure-concave-v0")
    on_hull = convex_hull_supported(concave)
    assert on_hull.sum() < len(concave)
    assert on_hull[np.argmax(concave[:, 0])] and on_hull[np.argmax(concave[:, 1])]


def test_metrics_reject_bad_input() -> None:
    with pytest.raises(ValueError, match="same number of objectives"):
        igd([[1.0, 2.0]], [[1.0, 2.0, 3.0]])
    with pytest.raises(ValueError, match="at least one vector"):
        igd(np.empty((0, 2)), [[1.0, 2.0]])
    with pytest.raises(ValueError, match="two objectives"):
        convex_hull_supported([[1.0, 2.0, 3.0]])
    with pytest.raises(ValueError, match="finite"):
        igd([[np.nan, 1.0]], [[1.0, 1.0]])
