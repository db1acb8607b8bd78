"""The Pareto-set math: the paper's examples, properties, and exact references."""

from __future__ import annotations

import math

import moocore
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from mofql import pareto
from mofql.pareto import front2d, prune2d
from mofql.pareto import workspace as ws
from reference import (
    brute_nondominated_mask,
    mixed_point_sets,
    point_sets,
    reference_crowding,
    reference_prune,
)

# ---------------------------------------------------------------------------------------------
# The paper's numbers
# ---------------------------------------------------------------------------------------------


def test_example_2_corrected_value_function() -> None:
    # Example 2 of the paper, gamma = 0.9; its erratum (docs/paper-notes.md) gives the correct
    # ND set of V*(s1).
    gamma = 0.9
    v2 = pareto.nondominated([[1, 6], [8, 1], [9, 1]])
    v3 = pareto.nondominated([[6, 7], [8, 4], [7, 1]])
    v4 = pareto.nondominated([[5, 3], [7, 1], [6, 3]])
    np.testing.assert_array_equal(v2, [[1, 6], [9, 1]])
    np.testing.assert_array_equal(v3, [[6, 7], [8, 4]])
    np.testing.assert_array_equal(v4, [[7, 1], [6, 3]])
    union = np.vstack(
        [
            pareto.set_add([[2, 10]], gamma * v2),
            pareto.set_add([[7, 1]], gamma * v3),
            pareto.set_add([[8, 11]], gamma * v4),
        ]
    )
    # The third action's vectors, corrected (docs/paper-notes.md, Example 2).
    np.testing.assert_allclose(union[4:], [[14.3, 11.9], [13.4, 13.7]])
    v1 = pareto.nondominated(union)
    expected = np.array([[2.9, 15.4], [13.4, 13.7], [14.3, 11.9]])
    np.testing.assert_allclose(v1[np.lexsort(v1.T[::-1])], expected[np.lexsort(expected.T[::-1])])


def test_example_3_global_set() -> None:
    # Example 3: G*_l = ND of the union of the three actions' Q-sets, in input order.
    q1 = [[10, 1], [9, 3], [5, 4]]
    q2 = [[6, 1], [8, 3], [2, 4]]
    q3 = [[9, 7], [8, 8]]
    g = pareto.nondominated(np.vstack([q1, q2, q3]))
    np.testing.assert_array_equal(g, [[10, 1], [9, 7], [8, 8]])


def test_equation_24_set_addition() -> None:
    out = pareto.set_add([[2, 3], [4, 6]], [[1, 2], [4, 3], [6, 1]])
    np.testing.assert_array_equal(out, [[3, 5], [6, 6], [8, 4], [5, 8], [8, 9], [10, 7]])


def test_set_sub_row_order_and_inverse() -> None:
    V = np.array([[2.0, 3.0], [4.0, 6.0]])
    W = np.array([[1.0, 2.0], [4.0, 3.0], [6.0, 1.0]])
    diff = pareto.set_sub(V, W)
    np.testing.assert_array_equal(diff, [[1, 1], [-2, 0], [-4, 2], [3, 4], [0, 3], [-2, 5]])
    # (V ⊕ W) ⊖ W holds every V[i] at the rows (i*h + j)*h + j.
    back = pareto.set_sub(pareto.set_add(V, W), W)
    h = W.shape[0]
    for i in range(V.shape[0]):
        for j in range(h):
            np.testing.assert_array_equal(back[(i * h + j) * h + j], V[i])


# ---------------------------------------------------------------------------------------------
# The non-dominated filter
# ---------------------------------------------------------------------------------------------


@given(mixed_point_sets(max_obj=5))
def test_filter_equals_brute_force(points: np.ndarray) -> None:
    np.testing.assert_array_equal(pareto.nondominated_mask(points), brute_nondominated_mask(points))


@given(mixed_point_sets(max_obj=4), st.randoms(use_true_random=False))
def test_filter_properties(points: np.ndarray, rnd: object) -> None:
    kept = pareto.nondominated(points)
    # Idempotent.
    np.testing.assert_array_equal(pareto.nondominated(kept), kept)
    # A subset with no duplicates and nothing dominated inside.
    for i, u in enumerate(kept):
        assert any(np.array_equal(u, p) for p in points)
        for j, v in enumerate(kept):
            if i != j:
                assert not np.all(v >= u), "a kept vector is dominated or duplicated"
    # Everything left out is dominated by, or equal to, something kept.
    for p in points:
        assert any(np.all(u >= p) for u in kept)
    # Order-invariant as a set.
    perm = np.random.default_rng(len(points)).permutation(len(points))
    shuffled = pareto.nondominated(points[perm])
    key = lambda a: sorted(map(tuple, a))  # noqa: E731
    assert key(shuffled) == key(kept)


