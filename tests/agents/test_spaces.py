"""From Gymnasium spaces to a rule base and an action set: what each space gets, the limits, and
every refusal with its message (found unchecked by mutmut on mofql/agents/spaces.py); and what
an environment returns, refused when it is not finite."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from gymnasium import spaces

from mofql import MOFQL, MOFQLConfig
from mofql.agents.spaces import CRISP_MAX_RULES, CRISP_MAX_VALUES, build_actions, build_rule_base
from mofql.cli import train_message
from mofql.fuzzy import CrispPartition, TriangularPartition
from toy_envs import LineEnv

# ---- observations -----------------------------------------------------------------------------


def test_discrete_observations_are_crisp_and_take_nothing_else() -> None:
    assert build_rule_base(spaces.Discrete(4), 5).partitions == (CrispPartition(4),)
    with pytest.raises(ValueError, match="a Discrete observation space takes no partitions"):
        build_rule_base(spaces.Discrete(4), 5, [CrispPartition(4)])
    with pytest.raises(ValueError, match="a Discrete observation space must start at 0"):
        build_rule_base(spaces.Discrete(4, start=1), 5)


def test_crisp_by_default_up_to_the_limits_and_not_beyond() -> None:
    # Up to 2^62 states (a rule index is an int64) and a million values over the dimensions.
    assert CRISP_MAX_RULES == 2**62 and CRISP_MAX_VALUES == 1_000_000
    at = build_rule_base(spaces.Box(0, CRISP_MAX_VALUES - 1, (1,), dtype=np.int64), 3)
    assert at.partitions == (CrispPartition(CRISP_MAX_VALUES),)
    over = build_rule_base(spaces.Box(0, CRISP_MAX_VALUES, (1,), dtype=np.int64), 3)
    assert isinstance(over.partitions[0], TriangularPartition)
    assert build_rule_base(spaces.MultiDiscrete([2] * 62), 3).n_rules == CRISP_MAX_RULES
    four_rooms = build_rule_base(spaces.Box(0, 13, (14,), dtype=np.int32), 3)
    assert four_rooms.n_rules == 14**14 and four_rooms.max_fired == 1
    with pytest.raises(ValueError, match="has 9,223,372,036,854,775,808 states in 126 values"):
        build_rule_base(spaces.MultiDiscrete([2] * 63), 3)
    with pytest.raises(ValueError, match="1,000,001 values, more than the"):
        build_rule_base(spaces.MultiDiscrete([CRISP_MAX_VALUES + 1]), 3)


def test_given_partitions_are_used_as_they_are_and_counted() -> None:
    two = [TriangularPartition([0.0, 1.0, 2.0]), TriangularPartition([0.0, 3.0])]
    assert build_rule_base(spaces.MultiDiscrete([3, 4]), 5, two).partitions == tuple(two)
    assert build_rule_base(spaces.Box(0.0, 1.0, (2,)), 5, two).partitions == tuple(two)
    for space in (spaces.MultiDiscrete([3, 4]), spaces.Box(0.0, 1.0, (2,))):
        with pytest.raises(ValueError, match="got 1 partitions for an observation of 2 dim"):
            build_rule_base(space, 5, two[:1])


def test_unusable_observation_spaces_are_refused() -> None:
    cases = [
        (spaces.MultiDiscrete([3, 4], start=[1, 0]),
         r"not one row of dimensions counting from 0 \(nvec \[3, 4\], start \[1, 0\]\): give"),
        (spaces.MultiDiscrete([[2, 3], [4, 5]]), r"\(nvec \[\[2, 3\], \[4, 5\]\], start"),
        (spaces.Tuple([spaces.Discrete(2)]), "must be a Box, Discrete or MultiDiscrete, got Tuple"),
        (spaces.Box(0.0, 1.0, (2, 2)), r"must be one-dimensional, got shape \(2, 2\)"),
        (spaces.Box(np.array([0.0, 0.0]), np.array([1.0, np.inf])),
         r"observation dimension 1 has an infinite bound \(0.0, inf\): give its membership "
         r"centres explicitly \(partitions=...\)"),
    ]  # fmt: skip
    for space, says in cases:
        with pytest.raises(ValueError, match=says):
            build_rule_base(space, 3)


def test_mofql_train_names_the_flags_that_answer_each_refusal() -> None:
    # The library's refusals as the command line says them: every "give ..." names a flag.
    cases = [
        (spaces.MultiDiscrete([3, 4], start=[1, 0]), "give --partition"),
        (spaces.MultiDiscrete([2] * 63), "values made by default: give --partition"),
        (spaces.Box(np.array([0.0]), np.array([np.inf])),
         "explicitly (--partition LOW:HIGH:N, e.g. 0:200:5 for 5 triangles on [0, 200])"),
    ]  # fmt: skip
    for space, says in cases:
        with pytest.raises(ValueError) as refused:
            build_rule_base(space, 3)
        assert says in train_message(refused.value)
        assert "partitions=" not in train_message(refused.value)
    for space, says in [
        (spaces.Box(0.0, np.inf, (1,)), "give --actions as values, e.g. --actions 0,25,50,75,100"),
        (spaces.Box(0.0, 1.0, (5,)), "has 5 values: give --actions; a grid of values"),
    ]:
        with pytest.raises(ValueError) as refused:
            build_actions(space, 5)
        assert says in train_message(refused.value)
        assert "actions=" not in train_message(refused.value)


def test_an_empty_range_needs_a_single_membership() -> None:
    flat = spaces.Box(np.array([0.0, 2.0]), np.array([1.0, 2.0]))
    for n in (2, 3):
        with pytest.raises(ValueError, match=r"observation dimension 1 has an empty range \[2.0"):
            build_rule_base(flat, n)
    assert build_rule_base(flat, 1).n_rules == 1


# ---- actions ----------------------------------------------------------------------------------


def test_discrete_actions_are_their_indices_combined_by_vote() -> None:
    values, discrete = build_actions(spaces.Discrete(3), 5)
    assert discrete and values.dtype == np.float64
    np.testing.assert_array_equal(values, [[0.0], [1.0], [2.0]])
    with pytest.raises(ValueError, match="a Discrete action space takes no action values"):
        build_actions(spaces.Discrete(3), 5, [0, 1])


def test_a_one_value_box_gets_evenly_spaced_or_given_actions() -> None:
    box = spaces.Box(-1.0, 1.0, (1,))
    values, discrete = build_actions(box, 5)
    assert not discrete
    np.testing.assert_array_equal(values, [[-1.0], [-0.5], [0.0], [0.5], [1.0]])
    given, discrete = build_actions(box, 5, [0.25, -1.0])
    assert not discrete and given.shape == (2, 1)
    np.testing.assert_array_equal(given, [[0.25], [-1.0]])
    one, _ = build_actions(box, 5, [0.5])  # one action is a valid set here (the CLI asks 2)
    assert one.shape == (1, 1)
    np.testing.assert_array_equal(build_actions(box, 5, [[0.1], [0.2]])[0], [[0.1], [0.2]])


def test_a_box_of_several_values_gets_a_grid_of_its_bounds_and_middles() -> None:
    box = spaces.Box(np.array([-1.0, 0.0]), np.array([1.0, 2.0]))
    grid, discrete = build_actions(box, 5)
    assert not discrete and grid.flags.c_contiguous
    assert grid.tolist() == [[-1.0, 0.0], [-1.0, 1.0], [-1.0, 2.0], [0.0, 0.0], [0.0, 1.0],
                             [0.0, 2.0], [1.0, 0.0], [1.0, 1.0], [1.0, 2.0]]  # fmt: skip
    assert build_actions(spaces.Box(-1.0, 1.0, (2, 2)), 5)[0].shape == (81, 4)
    with pytest.raises(ValueError, match=r"has 5 values: give .*only for up to 4 \(3\^4"):
        build_actions(spaces.Box(-1.0, 1.0, (5,)), 5)
    with pytest.raises(ValueError, match="the action Box has an infinite bound"):
        build_actions(spaces.Box(np.array([-1.0, 0.0]), np.array([1.0, np.inf])), 5)
    values, _ = build_actions(box, 5, [[0.0, 1.0], [1.0, 2.0]])
    assert values.shape == (2, 2) and values.flags.c_contiguous


def test_bad_action_sets_are_refused() -> None:
    box = spaces.Box(-1.0, 1.0, (1,))
    cases = [
        (box, [[0.1, 0.2]], r"actions must have shape \(n, 1\)"),
        (box, np.zeros((0, 1)), r"actions must have shape \(n, 1\)"),
        (box, np.zeros((2, 1, 1)), r"actions must have shape \(n, 1\)"),
        (spaces.Box(np.zeros(2), np.ones(2)), [0.1, 0.2], r"actions must have shape \(n, 2\)"),
        (box, [0.0, np.nan], "actions must be finite"),
        (box, [-1.5, 0.0], "actions must lie within the action space bounds"),
        (box, [0.0, 1.5], "actions must lie within the action space bounds"),
    ]
    for space, actions, says in cases:
        with pytest.raises(ValueError, match=says):
            build_actions(space, 5, actions)
    with pytest.raises(ValueError, match="must be a Box or Discrete, got MultiBinary"):
        build_actions(spaces.MultiBinary(2), 5)
    with pytest.raises(ValueError, match="the action Box has an infinite bound"):
        build_actions(spaces.Box(-np.inf, 1.0, (1,)), 5)


# ---- what the environment returns ------------------------------------------------------------


class _Glitch(LineEnv):
    """The toy line, whose third step returns a NaN in the observation or in the reward."""

    def __init__(self, where: str) -> None:
        super().__init__()
        self.where = where

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = super().step(action)
        if self.t == 3:
            (obs if self.where == "observation" else reward)[0] = np.nan
        return obs, reward, terminated, truncated, info


@pytest.mark.parametrize("where", ["observation", "reward"])
def test_a_non_finite_observation_or_reward_stops_learning_and_evaluation(where: str) -> None:
    # Learning on would spread the NaN through every Q-set the update touches, silently.
    agent = MOFQL(_Glitch(where), MOFQLConfig(epochs=2), seed=0)
    with pytest.raises(ValueError, match=f"the environment returned a non-finite {where}"):
        agent.learn()
    assert not np.isnan(agent.q_sets).any()
    with pytest.raises(ValueError, match=f"the environment returned a non-finite {where}"):
        agent.evaluate(ref=[-10.0, -10.0])
