"""Fixed-seed fingerprints of learning: the Q-sets bit for bit, as every earlier version made them.

Each case trains a small run with a fixed seed and compares a hash of its Q-table (and its
hypervolume and step count) with the value recorded when the learning step was last changed
on purpose. A refactoring of the compiled step must leave all of them as they are; a change of
the learning rules changes them, and then the new values are recorded here with the reason.
(The full default run, 878,708 steps and HV 9.05495, is the slow test at the end.)
"""

from __future__ import annotations

import hashlib
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mofql import FQL, MOFQL, FQLConfig, MOFQLConfig, ReachAvoidEnv
from mofql.agents.presets import default_preset, preset_config
from mofql.fuzzy import TriangularPartition


def digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def three_objective_env() -> Any:
    """The three-objective synthetic environment of benchmarks/bench_step.py."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from bench_step import ThreeObjectiveLine
    finally:
        sys.path.pop(0)
    return ThreeObjectiveLine()


# (selector, pairing, K_max) -> (Q-table hash, hypervolume, env steps) after 20 epochs, seed 0.
# The hypervolumes moved in the 11th digit when the game's reward_space took a margin of 1e-12
# for rounding (so the default reference, reward_space.low / (1 - gamma), moved by 5e-12); the
# hashes, and so the learning, did not change. All of them changed when the game's dynamics
# were compiled (issue #20): a distance is now sqrt(dx * dx + dy * dy), which differs from
# CPython's math.hypot in the last bit for about 16 % of inputs, and the trajectories move from
# the first such difference on (docs/paper-notes.md, the reach-avoid game; the old values:
# 7d327c68cab8586c, e426a0df2fe33f92, fe3bd478813612c9, abfa5e7e963e1c20 with HV 8.124227,
# 30652de2ff107367 with HV 4.597236 and 9611 steps).
GAME = {
    ("hypervolume-softmax", "row", 30): ("4ed4cbeed4ad8464", 4.123670746115367, 9442),
    ("hypervolume-softmax", "literal", 6): ("cafbbc9fb4fae2c5", 4.123670746115367, 9442),
    ("epsilon-greedy", "row", 30): ("169f477f53762fd2", 7.9476705644791314, 10000),
    ("cardinality", "row", 30): ("f39ae49fc866d675", 7.420806726413354, 10000),
    ("pareto", "row", 30): ("a003877c019f28b9", 4.601563801296197, 9167),
}


@pytest.mark.parametrize(("selector", "pairing", "k_max"), list(GAME))
def test_twenty_epochs_of_the_game(selector: str, pairing: str, k_max: int) -> None:
    # Through the preset mofql train picks for the game: the paper's rules.
    game = ReachAvoidEnv()
    config = preset_config(default_preset(game), epochs=20, selector=selector, pairing=pairing,
                           K_max=k_max)  # fmt: skip
    agent = MOFQL(game, config, seed=0)
    steps = sum(agent.learn().steps)
    hv = agent.evaluate().hypervolume
    assert (digest(agent.q_sets, agent.counts), hv, steps) == GAME[(selector, pairing, k_max)]


@pytest.mark.parametrize(
    ("H", "expected"),
    [(3, ("4f314f0d26e65f36", 8413.59803734444, 3000)),
     (4, ("9a01795a0ae47bed", 8413.59803734444, 3000))],
)  # fmt: skip
def test_three_objectives(H: int, expected: tuple[str, float, int]) -> None:
    parts = [TriangularPartition.from_range(0.0, 1.0, 5)] * 2
    config = MOFQLConfig(epochs=15, H=H, K_max=10)
    agent = MOFQL(three_objective_env(), config, partitions=parts, seed=1)
    steps = sum(agent.learn().steps)
    hv = agent.evaluate(ref=[-20, -20, -20]).hypervolume
    assert (digest(agent.q_sets, agent.counts), hv, steps) == expected


@pytest.mark.parametrize(
    ("selector", "weights", "seed", "expected"),
    # (Before the game's dynamics were compiled: 30362d151effe31c and 579ecb0e4a1b58a2. The
    # second was c889cdd00b871835 while the weighted sum was numpy's BLAS dot, which on some
    # CPUs fuses 0.7 r1 into the sum: c889... is exactly that fused sum's run.)
    [("softmax", [0.5, 0.5], 0, ("7f292cd390328e51", 9554)),
     ("epsilon-greedy", [0.3, 0.7], 2, ("1bca4646e1250648", 10000))],
)  # fmt: skip
def test_weighted_sum_fql(
    selector: str, weights: list[float], seed: int, expected: tuple[str, int]
) -> None:
    agent = FQL(ReachAvoidEnv(), FQLConfig(epochs=20, selector=selector), weights=weights,
                seed=seed)  # fmt: skip
    steps = sum(agent.learn().steps)
    assert (digest(agent.q), steps) == expected


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 kernels")
def test_the_golden_runs_do_not_depend_on_the_cpus_numpy() -> None:
    # The weighted sums' golden runs again, in a fresh interpreter whose numpy acts as on
    # another CPU: OpenBLAS told to use its SkylakeX kernels (whose dot fuses a product into the
    # sum) and numpy's AVX2 and FMA code paths turned off. The golden weighted-sum run was once
    # recorded on a CPU whose dot fused the sum, and other CPUs gave another run
    # (docs/paper-notes.md, Conventions). (The whole suite passed with those paths off on
    # 2026-12-18; the game's runs are left out here for the compiling they would cost.)
    blas = "SkylakeX"
    env = {**os.environ, "OPENBLAS_CORETYPE": blas, "NPY_DISABLE_CPU_FEATURES": "X86_V3"}
    here = Path(__file__)
    cases = [f"{here}::test_weighted_sum_fql"]
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:xdist", "-p", "no:cacheprovider",
         "-o", "addopts=", *cases],
        env=env, cwd=here.parents[1], capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    if done.returncode < 0:  # e.g. SIGILL: those kernels do not run on this CPU
        pytest.skip(f"OpenBLAS's {blas} kernels do not run here (signal {-done.returncode})")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "2 passed" in done.stdout


@pytest.mark.slow
def test_the_full_default_run() -> None:
    # Before the game's dynamics were compiled (issue #20): 871,745 steps, HV 8.823713355846328,
    # hash a1925bdf6530d82b.
    game = ReachAvoidEnv()
    agent = MOFQL(game, preset_config(default_preset(game)), seed=0)
    steps = sum(agent.learn().steps)
    hv = agent.evaluate().hypervolume
    assert steps == 878_708
    assert hv == 9.05495327938783
    assert digest(agent.q_sets, agent.counts) == "81578451f11afa2d"
