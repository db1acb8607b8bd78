"""Random deterministic trees whose fronts are known by enumeration: the defaults, with nothing
declared, find the whole front; the step size resolves from the table and the transitions."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from mofql import MOFQL
from mofql.agents.presets import default_preset, preset_config
from mofql.agents.qtables import FUZZY_K_MAX, SET_MEMORY, auto_k_max, set_bytes
from mofql.cli import main
from mofql.experiments.train import train_run
from toy_envs import LineEnv, NoisyFork, RandomTree

GAMMA = 0.99


def test_a_trees_enumerated_returns_are_its_episodes() -> None:
    # The front the tests compare with is only as good as the enumeration: every path's
    # return, rolled out through the env, is the one it lists (in breadth-first leaf order).
    tree = RandomTree(depth=3, branching=3, n_objectives=4, seed=5)
    listed = tree.returns(GAMMA)
    assert listed.shape == (27, 4)
    for leaf, expected in enumerate(listed):
        tree.reset(seed=leaf)
        total, discount = np.zeros(4), 1.0
        for level in reversed(range(3)):
            action = leaf // 3**level % 3
            _, reward, terminated, truncated, _ = tree.step(action)
            total += discount * reward
            discount *= GAMMA
        assert terminated and not truncated
        np.testing.assert_allclose(total, expected, rtol=0, atol=1e-12)
    assert len(tree.front(GAMMA)) > len(listed) // 2  # most leaves are trade-offs, as in fruit-tree


@pytest.mark.parametrize(
    ("depth", "branching", "n_objectives", "seed", "points"),
    # The last: a front of 50 points, more than the 30 vectors a fuzzy table's set keeps.
    [(4, 2, 3, 1, 8), (3, 3, 4, 0, 18), (5, 2, 6, 0, 32), (7, 2, 4, 3, 50)],
)
def test_the_defaults_find_every_point_of_a_trees_front(
    tmp_path: Path, depth: int, branching: int, n_objectives: int, seed: int, points: int
) -> None:
    # The tree says nothing about itself: probing finds the fixed start and the determinism,
    # the crisp table then learns each set by the exact backup and tracking reads it all out.
    tree = RandomTree(depth, branching, n_objectives, seed)
    true_front = tree.front(GAMMA)
    assert len(true_front) == points
    preset = default_preset(tree)
    out = tmp_path / "run"
    summary = train_run(out, preset_config(preset, gamma=GAMMA, steps=30_000), env=tree,
                        plots=False, preset=preset)  # fmt: skip
    with open(out / "front.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["on_front"] == "True"]
    found = np.array([[float(r[f"return_{k}"]) for k in range(n_objectives)] for r in rows])
    found = found[np.lexsort(found.T[::-1])]
    np.testing.assert_allclose(found, true_front, rtol=0, atol=1e-9)
    assert summary["policies_on_front"] == points


def test_the_step_size_resolves_to_the_exact_backup_only_on_a_deterministic_crisp_table() -> None:
    front = preset_config("front", gamma=GAMMA, steps=100)
    assert front.step_size == "auto"
    assert MOFQL(RandomTree(), front).resolved.step_size == "constant"  # alpha_0 = 1 each step
    # Noisy transitions average their targets; firing strengths that mix states too.
    assert MOFQL(NoisyFork(), front).resolved.step_size == "visits"
    line = MOFQL(LineEnv(), front)
    assert not line.crisp_table() and line.resolved.step_size == "visits"
    assert MOFQL(RandomTree(), preset_config("front", step_size="visits")).resolved.step_size == (
        "visits"  # a value given is kept
    )
    with pytest.raises(ValueError, match="step_size 'auto' has no schedule of its own"):
        front.alpha(0)


def test_exact_sets_keep_every_vector_up_to_the_memory_bound(tmp_path: Path) -> None:
    front = preset_config("front", gamma=GAMMA, steps=100)
    assert front.K_max == "auto"
    tree = MOFQL(RandomTree(depth=7), front)
    k = tree.resolved.K_max
    rules, actions = tree.rule_base.n_rules, tree.action_values.shape[0]
    # The largest K_max that fits, and what the agent allocated is what was counted.
    assert set_bytes(rules, actions, k, 3) <= SET_MEMORY < set_bytes(rules, actions, k + 1, 3)
    arrays = [tree.q_sets, *(a for a in tree.scratch if isinstance(a, np.ndarray)),
              tree.scratch.work.floats, tree.scratch.work.ints]  # fmt: skip
    grown = [a for a in arrays if a.size >= k]  # the ones that grow with K_max
    assert sum(a.nbytes for a in grown) == set_bytes(rules, actions, k, 3)
    assert auto_k_max(10**9, 4, 2, exact=True) == FUZZY_K_MAX  # never below the fuzzy default
    # Approximate sets (noisy transitions, or a fuzzy table) keep the fuzzy default.
    assert MOFQL(NoisyFork(), front).resolved.K_max == FUZZY_K_MAX
    assert MOFQL(LineEnv(), front).resolved.K_max == FUZZY_K_MAX
    assert MOFQL(RandomTree(), preset_config("front", K_max=12)).resolved.K_max == 12
    # A saved model records what auto resolved to, and loads with it.
    paths = tree.save(tmp_path / "model")
    loaded = MOFQL.load(paths[0].with_suffix(""), env=RandomTree(depth=7))
    assert loaded.resolved.K_max == k


def test_kmax_takes_auto_or_a_count_on_the_command_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as done:
        main(["train", "--kmax", "many", "--quiet", "--no-plots"])
    assert done.value.code == 2
    assert "--kmax: expected an integer, got 'many'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    assert "up to 64 MiB of sets and scratch, else 30) (paper: 30; front: auto)" in " ".join(
        capsys.readouterr().out.split()
    )
