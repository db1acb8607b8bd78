"""Every public Pareto function rejects bad input with a ValueError that says what is wrong."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from mofql import pareto

GOOD = np.array([[1.0, 2.0], [2.0, 1.0]])

BAD_SETS: list[tuple[Any, str]] = [
    ([[1.0, np.nan]], "finite"),
    ([[1.0, np.inf]], "finite"),
    ([1.0, 2.0], "2-D"),
    (np.zeros((2, 2, 2)), "2-D"),
    (np.zeros((3, 0)), "at least one objective"),
    ([["a", "b"]], "real numbers"),
    ([[True, False]], "real numbers"),
    ([[1.0, 2.0], [3.0]], "array of numbers"),
]

ONE_SET: list[tuple[str, Callable[[Any], Any]]] = [
    ("nondominated_mask", pareto.nondominated_mask),
    ("nondominated", pareto.nondominated),
    ("crowding_distance", pareto.crowding_distance),
    ("prune", lambda p: pareto.prune(p, 1)),
    ("hypervolume", lambda p: pareto.hypervolume(p, [0.0, 0.0])),
    ("choose_by_angle", lambda p: pareto.choose_by_angle(p, [0.0])),
    ("choose_by_weights", lambda p: pareto.choose_by_weights(p, [[1.0, 0.0]])),
    ("set_add V", lambda p: pareto.set_add(p, GOOD)),
    ("set_add W", lambda p: pareto.set_add(GOOD, p)),
    ("set_sub V", lambda p: pareto.set_sub(p, GOOD)),
    ("set_sub W", lambda p: pareto.set_sub(GOOD, p)),
]


@pytest.mark.parametrize(("bad", "message"), BAD_SETS)
@pytest.mark.parametrize(("name", "fn"), ONE_SET, ids=[n for n, _ in ONE_SET])
def test_bad_sets_rejected(name: str, fn: Callable[[Any], Any], bad: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        fn(bad)


def test_mismatched_dimensions_rejected() -> None:
    three = np.ones((2, 3))
    with pytest.raises(ValueError, match="same number of objectives"):
        pareto.set_add(GOOD, three)
    with pytest.raises(ValueError, match="same number of objectives"):
        pareto.set_sub(three, GOOD)
    with pytest.raises(ValueError, match="ref must have 2 entries"):
        pareto.hypervolume(GOOD, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="ref must be finite"):
        pareto.hypervolume(GOOD, [0.0, np.nan])
    with pytest.raises(ValueError, match="ref must be a 1-D"):
        pareto.hypervolume(GOOD, [[0.0, 0.0]])
    with pytest.raises(ValueError, match="two objectives"):
        pareto.choose_by_angle(three, [0.0])
    with pytest.raises(ValueError, match="3 columns"):
        pareto.choose_by_weights(three, [[1.0, 0.0]])


def test_bad_counts_and_directions_rejected() -> None:
    for k in (0, -1, 1.5, "2", True):
        with pytest.raises(ValueError, match="k"):
            pareto.prune(GOOD, k)
    with pytest.raises(ValueError, match=r"\[0, pi/2\]"):
        pareto.choose_by_angle(GOOD, [-0.1])
    with pytest.raises(ValueError, match=r"\[0, pi/2\]"):
        pareto.choose_by_angle(GOOD, [2.0])
    with pytest.raises(ValueError, match="angles must be finite"):
        pareto.choose_by_angle(GOOD, [np.nan])
    with pytest.raises(ValueError, match="angles must not be empty"):
        pareto.choose_by_angle(GOOD, [])
    with pytest.raises(ValueError, match="at least one vector"):
        pareto.choose_by_angle(np.empty((0, 2)), [0.0])
    with pytest.raises(ValueError, match="non-negative"):
        pareto.choose_by_weights(GOOD, [[-1.0, 1.0]])
    with pytest.raises(ValueError, match="non-zero"):
        pareto.choose_by_weights(GOOD, [[0.0, 0.0]])
    for H in (0, 2.5):
        with pytest.raises(ValueError, match="H"):
            pareto.direction_angles(H)
    with pytest.raises(ValueError, match="n_partitions"):
        pareto.simplex_lattice(3, 0)
    with pytest.raises(ValueError, match="n_objectives"):
        pareto.simplex_lattice(0, 2)
