"""Policy tracking reaches the trade-off that per-rule angle extraction misses on a chain."""

from __future__ import annotations

import numpy as np
import pytest

from mofql import MOFQL, MOFQLConfig
from mofql.agents.tracking import default_targets, evaluate_tracking, start_front, track
from toy_envs import ChainEnv


def trained_chain() -> MOFQL:
    cfg = MOFQLConfig(gamma=0.9, tau=0.0, alpha_0=0.3, alpha_end=0.3, epochs=600, H=3,
                      n_policies=5)  # fmt: skip
    agent = MOFQL(ChainEnv(), cfg, seed=2)
    agent.learn()
    return agent


def test_tracking_follows_the_chosen_return() -> None:
    agent = trained_chain()
    # (0.45, 0.45): right at s0, then right at s1. Tracking gets it exactly.
    ret, steps = track(agent, [0.45, 0.45])
    np.testing.assert_allclose(ret, [0.45, 0.45], atol=1e-9)
    assert steps == 2
    ret, _ = track(agent, [1.0, 0.0])
    np.testing.assert_allclose(ret, [1.0, 0.0], atol=1e-9)
    ret, _ = track(agent, [0.0, 0.9])
    np.testing.assert_allclose(ret, [0.0, 0.9], atol=1e-9)


def test_tracking_front_holds_the_concave_point_angle_extraction_misses() -> None:
    agent = trained_chain()
    angle = agent.evaluate(ref=[0, 0], episodes=1).returns
    # The per-rule choice at s1 ties (0, 1) and (0.5, 0.5) at 45 degrees and takes the former:
    # no extracted policy returns (0.45, 0.45).
    assert not np.any(np.all(np.isclose(angle, [0.45, 0.45]), axis=1))
    tracked = evaluate_tracking(agent, ref=[0, 0])
    assert np.any(np.all(np.isclose(tracked.returns, [0.45, 0.45]), axis=1))
    assert tracked.hypervolume > agent.evaluate(ref=[0, 0], episodes=1).hypervolume
    assert len(default_targets(agent)) >= 3


def test_the_readout_tracks_every_target_as_one_track_would() -> None:
    # evaluate_tracking runs its episodes on one copy of the environment (reset for each
    # target); each is the episode track() runs on a copy of its own, and the agent's
    # environment is not touched.
    agent = trained_chain()
    agent.env.reset()
    agent.env.step(1)
    where = agent.env.unwrapped.state
    goals = start_front(agent)
    tracked = evaluate_tracking(agent, ref=[0, 0])
    one_by_one = np.array([track(agent, g)[0] for g in goals])
    np.testing.assert_array_equal(tracked.returns, one_by_one)
    assert len(goals) >= 3 and agent.env.unwrapped.state == where
    given = evaluate_tracking(agent, targets=goals[::-1], ref=[0, 0])
    np.testing.assert_array_equal(given.returns, one_by_one[::-1])
    with pytest.raises(ValueError, match="targets must be rows of 2 values"):
        evaluate_tracking(agent, targets=[[1.0, 2.0, 3.0]])


def test_the_tracked_action_holds_the_nearest_vector_and_ties_go_to_the_lower_action() -> None:
    untrained = MOFQL(ChainEnv(), MOFQLConfig(H=3), seed=0)
    # Every Q-set is still {0}: all actions tie, the lowest is taken.
    assert untrained.nearest_action(0, np.array([0.3, -0.2])) == 0
    agent = trained_chain()
    rng = np.random.default_rng(4)
    n_actions = agent.counts.shape[1]
    for rule in range(agent.rule_base.n_rules):
        sets = [agent.q_set(rule, a) for a in range(n_actions)]
        for target in rng.uniform(-0.2, 1.2, size=(50, 2)):
            gaps = [float(np.min(np.sum((s - target) ** 2, axis=1))) for s in sets]
            assert agent.nearest_action(rule, target) == int(np.argmin(gaps))
        # A target on one of the vectors: the action holding it (the first of those that do).
        for a in range(n_actions):
            for vector in sets[a]:
                holders = [b for b in range(n_actions) if (sets[b] == vector).all(axis=1).any()]
                assert agent.nearest_action(rule, vector.copy()) == holders[0]