@pytest.mark.parametrize("n_obj", [2, 3, 4])
def test_filter_recovers_known_front_among_dominated_points(n_obj: int) -> None:
    # MO-Gymnasium's generator: a known front on the simplex, plus points below it.
    rng = np.random.default_rng(n_obj)
    front = rng.dirichlet(np.ones(n_obj), size=40)
    below = front[rng.integers(0, 40, 200)] - rng.uniform(0.0, 0.2, (200, n_obj))
    below[np.arange(200), rng.integers(0, n_obj, 200)] -= 1e-3  # strictly dominated
    points = np.vstack([below, front, front[:5]])  # duplicates of front points too
    perm = rng.permutation(len(points))
    kept = pareto.nondominated(points[perm])
    assert sorted(map(tuple, kept)) == sorted(map(tuple, front))


def test_filter_keeps_first_of_identical_vectors() -> None:
    mask = pareto.nondominated_mask([[1, 2], [0, 0], [1, 2], [2, 1], [1, 2]])
    np.testing.assert_array_equal(mask, [True, False, False, True, False])


def test_filter_single_objective_and_empty() -> None:
    np.testing.assert_array_equal(pareto.nondominated_mask([[1.0], [3.0], [3.0]]), [0, 1, 0])
    assert pareto.nondominated(np.empty((0, 3))).shape == (0, 3)


# ---------------------------------------------------------------------------------------------
# Hypervolume
# ---------------------------------------------------------------------------------------------


def test_hypervolume_hand_values() -> None:
    # Staircase of (10,1), (9,7), (8,8) over (0,0): 10*1 + 9*6 + 8*1 = 72.
    assert pareto.hypervolume([[10, 1], [9, 7], [8, 8]], [0, 0]) == 72.0
    # A point on or below the reference in one objective adds nothing.
    assert pareto.hypervolume([[10, 1], [5, 0], [-1, 20]], [0, 0]) == 10.0
    assert pareto.hypervolume(np.empty((0, 2)), [0, 0]) == 0.0
    # Two 3-D boxes [0,2]x[0,1]x[0,1] and [0,1]x[0,2]x[0,1]: 2 + 2 - 1 = 3.
    assert pareto.hypervolume([[2, 1, 1], [1, 2, 1]], [0, 0, 0]) == 3.0


@pytest.mark.parametrize("n_obj", [2, 3, 4])
@pytest.mark.parametrize("seed", range(6))
def test_hypervolume_equals_moocore(n_obj: int, seed: int) -> None:
    rng = np.random.default_rng(100 * n_obj + seed)
    m = int(rng.integers(1, 60))
    points = rng.normal(size=(m, n_obj))
    if seed % 2:
        points = np.round(points, 1)  # ties and duplicates
    ref = np.full(n_obj, -1.0)
    expected = moocore.hypervolume(points, ref=ref, maximise=True)
    assert pareto.hypervolume(points, ref) == pytest.approx(expected, rel=1e-12, abs=1e-14)


@given(point_sets(min_rows=1, max_rows=15, max_obj=4, coarse=False))
def test_hypervolume_matches_moocore_property(points: np.ndarray) -> None:
    ref = points.min(axis=0) - 1.0
    expected = moocore.hypervolume(points, ref=ref, maximise=True)
    assert pareto.hypervolume(points, ref) == pytest.approx(expected, rel=1e-9, abs=1e-9)


@given(mixed_point_sets(max_obj=2), st.data())
def test_two_objective_python_paths_equal_the_compiled_kernels(
    points: np.ndarray, data: st.DataObject
) -> None:
    # Callers outside the compiled step get numpy versions of the two-objective filter and
    # hypervolume (nothing to compile); the learning step uses the kernels: the same bits.
    from mofql.pareto import nd

    np.testing.assert_array_equal(pareto.nondominated_mask(points), nd.nondominated_mask_2d(points))
    low = points.min(axis=0) if len(points) else np.zeros(2)
    ref = low - data.draw(st.sampled_from([0.0, 0.5, 3.0]))
    assert pareto.hypervolume(points, ref).hex() == float(nd.hypervolume_2d(points, ref)).hex()


@pytest.mark.parametrize("seed", range(4))
def test_two_objective_python_paths_equal_the_kernels_on_large_sets(seed: int) -> None:
    from mofql.pareto import nd

    rng = np.random.default_rng(seed)
    points = rng.normal(size=(3000, 2)) * 10.0 ** rng.uniform(-3, 3)
    if seed % 2:
        points = np.round(points, 1)  # many ties and duplicates
    ref = np.quantile(points, 0.3, axis=0)  # part of the set below the reference
    np.testing.assert_array_equal(pareto.nondominated_mask(points), nd.nondominated_mask_2d(points))
    assert pareto.hypervolume(points, ref).hex() == float(nd.hypervolume_2d(points, ref)).hex()


