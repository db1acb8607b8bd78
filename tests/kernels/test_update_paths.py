"""The shortcuts of the two-objective update give the full update's Q-set, bit for bit.

The full update writes all H x c candidates, filters them and prunes the front with the plain
(global-order) pruning; the shortcuts skip work when the candidates come in separated
clusters. Each case here runs both and compares, and counts how often the shortcut applied,
so that the comparison is not vacuous.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mofql import pareto
from mofql.kernels import update, update2d
from mofql.kernels.bundles import MOFQLParams, QTable
from mofql.kernels.variants import StepVariants
from mofql.pareto import workspace as ws
from reference import brute_nondominated_mask, reference_prune

# The rules of the update the learning step runs by default: row pairing, crowding pruning.
ROW_PAIRING = StepVariants(pairing=update.PAIR_ROW, pruning=update.PRUNE_CROWDING)


def _sorted_front(points: np.ndarray) -> np.ndarray:
    front = points[brute_nondominated_mask(points)]
    return front[np.argsort(front[:, 0], kind="stable")]


def full_update(q: np.ndarray, reward: np.ndarray, gamma: float, step: float,
                q_star: np.ndarray, k_max: int, plain: bool = True) -> np.ndarray:  # fmt: skip
    """The update of (25)-(26): every candidate, the filter, and the pruning in the global order
    (in plain Python, or with ``plain=False`` by the general n-objective kernels, which are
    tested against the plain ones elsewhere and are much faster on large fronts)."""
    cands = np.array([qi + step * (reward + gamma * t - qi) for t in q_star for qi in q])
    if plain:
        return reference_prune(_sorted_front(cands), k_max)
    front = pareto.nondominated(cands)
    return pareto.prune(front[np.argsort(front[:, 0], kind="stable")], k_max)


def edges_update(q: np.ndarray, reward: np.ndarray, gamma: float, step: float,
                 q_star: np.ndarray, k_max: int) -> np.ndarray | None:  # fmt: skip
    """The update by the clusters' edges alone (the step's own stages), or None where that
    shortcut does not apply."""
    work = ws.new_workspace(len(q) * len(q_star))
    qq = np.ascontiguousarray(q)
    m = update2d.cluster_edges_xy(qq, len(q), reward, gamma, step, q_star, k_max, work)
    if m < 0:
        return None
    front = ws.front(work)
    kept = update2d.prune_row_front_2d(m, update2d.PATH_EDGES, k_max, work, front)
    rows, i = [], 0
    for _ in range(kept):
        rows.append(i)
        i = ws.prune_next(work)[i]
    return np.c_[front.x[rows], front.y[rows]]


def kernel_update(q: np.ndarray, reward: np.ndarray, gamma: float, step: float,
                  q_star: np.ndarray, k_max: int) -> np.ndarray:  # fmt: skip
    """The learning step's update_rule, whichever path it takes."""
    c = len(q)
    q_sets = np.zeros((1, 1, max(k_max, c), 2))
    q_sets[0, 0, :c] = q
    counts = np.array([[c]], dtype=np.int64)
    params = update_params(gamma=gamma, rates=np.array([step, 0.0]), k_max=k_max)
    work = ws.new_workspace(max(k_max, c) * len(q_star))
    candidates = np.zeros((max(k_max, c) * len(q_star), 2))
    table = QTable(q_sets, counts, np.zeros((1, 1)), np.empty(0, np.int64), np.zeros(1, np.int64))
    update.update_rule(ROW_PAIRING, table, 0, 0, 1.0, reward, q_star, params, candidates, work)
    return q_sets[0, 0, : counts[0, 0]].copy()


def update_params(**given: object) -> MOFQLParams:
    """MOFQLParams for an update alone: what it reads is given, the rest is neutral."""
    fields: dict[str, object] = {
        "gamma": 0.0, "tau": 0.0, "rates": np.array([1.0, 0.0]), "k_max": 1,
        "use_fixed_ref": False, "fixed_ref": np.zeros(2), "angles": np.zeros(1),
        "weights": np.zeros((1, 2)), "action_values": np.zeros((1, 1)), "discrete": False,
        "visit_power": 0.0, "alpha_floor": 0.0,
    }  # fmt: skip
    fields.update(given)
    return MOFQLParams(**fields)


