"""Three objectives, one of them constant, against the two-objective code (issue: beyond).

A third objective whose reward is always 0 leaves every Q-vector's third entry at 0. Then the
hypervolume, the selection and the extraction of the n-objective code must give what the
two-objective code gives, wherever the third objective is given a non-zero extent. Where it
has none (the per-rule selection reference of docs/paper-notes.md has no margin on an
objective without spread), every hypervolume is 0 and the selection is uniform: that is
tested too, as the documented behaviour.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from hypothesis import given
from hypothesis import strategies as st

from mofql import MOFQL, MOFQLConfig, pareto
from mofql.agents.policy import evaluate_policies
from mofql.fuzzy import TriangularPartition
from mofql.selection import normalize_hypervolumes, softmax
from reference import point_sets
from toy_envs import LineEnv


class ZeroThirdObjective(gym.Wrapper[Any, Any, Any, Any]):
    """A two-objective environment with a third reward that is always 0."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        low = np.r_[np.asarray(env.unwrapped.reward_space.low), 0.0]  # type: ignore[attr-defined]
        high = np.r_[np.asarray(env.unwrapped.reward_space.high), 0.0]  # type: ignore[attr-defined]
        self.reward_space = spaces.Box(low, high, dtype=np.float64)
        self.reward_dim = 3

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, np.r_[reward, 0.0], terminated, truncated, info


PARTS = [TriangularPartition([0.0, 0.5, 1.0])]
ACTIONS = [-0.1, 0.0, 0.1]


def trained_pair(selection_ref: tuple[float, ...] | None) -> tuple[MOFQL, MOFQL]:
    """A trained two-objective agent and a three-objective one holding the same sets, lifted."""
    ref2 = None if selection_ref is None else selection_ref[:2]
    config2 = MOFQLConfig(epochs=30, H=5, K_max=8, tau=4.0, alpha_0=0.3, alpha_end=0.1,
                          selection_ref=ref2)  # fmt: skip
    two = MOFQL(LineEnv(), config2, seed=3, partitions=PARTS, actions=ACTIONS)
    two.learn()
    config3 = MOFQLConfig(epochs=30, H=5, K_max=8, tau=4.0, alpha_0=0.3, alpha_end=0.1,
                          selection_ref=selection_ref)  # fmt: skip
    three = MOFQL(ZeroThirdObjective(LineEnv()), config3, seed=3, partitions=PARTS,
                  actions=ACTIONS)  # fmt: skip
    assert three.n_objectives == 3
    three.q_sets[..., :2] = two.q_sets
    three.q_sets[..., 2] = 0.0
    three.counts[...] = two.counts
    assert np.all(two.counts >= 2)  # real sets, not the initial {0}
    # The same random stream from here on: equal probabilities must give equal choices.
    three.rng.bit_generator.state = two.rng.bit_generator.state
    three.draws.uniforms[:] = two.draws.uniforms
    three.draws.position[:] = two.draws.position
    return two, three


@given(point_sets(min_rows=1, max_rows=25, min_obj=2, max_obj=2, coarse=False),
       st.floats(-5.0, 5.0))  # fmt: skip
def test_hypervolume_of_a_lifted_front_is_the_2d_one(points: np.ndarray, level: float) -> None:
    # A constant third objective at `level`, the reference one unit below it: a slab of height
    # 1 over the two-objective region.
    ref2 = np.array([-11.0, -11.0])
    lifted = np.c_[points, np.full(len(points), level)]
    hv3 = pareto.hypervolume(lifted, np.r_[ref2, level - 1.0])
    assert hv3 == pytest.approx(pareto.hypervolume(points, ref2), rel=1e-12, abs=1e-12)


