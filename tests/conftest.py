"""Shared test settings: hypothesis profiles, and ``benchmarks/`` on the import path (the
plain-numpy step there, ``plain_step``, is the tests' oracle and the benchmarks' baseline).

The tests are grouped by layer: ``kernels/`` (the compiled numerics and the Pareto-set math,
against exact references), ``agents/`` (the Python side: agents, spaces, policies, plug
points), ``commands/`` (the command line, sweeps, files and faults) and ``golden/`` (fixed-seed
runs whose fingerprints must not move).

Hypothesis profiles are chosen by ``HYPOTHESIS_PROFILE`` (``default``, ``ci`` or ``thorough``);
``ci`` under CI.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
# The tests' shared helpers (toy_envs, reference, command_line), for the tests of every layer.
sys.path.insert(0, str(Path(__file__).resolve().parent))

settings.register_profile(
    "default", max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "ci",
    max_examples=300,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("thorough", max_examples=3000, deadline=None)
settings.load_profile(
    os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "default")
)


ROOT = Path(__file__).resolve().parents[1]

#: Tests that compile the same variants of the learning step, by node id prefix (the first that
#: matches wins), run in one pytest-xdist worker (``--dist loadgroup``): a variant costs seconds
#: of compiling on an empty numba cache, and the kernels the variants of one kind share are
#: then compiled once, not once per worker. "front": the front preset's variants (front
#: targets, direction-greedy); "paper": the game's (angle targets, the paper's selectors);
#: "n-objective": more than two objectives.
COMPILE_GROUPS = {
    "tests/agents/test_agents.py::test_a_loaded_model_keeps_what_auto_resolved_to": "front",
    # Rank pairing's update, which the rank tests compile there.
    "tests/agents/test_agents.py::test_past_a_terminal_state": "front",
    "tests/agents/test_agents.py": "paper",
    "tests/agents/test_plug_points.py": "paper",
    "tests/kernels/test_selectors.py::test_direction_greedy": "front",
    "tests/kernels/test_selectors.py": "paper",
    "tests/golden/test_golden.py::test_the_golden_run[game/": "paper",
    "tests/agents/test_rank_blended.py": "front",
    "tests/agents/test_budgets_and_readout.py": "front",
    "tests/agents/test_tracking.py": "front",
    "tests/agents/test_placed.py": "front",
    "tests/kernels/test_front_targets.py": "front",
    "tests/agents/test_controllers.py::test_a_grid_world_policy_reads_and_exports": "front",
    "tests/agents/test_episode.py::test_the_front_preset": "front",
    "tests/commands/test_benchmarks.py::test_baseline_benchmark_prints_a_table_per_environment"
    "[water-reservoir-v0]": "front",
    "tests/commands/test_benchmarks.py::test_the_suite_benchmark_runs_mofql_alone": "front",
    "tests/agents/test_random_trees.py": "n-objective",
    "tests/agents/test_constant_objective.py": "n-objective",
    "tests/agents/test_sparse_table.py": "n-objective",
    "tests/kernels/test_assignment.py::test_assignment_pairing": "front",
}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        group = next((g for p, g in COMPILE_GROUPS.items() if item.nodeid.startswith(p)), None)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))


# ---- trained runs shared by the tests of every layer (once per process: under pytest-xdist, once
# per worker). They are read, never changed: a test that damages or extends one copies it first.


@pytest.fixture(scope="session")
def game_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small run of ``mofql train`` on the game (30 epochs, H 5, K_max 8), its folder."""
    from command_line import run_mofql

    out = tmp_path_factory.mktemp("game") / "run"
    # In this process: the kernels it compiles are then this worker's for the tests after it.
    done = run_mofql("train", "--epochs", "30", "--H", "5", "--kmax", "8", "--no-plots",
                     "--quiet", "--out", str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="session")
def game_agent(game_run: Path) -> Any:
    """The agent of :func:`game_run`, loaded (to read, not to train further)."""
    from mofql import MOFQL

    return MOFQL.load(game_run / "model")


@pytest.fixture(scope="session")
def smoke_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The smoke sweep (configs/smoke.toml) run on two workers, its folder."""
    from mofql.experiments.sweep import run_sweep

    out = tmp_path_factory.mktemp("smoke") / "sweep"
    counts = run_sweep(ROOT / "configs" / "smoke.toml", out, workers=2)
    assert counts["done"] == 10 and counts["failed"] == 0
    return out
