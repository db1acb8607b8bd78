"""The compiled learning step and the plain-numpy baseline give the same Q-sets, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from plain_step import PlainMOFQL

from mofql import MOFQL, MOFQLConfig, ReachAvoidEnv


@pytest.mark.parametrize(
    ("H", "K_max", "seed", "alpha"),
    # Large steps make the candidates' clusters overlap (the merged path); the paper's 0.01
    # mostly keeps them apart (the cluster-edge path of the compiled update).
    [(9, 30, 0, 0.2), (3, 5, 1, 0.2), (1, 2, 2, 0.2), (9, 12, 3, 0.01), (5, 8, 4, 0.01)],
)
def test_compiled_and_plain_steps_agree(H: int, K_max: int, seed: int, alpha: float) -> None:
    config = MOFQLConfig(H=H, K_max=K_max, epochs=3, alpha_0=alpha, alpha_end=alpha / 4)
    fast = MOFQL(ReachAvoidEnv(max_steps=120), config, seed=seed)
    plain = PlainMOFQL(ReachAvoidEnv(max_steps=120), config, seed=seed)
    h_fast = fast.learn()
    h_plain = plain.learn()
    assert sum(h_fast.steps) >= 200
    np.testing.assert_array_equal(fast.counts, plain.counts)
    for rule in range(fast.rule_base.n_rules):
        for a in range(fast.counts.shape[1]):
            np.testing.assert_array_equal(fast.q_set(rule, a), plain.q_set(rule, a))
    np.testing.assert_array_equal(np.array(h_fast.returns), np.array(h_plain.returns))


def test_plain_step_refuses_what_it_does_not_cover() -> None:
    with pytest.raises(ValueError, match="row pairing"):
        PlainMOFQL(ReachAvoidEnv(), MOFQLConfig(pairing="literal"))