def test_selection_agrees_given_a_reference_with_extent_in_the_constant_objective() -> None:
    two, three = trained_pair(selection_ref=(-1.0, -1.0, -1.0))
    xs = np.linspace(0.0, 1.0, 41)
    for _ in range(5):
        for x in xs:
            two.begin_episode([x])
            three.begin_episode([x])
            n = int(two.firing.count[0])
            assert n == int(three.firing.count[0])
            np.testing.assert_array_equal(two.firing.choice[:n], three.firing.choice[:n])
            assert two.output[0] == three.output[0]
    # The probabilities themselves, rule by rule.
    for rule in range(two.rule_base.n_rules):
        hv2 = [pareto.hypervolume(two.q_set(rule, a), [-1.0, -1.0]) for a in range(3)]
        hv3 = [pareto.hypervolume(three.q_set(rule, a), [-1.0, -1.0, -1.0]) for a in range(3)]
        np.testing.assert_allclose(hv3, hv2, rtol=1e-12)
        p2 = softmax(normalize_hypervolumes(hv2), 4.0)
        p3 = softmax(normalize_hypervolumes(hv3), 4.0)
        np.testing.assert_allclose(p3, p2, rtol=1e-12)


def test_per_rule_reference_gives_no_extent_to_a_constant_objective() -> None:
    # docs/paper-notes.md: ref_l = lo - 0.1 (hi - lo). With hi == lo in the third objective
    # the reference sits on it, every action's hypervolume is 0 and the choice is uniform,
    # unlike the two-objective agent's (noted for the planner: the rule would need a margin here).
    two, three = trained_pair(selection_ref=None)
    rule = 1
    union3 = np.vstack([three.q_set(rule, a) for a in range(3)])
    lo, hi = union3.min(axis=0), union3.max(axis=0)
    ref3 = lo - 0.1 * (hi - lo)
    assert ref3[2] == 0.0
    hv3 = [pareto.hypervolume(three.q_set(rule, a), ref3) for a in range(3)]
    assert hv3 == [0.0, 0.0, 0.0]
    np.testing.assert_allclose(softmax(normalize_hypervolumes(hv3), 4.0), [1 / 3] * 3)
    union2 = np.vstack([two.q_set(rule, a) for a in range(3)])
    lo2, hi2 = union2.min(axis=0), union2.max(axis=0)
    hv2 = [pareto.hypervolume(two.q_set(rule, a), lo2 - 0.1 * (hi2 - lo2)) for a in range(3)]
    assert max(hv2) > 0.0


def test_extraction_agrees_at_weights_on_the_first_two_objectives() -> None:
    two, three = trained_pair(selection_ref=(-1.0, -1.0, -1.0))
    angles = pareto.direction_angles(7)
    # The agent's own unit vectors (the C library's cos and sin), so both runs use the same lines.
    weights = np.c_[pareto.unit_vectors(angles), np.zeros(len(angles))]
    p2 = two.global_policies(angles=angles)
    p3 = three.global_policies(weights=weights)
    assert len(p2) == len(p3) == 7
    for a, b in zip(p2, p3, strict=True):
        np.testing.assert_array_equal(a.rule_actions, b.rule_actions)
    # And the policies behave the same in the environment (the third return is 0).
    r2 = evaluate_policies(LineEnv(), p2, 0.9, ref=[-5.0, -5.0]).returns
    r3 = evaluate_policies(ZeroThirdObjective(LineEnv()), p3, 0.9, ref=[-5.0, -5.0, -1.0]).returns
    np.testing.assert_array_equal(np.asarray(r3)[:, :2], r2)
    np.testing.assert_array_equal(np.asarray(r3)[:, 2], 0.0)


def test_a_wrapper_that_adds_an_objective_is_respected() -> None:
    from mofql.agents.policy import default_reference
    from mofql.agents.spaces import reward_dimension

    wrapped = ZeroThirdObjective(LineEnv())
    assert reward_dimension(LineEnv()) == 2
    assert reward_dimension(wrapped) == 3
    np.testing.assert_allclose(default_reference(wrapped, 0.5), [-0.2, -0.2, 0.0])
    with pytest.raises(ValueError, match="weights has 2 entries; the reward has shape \\(3,\\)"):
        from mofql import FQL, FQLConfig

        FQL(wrapped, FQLConfig(epochs=1), weights=[1.0, 0.0], partitions=PARTS)
