"""Rank pairing and the blended TD error (beyond the paper; docs/paper-notes.md).

- Rank pairing pairs each TD target with the Q-vector of the same relative rank along the
  front: the rule itself, and a noisy fork where the nearest-vector (matched) pairing pulls a
  set onto one vector while rank pairing keeps it spread.
- The blended TD error compares a target with the fired rules' paired vectors blended by
  firing strength, as FQL's (9) does: two updates worked by hand, the crisp case (the rule's
  own error, bit for bit), and a linear value that the blended error fits where the rule's own
  error averages it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from mofql import MOFQL, MOFQLConfig
from mofql.agents.presets import preset_config
from mofql.fuzzy import TriangularPartition
from mofql.kernels.update import PAIR_MATCHED, PAIR_RANK, paired_rows
from toy_envs import UNIFORM_FRONT, ChoiceEnv, FixedPoint, NoisyFork, TreasureChain

GAMMA = 0.9


class RandomPoint(gym.Env[np.ndarray, int]):
    """A uniform x in [0, 1] at each reset; the one action ends the episode with reward
    (x, 1 - x), which two triangles at 0 and 1 represent exactly (their blend is linear)."""

    def __init__(self) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float64)
        self.action_space = spaces.Discrete(1)
        self.reward_space = spaces.Box(0.0, 1.0, shape=(2,))
        self.x = 0.0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.x = float(self.np_random.uniform())
        return np.array([self.x]), {}

    def step(self, action: int) -> Any:
        return np.array([self.x]), np.array([self.x, 1.0 - self.x]), True, False, {}


def rows_for(q: list[list[float]], y: list[list[float]], pairing: int) -> list[int]:
    rows = np.zeros(len(y), dtype=np.int64)
    paired_rows(np.array(q, dtype=np.float64), len(q), np.array(y, dtype=np.float64), pairing,
                rows)  # fmt: skip
    return rows.tolist()


def test_rank_pairing_pairs_each_target_with_the_vector_of_its_rank() -> None:
    q = [[0.0, 3.0], [1.0, 2.0], [2.0, 1.0], [3.0, 0.0]]  # sorted by objective 1
    # Targets of ranks 2, 0, 1 (by objective 1): rank r of 3 moves row round(r 3 / 2), halves
    # up: rows 0, 2 (1.5 rounded up) and 3, wherever the targets lie.
    y = [[9.0, -9.0], [-5.0, 5.0], [-4.0, 4.0]]
    assert rows_for(q, y, PAIR_RANK) == [3, 0, 2]
    # Equal objective-1 values keep their order.
    assert rows_for(q, [[1.0, 0.0], [1.0, 5.0]], PAIR_RANK) == [0, 3]
    # A lone target moves the nearest vector; one vector takes every target.
    assert rows_for(q, [[2.2, 0.7]], PAIR_RANK) == [2]
    assert rows_for(q[:1], y, PAIR_RANK) == [0, 0, 0]
    # Matched pairing: the nearest vector, whatever the ranks.
    assert rows_for(q, y, PAIR_MATCHED) == [3, 0, 0]


def fork_start_set(pairing: str, seed: int) -> np.ndarray:
    cfg = MOFQLConfig(gamma=GAMMA, K_max=10, targets="front", pairing=pairing,
                      step_size="constant", alpha_0=0.1, alpha_end=0.1, epochs=3000,
                      **UNIFORM_FRONT)  # fmt: skip
    agent = MOFQL(NoisyFork(), cfg, seed=seed)
    agent.learn()
    start = agent.q_set(0, 0)
    return start[np.argsort(start[:, 0])]


@pytest.mark.parametrize("seed", [0, 1])
def test_rank_pairing_keeps_a_noisy_set_spread_where_matched_pairing_collapses_it(
    seed: int,
) -> None:
    fork = NoisyFork()
    # Rank pairing: the vector of rank r follows the targets of rank r, which are the same
    # trade-off in both cells, so the set keeps the front's shape exactly (its place moves
    # with the last targets seen: a constant step does not average the noise out).
    rank = fork_start_set("rank", seed)
    assert len(rank) == 3
    np.testing.assert_allclose(np.diff(rank, axis=0), GAMMA * np.diff(fork.front, axis=0),
                               atol=1e-9)  # fmt: skip
    # Matched pairing: each target moves the vector nearest it, and all of the moved cell's
    # targets are nearest the set's last vector, so they pull it alone: the set shrinks to a
    # step's share of the front (spread 0.18 to 0.41 against 1.8, measured).
    matched = fork_start_set("matched", seed)
    assert np.ptp(matched[:, 0]) < 0.3 * GAMMA * np.ptp(fork.front[:, 0]), matched


def fixed_point_sets(td_error: str, episodes: int) -> np.ndarray:
    cfg = MOFQLConfig(gamma=GAMMA, K_max=5, targets="front", pairing="matched",
                      td_error=td_error, step_size="constant", alpha_0=0.5, alpha_end=0.5,
                      epochs=episodes, **UNIFORM_FRONT)  # fmt: skip
    agent = MOFQL(FixedPoint(x=0.3, reward=(1.0, 2.0)), cfg, seed=0,
                  partitions=[TriangularPartition([0.0, 1.0])])  # fmt: skip
    agent.learn()
    return np.vstack([agent.q_set(0, 0), agent.q_set(1, 0)])


def test_blended_error_two_updates_by_hand() -> None:
    y = np.array([1.0, 2.0])  # terminal: the target is the reward
    # Firing 0.7 and 0.3, step 0.5 Phi. First update from {0}: both errors are y.
    np.testing.assert_allclose(fixed_point_sets("blended", 1), [0.35 * y, 0.15 * y])
    np.testing.assert_allclose(fixed_point_sets("own", 1), [0.35 * y, 0.15 * y])
    # Second: the blended error is y - (0.7 0.35 y + 0.3 0.15 y) = 0.71 y for both rules; each
    # rule's own errors are 0.65 y and 0.85 y.
    np.testing.assert_allclose(fixed_point_sets("blended", 2),
                               [(0.35 + 0.35 * 0.71) * y, (0.15 + 0.15 * 0.71) * y])  # fmt: skip
    np.testing.assert_allclose(fixed_point_sets("own", 2),
                               [(0.35 + 0.35 * 0.65) * y, (0.15 + 0.15 * 0.85) * y])  # fmt: skip


@pytest.mark.parametrize("pairing", ["matched", "rank"])
def test_blended_error_in_crisp_states_is_the_rules_own_bit_for_bit(pairing: str) -> None:
    sets = []
    for td_error in ("own", "blended"):
        cfg = MOFQLConfig(gamma=GAMMA, K_max=10, H=3, epochs=300, targets="front",
                          pairing=pairing, td_error=td_error, step_size="visits",
                          visit_power=0.5, alpha_0=1.0, alpha_end=0.01,
                          **UNIFORM_FRONT)  # fmt: skip
        agent = MOFQL(TreasureChain(), cfg, seed=0)
        agent.learn()
        sets.append((agent.q_sets.copy(), agent.counts.copy(), agent.visits.copy()))
    for own, blended in zip(sets[0], sets[1], strict=True):
        np.testing.assert_array_equal(own, blended)


@pytest.mark.parametrize("td_error", ["own", "blended"])
def test_rank_pairing_with_step_one_learns_the_exact_q_sets(td_error: str) -> None:
    cfg = MOFQLConfig(gamma=GAMMA, K_max=10, H=3, epochs=400, targets="front",
                      pairing="rank", td_error=td_error, step_size="constant", alpha_0=1.0,
                      alpha_end=1.0, **UNIFORM_FRONT)  # fmt: skip
    agent = MOFQL(TreasureChain(), cfg, seed=0)
    agent.learn()
    for (cell, action), exact in TreasureChain().true_q_sets(GAMMA).items():
        learned = agent.q_set(cell, action)
        np.testing.assert_allclose(np.sort(learned, axis=0), np.sort(exact, axis=0), atol=1e-12)


def line_fit(td_error: str) -> np.ndarray:
    cfg = MOFQLConfig(gamma=GAMMA, K_max=5, targets="front", pairing="matched",
                      td_error=td_error, step_size="constant", alpha_0=0.05, alpha_end=0.05,
                      epochs=4000, **UNIFORM_FRONT)  # fmt: skip
    agent = MOFQL(RandomPoint(), cfg, seed=0, partitions=[TriangularPartition([0.0, 1.0])])
    agent.learn()
    return np.vstack([agent.q_set(0, 0), agent.q_set(1, 0)])


def test_blended_error_fits_a_linear_value_that_the_rules_own_error_averages() -> None:
    # The blend (1 - x) q_0 + x q_1 equals (x, 1 - x) for every x only with q_0 = (0, 1) and
    # q_1 = (1, 0): the blended error's fixed point (least squares, as FQL's).
    np.testing.assert_allclose(line_fit("blended"), [[0.0, 1.0], [1.0, 0.0]], atol=0.06)
    # Each rule's own error makes q_l the firing-weighted mean of the rewards where it fires:
    # E[(1 - x) (x, 1 - x)] / E[1 - x] = (1/3, 2/3) for rule 0, and (2/3, 1/3) for rule 1.
    np.testing.assert_allclose(line_fit("own"), [[1 / 3, 2 / 3], [2 / 3, 1 / 3]], atol=0.06)


def test_blended_error_and_rank_pairing_are_refused_where_they_do_not_apply() -> None:
    with pytest.raises(ValueError, match="td_error 'blended' pairs each target with one vector"):
        MOFQLConfig(td_error="blended")  # row pairing
    with pytest.raises(ValueError, match="td_error must be one of"):
        MOFQLConfig(td_error="mean")
    three = FixedPoint(reward=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="pairing 'rank' orders the vectors along a two-obj"):
        MOFQL(three, MOFQLConfig(pairing="rank"), partitions=[TriangularPartition([0.0, 1.0])])


def test_the_front_preset_pairs_by_the_environment() -> None:
    two = preset_config("front")
    assert (two.pairing, two.td_error) == ("auto", "auto")

    def resolved(env: gym.Env[Any, Any], cfg: MOFQLConfig, **kw: Any) -> tuple[str, str]:
        agent = MOFQL(env, cfg, **kw)
        return agent.pairing(), agent.td_error()

    # On deterministic transitions (TreasureChain declares them) the nearest vector, by each
    # rule's own error on a crisp table and by the blended error on a fuzzy one; where the
    # successor is random the vector of the target's rank by the blended error; beyond two
    # objectives (no rank order) the nearest, by the same errors as on deterministic ones.
    assert resolved(TreasureChain(), two) == ("matched", "own")
    assert resolved(NoisyFork(), two) == ("rank", "blended")
    three = FixedPoint(reward=(1.0, 2.0, 3.0))
    line = {"partitions": [TriangularPartition([0.0, 1.0])]}
    assert resolved(three, two, **line) == ("matched", "blended")
    assert resolved(three, MOFQLConfig(pairing="auto", td_error="auto"), **line) == (
        "matched",
        "blended",
    )
    for n in (3, 6):
        many = preset_config("front", n_objectives=n)
        assert (many.pairing, many.td_error) == ("matched", "auto")
        crisp = ChoiceEnv(rewards=np.eye(n))  # one state: a crisp table
        assert resolved(crisp, many) == ("matched", "own")
    # Row pairing has no one vector per target: "auto" is the own error.
    assert resolved(NoisyFork(), MOFQLConfig(td_error="auto")) == ("row", "own")


def test_the_mountain_cars_are_found_to_move_deterministically_from_a_random_start() -> None:
    pytest.importorskip("mo_gymnasium")
    from mofql.agents.environment import probe
    from mofql.envs import make_env

    for env_id in ("mo-mountaincar-v0", "mo-mountaincar-timemove-v0"):
        assert probe(make_env(env_id)) == {"fixed_start": False, "deterministic": True}
    for env_id in ("deep-sea-treasure-v0", "deep-sea-treasure-concave-v0"):
        assert probe(make_env(env_id)) == {"fixed_start": True, "deterministic": True}
    assert probe(make_env("water-reservoir-v0"))["deterministic"] is False


def test_probing_finds_what_an_undeclared_environment_does() -> None:
    from mofql.agents.environment import has_fixed_start, is_deterministic, probe
    from toy_envs import ChainEnv, ChoiceEnv, LineEnv

    assert probe(NoisyFork()) == {"fixed_start": True, "deterministic": False}
    assert probe(ChoiceEnv()) == {"fixed_start": True, "deterministic": True}
    assert probe(LineEnv()) == {"fixed_start": False, "deterministic": True}  # random start

    class RandomStart(gym.Wrapper[Any, Any, Any, Any]):
        """Starts in s0 or, by a coin of the env's own stream, one step on in s1."""

        def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
            obs, info = self.env.reset(seed=seed)
            if self.env.unwrapped.np_random.integers(2):
                obs, *_ = self.env.step(1)
            return obs, info

    assert has_fixed_start(ChainEnv()) and not has_fixed_start(RandomStart(ChainEnv()))
    assert is_deterministic(RandomStart(ChainEnv()))
    # A declaration wins over what probing would find.
    declared = NoisyFork()
    declared.deterministic = True  # type: ignore[attr-defined]
    assert is_deterministic(declared)
    # The caller's environment is left as it was: probing runs on copies.
    env = NoisyFork()
    env.reset(seed=3)
    env.step(0)
    cell = env.cell
    probe(env)
    assert env.cell == cell


