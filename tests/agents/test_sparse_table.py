"""The sparse Q-table: rows allocated as states are first updated, found through a hashed map.

It must learn exactly what the dense table learns, hold a row only for the rules updated,
survive its pool being made larger mid-run and a save and load, and be chosen by default only
where a dense table would be too large.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from command_line import run_mofql
from mofql import MOFQL, MOFQLConfig
from mofql.agents import qtables
from mofql.agents.qtables import SparseQTable, auto_layout
from mofql.kernels.layouts import EMPTY, hashed_row, store_pairs
from toy_envs import LineEnv, RandomTree

CONFIG = MOFQLConfig(gamma=0.9, epochs=150, H=3, K_max=8, step_size="visits")


def trained(q_table: str) -> MOFQL:
    agent = MOFQL(RandomTree(depth=4, branching=3, n_objectives=3, seed=2), CONFIG, seed=5,
                  q_table=q_table)  # fmt: skip
    agent.learn()
    return agent


def test_the_hashed_map_finds_every_rule_it_stored_and_row_0_for_the_others() -> None:
    rng = np.random.default_rng(0)
    rules = rng.choice(10**15, size=300, replace=False)
    # Rules that share their first slot (the same low bits of the hash) probe onwards.
    rows = np.full(2 * 1024, EMPTY, dtype=np.int64)
    used = np.array([1, 0], dtype=np.int64)
    for r in rules:
        hashed_row(rows, used, r, True)
    assert used.tolist() == [301, 300]
    for i, r in enumerate(rules):
        assert hashed_row(rows, used, r, False) == i + 1
        assert hashed_row(rows, used, r, True) == i + 1  # stored once: no new row
    assert used.tolist() == [301, 300]
    others = [r for r in rng.choice(10**15, size=300) if r not in set(rules)]
    assert all(hashed_row(rows, used, r, False) == 0 for r in others)
    # store_pairs rebuilds the same map in a larger one.
    larger = np.full(2 * 4096, EMPTY, dtype=np.int64)
    store_pairs(larger, rules.astype(np.int64), np.arange(1, 301))
    assert all(hashed_row(larger, used, r, False) == i + 1 for i, r in enumerate(rules))


def test_a_sparse_table_learns_the_dense_tables_sets_and_holds_the_updated_rules_alone(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    dense = trained("dense")
    # A small first pool: the table doubles several times during the run.
    monkeypatch.setattr(qtables, "FIRST_ROWS", 2)
    sparse = trained("sparse")
    assert isinstance(sparse.table, SparseQTable) and sparse.table.capacity > 3
    assert sparse.last_history.steps == dense.last_history.steps
    n_rules, n_actions = dense.rule_base.n_rules, dense.counts.shape[1]
    for rule in range(n_rules):
        for a in range(n_actions):
            np.testing.assert_array_equal(sparse.q_set(rule, a), dense.q_set(rule, a))
    # A row for each rule updated (the dense table's visits say which) and row 0.
    updated = np.flatnonzero(dense.visits.sum(axis=1) > 0)
    assert 0 < len(updated) < n_rules
    assert sparse.counts.shape[0] == len(updated) + 1
    np.testing.assert_array_equal(np.sort(sparse.table.stored()[0]), updated)
    assert np.all(sparse.counts[0] == 1) and not np.any(sparse.q_sets[0])
    assert sparse.mean_q_size() == dense.mean_q_size()  # over every rule's sets, both
    np.testing.assert_array_equal(sparse.evaluate().returns, dense.evaluate().returns)
    # Saved and loaded, the same table and policies; the file keeps the rows in use.
    sparse.save(tmp_path / "model")
    assert json.loads((tmp_path / "model.json").read_text())["q_table"] == "sparse"
    with np.load(tmp_path / "model.npz", allow_pickle=False) as saved:
        assert saved["q_sets"].shape[0] == len(updated) + 1
    loaded = MOFQL.load(
        tmp_path / "model", env=RandomTree(depth=4, branching=3, n_objectives=3, seed=2)
    )
    for rule in range(n_rules):
        for a in range(n_actions):
            np.testing.assert_array_equal(loaded.q_set(rule, a), dense.q_set(rule, a))
    np.testing.assert_array_equal(loaded.table.rows(), sparse.table.rows())


def test_damaged_sparse_arrays_are_refused() -> None:
    agent = trained("sparse")
    arrays = {k: v.copy() for k, v in agent.table.arrays().items()}
    fresh = MOFQL(RandomTree(depth=4, branching=3, n_objectives=3, seed=2), CONFIG,
                  q_table="sparse")  # fmt: skip
    fresh.table.restore(arrays, "model.npz")  # intact: taken back
    bad = dict(arrays, rules=np.concatenate([arrays["rules"][:-1], arrays["rules"][:1]]))
    with pytest.raises(ValueError, match=r"model\.npz: the sparse Q-table.s arrays do not fit"):
        fresh.table.restore(bad, "model.npz")
    missing = {k: v for k, v in arrays.items() if k != "rule_rows"}
    with pytest.raises(ValueError, match="needs the arrays q_sets, counts, visits, rules"):
        fresh.table.restore(missing, "model.npz")


def test_auto_takes_the_sparse_layout_only_for_a_crisp_table_too_large_for_dense_or_growing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert auto_layout(1000, 4, 30, 3, crisp=True) == "dense"
    assert auto_layout(1000, 4, 30, 3, crisp=True, grows=True) == "sparse"
    assert auto_layout(14**14, 4, 30, 3, crisp=True) == "sparse"
    assert auto_layout(14**14, 4, 30, 3, crisp=False) == "dense"  # fuzzy: refused as too large
    assert auto_layout(1000, 4, 30, 3, crisp=False, grows=True) == "dense"
    tree = RandomTree(depth=4, branching=3, n_objectives=3, seed=2)
    assert MOFQL(tree, CONFIG).table.name == "dense"
    monkeypatch.setattr(qtables, "DENSE_MEMORY", 1000)
    assert MOFQL(tree, CONFIG).table.name == "sparse"
    assert MOFQL(LineEnv(), MOFQLConfig(H=2, K_max=2)).table.name == "dense"  # fuzzy


def test_a_table_too_large_even_to_allocate_is_one_line_naming_the_flags() -> None:
    with pytest.raises(ValueError, match=r"would take [\d,.]+ GiB: fewer rules .*--kmax"):
        qtables.make_q_table("dense", 10**13, 4, 30, 3)
    # FQL (the weighted-sum baseline) keeps a dense table of one value per rule and action.
    pytest.importorskip("mo_gymnasium")
    from mofql import FQL, FQLConfig
    from mofql.envs import make_env

    with pytest.raises(ValueError, match=r"FQL's Q-table of 11,112,006,825,558,016 rules"):
        FQL(make_env("four-room-v0"), FQLConfig(), weights=[1.0, 1.0, 1.0])


def test_four_room_trains_through_the_command_line_on_a_sparse_table(tmp_path: Path) -> None:
    pytest.importorskip("mo_gymnasium")
    out = tmp_path / "run"
    done = run_mofql("train", "--env", "four-room-v0", "--gamma", "0.99", "--steps", "3000",
                     "--out", str(out), "--quiet", "--no-plots")  # fmt: skip
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    table = summary["q_table"]
    assert table["layout"] == "sparse" and 1 < table["rows"] <= 3000 + 1
    assert table["bytes"] < 64 * 2**20  # the dense table would take 16 TiB
    assert summary["env_steps"] == 3000 and summary["policies"] >= 1


def test_per_rule_listings_of_a_huge_rule_base_are_refused_in_one_line() -> None:
    pytest.importorskip("mo_gymnasium")
    from mofql.envs import make_env

    agent = MOFQL(make_env("four-room-v0"), MOFQLConfig(H=2, K_max=4))
    assert agent.table.name == "sparse" and agent.rule_base.n_rules == 14**14
    with pytest.raises(ValueError, match="a global policy gives each an action, and more than"):
        agent.global_policies()
    with pytest.raises(ValueError, match=r"lists no row per rule .* holds the 0 rules updated"):
        agent.table.rows()
