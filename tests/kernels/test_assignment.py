"""Assignment pairing (beyond the paper; docs/paper-notes.md): the least-cost assignment against
enumeration, the pairing's capacity and tie rules, and a noisy fork where
matched pairing pulls a set onto one vector and assignment pairing keeps its shape (two
objectives by default, three in the slow suite)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mofql import MOFQL, MOFQLConfig
from mofql.kernels.assignment import assigned_rows, least_cost_assignment
from mofql.kernels.update import PAIR_ASSIGNMENT, PAIR_MATCHED, paired_rows
from toy_envs import UNIFORM_FRONT, NoisyFork


def solved(cost: np.ndarray) -> np.ndarray:
    cols = np.full(cost.shape[0], -1, dtype=np.int64)
    least_cost_assignment(cost, cols)
    return cols


@st.composite
def costs(draw: st.DrawFn) -> np.ndarray:
    """Cost matrices of h <= m <= 6, with real costs or small integers (many ties)."""
    h = draw(st.integers(1, 5))
    m = draw(st.integers(h, 6))
    element = draw(
        st.sampled_from([st.floats(-10.0, 10.0, allow_nan=False), st.integers(0, 3).map(float)])
    )
    return np.array(draw(st.lists(st.lists(element, min_size=m, max_size=m), min_size=h,
                                  max_size=h)), dtype=np.float64)  # fmt: skip


@given(costs())
def test_the_assignment_is_one_to_one_at_the_enumerated_least_cost(cost: np.ndarray) -> None:
    h, m = cost.shape
    cols = solved(cost)
    assert len(set(cols.tolist())) == h and cols.min() >= 0 and cols.max() < m
    best = min(cost[np.arange(h), list(p)].sum() for p in itertools.permutations(range(m), h))
    assert cost[np.arange(h), cols].sum() == pytest.approx(best, rel=1e-12, abs=1e-9)


def test_more_rows_than_columns_are_refused() -> None:
    with pytest.raises(ValueError, match="at least as many columns as rows"):
        solved(np.zeros((3, 2)))


def test_ties_go_to_the_lower_column() -> None:
    assert solved(np.zeros((1, 4))).tolist() == [0]
    assert solved(np.zeros((3, 3))).tolist() == [0, 1, 2]
    assert solved(np.array([[1.0, 0.0, 0.0]])).tolist() == [1]


def rows_for(q: np.ndarray, y: np.ndarray, pairing: int = PAIR_ASSIGNMENT) -> list[int]:
    """The rows of ``q`` the targets ``y`` move, by assignment or (PAIR_MATCHED) nearest."""
    rows = np.full(len(y), -1, dtype=np.int64)
    if pairing == PAIR_ASSIGNMENT:
        assigned_rows(q, len(q), y, rows)
    else:
        paired_rows(q, len(q), y, pairing, rows)
    return rows.tolist()


VECTOR = st.lists(st.integers(-3, 3).map(float), min_size=3, max_size=3)


@given(st.lists(VECTOR, min_size=1, max_size=4), st.lists(VECTOR, min_size=1, max_size=6))
def test_each_vector_takes_its_share_of_the_targets_at_the_least_summed_distance(
    vectors: list[list[float]], targets: list[list[float]]
) -> None:
    q, y = np.array(vectors), np.array(targets)
    c, h = len(q), len(y)
    share = -(-h // c)
    rows = rows_for(q, y)
    assert np.bincount(rows, minlength=c).max() <= share
    gaps = ((y[:, None, :] - q[None, :, :]) ** 2).sum(axis=2)  # gaps[j, i]
    best = min(
        gaps[np.arange(h), list(p)].sum()
        for p in itertools.product(range(c), repeat=h)
        if np.bincount(p, minlength=c).max() <= share
    )
    assert gaps[np.arange(h), rows].sum() == pytest.approx(best, rel=1e-12, abs=1e-9)


def test_against_matched_pairing() -> None:
    q = np.array([[0.0, 3.0, 0.0], [1.0, 2.0, 1.0], [2.0, 1.0, 2.0], [3.0, 0.0, 3.0]])
    # Targets each nearest a different vector: both pairings move those vectors.
    y = np.array([[2.9, 0.2, 3.0], [0.1, 2.9, 0.0], [1.2, 1.9, 1.0]])
    assert rows_for(q, y) == rows_for(q, y, PAIR_MATCHED) == [3, 0, 1]
    # Targets all nearest the last vector: matched pairing moves it alone, assignment pairing
    # shares the vectors out, nearest first in total.
    far = np.array([[5.0, -2.0, 5.0], [4.0, -1.0, 4.0], [6.0, -3.0, 6.0]])
    assert rows_for(q, far, PAIR_MATCHED) == [3, 3, 3]
    assert sorted(rows_for(q, far)) == [1, 2, 3]
    # A lone target moves the nearest vector, the lower one on ties (as matched pairing).
    lone = np.array([[1.5, 1.5, 1.5]])
    assert rows_for(q, lone) == rows_for(q, lone, PAIR_MATCHED) == [1]
    # One vector takes every target; two vectors take two targets of three at most.
    assert rows_for(q[:1], far) == [0, 0, 0]
    assert np.bincount(rows_for(q[2:], far), minlength=2).max() == 2


def fork_start_set(pairing: str, n_objectives: int) -> np.ndarray:
    cfg = MOFQLConfig(gamma=0.9, K_max=10, targets="front", pairing=pairing,
                      step_size="constant", alpha_0=0.1, alpha_end=0.1, epochs=3000,
                      **UNIFORM_FRONT)  # fmt: skip
    agent = MOFQL(NoisyFork(n_objectives), cfg, seed=0)
    agent.learn()
    start = agent.q_set(0, 0)
    return start[np.argsort(start[:, 0])]


# Two objectives in the default suite; three (the step's n-objective path, a compile of its own
# of some 15 s on an empty cache) with -m slow. The kernel tests above are in three objectives.
@pytest.mark.parametrize("n_objectives", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_assignment_pairing_keeps_a_noisy_set_spread(n_objectives: int) -> None:
    fork = NoisyFork(n_objectives)
    # Both cells' targets are the same front moved along itself, so the least-cost sharing
    # pairs the vector at each place of the set with the target at the same place, in either
    # cell: the set keeps the front's shape exactly (docs/paper-notes.md says why).
    spread = fork_start_set("assignment", n_objectives)
    assert len(spread) == 3
    np.testing.assert_allclose(np.diff(spread, axis=0), 0.9 * np.diff(fork.front, axis=0),
                               atol=1e-9)  # fmt: skip
    # Matched pairing: every target of the cell whose front lies beyond is nearest the set's
    # last vector, which they pull alone; the set shrinks to a step's share of the front.
    matched = fork_start_set("matched", n_objectives)
    assert np.ptp(matched[:, 0]) < 0.3 * 0.9 * np.ptp(fork.front[:, 0]), matched