@given(point_sets(min_rows=0, max_rows=12, max_obj=4), st.data())
def test_hypervolume_monotone_and_dominated_invariant(
    points: np.ndarray, data: st.DataObject
) -> None:
    n = points.shape[1]
    ref = np.full(n, -5.0)
    base = pareto.hypervolume(points, ref)
    extra = np.array(data.draw(st.lists(st.integers(-4, 4), min_size=n, max_size=n)), float)
    assert pareto.hypervolume(np.vstack([points, extra]), ref) >= base
    if len(points):
        dominated = points[data.draw(st.integers(0, len(points) - 1))] - 0.5
        assert pareto.hypervolume(np.vstack([points, dominated]), ref) == pytest.approx(base)


@given(st.lists(st.floats(-5, 5, allow_nan=False), min_size=1, max_size=5))
def test_hypervolume_of_one_vector_is_its_box(values: list[float]) -> None:
    p = np.array([values])
    ref = p[0] - np.arange(1, len(values) + 1)
    assert pareto.hypervolume(p, ref) == pytest.approx(math.factorial(len(values)))


# ---------------------------------------------------------------------------------------------
# Crowding distance and pruning
# ---------------------------------------------------------------------------------------------


def test_crowding_distance_hand_values() -> None:
    # Sorted by objective 1: (0,4) (1,3) (3,1) (4,0); spreads 4 and 4.
    d = pareto.crowding_distance([[0, 4], [1, 3], [3, 1], [4, 0]])
    np.testing.assert_array_equal(
        d, [np.inf, (3 - 0) / 4 + (4 - 1) / 4, (4 - 1) / 4 + (3 - 0) / 4, np.inf]
    )
    # An objective with no spread adds 0 to every vector, ends included.
    np.testing.assert_array_equal(
        pareto.crowding_distance([[1, 5], [2, 5], [3, 5]]), [np.inf, 1.0, np.inf]
    )
    np.testing.assert_array_equal(pareto.crowding_distance([[1, 5]]), [0.0])


@given(mixed_point_sets(min_rows=0, max_rows=20, max_obj=4))
def test_crowding_distance_equals_reference(points: np.ndarray) -> None:
    np.testing.assert_array_equal(pareto.crowding_distance(points), reference_crowding(points))


@given(mixed_point_sets(min_rows=1, max_rows=30, max_obj=4), st.integers(1, 30))
def test_prune_equals_full_recomputation(points: np.ndarray, k: int) -> None:
    np.testing.assert_array_equal(pareto.prune(points, k), reference_prune(points, k))


@given(point_sets(min_rows=2, max_rows=40, min_obj=2, max_obj=2, coarse=False), st.integers(2, 40))
def test_prune_keeps_ends_and_size(points: np.ndarray, k: int) -> None:
    front = pareto.nondominated(points)
    assume(len(front) >= 2)
    pruned = pareto.prune(front, k)
    assert len(pruned) == min(k, len(front))
    for obj in range(2):
        assert front[:, obj].max() in pruned[:, obj]
    # The survivors are a subsequence of the input.
    positions = [int(np.flatnonzero((front == row).all(axis=1))[0]) for row in pruned]
    assert positions == sorted(positions)


@given(mixed_point_sets(min_rows=0, max_rows=80, min_obj=1, max_obj=5))
def test_lex_order_is_the_stable_sorts_from_the_last_objective(points: np.ndarray) -> None:
    # The kernel's one merge sort against its definition: stable sorts by each objective,
    # descending, from the least significant (the last) to the most.
    from mofql.pareto.nd import lex_descending_order

    expected = np.arange(points.shape[0])
    for k in range(points.shape[1] - 1, -1, -1):
        expected = expected[np.argsort(-points[expected, k], kind="stable")]
    np.testing.assert_array_equal(lex_descending_order(points), expected)


@pytest.mark.parametrize("m", [3, 511, 512, 3000])
def test_column_order_is_the_stable_argsort_on_both_sides_of_the_radix_threshold(m: int) -> None:
    from mofql.pareto.crowding import RADIX_MIN, column_order

    assert RADIX_MIN == 512  # the sizes above straddle it
    rng = np.random.default_rng(m)
    points = rng.normal(scale=100.0, size=(m, 3))
    points[:, 1] = np.round(points[:, 1] / 50.0)  # many ties, kept in input order
    special = [0.0, -0.0, np.inf, -np.inf, 5e-324, -5e-324, 1e308, -1e308]
    rows = rng.integers(0, m, size=min(m, 40))
    points[rows, 2] = rng.choice(special, size=rows.size)  # -0.0 ties with 0.0
    for k in range(3):
        np.testing.assert_array_equal(
            column_order(points, k), np.argsort(points[:, k], kind="stable"), err_msg=f"k={k}"
        )


def test_prune_of_a_set_sorted_by_radix_equals_full_recomputation() -> None:
    # 600 rows: the pruning's objective orders come from the radix sort.
    rng = np.random.default_rng(5)
    raw = np.round(np.abs(rng.normal(size=(4000, 3))), 2)
    front = pareto.nondominated(raw / np.linalg.norm(raw, axis=1, keepdims=True))[:600]
    assert len(front) == 600
    np.testing.assert_array_equal(pareto.prune(front, 560), reference_prune(front, 560))