def test_what_the_caller_gives_wins_over_declaration_and_probe() -> None:
    from mofql.agents.environment import give_properties, is_deterministic, property_sources

    # A probe finds the fork stochastic and the chain declares itself deterministic: what is
    # given wins over both, for that environment object alone, and the agent resolves by it.
    fork, chain = NoisyFork(), TreasureChain()
    assert property_sources(fork)["deterministic"] == {"value": False, "from": "probed"}
    assert property_sources(chain)["deterministic"] == {"value": True, "from": "declared"}
    give_properties(fork, deterministic=True)
    give_properties(chain, deterministic=False)
    assert is_deterministic(fork) and not is_deterministic(chain)
    assert property_sources(chain)["deterministic"] == {"value": False, "from": "given"}
    assert chain.deterministic is True  # the environment itself is not changed
    assert is_deterministic(TreasureChain())
    auto = MOFQLConfig(pairing="auto", readout="auto")
    assert MOFQL(chain, auto).resolved.pairing == "rank"
    assert MOFQL(chain, auto).resolved.readout == "monte-carlo"  # fixed start, now noisy
    with pytest.raises(ValueError, match="unknown environment property 'determinstic'"):
        give_properties(chain, determinstic=True)
    with pytest.raises(ValueError, match="fixed_start must be true or false, got 'yes'"):
        give_properties(chain, fixed_start="yes")  # type: ignore[arg-type]


def test_probing_finds_the_rare_noise_of_two_mo_gymnasium_environments() -> None:
    pytest.importorskip("mo_gymnasium")
    from mofql.agents.environment import probe
    from mofql.envs import make_env

    # Enemies that strike now and then, bottles that break at random: neither shows in the
    # first 50 steps of random play, both within the probe's 500.
    for env_id in ("resource-gathering-v0", "breakable-bottles-v0"):
        assert probe(make_env(env_id)) == {"fixed_start": True, "deterministic": False}
    assert probe(make_env("fruit-tree-v0")) == {"fixed_start": True, "deterministic": True}