def clustered_case(
    rng: np.random.Generator, c: int, h: int, grid: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A sorted front of c vectors and h targets near a front (on a coarse grid if asked)."""
    t = np.sort(rng.uniform(0.0, np.pi / 2, c))
    q = _sorted_front(np.c_[np.cos(t), np.sin(t)] * 3.0)
    u = np.sort(rng.uniform(0.0, np.pi / 2, h))
    q_star = np.c_[np.cos(u), np.sin(u)] * rng.uniform(1.0, 5.0)
    q_star += rng.normal(scale=0.3, size=q_star.shape)  # some targets dominated
    if grid:
        q_star = np.round(q_star * 4) / 4  # equal coordinates among the targets
    reward = rng.normal(scale=0.1, size=2)
    return q, np.ascontiguousarray(q_star), reward


@pytest.mark.parametrize("grid", [False, True])
def test_edge_update_equals_the_full_update(grid: bool) -> None:
    rng = np.random.default_rng(7 if grid else 3)
    applied = 0
    cases = 120
    for _ in range(cases):
        c = int(rng.integers(3, 31))
        h = int(rng.integers(3, 10))
        k_max = int(rng.integers(2, 31))
        q, q_star, reward = clustered_case(rng, c, h, grid)
        step = 10.0 ** rng.uniform(-6, -1)
        expected = full_update(q, reward, 0.8, step, q_star, k_max, plain=False)
        got = edges_update(q, reward, 0.8, step, q_star, k_max)
        if got is not None:
            applied += 1
            np.testing.assert_array_equal(got, expected)
        np.testing.assert_array_equal(kernel_update(q, reward, 0.8, step, q_star, k_max), expected)
    assert applied > cases // 5, applied  # the shortcut was exercised


@settings(max_examples=200)
@given(
    st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6)), min_size=1, max_size=12),
    st.lists(st.tuples(st.integers(-4, 4), st.integers(-4, 4)), min_size=1, max_size=6),
    st.sampled_from([1e-12, 1e-3, 0.125, 0.5]),
    st.integers(2, 12),
)
def test_every_update_path_equals_the_full_update_on_coarse_values(
    qs: list[tuple[int, int]], ts: list[tuple[int, int]], step: float, k_max: int
) -> None:
    # Coarse values: equal coordinates, targets that tie or dominate one another, steps so
    # small that rounding merges candidates, and clusters that overlap.
    q = _sorted_front(np.array(qs, float))
    q_star = np.ascontiguousarray(np.array(ts, float))
    reward = np.array([0.25, -0.5])
    expected = full_update(q, reward, 0.5, step, q_star, k_max)
    got = edges_update(q, reward, 0.5, step, q_star, k_max)
    if got is not None:
        np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(kernel_update(q, reward, 0.5, step, q_star, k_max), expected)


def test_matched_pairing_moves_the_lower_of_two_equally_near_vectors() -> None:
    # The target (1, 1) is as near (0, 2) as (2, 0): the lower row moves, the other stays out.
    q = np.array([[0.0, 2.0], [2.0, 0.0]])
    candidates = np.zeros((1, 2))
    matched = StepVariants(pairing=update.PAIR_MATCHED)
    m = update.pair_candidates(matched, q, 2, np.zeros(2), 1.0, 0.5, np.array([[1.0, 1.0]]),
                               candidates)  # fmt: skip
    assert m == 1
    np.testing.assert_array_equal(candidates[0], [0.5, 1.5])  # (0, 2) + 0.5 ((1, 1) - (0, 2))
    q = q[::-1].copy()
    update.pair_candidates(matched, q, 2, np.zeros(2), 1.0, 0.5, np.array([[1.0, 1.0]]),
                           candidates)  # fmt: skip
    np.testing.assert_array_equal(candidates[0], [1.5, 0.5])
