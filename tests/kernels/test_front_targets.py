"""TD targets from the whole successor front, matched pairing, and phantoms (beyond the paper).

On a deterministic corridor with a known concave front (``TreasureChain``), the front targets
with a step of 1 learn the exact Pareto Q-sets, with row pairing and with matched pairing: no
vector that no policy achieves. The paper's row pairing with a step below 1 mixes different
continuations into vectors no policy achieves (phantoms); the tests show both.
"""

from __future__ import annotations

import numpy as np
import pytest

from mofql import MOFQL, MOFQLConfig
from mofql.agents.tracking import evaluate_tracking
from toy_envs import UNIFORM_FRONT, TreasureChain

GAMMA = 0.9


def trained(**config: object) -> MOFQL:
    """An agent trained exploring uniformly (what the checks below rely on)."""
    given = {"gamma": GAMMA, **UNIFORM_FRONT, "K_max": 10, "H": 3, "epochs": 400,
             "step_size": "constant", **config}  # fmt: skip
    cfg = MOFQLConfig(**given)  # type: ignore[arg-type]
    agent = MOFQL(TreasureChain(), cfg, seed=0)
    agent.learn()
    return agent


def near(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> bool:
    """Every row of ``a`` lies within ``tol`` of some row of ``b``."""
    return all(np.min(np.max(np.abs(b - row), axis=1)) <= tol for row in a)


@pytest.mark.parametrize("pairing", ["row", "matched"])
def test_front_targets_with_step_one_learn_the_exact_q_sets(pairing: str) -> None:
    agent = trained(targets="front", pairing=pairing, alpha_0=1.0, alpha_end=1.0)
    truth = TreasureChain().true_q_sets(GAMMA)
    for (cell, action), exact in truth.items():
        learned = agent.q_set(cell, action)
        assert near(learned, exact) and near(exact, learned), (cell, action, learned, exact)
    # The start's walk set holds all four later treasures, the concave one included.
    assert len(truth[(0, 1)]) == 4


def test_tracking_every_start_vector_reads_out_the_whole_front() -> None:
    agent = trained(targets="front", pairing="matched", alpha_0=1.0, alpha_end=1.0)
    start_set, _ = agent.global_set(0)
    assert len(start_set) == 5  # one point per treasure
    evaluation = evaluate_tracking(agent, targets=start_set, ref=[0.0, -10.0])
    np.testing.assert_allclose(np.sort(evaluation.returns, axis=0), np.sort(start_set, axis=0),
                               atol=1e-9)  # fmt: skip
    assert evaluation.on_front.all()


def test_row_pairing_with_a_small_step_makes_phantoms_and_matched_pairing_does_not() -> None:
    exact = TreasureChain().true_q_sets(GAMMA)[(0, 1)]
    step = {"targets": "front", "alpha_0": 0.3, "alpha_end": 0.3, "epochs": 2000}
    row = trained(pairing="row", **step).q_set(0, 1)
    # Mixtures q_i + 0.3 (y_j - q_i) of different continuations fill the set to K_max with
    # vectors far from every true one (0.76 away at the farthest, measured), however long it
    # learns: they are re-made at every update.
    assert len(row) == 10
    assert max(np.min(np.max(np.abs(exact - v), axis=1)) for v in row) > 0.5
    matched = trained(pairing="matched", **step).q_set(0, 1)
    # Matched pairing moves each vector toward one continuation only: the set converges to
    # the true one (within 1e-7 by 2000 episodes, measured; 0.15 away after 400).
    assert near(matched, exact, 1e-6) and near(exact, matched, 1e-6)


def test_the_paper_preset_is_unchanged_by_the_new_options() -> None:
    # The defaults are the paper's rules: angle targets, row pairing.
    cfg = MOFQLConfig()
    assert (cfg.targets, cfg.pairing, cfg.step_size, cfg.extraction) == (
        "angle",
        "row",
        "geometric",
        "angle",
    )


def test_direction_greedy_exploration_with_front_targets_learns_the_exact_front() -> None:
    agent = trained(targets="front", pairing="matched", alpha_0=1.0, alpha_end=1.0,
                    selector="direction-greedy", epsilon=0.1)  # fmt: skip
    truth = TreasureChain().true_q_sets(GAMMA)
    for (cell, action), exact in truth.items():
        learned = agent.q_set(cell, action)
        assert near(learned, exact) and near(exact, learned), (cell, action, learned, exact)


def _random_sorted_front(rng: np.random.Generator, size: int, grid: float) -> np.ndarray:
    """A non-dominated 2-D set sorted by ascending objective 1, on a coarse grid (so that sums
    coincide and crowding distances tie)."""
    x = np.unique(np.round(rng.uniform(-3.0, 3.0, size) / grid) * grid)
    y = np.unique(np.round(rng.uniform(-3.0, 3.0, len(x)) / grid) * grid)[::-1]
    k = min(len(x), len(y))
    return np.c_[x[:k], y[:k]]


@pytest.mark.parametrize("seed", range(4))
def test_the_two_objective_front_targets_are_the_general_kernels(seed: int) -> None:
    # The workspace version of the front targets (two objectives) against the general set
    # kernels it replaced, on Q-tables drawn with ties and repeated vectors: the same rows, bit
    # for bit, for one to four fired rules.
    from mofql.kernels.qtable import TARGETS_FRONT, front_targets_2d, front_targets_general
    from mofql.kernels.variants import StepVariants
    from toy_envs import LineEnv

    k_max = 6
    agent = MOFQL(LineEnv(), MOFQLConfig(targets="front", K_max=k_max), seed=0)
    rules = StepVariants(targets=TARGETS_FRONT, two_objectives=True)
    rng = np.random.default_rng(seed)
    n_rules, n_act = agent.counts.shape
    for trial in range(40):
        grid = (0.5, 0.25, 1e-3)[trial % 3]
        for rule in range(n_rules):
            for a in range(n_act):
                s = _random_sorted_front(rng, int(rng.integers(1, k_max + 1)), grid)
                if a > 0 and rng.random() < 0.3:  # a set repeated by another action
                    s = agent.q_set(rule, 0)
                agent.q_sets[rule, a, : len(s)] = s
                agent.counts[rule, a] = len(s)
        count = int(rng.integers(1, 5))
        index = np.ascontiguousarray(rng.choice(n_rules, count, replace=False), dtype=np.int64)
        strength = rng.dirichlet(np.ones(count)) if trial % 2 else np.full(count, 1.0 / count)
        results = []
        for kernel in (front_targets_general, front_targets_2d):
            agent.scratch.q_star[:] = np.nan
            m = kernel(rules, agent.q_table, index, strength, count, agent.params(), agent.scratch)
            results.append(agent.scratch.q_star[:m].copy())
        general, fast = results
        assert 1 <= len(general) <= k_max
        np.testing.assert_array_equal(fast, general)


@pytest.mark.parametrize("seed", range(3))
def test_the_two_objective_pruned_store_is_the_general_one(seed: int) -> None:
    # One candidate per target (matched and rank pairing, the blended error): ND and pruning in
    # the workspace against the general kernels, on drawn candidates with repeats and ties.
    from mofql.kernels.update import PAIR_MATCHED, _store_pruned_2d, _store_pruned_general
    from mofql.kernels.variants import StepVariants
    from mofql.pareto.workspace import new_workspace

    rules = StepVariants(pairing=PAIR_MATCHED, two_objectives=True)
    rng = np.random.default_rng(seed)
    for trial in range(200):
        m = int(rng.integers(1, 40))
        grid = (0.5, 0.1, 1e-6)[trial % 3]
        candidates = np.round(rng.normal(size=(m, 2)) / grid) * grid
        if m > 2:
            candidates[rng.integers(0, m)] = candidates[0]  # a repeated candidate
        k_max = int(rng.integers(1, 12))
        stored = []
        for kernel in (_store_pruned_general, _store_pruned_2d):
            s = np.full((40, 2), np.nan)
            kept = kernel(rules, candidates, m, k_max, s, new_workspace(40))
            stored.append(s[:kept].copy())
        np.testing.assert_array_equal(stored[1], stored[0])
        assert 1 <= len(stored[0]) <= k_max