def test_prune_tie_removes_the_last() -> None:
    # Evenly spaced points: the three interior ones tie; the last of them goes first.
    pts = np.array([[0, 4], [1, 3], [2, 2], [3, 1], [4, 0]], float)
    np.testing.assert_array_equal(pareto.prune(pts, 4), pts[[0, 1, 2, 4]])
    np.testing.assert_array_equal(pareto.prune(pts, 2), pts[[0, 4]])
    np.testing.assert_array_equal(pareto.prune(pts, 1), pts[[0]])


# ---------------------------------------------------------------------------------------------
# Direction choice
# ---------------------------------------------------------------------------------------------


def reference_choose(points: np.ndarray, angles: np.ndarray) -> list[int]:
    lo, hi = points.min(axis=0), points.max(axis=0)
    spread = hi - lo
    unit = np.where(spread > 0, (points - lo) / np.where(spread > 0, spread, 1), 0.0)
    phi = [math.pi / 4 if (x == 0 and y == 0) else math.atan2(y, x) for x, y in unit]
    norm = [math.sqrt(x * x + y * y) for x, y in unit]
    out = []
    for theta in angles:
        # Smallest gap, then largest norm, then lowest index.
        gaps = [abs(p - theta) for p in phi]
        near = [i for i in range(len(points)) if gaps[i] <= min(gaps) + 1e-12]
        out.append(min(near, key=lambda i: (-norm[i], i)))
    return out


def test_direction_angles() -> None:
    np.testing.assert_allclose(pareto.direction_angles(5), np.deg2rad([0, 22.5, 45, 67.5, 90]))
    np.testing.assert_array_equal(pareto.direction_angles(1), [math.pi / 4])
    assert pareto.direction_angles(9)[0] == 0.0
    assert pareto.direction_angles(9)[-1] == math.pi / 2


def test_choose_by_angle_example_3() -> None:
    # G*_l of Example 3 normalised: (1,0), (0.5, 6/7), (0,1). theta=0 -> (10,1); 90 deg -> (8,8).
    g = np.array([[10, 1], [9, 7], [8, 8]], float)
    chosen = pareto.choose_by_angle(g, pareto.direction_angles(3))
    # atan2(6/7, 1/2) = 59.7 deg is nearer 45 than (0,1) at 90 or (1,0) at 0.
    np.testing.assert_array_equal(chosen, [0, 1, 2])


def test_choose_by_angle_ties() -> None:
    # (1,0) and (0,1) are both 45 degrees from the 45-degree line; (1,1) is on it.
    pts = np.array([[1, 0], [0, 1]], float)
    np.testing.assert_array_equal(pareto.choose_by_angle(pts, [math.pi / 4]), [0])
    # Same angle, larger norm wins: (0.5, 0.5) and (1, 1) after normalisation.
    pts = np.array([[0, 0], [1, 1], [2, 2], [2, 2]], float)
    np.testing.assert_array_equal(pareto.choose_by_angle(pts, [0.0, math.pi / 4]), [2, 2])
    # A single vector normalises to the origin (angle pi/4) and is chosen for every line.
    np.testing.assert_array_equal(pareto.choose_by_angle([[3, 4]], [0.0, 1.0]), [0, 0])


@given(mixed_point_sets(min_rows=1, max_rows=20, min_obj=2, max_obj=2), st.integers(1, 9))
def test_choose_by_angle_equals_reference(points: np.ndarray, H: int) -> None:
    angles = pareto.direction_angles(H)
    assert pareto.choose_by_angle(points, angles).tolist() == reference_choose(points, angles)


@given(mixed_point_sets(min_rows=1, max_rows=20, min_obj=2, max_obj=2), st.data())
def test_weights_choose_as_angles_in_two_objectives(
    points: np.ndarray, data: st.DataObject
) -> None:
    # For n = 2 the weight form is the angle rule at the weights' own angles, ties included.
    weights = np.array(
        data.draw(
            st.lists(
                st.sampled_from([[1, 0], [0, 1], [1, 1], [2, 1], [1, 3], [0.3, 0.7]]),
                min_size=1,
                max_size=6,
            )
        ),
        float,
    )
    angles = np.arctan2(weights[:, 1], weights[:, 0])
    np.testing.assert_array_equal(
        pareto.choose_by_weights(points, weights), pareto.choose_by_angle(points, angles)
    )


