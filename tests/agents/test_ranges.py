"""Ranges of unbounded Box spaces found by trying the environment (agents/ranges.py)."""

from __future__ import annotations

import numpy as np
import pytest

from mofql import FQL, MOFQL, MOFQLConfig
from mofql.agents import ranges
from mofql.fuzzy import TriangularPartition
from mofql.options import ArgumentNeededError
from toy_envs import Tank

CONFIG = MOFQLConfig(gamma=0.9, H=3, K_max=5, epochs=2)


def start_levels() -> list[float]:
    return [float(Tank().reset(seed=s)[0][0]) for s in ranges.PROBE_SEEDS]


def test_an_action_range_ends_where_the_environment_clips_it() -> None:
    found = ranges.find_action_ranges(Tank())
    assert found is not None and list(found) == [0]
    low, high = found[0]
    assert low == 0.0  # the finite bound is kept
    # Each state clips the release at its level: the range ends at the highest level among the
    # states tried (the starts, and at most three steps of inflow 3 after them), found to
    # within 1/64 of the last doubling.
    top = max(start_levels())
    assert top <= high <= (top + 3 * 3.0) * (1 + 1 / 32)


def test_an_action_range_is_the_highest_clipping_point_to_the_bisections_precision() -> None:
    # No inflow: a release only lowers the level, so the highest level among the states tried is
    # the highest start, where that state clips; bisection puts the end within 1/64 of the last
    # doubling (which is shorter than the level) above it.
    ((low, high),) = ranges.find_action_ranges(Tank(inflow=0.0)).values()
    top = max(start_levels())
    assert low == 0.0 and top <= high <= top * (1 + 1 / ranges.BISECTIONS)


def test_a_two_sided_action_range_is_found_on_each_side() -> None:
    found = ranges.find_action_ranges(Tank(signed=True))
    assert found is not None
    low, high = found[0]
    # Both sides clip at the level of the same states: mirror images, within the bisection.
    assert low < -max(start_levels()) and high > max(start_levels())
    assert abs(low + high) <= high / 32


def test_an_action_the_environment_never_clips_has_no_range_and_the_agent_asks_for_actions() -> (
    None
):
    assert ranges.find_action_ranges(Tank(clip=False)) is None
    with pytest.raises(ArgumentNeededError, match="no value beyond which") as err:
        MOFQL(Tank(clip=False), CONFIG)
    assert err.value.field == "actions"
    # Given actions, nothing is tried.
    agent = MOFQL(Tank(clip=False), CONFIG, actions=[0.0, 2.0, 4.0])
    assert "action" not in agent.ranges.record() and agent.ranges.observation


def test_an_observation_range_spans_what_random_actions_reach() -> None:
    agent = MOFQL(Tank(), CONFIG)
    (low, high) = agent.ranges.observation[0]
    assert low == 0.0 and high > max(start_levels())  # the inflow fills the tank beyond a start
    (part,) = agent.rule_base.partitions
    assert isinstance(part, TriangularPartition)
    np.testing.assert_allclose(part.centres, np.linspace(low, high, CONFIG.n_memberships))
    action_low, action_high = agent.ranges.action[0]
    np.testing.assert_allclose(agent.action_values[:, 0],
                               np.linspace(action_low, action_high, CONFIG.n_actions))  # fmt: skip
    record = agent.ranges.record()
    assert set(record) == {"observation", "action", "seconds"}
    assert record["action"]["ranges"] == {"0": [action_low, action_high]}


def test_ranges_are_found_alike_every_time_and_leave_the_callers_environment_alone() -> None:
    env = Tank()
    env.reset(seed=7)
    level, state = env.level, env.np_random.bit_generator.state
    one, two = MOFQL(env, CONFIG), FQL(Tank(), weights=[0.5, 0.5])
    assert (one.ranges.action, one.ranges.observation) == (
        two.ranges.action,
        two.ranges.observation,
    )
    assert env.level == level and env.np_random.bit_generator.state == state
    # Its spaces keep their infinite bounds: the ranges found are the agent's, not the env's.
    assert env.action_space.high[0] == np.inf and env.observation_space.high[0] == np.inf
    assert one.ranges.action and one.ranges.observation


def test_given_partitions_and_actions_are_used_as_they_are() -> None:
    agent = MOFQL(Tank(), CONFIG, partitions=[TriangularPartition([0.0, 5.0, 20.0])],
                  actions=[0.0, 5.0])  # fmt: skip
    assert agent.ranges.record() == {}
    assert list(agent.rule_base.partitions[0].centres) == [0.0, 5.0, 20.0]


def test_a_model_keeps_its_ranges_and_loads_without_trying_the_environment(
    tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    agent = MOFQL(Tank(), CONFIG, seed=1)
    agent.learn()
    agent.save(tmp_path / "m")

    def refuse(*args: object) -> None:
        raise AssertionError("a loaded model tried the environment")

    monkeypatch.setattr(ranges, "find_action_ranges", refuse)
    monkeypatch.setattr(ranges, "find_observation_ranges", refuse)
    loaded = MOFQL.load(tmp_path / "m", env=Tank())
    np.testing.assert_array_equal(loaded.action_values, agent.action_values)
    assert loaded.rule_base.to_dict() == agent.rule_base.to_dict()


class DeafTank(Tank):
    """A tank whose step ignores the action: every value gives the same step."""

    def step(self, action: object) -> object:
        return super().step(np.zeros(1))


def test_an_action_the_environment_ignores_has_no_range() -> None:
    assert ranges.find_action_ranges(DeafTank()) is None
    assert ranges.find_action_ranges(DeafTank(signed=True)) is None
