"""Step budgets, the visit-count step size, the readout option and crisp default partitions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from gymnasium import spaces

from mofql import MOFQL, MOFQLConfig
from mofql.agents.config import FQLConfig
from mofql.agents.spaces import build_rule_base
from mofql.experiments.train import train_run
from mofql.fuzzy import CrispPartition, TriangularPartition
from toy_envs import (
    UNIFORM_FRONT,
    ChoiceEnv,
    FixedPoint,
    LineEnv,
    RewardSequence,
    TreasureChain,
)

# ---- a budget of env steps ---------------------------------------------------------------


def test_a_step_budget_runs_exactly_that_many_steps_cutting_the_last_episode() -> None:
    cfg = MOFQLConfig(gamma=0.9, tau=0.0, H=3, K_max=5, steps=23)
    agent = MOFQL(TreasureChain(), cfg, seed=0)
    history = agent.learn()
    assert sum(history.steps) == 23 == agent.steps_trained
    assert agent.epochs_trained == len(history)
    # Episodes last 1 to 5 steps: the budget ends inside one unless it happens to fit.
    assert all(1 <= s <= 5 for s in history.steps)
    assert agent.learn().steps == []  # the config's budget is spent
    more = agent.learn(steps=4)
    assert sum(more.steps) == 4 and agent.steps_trained == 27


def test_the_schedule_runs_over_the_steps_with_a_step_budget() -> None:
    cfg = MOFQLConfig(gamma=0.9, tau=0.0, H=3, K_max=5, steps=200, alpha_0=0.1, alpha_end=0.001)
    agent = MOFQL(TreasureChain(), cfg, seed=1)
    history = agent.learn()
    done = np.concatenate([[0], np.cumsum(history.steps)[:-1]])
    expected = 0.1 * 0.01 ** (done / 199)
    np.testing.assert_allclose(history.alpha, expected, rtol=1e-12)
    assert history.alpha[0] == pytest.approx(0.1) and history.alpha[-1] < history.alpha[0]


def test_step_budget_survives_save_and_load(tmp_path: Path) -> None:
    cfg = MOFQLConfig(gamma=0.9, tau=0.0, H=3, K_max=5, steps=40)
    agent = MOFQL(TreasureChain(), cfg, seed=2)
    agent.learn(steps=15)
    agent.save(tmp_path / "m")
    loaded = MOFQL.load(tmp_path / "m", env=TreasureChain())
    assert loaded.steps_trained == agent.steps_trained
    agent.learn()
    loaded.learn()
    assert agent.steps_trained == loaded.steps_trained == 40
    np.testing.assert_array_equal(agent.q_sets, loaded.q_sets)


@pytest.mark.parametrize("value", [0, -3, 2.5, True])
def test_bad_step_budgets_are_refused(value: object) -> None:
    with pytest.raises(ValueError, match="steps must be"):
        MOFQLConfig(steps=value)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="steps must be"):
        FQLConfig(steps=value)  # type: ignore[arg-type]
    agent = MOFQL(ChoiceEnv(), MOFQLConfig(H=2))
    if value != 0:
        with pytest.raises(ValueError, match="steps must be a non-negative integer"):
            agent.learn(steps=value)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="epochs or steps, not both"):
        agent.learn(1, steps=1)


# ---- the visit-count step size -------------------------------------------------------------

REWARDS = np.array([[1.0, 0.0], [3.0, 2.0], [2.0, 7.0], [0.0, 1.0], [5.0, 5.0], [4.0, 3.0]])


def sequence_agent(**config: object) -> MOFQL:
    given = {"gamma": 0.5, "tau": 0.0, "H": 1, "K_max": 1, "step_size": "visits",
             "alpha_0": 1.0, "alpha_end": 1e-6, "epochs": len(REWARDS), **config}  # fmt: skip
    return MOFQL(RewardSequence(REWARDS), MOFQLConfig(**given), seed=0)  # type: ignore[arg-type]


def test_visit_counts_with_power_one_average_the_rewards() -> None:
    agent = sequence_agent(visit_power=1.0)
    agent.learn()
    # A terminal step's target is the reward; steps 1/1, 1/2, ... make the running mean.
    np.testing.assert_allclose(agent.q_set(0, 0), [REWARDS.mean(axis=0)], rtol=1e-12)
    assert agent.visits[0, 0] == len(REWARDS)


def test_visit_counts_follow_alpha_over_n_to_the_power() -> None:
    agent = sequence_agent(visit_power=0.5, alpha_0=0.8, alpha_end=0.35)
    agent.learn()
    q = np.zeros(2)
    for n, r in enumerate(REWARDS, start=1):
        q = q + max(0.35, 0.8 / n**0.5) * (r - q)
    np.testing.assert_allclose(agent.q_set(0, 0), [q], rtol=1e-12)


def test_visits_sum_the_firing_strengths_of_fuzzy_updates() -> None:
    # x = 0.3 fires rule 0 at 0.7 and rule 1 at 0.3: their visits grow by those strengths, and
    # each update steps by phi max(alpha_end, alpha_0 / max(1, n)^p).
    cfg = MOFQLConfig(gamma=0.5, H=1, K_max=1, epochs=8, step_size="visits", visit_power=0.5,
                      alpha_0=1.0, alpha_end=0.05)  # fmt: skip
    agent = MOFQL(FixedPoint(0.3), cfg, partitions=[TriangularPartition.from_range(0, 1, 2)])
    agent.learn()
    np.testing.assert_allclose(agent.visits[:, 0], [0.7 * 8, 0.3 * 8], rtol=1e-12)
    for rule, phi in ((0, 0.7), (1, 0.3)):
        q, n = np.zeros(2), 0.0
        for _ in range(8):
            n += phi
            q = q + phi * max(0.05, 1.0 / max(n, 1.0) ** 0.5) * (np.array([1.0, 2.0]) - q)
        np.testing.assert_allclose(agent.q_set(rule, 0), [q], rtol=1e-12)


def test_the_other_schedules_count_no_visits() -> None:
    agent = sequence_agent(step_size="constant", alpha_0=0.5, alpha_end=0.5)
    agent.learn()
    assert agent.visits[0, 0] == 0.0
    q = np.zeros(2)
    for r in REWARDS:
        q = q + 0.5 * (r - q)
    np.testing.assert_allclose(agent.q_set(0, 0), [q], rtol=1e-12)


def test_visits_are_saved_and_fql_refuses_them(tmp_path: Path) -> None:
    agent = sequence_agent()
    agent.learn(3)
    agent.save(tmp_path / "m")
    loaded = MOFQL.load(tmp_path / "m", env=RewardSequence(REWARDS))
    np.testing.assert_array_equal(loaded.visits, agent.visits)
    with pytest.raises(ValueError, match="step_size must be one of geometric, constant"):
        FQLConfig(step_size="visits")
    with pytest.raises(ValueError, match="visit_power must lie in"):
        MOFQLConfig(visit_power=0.0)


# ---- the readout -------------------------------------------------------------------------


def chain_agent(readout: str) -> MOFQL:
    cfg = MOFQLConfig(gamma=0.9, H=3, K_max=10, epochs=400, targets="front", pairing="matched",
                      step_size="constant", alpha_0=1.0, alpha_end=1.0, readout=readout,
                      **UNIFORM_FRONT)  # fmt: skip
    agent = MOFQL(TreasureChain(), cfg, seed=0)
    agent.learn()
    return agent


def test_auto_readout_tracks_every_start_vector_where_the_env_allows() -> None:
    agent = chain_agent("auto")
    assert agent.readout() == "tracking"
    evaluation = agent.evaluate(ref=[0.0, -10.0])
    start, _ = agent.global_set(0)
    np.testing.assert_allclose(np.sort(evaluation.returns, axis=0), np.sort(start, axis=0),
                               atol=1e-9)  # fmt: skip
    assert len(evaluation.labels) == len(start) == 5
    assert all(label.startswith("track (") for label in evaluation.labels)
    # The angle readout names its ten fuzzy controllers by their directions.
    angle = chain_agent("angle").evaluate(ref=[0.0, -10.0])
    assert len(angle.returns) == 10 and angle.labels[0] == "0.00 deg"


def test_tracking_is_refused_where_it_does_not_apply() -> None:
    with pytest.raises(ValueError, match="readout 'tracking' needs an environment with a fixed"):
        MOFQL(LineEnv(), MOFQLConfig(H=2, readout="tracking"))
    assert MOFQL(LineEnv(), MOFQLConfig(H=2, readout="auto")).readout() == "angle"
    choices = "readout must be one of angle, tracking, monte-carlo, auto"
    with pytest.raises(ValueError, match=choices):
        MOFQLConfig(readout="best")


def test_a_run_folder_labels_its_front_by_the_readout(tmp_path: Path) -> None:
    cfg = MOFQLConfig(gamma=0.9, H=3, K_max=10, steps=600, targets="front", pairing="matched",
                      step_size="constant", alpha_0=1.0, alpha_end=1.0, readout="auto",
                      **UNIFORM_FRONT)  # fmt: skip
    summary = train_run(tmp_path / "run", cfg, env=TreasureChain(), ref=[0.0, -10.0],
                        plots=False)  # fmt: skip
    assert summary["readout"] == "tracking" and summary["env_steps"] == 600
    front = (tmp_path / "run" / "front.csv").read_text().splitlines()
    assert front[0].startswith("policy,direction,return_0,return_1,on_front")
    assert len(front) == 6 and all('"track (' in line for line in front[1:])


# ---- crisp partitions by default ---------------------------------------------------------


def test_small_integer_spaces_get_crisp_partitions() -> None:
    grid = build_rule_base(spaces.Box(0, 11, (2,), dtype=np.int32), 5)
    assert grid.partitions == (CrispPartition(12), CrispPartition(12)) and grid.n_rules == 144
    multi = build_rule_base(spaces.MultiDiscrete([3, 4]), 5)
    assert multi.partitions == (CrispPartition(3), CrispPartition(4))


def test_only_zero_based_one_dimensional_integer_spaces_count_as_crisp() -> None:
    from mofql.agents.spaces import crisp_sizes

    assert crisp_sizes(spaces.MultiDiscrete([3, 4])) == [3, 4]
    assert crisp_sizes(spaces.Box(0, 11, (2,), dtype=np.int32)) == [12, 12]
    assert crisp_sizes(spaces.Box(np.array([0, 0]), np.array([2, 5]), dtype=np.int64)) == [3, 6]
    refused = [
        spaces.MultiDiscrete([3, 4], start=[1, 0]),  # values 1 to 3 are not cells 0 to n - 1
        spaces.MultiDiscrete([[2, 3], [4, 5]]),  # a grid of grids
        spaces.Box(0, 3, (2, 2), dtype=np.int32),  # not one-dimensional
        spaces.Box(np.array([0, 1]), np.array([3, 3]), dtype=np.int32),  # one low is not 0
        spaces.Box(0.0, 3.0, (2,)),  # real-valued
        spaces.Discrete(4),  # crisp, but by its own path (build_rule_base)
    ]
    assert [crisp_sizes(space) for space in refused] == [None] * len(refused)


def test_environments_and_inputs_of_the_wrong_shape_are_refused() -> None:
    from mofql.agents.spaces import observation_vector

    # Without a one-dimensional reward_space there are no objectives to count.
    for reward in (None, spaces.Box(0.0, 1.0, shape=(2, 2))):
        env = ChoiceEnv()
        if reward is None:
            del env.reward_space
        else:
            env.reward_space = reward
        with pytest.raises(ValueError, match="no one-dimensional reward_space: a multi-objective"):
            MOFQL(env, MOFQLConfig())
    with pytest.raises(ValueError, match="got 1 partitions for an observation of 2 dimensions"):
        build_rule_base(spaces.Box(0.0, 1.0, (2,)), 5, [TriangularPartition([0.0, 1.0])])
    with pytest.raises(ValueError, match="expected an observation of 2 values, got 3"):
        observation_vector([0.1, 0.2, 0.3], 2)
    np.testing.assert_array_equal(observation_vector(np.array([[1], [2]]), 2), [1.0, 2.0])
    assert observation_vector(np.array([1, 2]), 2).dtype == np.float64


def test_other_spaces_keep_triangles_or_ask_for_partitions() -> None:
    real = build_rule_base(spaces.Box(0.0, 11.0, (2,)), 5)
    assert all(isinstance(p, TriangularPartition) for p in real.partitions)
    shifted = build_rule_base(spaces.Box(-1, 3, (1,), dtype=np.int64), 4)
    assert isinstance(shifted.partitions[0], TriangularPartition)
    # 10^9 states are crisp (a sparse table holds the states visited); 2 million values over
    # the dimensions are not.
    large = build_rule_base(spaces.Box(0, 999, (3,), dtype=np.int64), 3)
    assert all(isinstance(p, CrispPartition) for p in large.partitions)
    assert build_rule_base(spaces.MultiDiscrete([1000, 1000, 1000]), 3).n_rules == 10**9
    huge = build_rule_base(spaces.Box(0, 999_999, (2,), dtype=np.int64), 3)
    assert all(isinstance(p, TriangularPartition) for p in huge.partitions)
    with pytest.raises(ValueError, match="has 1,000,000,000,000 states in 2,000,000 values"):
        build_rule_base(spaces.MultiDiscrete([10**6, 10**6]), 3)
    given = build_rule_base(spaces.Box(0, 11, (1,), dtype=np.int32), 5,
                            [TriangularPartition.from_range(0, 11, 3)])  # fmt: skip
    assert isinstance(given.partitions[0], TriangularPartition)


# ---- a falling exploration rate ------------------------------------------------------------


def test_epsilon_falls_linearly_over_the_budget() -> None:
    by_epochs = MOFQLConfig(epochs=11, epsilon=1.0, epsilon_end=0.0)
    assert [by_epochs.epsilon_at(e, 0) for e in (0, 5, 10, 50)] == pytest.approx([1, 0.5, 0, 0])
    by_steps = MOFQLConfig(steps=101, epsilon=0.5, epsilon_end=0.1)
    assert by_steps.epsilon_at(3, 50) == pytest.approx(0.3)
    assert MOFQLConfig(epsilon=0.2).epsilon_at(1999, 0) == 0.2  # no epsilon_end: constant
    with pytest.raises(ValueError, match="epsilon_end must lie in"):
        MOFQLConfig(epsilon_end=1.5)
    assert FQLConfig(epochs=3, epsilon=0.4, epsilon_end=0.2).epsilon_at(2, 0) == pytest.approx(0.2)


def test_the_step_explores_at_the_episode_rate() -> None:
    # Front targets and matched pairing: the step variant the front preset compiles.
    cfg = MOFQLConfig(gamma=0.9, H=3, K_max=5, epochs=5, selector="direction-greedy",
                      epsilon=0.8, epsilon_end=0.0, targets="front", pairing="matched")  # fmt: skip
    agent = MOFQL(TreasureChain(), cfg, seed=0)
    for epoch in range(5):
        agent.learn(1)
        assert agent.epsilon == pytest.approx(0.8 * (1 - epoch / 4))
        assert agent.params().rates[1] == agent.epsilon  # what the compiled step reads


# ---- presets -----------------------------------------------------------------------------


def test_presets_are_partial_configs_over_the_paper_defaults() -> None:
    from mofql.agents.presets import PRESETS, objective_defaults, preset_config

    assert preset_config("paper") == MOFQLConfig()
    front = preset_config("front", gamma=0.99)
    assert front.gamma == 0.99 and front.targets == "auto" and front.readout == "auto"
    assert all(getattr(front, k) == v for k, v in PRESETS["front"].items())
    assert preset_config("front", epsilon_end=None).epsilon_end is None  # overrides win
    many = preset_config("paper", n_objectives=6)
    assert objective_defaults("paper", 6) == objective_defaults("paper", 9) != {}
    for bad in (1, 3.0, "3", True):  # 3.0 would index the table as 3
        with pytest.raises(ValueError, match="n_objectives must be an integer >= 2"):
            objective_defaults("paper", bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown preset 'fast'; the presets are paper, front"):
        preset_config("fast")
    assert {k: getattr(many, k) for k in objective_defaults("paper", 6)} == objective_defaults(
        "paper", 6
    )
    assert preset_config("paper", n_objectives=2) == MOFQLConfig()
    with pytest.raises(ValueError, match="n_objectives must be an integer >= 2"):
        preset_config("paper", n_objectives=1)
    with pytest.raises(ValueError, match="unknown preset 'fast'"):
        preset_config("fast")
