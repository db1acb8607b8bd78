"""The fuzzy inference system: partitions, the rule grid, sparse firing and the outputs."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mofql.fuzzy import CrispPartition, RuleBase, TriangularPartition

REACH_AVOID_PARTITIONS = [
    TriangularPartition.from_range(-math.pi, math.pi, 5),
    TriangularPartition.from_range(-math.pi, math.pi, 5),
    TriangularPartition.from_range(0.0, 50 * math.sqrt(2), 5),
]


def test_partition_from_range_equals_explicit_centres() -> None:
    p = TriangularPartition.from_range(0.0, 50 * math.sqrt(2), 5)
    assert p == TriangularPartition(np.linspace(0.0, 50 * math.sqrt(2), 5))
    assert p.size == 5


def test_memberships_hand_values() -> None:
    p = TriangularPartition([0.0, 1.0, 3.0])
    np.testing.assert_allclose(p.memberships(0.25), [0.75, 0.25, 0.0])
    np.testing.assert_allclose(p.memberships(2.5), [0.0, 0.25, 0.75])
    np.testing.assert_array_equal(p.memberships(1.0), [0.0, 1.0, 0.0])
    # Shoulders: 1 beyond the end centres.
    np.testing.assert_array_equal(p.memberships(-7.0), [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(p.memberships(9.0), [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(TriangularPartition([2.0]).memberships(-1e9), [1.0])


@given(st.floats(-20, 20, allow_nan=False), st.integers(1, 7))
def test_memberships_form_a_strong_partition(x: float, k: int) -> None:
    p = TriangularPartition.from_range(-5.0, 5.0, k)
    mu = p.memberships(x)
    assert mu.sum() == pytest.approx(1.0)
    assert np.count_nonzero(mu) <= 2
    nz = np.flatnonzero(mu)
    assert len(nz) < 2 or nz[1] == nz[0] + 1  # only neighbours overlap


def test_mixed_radix_numbering() -> None:
    rb = RuleBase(REACH_AVOID_PARTITIONS)
    assert rb.n_rules == 125 and rb.max_fired == 8
    assert rb.rule_index([1, 2, 3]) == 1 * 25 + 2 * 5 + 3
    for rule in range(rb.n_rules):
        assert rb.rule_index(rb.mf_indices(rule)) == rule


@given(st.lists(st.floats(-10, 10, allow_nan=False), min_size=3, max_size=3))
def test_fired_rules_are_the_product_of_memberships(x: list[float]) -> None:
    partitions = [
        TriangularPartition([-3, 0, 2]),
        TriangularPartition([0, 1]),
        TriangularPartition([-1, 0, 1, 4]),
    ]
    rb = RuleBase(partitions)
    idx, phi = rb.fire(x)
    assert len(idx) <= rb.max_fired
    assert np.all(np.diff(idx) > 0) and np.all(phi > 0)
    assert phi.sum() == pytest.approx(1.0)
    dense = np.zeros(rb.n_rules)
    for combo in itertools.product(*(range(p.size) for p in partitions)):
        dense[rb.rule_index(combo)] = np.prod(
            [p.memberships(v)[j] for p, v, j in zip(partitions, x, combo, strict=True)]
        )
    np.testing.assert_allclose(rb.firing_dense(x), dense / dense.sum(), atol=1e-15)


def test_crisp_partition_fires_one_rule() -> None:
    rb = RuleBase([CrispPartition(6)])
    idx, phi = rb.fire([4])
    assert idx.tolist() == [4] and phi.tolist() == [1.0]
    mixed = RuleBase([CrispPartition(3), TriangularPartition([0.0, 1.0])])
    idx, phi = mixed.fire([2, 0.25])
    assert idx.tolist() == [4, 5]
    np.testing.assert_allclose(phi, [0.75, 0.25])
    for bad in (3, -1, 1.5):
        with pytest.raises(ValueError, match="discrete input"):
            mixed.fire([bad, 0.0])


def test_takagi_sugeno_output_and_vote() -> None:
    rb = RuleBase([TriangularPartition([0.0, 1.0, 2.0])])
    actions = np.array([-1.0, 0.0, 3.0])
    assert rb.output([0.5], actions) == pytest.approx(-0.5)
    assert rb.output([1.75], actions) == pytest.approx(0.25 * 0.0 + 0.75 * 3.0)
    vec = rb.output([1.5], np.c_[actions, 2 * actions])
    np.testing.assert_allclose(vec, [1.5, 3.0])
    # Vote: rules 0 and 1 choose actions 2 and 0 with strengths 0.5 each: a tie, lowest wins.
    assert rb.vote([0.5], np.array([2, 0, 1]), 3) == 0
    assert rb.vote([0.4], np.array([2, 0, 1]), 3) == 2


def _simpful_system(partitions: list[TriangularPartition], rule_values: np.ndarray):  # type: ignore[no-untyped-def]
    simpful = pytest.importorskip("simpful")
    fs = simpful.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
    names = [f"x{i}" for i in range(len(partitions))]
    for name, p in zip(names, partitions, strict=True):
        c = p.centres
        sets = []
        for j in range(p.size):
            pts = []
            if j > 0:
                pts.append([c[j - 1], 0.0])
            pts.append([c[j], 1.0])
            if j < p.size - 1:
                pts.append([c[j + 1], 0.0])
            if len(pts) == 1:  # a single centre: constant membership 1
                pts = [[c[j] - 1.0, 1.0], [c[j] + 1.0, 1.0]]
            sets.append(simpful.FuzzySet(points=pts, term=f"m{j}"))
        fs.add_linguistic_variable(name, simpful.LinguisticVariable(sets, concept=name))
    rules = []
    for combo in itertools.product(*(range(p.size) for p in partitions)):
        rule = RuleBase(partitions).rule_index(combo)
        fs.set_crisp_output_value(f"a{rule}", float(rule_values[rule]))
        antecedent = " AND ".join(f"({n} IS m{j})" for n, j in zip(names, combo, strict=True))
        rules.append(f"IF {antecedent} THEN (u IS a{rule})")
    fs.add_rules(rules)
    return fs, names


@pytest.mark.parametrize("seed", range(4))
def test_firing_and_output_equal_simpful(seed: int) -> None:
    rng = np.random.default_rng(seed)
    partitions = [
        TriangularPartition(
            np.sort(rng.choice(np.arange(-10, 10), size=k, replace=False)).astype(float)
        )
        for k in rng.integers(2, 5, size=3)
    ]
    rb = RuleBase(partitions)
    rule_values = rng.normal(size=rb.n_rules)
    fs, names = _simpful_system(partitions, rule_values)
    for _ in range(25):
        x = rng.uniform(-14, 14, size=3)  # out-of-range values hit the shoulders
        for name, v in zip(names, x, strict=True):
            fs.set_variable(name, float(v))
        raw = np.array(fs.get_firing_strengths())
        # simpful lists the rules in the order added, which is the mixed-radix order.
        np.testing.assert_allclose(rb.firing_dense(x), raw / raw.sum(), atol=1e-12)
        expected = fs.Sugeno_inference(["u"])["u"]
        assert rb.output(x, rule_values) == pytest.approx(expected, abs=1e-10)


@pytest.mark.parametrize(
    "centres", [[], [1.0, 1.0], [2.0, 1.0], [0.0, np.nan], [[0.0, 1.0]], ["a", "b"]]
)
def test_bad_centres_rejected(centres: object) -> None:
    with pytest.raises(ValueError, match="centres"):
        TriangularPartition(centres)


def test_bad_partition_arguments_rejected() -> None:
    with pytest.raises(ValueError, match="high"):
        TriangularPartition.from_range(1.0, 1.0, 3)
    with pytest.raises(ValueError, match="count"):
        TriangularPartition.from_range(0.0, 1.0, 0)
    with pytest.raises(ValueError, match="n_states"):
        CrispPartition(0)
    with pytest.raises(ValueError, match="at least one"):
        RuleBase([])
    with pytest.raises(ValueError, match="partition 0"):
        RuleBase([[0.0, 1.0]])  # type: ignore[list-item]


def test_bad_inference_input_rejected() -> None:
    rb = RuleBase(REACH_AVOID_PARTITIONS)
    for x in ([0.0, 0.0], [0.0, 0.0, np.nan], [[0.0, 0.0, 0.0]], [0.0, np.inf, 1.0]):
        with pytest.raises(ValueError, match="x"):
            rb.fire(x)
    with pytest.raises(ValueError, match="rule_values"):
        rb.output([0.0, 0.0, 1.0], np.zeros(124))
    with pytest.raises(ValueError, match="rule_actions"):
        rb.vote([0.0, 0.0, 1.0], np.zeros(125), 5)  # floats, not action indices
    with pytest.raises(ValueError, match="rule_actions"):
        rb.vote([0.0, 0.0, 1.0], np.full(125, 5), 5)
    with pytest.raises(ValueError, match="rule"):
        rb.mf_indices(125)
    with pytest.raises(ValueError, match="membership index"):
        rb.rule_index([0, 0, 5])


def test_rule_base_round_trips_through_dict() -> None:
    rb = RuleBase([*REACH_AVOID_PARTITIONS, CrispPartition(3)])
    assert RuleBase.from_dict(rb.to_dict()) == rb