@given(point_sets(min_rows=2, max_rows=25, min_obj=2, max_obj=2, coarse=False), st.integers(1, 9))
def test_weights_at_line_angles_choose_as_the_lines(points: np.ndarray, H: int) -> None:
    # Weights (cos theta, sin theta) for the lines of (21) choose what the lines choose. (On
    # exact ties the 1-ulp error of atan2(sin, cos) could matter; a front of continuous values
    # has none but at 45 degrees, where the round trip is exact.)
    front = pareto.nondominated(points)
    assume(len(front) >= 2)
    angles = pareto.direction_angles(H)
    weights = pareto.unit_vectors(angles)  # the kernel's cos and sin (the C library's)
    np.testing.assert_array_equal(
        pareto.choose_by_weights(front, weights), pareto.choose_by_angle(front, angles)
    )


@given(point_sets(min_rows=2, max_rows=25, min_obj=2, max_obj=2, coarse=False), st.integers(1, 9))
def test_cosine_rule_in_three_objectives_agrees_with_angle_rule(points: np.ndarray, H: int) -> None:
    # A constant third objective: the 3-D cosine rule must pick what the 2-D angle rule picks.
    front = pareto.nondominated(points)
    assume(len(front) >= 2)
    angles = pareto.direction_angles(H)
    weights = np.c_[pareto.unit_vectors(angles), np.zeros(H)]
    lifted = np.c_[front, np.full(len(front), 7.0)]
    np.testing.assert_array_equal(
        pareto.choose_by_weights(lifted, weights), pareto.choose_by_angle(front, angles)
    )


def test_choose_by_weights_three_objectives() -> None:
    pts = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.6, 0.6, 0.0]], float)
    w = pareto.simplex_lattice(3, 2)  # (1,0,0) (.5,.5,0) (.5,0,.5) (0,1,0) (0,.5,.5) (0,0,1)
    # (.5,0,.5) ties (1,0,0) and (0,0,1) at cosine 1/sqrt 2: equal norms, lower index wins.
    np.testing.assert_array_equal(pareto.choose_by_weights(pts, w), [0, 3, 0, 1, 1, 2])


def test_simplex_lattice() -> None:
    lat = pareto.simplex_lattice(3, 4)
    assert lat.shape == (math.comb(6, 2), 3)
    np.testing.assert_allclose(lat.sum(axis=1), 1.0)
    np.testing.assert_array_equal(lat[0], [1, 0, 0])
    np.testing.assert_array_equal(lat[-1], [0, 0, 1])
    assert len({tuple(r) for r in lat}) == len(lat)
    np.testing.assert_allclose(pareto.simplex_lattice(2, 2), [[1, 0], [0.5, 0.5], [0, 1]])


# ---------------------------------------------------------------------------------------------
# The two-objective fast paths of the learning loop agree with the general kernels
# ---------------------------------------------------------------------------------------------


@given(mixed_point_sets(min_rows=0, max_rows=40, min_obj=2, max_obj=2), st.integers(1, 30))
def test_sorted_2d_paths_equal_the_general_kernels(points: np.ndarray, k: int) -> None:
    m = len(points)
    owner = np.zeros(m, dtype=np.int64)
    index = np.empty(m, dtype=np.int64)
    count = front2d.nondominated_sorted_2d(np.ascontiguousarray(points), m, owner, index)
    front = points[index[:count]]
    expected = pareto.nondominated(points)
    np.testing.assert_array_equal(front, expected[np.argsort(expected[:, 0], kind="stable")])
    assert np.all(np.diff(front[:, 0]) > 0)
    ref = np.array([-5.0, -5.0])
    # The same volume; the general sweep may add a tied slab in two pieces (rounding).
    expected_hv = pareto.hypervolume(points, ref)
    assert front2d.hypervolume_sorted_2d(front, count, ref) == pytest.approx(expected_hv, rel=1e-12)
    keep = np.empty(count, dtype=np.bool_)
    kept = prune2d.prune_sorted_2d(front, count, k, keep)
    np.testing.assert_array_equal(front[keep[:count]], pareto.prune(front, k))
    assert kept == min(k, count)


def test_sorted_2d_filter_prefers_the_lowest_owner() -> None:
    pts = np.array([[1.0, 2.0], [1.0, 2.0], [2.0, 1.0], [0.5, 0.5]])
    owner = np.array([3, 1, 2, 0], dtype=np.int64)
    index = np.empty(4, dtype=np.int64)
    count = front2d.nondominated_sorted_2d(pts, 4, owner, index)
    assert index[:count].tolist() == [1, 2]


# ---------------------------------------------------------------------------------------------
# The learning step's workspace kernels (structure of arrays) agree with the row-wise ones
# ---------------------------------------------------------------------------------------------


