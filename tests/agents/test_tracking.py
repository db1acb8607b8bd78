"""Policy tracking reaches the trade-off that per-rule angle extraction misses on a chain; on
noisy transitions the Monte-Carlo readout keeps the distinct non-dominated policies by their
seeded mean returns."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mofql import MOFQL, MOFQLConfig
from mofql.agents.policy import evaluate_policies, evaluation_seeds
from mofql.agents.presets import preset_config
from mofql.agents.tracking import (
    MONTE_CARLO_EPISODES,
    default_targets,
    evaluate_monte_carlo,
    evaluate_tracking,
    start_front,
    track,
)
from mofql.options import OptionError
from mofql.pareto import nondominated_mask
from toy_envs import ChainEnv, LineEnv, LossyFork, NoisyFork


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


def test_the_monte_carlo_readout_keeps_the_distinct_nondominated_seeded_means() -> None:
    # NoisyFork's start leads to either of two cells at random: a tracked vector's return is a
    # random variable, measured over the same seeded episodes for every candidate.
    agent = MOFQL(NoisyFork(), preset_config("front", gamma=0.9, steps=3_000), seed=1)
    assert agent.resolved.readout == "monte-carlo"  # probed: fixed start, noisy transitions
    agent.learn()
    seeds = evaluation_seeds(MONTE_CARLO_EPISODES)
    # The candidates, computed here from the public pieces: each start vector tracked over
    # the seeded episodes, and the angle extraction's policies over the same ones.
    tracked = [np.mean([track(agent, g, seed=s)[0] for s in seeds], axis=0)
               for g in start_front(agent)]  # fmt: skip
    angle = evaluate_policies(agent.env, agent.global_policies(), 0.9,
                              episodes=MONTE_CARLO_EPISODES).returns  # fmt: skip
    candidates = np.vstack([tracked, angle])
    evaluation = agent.evaluate()
    assert evaluation is not None and evaluation.episodes == MONTE_CARLO_EPISODES
    kept = evaluation.returns
    # Each kept return is a candidate's, bit for bit; none repeats; none is dominated; and
    # every candidate left out is dominated by a kept one or repeats one.
    assert all(any(np.array_equal(k, c) for c in candidates) for k in kept)
    assert len(np.unique(kept, axis=0)) == len(kept) >= 2
    assert nondominated_mask(kept).all() and evaluation.on_front.all()
    for c in candidates:
        assert any(np.all(k >= c) for k in kept)
    assert any(label.startswith("track (") for label in evaluation.labels)
    # The seeds make the readout repeatable; fewer episodes measure each candidate less.
    again = evaluate_monte_carlo(agent)
    np.testing.assert_array_equal(again.returns, kept)
    assert evaluate_monte_carlo(agent, episodes=3).episodes == 3
    with pytest.raises(ValueError, match="episodes must be an integer >= 1, got 0"):
        evaluate_monte_carlo(agent, episodes=0)


def test_readout_auto_takes_monte_carlo_only_for_a_fixed_start_with_noisy_transitions() -> None:
    front = preset_config("front", gamma=0.9, steps=100)
    assert MOFQL(ChainEnv(), front).resolved.readout == "tracking"  # deterministic
    assert MOFQL(NoisyFork(), front).resolved.readout == "monte-carlo"
    assert MOFQL(LineEnv(), front).resolved.readout == "angle"  # a random start
    with pytest.raises(OptionError, match=r"readout 'monte-carlo' .* needs an environment with a "
                       r"fixed start") as err:  # fmt: skip
        MOFQL(LineEnv(), preset_config("front", readout="monte-carlo"))
    assert err.value.field == "readout"


def test_the_angle_readout_measures_noisy_transitions_over_seeded_episodes() -> None:
    # A fixed start but noisy transitions: one episode would be one draw of the fork.
    agent = MOFQL(NoisyFork(), MOFQLConfig(gamma=0.9, epochs=50, H=2, K_max=4), seed=0)
    agent.learn()
    evaluation = evaluate_policies(agent.env, agent.global_policies(), 0.9)
    assert evaluation.episodes == 5
    assert evaluate_policies(ChainEnv(), trained_chain().global_policies(), 0.9).episodes == 1


def test_the_monte_carlo_readout_leaves_out_a_dominated_candidate(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    agent = MOFQL(LossyFork(), preset_config("front", gamma=0.9, steps=2_000), seed=0)
    agent.learn()
    policies = agent.global_policies()
    # A candidate that takes the loss everywhere, beside the extracted ones.
    loss = dataclasses.replace(policies[0], rule_actions=np.full_like(policies[0].rule_actions, 3),
                               label="the loss")  # fmt: skip
    monkeypatch.setattr(agent, "global_policies", lambda: [*policies, loss])
    evaluation = evaluate_monte_carlo(agent)
    assert "the loss" not in evaluation.labels
    assert nondominated_mask(evaluation.returns).all()
    measured = evaluate_policies(agent.env, [loss], 0.9, episodes=MONTE_CARLO_EPISODES)
    assert any(np.all(k >= measured.returns[0]) for k in evaluation.returns)
