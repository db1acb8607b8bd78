"""Random deterministic trees whose fronts are known by enumeration: the defaults, with nothing
declared, find the whole front; the step size resolves from the table and the transitions, and
exact sets widen as they fill, up to a memory bound."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from mofql import MOFQL
from mofql.agents.presets import default_preset, preset_config
from mofql.agents.qtables import (
    FUZZY_K_MAX,
    FUZZY_K_MAX_BY_OBJECTIVES,
    QTABLE_LAYOUTS,
    SET_MEMORY,
    set_bytes,
    widened_k_max,
)
from mofql.cli import main
from mofql.experiments.train import train_run
from mofql.kernels.layouts import q_row
from toy_envs import FanTree, FixedPoint, LineEnv, NoisyFork, RandomTree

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


def test_exact_sets_widen_as_they_fill_and_keep_every_vector(tmp_path: Path) -> None:
    # Every one of the fan's 64 leaves is on the front, and each root action's set must hold
    # 32 vectors: the sets start with room for 30 and double as they fill (30, 60).
    fan = FanTree(depth=6)
    front = preset_config("front", gamma=GAMMA, steps=5_000)
    assert front.K_max == "auto"
    agent = MOFQL(fan, front)
    assert agent.sets_grow and agent.resolved.K_max == FUZZY_K_MAX
    assert agent.table.name == "sparse"  # wider sets for the rows visited alone
    agent.learn()
    assert agent.resolved.K_max == 60
    assert int(agent.counts.max()) == 32
    evaluation = agent.evaluate()
    assert evaluation.front_points == 64
    found = np.unique(evaluation.returns, axis=0)
    np.testing.assert_allclose(found, fan.front(GAMMA), rtol=0, atol=1e-9)
    # What the agent allocated for the wider sets is what the memory bound counts.
    rows, actions = agent.table.capacity, agent.action_values.shape[0]
    arrays = [agent.table.bundle.sets, *(a for a in agent.scratch if isinstance(a, np.ndarray)),
              agent.scratch.work.floats, agent.scratch.work.ints]  # fmt: skip
    grown = [a for a in arrays if a.size >= 60]  # the ones that grow with K_max
    assert sum(a.nbytes for a in grown) == set_bytes(rows, actions, 60, 2)
    # A saved model records how far the sets grew and that they grow, and loads so.
    paths = agent.save(tmp_path / "model")
    loaded = MOFQL.load(paths[0].with_suffix(""), env=FanTree(depth=6))
    assert loaded.resolved.K_max == 60 and loaded.sets_grow
    np.testing.assert_array_equal(loaded.evaluate().returns, evaluation.returns)


def test_sets_of_a_fixed_size_or_approximate_sets_never_widen() -> None:
    # Cut to K_max where it is given, or where the sets are approximations (noisy transitions,
    # a fuzzy table), which keep the fuzzy default.
    fixed = MOFQL(FanTree(depth=6), preset_config("front", gamma=GAMMA, steps=2_000, K_max=12))
    fixed.learn()
    assert not fixed.sets_grow and fixed.resolved.K_max == 12 and int(fixed.counts.max()) == 12
    for env in (NoisyFork(), LineEnv()):
        agent = MOFQL(env, preset_config("front", steps=100))
        assert not agent.sets_grow and agent.resolved.K_max == FUZZY_K_MAX


def test_widening_doubles_k_max_while_the_sets_and_scratch_fit_in_the_memory_bound() -> None:
    assert widened_k_max(30, 100, 2, 3) == 60
    assert 30 < widened_k_max(30, 15_000, 4, 3) < 60  # type: ignore[operator]
    # Where twice as many do not fit, the most that do; where one more does not, none.
    for rows, actions in ((15_000, 4), (1, 2)):  # bound by the sets; by the update's scratch
        k: int | None = 30
        while (wider := widened_k_max(k, rows, actions, 3)) is not None:
            assert k < wider <= 2 * k
            k = wider
        assert k is not None and 30 < k < 1000
        assert set_bytes(rows, actions, k, 3) <= SET_MEMORY < set_bytes(rows, actions, k + 1, 3)
    assert widened_k_max(30, 10**7, 4, 3) is None


@pytest.mark.parametrize("layout", sorted(QTABLE_LAYOUTS))
def test_a_widened_table_keeps_every_set(layout: str) -> None:
    rng = np.random.default_rng(3)
    table = QTABLE_LAYOUTS[layout](50, 3, 4, 2)
    table.reserve(50)
    bundle = table.bundle
    for rule in range(0, 50, 7):  # some rules updated (given rows), the others never
        row = q_row(bundle, rule, True)
        bundle.counts[row] = rng.integers(1, 5, size=3)
        bundle.sets[row] = rng.random((3, 4, 2))
    before = {rule: table.sets[table.row(rule)].copy() for rule in range(50)}
    counts = table.counts.copy()
    mean = table.mean_count()
    table.widen(9)
    assert table.sets.shape[2] == 9
    for rule in range(50):
        widened = table.sets[table.row(rule)]
        np.testing.assert_array_equal(widened[:, :4], before[rule])
        assert not widened[:, 4:].any()
    np.testing.assert_array_equal(table.counts, counts)
    assert table.mean_count() == mean
    with pytest.raises(ValueError, match="more than the 9 vectors"):
        table.widen(9)


def test_kmax_takes_auto_or_a_count_on_the_command_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as done:
        main(["train", "--kmax", "many", "--quiet", "--no-plots"])
    assert done.value.code == 2
    assert "--kmax: expected an integer, got 'many'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    assert (
        "doubling as they fill while sets and scratch fit in 64 MiB; 30 on other crisp tables; "
        "on a fuzzy table by the objectives, 30 for 2, 15 for 3, 10 for 4 or more; the sets "
        "take rules x actions x K_max x objectives x 8 bytes, as summary.json's q_table says; "
        "the update's scratch may take at most 4 GiB) (paper: 30; front: auto)"
        in " ".join(capsys.readouterr().out.split())
    )


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_fuzzy_sets_get_smaller_as_the_objectives_grow(n: int) -> None:
    # A fuzzy table sums every fired rule's front at each step and cuts it to K_max, at a cost
    # that grows fast with the objectives; a crisp table fires one rule and keeps 30.
    expected = {2: 30, 3: 15, 4: 10, 6: 10}[n]
    assert FUZZY_K_MAX_BY_OBJECTIVES[min(n, 4)] == expected
    fuzzy = MOFQL(
        FixedPoint(reward=np.arange(1.0, n + 1)), preset_config("front", steps=10, n_objectives=n)
    )
    assert not fuzzy.sets_grow and fuzzy.resolved.K_max == expected
    crisp = MOFQL(RandomTree(n_objectives=n, depth=2, seed=0),
                  preset_config("front", steps=10, n_objectives=n))  # fmt: skip
    assert crisp.resolved.K_max == FUZZY_K_MAX
    given = MOFQL(FixedPoint(reward=np.arange(1.0, n + 1)),
                  preset_config("front", steps=10, n_objectives=n, K_max=7))  # fmt: skip
    assert given.resolved.K_max == 7
