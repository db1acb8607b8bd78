"""The golden runs: small fixed-seed trainings whose fingerprints (a hash of the learned
tables, the hypervolume, the step count) are recorded in ``golden.json`` beside this file.

``tests/golden/test_golden.py`` runs each and compares; ``python tools/golden.py --why "..."`` runs
each and records the new fingerprints with the reason (a change of the learning rules changes
them; a refactoring must not).
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mofql import FQL, MOFQL, FQLConfig, MOFQLConfig, ReachAvoidEnv
from mofql.agents.presets import default_preset, preset_config
from mofql.fuzzy import TriangularPartition

GOLDEN = Path(__file__).with_name("golden.json")


def digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def three_objective_env() -> Any:
    """The three-objective synthetic environment of benchmarks/bench_step.py."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    try:
        from bench_step import ThreeObjectiveLine
    finally:
        sys.path.pop(0)
    return ThreeObjectiveLine()


def game_run(selector: str, pairing: str, k_max: int) -> dict[str, Any]:
    # Through the preset mofql train picks for the game: the paper's rules.
    game = ReachAvoidEnv()
    config = preset_config(default_preset(game), epochs=20, selector=selector, pairing=pairing,
                           K_max=k_max)  # fmt: skip
    agent = MOFQL(game, config, seed=0)
    # The paper's own rules through the compiled episode, as mofql train runs them; the other
    # selectors and pairings through the Python loop, whose compiled step per variant the agent
    # tests compile anyway (the two loops learn the same, bit for bit: tests/agents/
    # test_episode.py), so the suite compiles no episode for them.
    agent.compiled_episodes = (selector, pairing) == ("hypervolume-softmax", "row")
    steps = sum(agent.learn().steps)
    hv = agent.evaluate().hypervolume
    return {"digest": digest(agent.q_sets, agent.counts), "hypervolume": hv, "steps": steps}


def three_objective_run(H: int) -> dict[str, Any]:
    parts = [TriangularPartition.from_range(0.0, 1.0, 5)] * 2
    agent = MOFQL(three_objective_env(), MOFQLConfig(epochs=15, H=H, K_max=10), partitions=parts,
                  seed=1)  # fmt: skip
    steps = sum(agent.learn().steps)
    hv = agent.evaluate(ref=[-20, -20, -20]).hypervolume
    return {"digest": digest(agent.q_sets, agent.counts), "hypervolume": hv, "steps": steps}


def weighted_sum_run(selector: str, weights: list[float], seed: int) -> dict[str, Any]:
    agent = FQL(ReachAvoidEnv(), FQLConfig(epochs=20, selector=selector), weights=weights,
                seed=seed)  # fmt: skip
    steps = sum(agent.learn().steps)
    return {"digest": digest(agent.q), "steps": steps}


def full_default_run() -> dict[str, Any]:
    game = ReachAvoidEnv()
    agent = MOFQL(game, preset_config(default_preset(game)), seed=0)
    steps = sum(agent.learn().steps)
    hv = agent.evaluate().hypervolume
    return {"digest": digest(agent.q_sets, agent.counts), "hypervolume": hv, "steps": steps}


#: Every golden run by name: (the run, whether it is slow).
RUNS: dict[str, tuple[Callable[[], dict[str, Any]], bool]] = {
    **{
        f"game/{s}/{p}/{k}": ((lambda s=s, p=p, k=k: game_run(s, p, k)), False)
        for s, p, k in [
            ("hypervolume-softmax", "row", 30),
            ("hypervolume-softmax", "literal", 6),
            ("epsilon-greedy", "row", 30),
            ("cardinality", "row", 30),
            ("pareto", "row", 30),
        ]
    },
    "three-objectives/H3": (lambda: three_objective_run(3), False),
    "three-objectives/H4": (lambda: three_objective_run(4), False),
    "weighted-sum/softmax/0.5,0.5/seed0": (
        lambda: weighted_sum_run("softmax", [0.5, 0.5], 0),
        False,
    ),
    "weighted-sum/epsilon-greedy/0.3,0.7/seed2": (
        lambda: weighted_sum_run("epsilon-greedy", [0.3, 0.7], 2),
        False,
    ),
    "full-default-run": (full_default_run, True),
}


def recorded() -> dict[str, dict[str, Any]]:
    """The recorded fingerprints, by run name."""
    data = json.loads(GOLDEN.read_text())
    return {name: entry["now"] for name, entry in data["runs"].items()}