def _sorted_front_from_runs(runs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Load the runs into a workspace, merge, filter: the front and its owners."""
    m = sum(len(r) for r in runs)
    work = ws.new_workspace(max(m, len(runs)))
    cand = ws.cand(work)
    at = 0
    for r, run in enumerate(runs):
        ws.runs(work)[r] = at
        cand.x[at : at + len(run)] = run[:, 0]
        cand.y[at : at + len(run)] = run[:, 1]
        cand.tag[at : at + len(run)] = r
        at += len(run)
    k = front2d.sorted_front_xy(work, m, len(runs))
    f = ws.front(work)
    return np.c_[f.x[:k], f.y[:k]], f.tag[:k].copy()


def _load_front(
    front: np.ndarray, n_rows: int = 0
) -> tuple[tuple[np.ndarray, np.ndarray], ws.Workspace]:
    """A workspace (for at least ``n_rows`` rows) whose ``front`` view holds ``front``: (its x
    and y, the workspace)."""
    work = ws.new_workspace(max(len(front), n_rows))
    f = ws.front(work)
    f.x[: len(front)] = front[:, 0]
    f.y[: len(front)] = front[:, 1]
    return (f.x, f.y), work


def _linked_rows(nxt: np.ndarray, kept: int, m: int) -> list[int]:
    """The rows of a pruning's linked list of kept rows, checking that it ends after them."""
    rows, i = [], 0
    for _ in range(kept):
        rows.append(i)
        i = nxt[i]
    assert i == m  # the list ends after the last kept row
    return rows


@given(st.lists(mixed_point_sets(min_rows=1, max_rows=12, min_obj=2, max_obj=2), max_size=9))
def test_merged_runs_give_the_sorted_filter(runs: list[np.ndarray]) -> None:
    # Runs in any order (sorted or not) give the front and owners of the sorting filter.
    front, owners = _sorted_front_from_runs(runs)
    points = np.vstack(runs) if runs else np.empty((0, 2))
    owner = np.concatenate([np.full(len(r), i) for i, r in enumerate(runs)] + [[]]).astype(np.int64)
    index = np.empty(len(points), dtype=np.int64)
    count = front2d.nondominated_sorted_2d(np.ascontiguousarray(points), len(points), owner, index)
    np.testing.assert_array_equal(front, points[index[:count]])
    np.testing.assert_array_equal(owners, owner[index[:count]])


@given(st.lists(mixed_point_sets(min_rows=0, max_rows=12, min_obj=2, max_obj=2), min_size=1,
                max_size=6))  # fmt: skip
def test_rule_global_front_is_the_filter_of_the_union(sets: list[np.ndarray]) -> None:
    # G*_l from a rule's sorted action sets (some empty): the sorting filter's front of their
    # union, each vector owned by the lowest action holding it.
    sorted_sets = []
    for points in sets:
        front = points[brute_nondominated_mask(points)] if len(points) else points
        sorted_sets.append(front[np.argsort(front[:, 0])])
    k_max = 12
    q_sets = np.zeros((1, len(sets), k_max, 2))
    counts = np.zeros((1, len(sets)), dtype=np.int64)
    for a, front in enumerate(sorted_sets):
        q_sets[0, a, : len(front)] = front
        counts[0, a] = len(front)
    work = ws.new_workspace(k_max * len(sets))
    f = ws.front(work)
    k = front2d.global_front_2d(q_sets, counts, 0, work)
    union = np.vstack(sorted_sets)
    owner = np.concatenate([np.full(len(f), a) for a, f in enumerate(sorted_sets)]).astype(np.int64)
    index = np.empty(len(union), dtype=np.int64)
    count = front2d.nondominated_sorted_2d(np.ascontiguousarray(union), len(union), owner, index)
    np.testing.assert_array_equal(f.x[:k], union[index[:count], 0])
    np.testing.assert_array_equal(f.y[:k], union[index[:count], 1])
    np.testing.assert_array_equal(f.tag[:k], owner[index[:count]])


@given(mixed_point_sets(min_rows=1, max_rows=40, min_obj=2, max_obj=2), st.integers(1, 12))
def test_sorted_direction_choice_equals_the_full_scan(points: np.ndarray, H: int) -> None:
    front, _ = _sorted_front_from_runs([points])
    angles = pareto.direction_angles(H)
    (x, y), work = _load_front(front, H)
    front2d.choose_by_angle_xy(x, y, len(front), angles, work)
    assert ws.angles(work).chosen[:H].tolist() == pareto.choose_by_angle(front, angles).tolist()


@given(mixed_point_sets(min_rows=1, max_rows=40, min_obj=2, max_obj=2), st.integers(1, 12))
def test_the_readouts_direction_choice_is_the_full_scans(points: np.ndarray, H: int) -> None:
    # choose_directions (the readout's) sends a sorted front to the learning step's sorted
    # choice and anything else to the full scan: the same rows either way, also for policy
    # angles that are not the H direction lines.
    from mofql.pareto import choose_directions

    front, _ = _sorted_front_from_runs([points])
    for angles in (pareto.direction_angles(H), np.linspace(0.1, 1.3, H)):
        expected = pareto.choose_by_angle(front, angles).tolist()
        assert front2d.choose_sorted_by_angle(front, angles).tolist() == expected
        assert choose_directions(front, angles, None).tolist() == expected
        shuffled = front[::-1]  # not sorted by objective 1: the full scan
        expected = pareto.choose_by_angle(shuffled, angles).tolist()
        assert choose_directions(shuffled, angles, None).tolist() == expected


def test_sorted_direction_choice_on_a_quarter_circle_with_near_ties() -> None:
    # Points on a quarter circle whose angles sit a hair either side of the directions, some
    # within the tie tolerance and some just beyond it: the bisection must find what the full
    # scan finds. (The plain-Python reference computes norms with sqrt rather than hypot, so
    # among three-way ties within an ulp of norm it may differ; the kernel is the standard.)

    angles = pareto.direction_angles(9)
    near = [angles + 3e-13, angles - 3e-13, angles + 5e-12, angles - 4e-12]
    t = np.sort(np.r_[np.concatenate(near), np.linspace(0, math.pi / 2, 101)])[::-1]
    t = np.clip(t, 0.0, math.pi / 2)
    front = np.unique(np.c_[np.cos(t), np.sin(t)], axis=0)
    front = front[np.argsort(front[:, 0])]
    front = front[np.r_[True, np.diff(front[:, 1]) < 0]]
    (x, y), work = _load_front(front, len(angles))
    front2d.choose_by_angle_xy(x, y, len(front), angles, work)
    chosen = ws.angles(work).chosen[: len(angles)]
    assert chosen.tolist() == pareto.choose_by_angle(front, angles).tolist()


def _prune_xy_rows(front: np.ndarray, k: int, group: np.ndarray | None = None) -> list[int]:
    """Rows kept by the workspace pruning (by the grouped one if ``group`` is given)."""
    m = len(front)
    (x, y), work = _load_front(front)
    if group is None:
        kept = prune2d.prune_xy(x, y, m, k, work)
    else:
        labels = np.ascontiguousarray(group, dtype=np.int64)
        kept = prune2d.prune_grouped_xy(x, y, labels, m, k, work)
    return _linked_rows(ws.prune(work).nxt, kept, m)


@given(mixed_point_sets(min_rows=0, max_rows=60, min_obj=2, max_obj=2), st.integers(1, 30))
def test_workspace_pruning_equals_the_general_pruning(points: np.ndarray, k: int) -> None:
    front, _ = _sorted_front_from_runs([points])
    np.testing.assert_array_equal(front[_prune_xy_rows(front, k)], pareto.prune(front, k))


@given(
    st.lists(st.sampled_from([0.5, 1.0, 2.0, 3.0, np.inf]) | st.floats(0, 10), min_size=1),
    st.data(),
)
def test_pruning_selection_finds_the_rth_largest(values: list[float], data: st.DataObject) -> None:
    v = np.array([7.0, *values, 7.0])  # a margin either side, outside the range searched
    r = data.draw(st.integers(1, len(values)))
    buf = np.zeros(len(v))
    got = prune2d.rth_largest(v, 1, len(v) - 1, r, buf)
    assert got == sorted(values, reverse=True)[r - 1]
    assert v[0] == v[-1] == 7.0


@given(
    st.lists(st.integers(1, 3), min_size=2, max_size=70),
    st.lists(st.integers(1, 3), min_size=70, max_size=70),
    st.integers(1, 70),
)
def test_workspace_pruning_with_many_equal_distances(dx: list[int], dy: list[int], k: int) -> None:
    # Integer steps of 1 to 3 along both objectives give many exactly equal crowding
    # distances, so the order of removals among ties decides which rows are kept.
    x = np.cumsum(dx).astype(float)
    y = -np.cumsum(dy[: len(dx)]).astype(float)
    front = np.c_[x, y]
    assert np.array_equal(front[_prune_xy_rows(front, k)], reference_prune(front, k))


@given(
    st.lists(st.integers(1, 3), min_size=2, max_size=60),
    st.lists(st.integers(1, 3), min_size=60, max_size=60),
    st.lists(st.booleans(), min_size=60, max_size=60),
    st.integers(1, 60),
    st.sampled_from([1.0, 0.05, 0.001]),
)
def test_grouped_pruning_equals_the_plain_pruning(
    dx: list[int], dy: list[int], cut: list[bool], k: int, scale: float
) -> None:
    # Groups of consecutive rows; the steps inside groups shrunk by ``scale`` so that the
    # shortcut (every group narrower than every gap) applies in some examples and not in others.
    m = len(dx)
    group = np.cumsum(cut[:m])
    steps = np.where(np.r_[True, np.diff(group) == 0], scale, 1.0)
    x = np.cumsum(np.array(dx, float) * steps)
    y = -np.cumsum(np.array(dy[:m], float) * steps)
    front = np.c_[x, y]
    got = front[_prune_xy_rows(front, k, group)]
    assert np.array_equal(got, reference_prune(front, k))


@given(
    st.lists(st.integers(1, 3), min_size=3, max_size=50),
    st.lists(st.integers(1, 3), min_size=50, max_size=50),
    st.data(),
)
def test_both_pruning_algorithms_equal_the_plain_pruning(
    dx: list[int], dy: list[int], data: st.DataObject
) -> None:
    # prune_xy picks the global-order replay or the local pass by how many rows go; each must
    # be exact for every k_max in 2 .. m - 1.

    x = np.cumsum(dx).astype(float)
    y = -np.cumsum(dy[: len(dx)]).astype(float)
    front, m = np.c_[x, y], len(dx)
    k = data.draw(st.integers(2, m - 1))
    expected = reference_prune(front, k)
    for prune in (prune2d.prune_blocks_xy, prune2d.prune_local_xy):
        (fx, fy), work = _load_front(front)
        kept = prune(fx, fy, m, k, work)
        assert np.array_equal(front[_linked_rows(ws.prune_next(work), kept, m)], expected), prune


@pytest.mark.parametrize("seed", range(4))
def test_workspace_pruning_of_clustered_candidates(seed: int) -> None:
    # The learning step's candidates: a 30-vector front moved a small step towards each of
    # nine targets that form a front themselves, so that nearly all 270 are non-dominated, in
    # clusters of nearly equal vectors; pruned back to 30.
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, np.pi / 2, 30))
    base = np.c_[np.cos(t), np.sin(t)]
    u = np.sort(rng.uniform(0.0, np.pi / 2, 9))
    targets = 2.0 * np.c_[np.cos(u), np.sin(u)]
    step = 10.0 ** rng.uniform(-4, -1)
    cands = np.concatenate([base + step * (target - base) for target in targets])
    row = np.tile(np.arange(30), 9)
    keep = brute_nondominated_mask(cands)
    order = np.argsort(cands[keep, 0])
    front, group = cands[keep][order], row[keep][order]
    assert len(front) > 200
    expected = reference_prune(front, 30)
    assert np.array_equal(front[_prune_xy_rows(front, 30)], expected)
    # Grouped by the row each candidate comes from: the shortcut applies here.
    assert np.array_equal(front[_prune_xy_rows(front, 30, group)], expected)


