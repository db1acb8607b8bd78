"""The learned Q-vectors against the returns the environment can give (mofql.agents.value_range)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest

from command_line import run_mofql
from mofql import MOFQL, MOFQLConfig
from mofql.agents.value_range import DIVERGED, TOLERANCE, check_values, return_range
from mofql.cli.train import divergence_text
from toy_envs import ChainEnv, LineEnv, Tank


def test_the_range_of_returns_follows_the_reward_space() -> None:
    # Rewards in [0, 1]: returns from 0 (an episode may end at once) to 1 / (1 - gamma).
    low, high = return_range(ChainEnv(), 0.9)  # type: ignore[misc]
    np.testing.assert_allclose(low, [0.0, 0.0])
    np.testing.assert_allclose(high, [10.0, 10.0])
    # Rewards in [-0.1, 0.1].
    low, high = return_range(LineEnv(), 0.5)  # type: ignore[misc]
    np.testing.assert_allclose(low, [-0.2, -0.2])
    np.testing.assert_allclose(high, [0.2, 0.2])
    # Rewards all positive (or all negative): the range still holds 0, where every set starts
    # and every episode's tail ends.
    positive, negative = ChainEnv(), ChainEnv()
    positive.reward_space = gymnasium.spaces.Box(1.0, 2.0, shape=(2,))
    negative.reward_space = gymnasium.spaces.Box(-2.0, -1.0, shape=(2,))
    low, high = return_range(positive, 0.9)  # type: ignore[misc]
    np.testing.assert_allclose([low, high], [[0.0, 0.0], [20.0, 20.0]])
    low, high = return_range(negative, 0.9)  # type: ignore[misc]
    np.testing.assert_allclose([low, high], [[-20.0, -20.0], [0.0, 0.0]])
    # No range: gamma 1, a reward unbounded below, no reward space at all.
    assert return_range(LineEnv(), 1.0) is None
    assert return_range(Tank(), 0.9) is None
    assert return_range(gymnasium.make("CartPole-v1"), 0.9) is None


def test_a_vector_outside_the_possible_returns_is_counted_and_one_on_a_bound_is_not() -> None:
    agent = MOFQL(LineEnv(), MOFQLConfig(gamma=0.5, H=3, K_max=4), seed=0)
    rules, actions = agent.counts.shape
    check = check_values(agent)
    assert check is not None
    assert (check.vectors, check.outside, check.worst) == (rules * actions, 0, 0.0)  # all {0}
    width = 0.4  # of the range [-0.2, 0.2]
    agent.q_sets[0, 0, 0] = [0.2, -0.2]  # on the bounds: a possible return
    agent.q_sets[1, 0, 0] = [0.2 + 0.5 * TOLERANCE * width, 0.0]  # within the tolerance
    agent.q_sets[2, 0, 0] = [0.0, -0.2 - 1e-3 * width]  # out by a thousandth of the width
    agent.q_sets[3, 0, 1] = [5.0, 5.0]  # beyond the set's count: not a vector in use
    check = check_values(agent)
    assert check is not None and (check.outside, check.vectors) == (1, rules * actions)
    assert check.worst == pytest.approx(1e-3)
    agent.counts[3, 0] = 2  # now it is in use, 12 widths out
    agent.q_sets[4, 0, 0] = [np.nan, 0.0]  # not a return either
    check = check_values(agent)
    assert check is not None and check.outside == 3 and check.worst == np.inf


def test_the_own_td_error_keeps_the_games_vectors_inside(game_run: Path, game_agent: Any) -> None:
    # The game's rewards lie in [-0.5, 0.5] (and rounding), its gamma is 0.8: returns within
    # +-2.5. The paper preset updates each vector towards its target (the own TD error), which
    # never leaves that range (docs/paper-notes.md).
    check = check_values(game_agent)
    assert check is not None and check.vectors > game_agent.counts.size and check.outside == 0
    np.testing.assert_allclose(check.high, [2.5, 2.5], rtol=1e-9)
    recorded = json.loads((game_run / "summary.json").read_text())["value_check"]
    assert recorded == {**check.to_dict(), "worst": recorded["worst"]}
    assert recorded["worst"] == 0.0


def test_the_warning_is_for_divergence_and_names_how_many_vectors_and_the_range() -> None:
    assert divergence_text(None) == ""  # no range known
    inside = {"vectors": 10, "outside": 0, "worst": 0.0, "diverged": False, "low": [0.0],
              "high": [1.0]}  # fmt: skip
    assert divergence_text(inside) == ""
    # A blended rule's vector a little outside (as on the mountain cars) is no divergence.
    assert divergence_text({**inside, "outside": 3, "worst": 0.36, "diverged": False}) == ""
    text = divergence_text(
        {"vectors": 62517, "outside": 633, "worst": 611.6, "diverged": True,
         "low": [0.0, -50.0], "high": [75.0, 0.0]}
    )  # fmt: skip
    assert text.startswith("warning: 633 of 62,517 learned Q-vectors lie outside")
    assert "([0, 75], [-50, 0]), up to 612 times the range" in text
    assert "diverged" in text and "--td-error own" in text and "\n" not in text


def test_more_than_a_range_width_outside_is_divergence() -> None:
    agent = MOFQL(LineEnv(), MOFQLConfig(gamma=0.5, H=3, K_max=4), seed=0)
    agent.q_sets[0, 0, 0] = [0.2 + 0.4 * DIVERGED * 0.99, 0.0]  # just under a width out
    check = check_values(agent)
    assert check is not None and check.outside == 1 and not check.diverged
    assert check.to_dict()["diverged"] is False
    agent.q_sets[0, 0, 0] = [0.2 + 0.4 * DIVERGED * 1.01, 0.0]
    check = check_values(agent)
    assert check is not None and check.diverged and check.to_dict()["diverged"] is True


@pytest.mark.slow
def test_the_blended_error_diverges_on_the_deterministic_minecart_and_the_own_does_not(
    tmp_path: Path,
) -> None:
    # A reproduction (docs/benchmarks.md): the defaults blend the TD error on the minecart's
    # placed rules, and by 200,000 steps some vectors pass every possible return.
    pytest.importorskip("mo_gymnasium")
    pytest.importorskip("scipy")
    checks = {}
    for td_error in ("auto", "own"):
        out = tmp_path / td_error
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            done = run_mofql("train", "--env", "minecart-deterministic-v0", "--gamma", "0.98",
                             "--td-error", td_error, "--no-plots", "--quiet",
                             "--out", str(out))  # fmt: skip
        assert done.returncode == 0, done.stderr
        checks[td_error] = (json.loads((out / "summary.json").read_text())["value_check"], done)
    blended, done = checks["auto"]
    assert blended["diverged"] and "the TD updates diverged" in done.stderr
    own, done = checks["own"]
    assert own["outside"] == 0 and "warning:" not in done.stderr
