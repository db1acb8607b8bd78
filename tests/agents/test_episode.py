"""The game's compiled training episode against the Python loop: the same run, bit for bit."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from numba import njit

from mofql import MOFQL, ReachAvoidEnv
from mofql.agents.environment import compiled_dynamics
from mofql.agents.presets import preset_config
from mofql.envs import REACH_AVOID_ID
from mofql.kernels import entries, episode


def trained(compiled: bool, env: gym.Env[Any, Any], preset: str = "paper", *,
            steps: tuple[int, ...] = (), **overrides: Any) -> tuple[MOFQL, list[Any]]:  # fmt: skip
    agent = MOFQL(env, preset_config(preset, **overrides), seed=5)
    agent.compiled_episodes = compiled
    histories = [agent.learn(steps=n) for n in steps] if steps else [agent.learn()]
    return agent, histories


def assert_same_run(
    a: tuple[Any, list[Any]],
    b: tuple[Any, list[Any]],
    tables: tuple[str, ...] = ("q_sets", "counts", "visits"),
) -> None:
    """The same learning (the agents' ``tables``, draws and histories) and, on the game, the
    same pose and path."""
    (one, h1), (two, h2) = a, b
    for name in tables:
        assert np.array_equal(getattr(one, name), getattr(two, name)), name
    assert np.array_equal(one.draws.uniforms, two.draws.uniforms)
    assert np.array_equal(one.draws.position, two.draws.position)
    assert one.rng.bit_generator.state == two.rng.bit_generator.state
    assert (one.epochs_trained, one.steps_trained) == (two.epochs_trained, two.steps_trained)
    for x, y in zip(h1, h2, strict=True):
        assert x.steps == y.steps
        for name in ("returns", "discounted_returns"):
            pairs = zip(getattr(x, name), getattr(y, name), strict=True)
            assert all(np.array_equal(u, v) for u, v in pairs), name
        assert x.mean_q_size == y.mean_q_size
    game_one, game_two = one.env.unwrapped, two.env.unwrapped
    if not isinstance(game_one, ReachAvoidEnv):
        return
    assert game_one.pose == game_two.pose
    assert game_one.steps_taken == game_two.steps_taken
    assert np.array_equal(game_one.path, game_two.path)


def test_the_paper_preset_learns_the_same_in_both_loops(monkeypatch: pytest.MonkeyPatch) -> None:
    # 12 epochs of about 500 steps read several times the uniform buffer: the loop returns to
    # Python to top it up many times (counted below).
    statuses: list[int] = []
    kernel = entries.CACHED.mofql_env_episode

    def counting(*args: Any) -> Any:
        status, rows = kernel(*args)
        statuses.append(status)
        return status, rows

    monkeypatch.setattr(entries, "CACHED", entries.CACHED._replace(mofql_env_episode=counting))
    fast = trained(True, ReachAvoidEnv(), epochs=12, H=3)
    monkeypatch.undo()
    assert statuses.count(episode.NEEDS_DRAWS) >= 5
    assert statuses.count(episode.ENDED) == 12
    assert_same_run(trained(False, ReachAvoidEnv(), epochs=12, H=3), fast)


def test_step_budgets_cut_episodes_alike_and_go_on_from_there() -> None:
    # Budgets that end inside episodes, then go on from the cut (a fresh reset each time).
    both = [trained(c, ReachAvoidEnv(), steps=(733, 1, 1500), H=3) for c in (False, True)]
    assert_same_run(*both)
    assert [sum(h.steps) for h in both[1][1]] == [733, 1, 1500]


def test_the_front_preset_and_random_starts_through_gymnasium_make() -> None:
    # Direction-greedy draws, front targets, random starts from the env's own generator, the
    # pit ending episodes, and the env made by gymnasium.make (its OrderEnforcing wrapper).
    def env() -> gym.Env[Any, Any]:
        return gym.make(REACH_AVOID_ID, random_start=True, pit_radius=6.0, max_steps=60)

    both = [trained(c, env(), "front", steps=(1200,), K_max=8) for c in (False, True)]
    assert_same_run(*both)
    assert compiled_dynamics(both[1][0].env) is not None


def test_a_non_finite_action_is_refused_as_the_env_refuses_it() -> None:
    messages = []
    for compiled in (False, True):
        agent = MOFQL(ReachAvoidEnv(), preset_config("paper", epochs=1), seed=0)
        agent.compiled_episodes = compiled
        agent.action_values[2, 0] = math.nan  # the controller's output becomes NaN
        with pytest.raises(ValueError, match="action must be finite") as err:
            agent.learn()
        messages.append(str(err.value))
    assert messages[0] == messages[1] == "action must be finite, got nan"


class Subclass(ReachAvoidEnv):
    pass


@pytest.mark.parametrize(
    ("make", "compiled"),
    [(ReachAvoidEnv, True),
     (lambda: gym.make(REACH_AVOID_ID), True),
     (lambda: gym.wrappers.TimeLimit(ReachAvoidEnv(), 50), False),
     (lambda: gym.wrappers.RecordEpisodeStatistics(gym.make(REACH_AVOID_ID)), False),
     (Subclass, False)],
)  # fmt: skip
def test_only_the_unaltered_game_takes_the_compiled_loop(make: Any, compiled: bool) -> None:
    assert (compiled_dynamics(make()) is not None) == compiled


def test_an_agent_with_a_step_of_its_own_keeps_the_python_loop() -> None:
    from plain_step import PlainMOFQL

    assert PlainMOFQL(ReachAvoidEnv(), preset_config("paper")).uses_compiled_episode() is False
    assert MOFQL(ReachAvoidEnv(), preset_config("paper")).uses_compiled_episode() is True


def test_wrapped_games_keep_the_python_loop_and_its_results() -> None:
    # A wrapper may change what an episode sees (here: a shorter time limit), so it is obeyed.
    agent = MOFQL(gym.wrappers.TimeLimit(ReachAvoidEnv(), 40), preset_config("paper", epochs=3))
    assert agent.learn().steps == [40, 40, 40]


@njit
def _state_rates(state: Any) -> tuple[float, float]:
    return state.params.rates[0], state.params.rates[1]


def _chain_agent(kind: str) -> Any:
    from mofql import FQL, FQLConfig, MOFQLConfig
    from toy_envs import TreasureChain

    if kind == "MOFQL":
        cfg = MOFQLConfig(gamma=0.9, H=3, K_max=6, epochs=200, selector="direction-greedy",
                          targets="front", pairing="matched", alpha_0=0.5, alpha_end=0.01,
                          epsilon=1.0, epsilon_end=0.05)  # fmt: skip
        return MOFQL(TreasureChain(), cfg, seed=3)
    fql = FQLConfig(gamma=0.9, epochs=200, selector="epsilon-greedy", alpha_0=0.5,
                    alpha_end=0.01, epsilon=1.0, epsilon_end=0.05)  # fmt: skip
    return FQL(TreasureChain(), fql, weights=[0.3, 0.7], seed=3)


@pytest.mark.parametrize("kind", ["MOFQL", "FQL"])
def test_the_step_state_is_made_once_and_reads_each_episodes_rates(kind: str) -> None:
    # The compiled step reads the episode's alpha and epsilon from the agent's array: one
    # state for the whole run, and every episode's rates (200 different pairs) are the ones
    # the compiled step sees.
    agent = _chain_agent(kind)
    states: list[Any] = []
    rates: list[tuple[float, ...]] = []

    def seen(a: Any, epoch: int, row: dict[str, Any]) -> None:
        states.append(a.step_state())
        rates.append((*_state_rates(a.step_state()), a.alpha, a.epsilon))

    agent.learn(callback=seen)
    assert all(state is states[0] for state in states)
    assert all((alpha, eps) == (a, e) for alpha, eps, a, e in rates)
    schedule = [(agent.config.alpha_at(k, 0), agent.config.epsilon_at(k, 0)) for k in range(200)]
    assert [(a, e) for _, _, a, e in rates] == schedule
    assert len({r[0] for r in rates}) == 200 and len({r[1] for r in rates}) == 200
    # What the agent is told between episodes, the compiled step reads at once.
    agent.alpha, agent.epsilon = 0.25, 0.75
    assert _state_rates(agent.step_state()) == (0.25, 0.75)