def _sweep_reference_3d(points: np.ndarray, ref: np.ndarray) -> float:
    """The dimension sweep in plain Python: slabs along objective 3, top down, each slab's
    area the 2-D sweep (descending objective 1) of the non-dominated (x, y) of the rows
    reaching it."""
    pts = points[np.all(points > ref, axis=1)]
    pts = pts[brute_nondominated_mask(pts)] if len(pts) else pts
    order = sorted(range(len(pts)), key=lambda i: -pts[i, 2])
    volume = 0.0
    for t, i in enumerate(order):
        low = ref[2] if t == len(order) - 1 else pts[order[t + 1], 2]
        thickness = pts[i, 2] - low
        if thickness > 0.0:
            slab = pts[order[: t + 1], :2]
            front = slab[brute_nondominated_mask(slab)]
            area, top = 0.0, ref[1]
            for x, y in sorted(front.tolist(), key=lambda p: -p[0]):
                if y > top:
                    area += (x - ref[0]) * (y - top)
                    top = y
            volume += thickness * area
    return volume


@given(mixed_point_sets(min_rows=0, max_rows=30, min_obj=3, max_obj=3))
def test_3d_hypervolume_is_the_dimension_sweep_to_the_bit(points: np.ndarray) -> None:
    # The 3-D kernel keeps each slab's front as a staircase instead of refiltering it; the
    # sums must be the same, in the same order.
    ref = np.array([-5.0, -5.0, -5.0])
    assert pareto.hypervolume(points, ref) == _sweep_reference_3d(points, ref)


@given(mixed_point_sets(min_rows=1, max_rows=30, min_obj=2, max_obj=4), st.data())
def test_weighted_sum_extraction_takes_the_first_largest_normalised_sum(
    points: np.ndarray, data: st.DataObject
) -> None:
    from mofql.pareto.directions import ANGLE_TIE, choose_by_weighted_sum

    n = points.shape[1]
    lo, hi = points.min(axis=0), points.max(axis=0)
    spread = np.where(hi > lo, hi - lo, 1.0)
    unit = np.where(hi > lo, (points - lo) / spread, 0.0)
    if n == 2:
        angles = np.array(data.draw(st.lists(st.floats(0, math.pi / 2), min_size=1, max_size=5)))
        weights = np.c_[np.cos(angles), np.sin(angles)]
    else:
        weights = pareto.simplex_lattice(n, 2)
        angles = np.zeros(len(weights))
    chosen = choose_by_weighted_sum(np.ascontiguousarray(points), angles, weights)
    for j, i in enumerate(chosen):
        sums = unit @ weights[j]
        assert sums[i] >= sums.max() - 1e-12
        assert not np.any(sums[:i] >= sums.max() - ANGLE_TIE)  # the first of the ties
