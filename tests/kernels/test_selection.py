"""Action-selection scores: Table 1 of the paper (corrected in docs/paper-notes.md) and the
softmax's properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mofql.selection import normalize_hypervolumes, softmax

# Table 1: the four actions' hypervolumes; its erratum gives the tau = 2 values (the caption says
# tau = 1.0, and the printed 0.25173 for action c is a typo for 0.25273).
TABLE_1_HV = [0.37115, 0.47256, 0.41032, 0.29698]
TABLE_1_NORMALISED = [0.24581, 0.27138, 0.25569, 0.22712]
TABLE_1_PROBABILITY = [0.24779, 0.26079, 0.25273, 0.23869]


def test_table_1_normalised_hypervolumes() -> None:
    np.testing.assert_allclose(normalize_hypervolumes(TABLE_1_HV), TABLE_1_NORMALISED, atol=5e-6)


def test_table_1_probabilities_at_tau_2() -> None:
    p = softmax(normalize_hypervolumes(TABLE_1_HV), 2.0)
    np.testing.assert_allclose(p, TABLE_1_PROBABILITY, atol=5e-6)
    assert p.sum() == pytest.approx(1.0)


def test_table_1_is_not_tau_1() -> None:
    # The caption's tau = 1.0 gives other probabilities: the erratum is real.
    p = softmax(normalize_hypervolumes(TABLE_1_HV), 1.0)
    assert np.max(np.abs(p - TABLE_1_PROBABILITY)) > 1e-3


def test_tau_zero_is_uniform() -> None:
    np.testing.assert_array_equal(softmax(normalize_hypervolumes(TABLE_1_HV), 0.0), [0.25] * 4)
    np.testing.assert_array_equal(softmax([3.0, -1.0, 7.5], 0), [1 / 3] * 3)


def test_batches_are_rowwise() -> None:
    hvs = np.array([TABLE_1_HV, [1.0, 0.0, 0.0, 0.0]])
    c = normalize_hypervolumes(hvs)
    np.testing.assert_allclose(c[0], normalize_hypervolumes(TABLE_1_HV))
    np.testing.assert_allclose(c.sum(axis=1), 1.0)
    p = softmax(c, 4.0)
    np.testing.assert_allclose(p[1], softmax(c[1], 4.0))


@given(
    st.lists(st.floats(0, 1e3, allow_nan=False), min_size=1, max_size=9),
    st.floats(0, 50, allow_nan=False),
)
def test_softmax_properties(hvs: list[float], tau: float) -> None:
    c = normalize_hypervolumes(hvs)
    assert np.all(c > 0) and c.sum() == pytest.approx(1.0)
    p = softmax(c, tau)
    assert np.all(p >= 0) and p.sum() == pytest.approx(1.0)
    # A larger hypervolume never gets a smaller probability.
    order = np.argsort(hvs, kind="mergesort")
    assert np.all(np.diff(p[order]) >= -1e-15)


def test_softmax_does_not_overflow() -> None:
    p = softmax([1000.0, 0.0], 10.0)
    np.testing.assert_allclose(p, [1.0, 0.0])


@pytest.mark.parametrize(
    "bad", [[], [[]], [np.nan, 1.0], [np.inf], np.zeros((2, 2, 2)), ["a", "b"], [True, False]]
)
def test_bad_scores_rejected(bad: object) -> None:
    with pytest.raises(ValueError):
        normalize_hypervolumes(bad)
    with pytest.raises(ValueError):
        softmax(bad, 1.0)


@pytest.mark.parametrize("tau", [-1.0, np.nan, np.inf, "2", None])
def test_bad_tau_rejected(tau: object) -> None:
    with pytest.raises(ValueError, match="tau"):
        softmax([0.5, 0.5], tau)
