"""The compiled learning step and the plain-numpy baseline give the same Q-sets, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from mofql import MOFQL, MOFQLConfig, ReachAvoidEnv
from mofql.agents.plain import PlainMOFQL


@pytest.mark.parametrize(("H", "K_max", "seed"), [(9, 30, 0), (3, 5, 1), (1, 2, 2)])
def test_compiled_and_plain_steps_agree(H: int, K_max: int, seed: int) -> None:
    config = MOFQLConfig(H=H, K_max=K_max, epochs=3, alpha_0=0.2, alpha_end=0.05)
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
