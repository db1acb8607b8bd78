"""Composite observations read as one vector: each space type's dimensions, values and
round trip, the rule base they get, and the agent learning through them."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from mofql import MOFQL, MOFQLConfig
from mofql.agents.environment import give_properties, is_deterministic
from mofql.agents.flatten import FlatObservation, flat_observations
from mofql.fuzzy import CrispPartition, TriangularPartition
from toy_envs import TreasureChain

NESTED = spaces.Dict({
    "cell": spaces.Discrete(4, start=1),
    "flags": spaces.MultiBinary(2),
    "more": spaces.Tuple((spaces.MultiDiscrete([3, 2], start=[1, 0]),
                          spaces.Box(-2, 5, shape=(1,), dtype=np.int64))),
})  # fmt: skip


class Observed(gym.Env[Any, int]):
    """Observations of ``space`` (drawn from it, seeded), one action, a 2-objective reward."""

    def __init__(self, space: gym.Space[Any]) -> None:
        self.observation_space = space
        self.action_space = spaces.Discrete(2)
        self.reward_space = spaces.Box(0.0, 1.0, shape=(2,))

    def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
        super().reset(seed=seed)
        self.observation_space.seed(int(self.np_random.integers(1 << 30)))
        return self.observation_space.sample(), {}

    def step(self, action: int) -> Any:
        return self.observation_space.sample(), np.array([action, 1.0 - action]), True, False, {}


def test_a_nested_dict_is_crisp_dimensions_counting_from_zero() -> None:
    flat = FlatObservation(Observed(NESTED))
    # Gymnasium orders a Dict's keys: cell, flags, more.
    assert isinstance(flat.observation_space, spaces.MultiDiscrete)
    assert flat.observation_space.nvec.tolist() == [4, 2, 2, 3, 2, 8]
    obs = {"cell": 3, "flags": np.array([1, 0], np.int8),
           "more": (np.array([2, 1]), np.array([-2]))}  # fmt: skip
    assert flat.observation(obs).tolist() == [2, 1, 0, 1, 1, 0]
    # Every drawn observation lies in the flat space, and distinct ones stay distinct.
    NESTED.seed(4)
    seen = {}
    for _ in range(400):
        raw = NESTED.sample()
        vec = flat.observation(raw)
        assert flat.observation_space.contains(vec.astype(np.int64))
        seen.setdefault(tuple(vec.tolist()), repr(raw))
        assert seen[tuple(vec.tolist())] == repr(raw)


def test_a_real_box_among_the_parts_makes_a_box() -> None:
    space = spaces.Tuple((spaces.Discrete(3), spaces.Box(-1.0, 2.0, shape=(2,))))
    flat = FlatObservation(Observed(space))
    assert isinstance(flat.observation_space, spaces.Box)
    assert flat.observation_space.low.tolist() == [0.0, -1.0, -1.0]
    assert flat.observation_space.high.tolist() == [2.0, 2.0, 2.0]
    assert flat.observation((2, np.array([0.5, -0.25]))).tolist() == [2.0, 0.5, -0.25]
    agent = MOFQL(Observed(space), MOFQLConfig(epochs=1, n_memberships=3))
    assert all(isinstance(p, TriangularPartition) for p in agent.rule_base.partitions)


def test_plain_spaces_are_left_as_they_are_and_others_refused() -> None:
    chain = TreasureChain()
    assert flat_observations(chain) is chain
    with pytest.raises(ValueError, match=r"observation \['t'\] is a Text, which mofql cannot"):
        FlatObservation(Observed(spaces.Dict({"t": spaces.Text(5)})))


def test_the_agent_learns_through_a_dict_observation_and_keeps_given_properties() -> None:
    env = Observed(spaces.Dict({"a": spaces.Discrete(3), "b": spaces.MultiBinary(2)}))
    give_properties(env, deterministic=False)
    agent = MOFQL(env, MOFQLConfig(epochs=30, H=3, K_max=4))
    assert isinstance(agent.env, FlatObservation)
    assert [type(p) for p in agent.rule_base.partitions] == [CrispPartition] * 3
    assert agent.rule_base.n_rules == 12
    agent.learn()
    assert np.any(agent.counts > 1) or np.any(agent.q_sets != 0)
    # What was given for the environment holds for the agent's view of it too.
    assert not is_deterministic(agent.env)
    assert agent.evaluate(ref=[0.0, 0.0]).returns.shape[1] == 2


def test_an_observation_outside_its_space_is_refused_not_read_past_the_rules() -> None:
    class Liar(Observed):
        def step(self, action: int) -> Any:
            return {"a": 7, "b": np.array([0, 1], np.int8)}, np.array([1.0, 0.0]), True, False, {}

    liar = Liar(spaces.Dict({"a": spaces.Discrete(3), "b": spaces.MultiBinary(2)}))
    agent = MOFQL(liar, MOFQLConfig(epochs=1, H=2, K_max=2))
    with pytest.raises(ValueError, match=r"observation\['a'\] is 7, outside its declared space"):
        agent.learn()

    class PlainLiar(gym.Env[int, int]):
        observation_space = spaces.Discrete(3)
        action_space = spaces.Discrete(2)
        reward_space = spaces.Box(0.0, 1.0, shape=(2,))

        def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
            super().reset(seed=seed)
            return 0, {}

        def step(self, action: int) -> Any:
            return 5, np.array([1.0, 0.0]), False, False, {}

    agent = MOFQL(PlainLiar(), MOFQLConfig(epochs=1, H=2, K_max=2))
    with pytest.raises(ValueError, match="returned 5 for observation dimension 0, a discrete "
                                         "input whose states are 0 to 2"):  # fmt: skip
        agent.learn()


def test_a_count_in_a_multibinary_entry_is_read_as_a_flag_with_one_warning() -> None:
    flat = FlatObservation(Observed(spaces.Dict({"cell": spaces.Discrete(3),
                                                 "bits": spaces.MultiBinary(3)})))  # fmt: skip
    # Gymnasium orders a Dict's keys: bits, then cell.
    with pytest.warns(UserWarning, match=r"observation\['bits'\] = \[2, 0, 1\] is not 0 or 1"):
        assert flat.observation({"cell": 1, "bits": [2, 0, 1]}).tolist() == [1, 0, 1, 1]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # warned once: the next ones are only counted
        assert flat.observation({"cell": 2, "bits": [0, 3, 0]}).tolist() == [0, 1, 0, 2]
        assert flat.observation({"cell": 0, "bits": [1, 0, 1]}).tolist() == [1, 0, 1, 0]
    assert flat.flags_coerced == 2
    with pytest.raises(ValueError, match=r"observation\['bits'\] has 2 entries, its declared"):
        flat.observation({"cell": 0, "bits": [1, 0]})
    # Any other discrete part outside its space would index past the rules: refused.
    with pytest.raises(ValueError, match=r"observation\['cell'\] is 3, outside its declared"):
        flat.observation({"cell": 3, "bits": [0, 0, 0]})
