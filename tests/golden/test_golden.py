"""Fixed-seed fingerprints of learning: the Q-sets bit for bit, as every earlier version made them.

Each golden run (tests/golden/runs.py) trains a small run with a fixed seed; its fingerprint (a
hash of the learned tables, its hypervolume and step count) must be the one recorded in
tests/golden/golden.json when the learning was last changed on purpose. A refactoring of the
compiled step must leave all of them as they are; a change of the learning rules changes them,
and then ``python tools/golden.py --why "..."`` records the new values with the reason (the
file keeps the earlier ones). The full default run, 878,708 steps and HV 9.05495, is the slow one.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

from golden.runs import RUNS, recorded

RECORDED = recorded()


def test_every_run_has_a_recorded_fingerprint() -> None:
    assert set(RECORDED) == set(RUNS)


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=pytest.mark.slow) if slow else n for n, (_, slow) in RUNS.items()],
)
def test_the_golden_run(name: str) -> None:
    run, _ = RUNS[name]
    assert run() == RECORDED[name]


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 kernels")
def test_the_golden_runs_do_not_depend_on_the_cpus_numpy() -> None:
    # The weighted sums' golden runs again, in a fresh interpreter whose numpy acts as on
    # another CPU: OpenBLAS told to use its SkylakeX kernels (whose dot fuses a product into the
    # sum) and numpy's AVX2 and FMA code paths turned off. A weighted-sum run was once recorded
    # on a CPU whose dot fused the sum, and other CPUs gave another run (docs/paper-notes.md,
    # Conventions). The game's runs are left out for the compiling they would cost.
    blas = "SkylakeX"
    env = {**os.environ, "OPENBLAS_CORETYPE": blas, "NPY_DISABLE_CPU_FEATURES": "X86_V3"}
    here = Path(__file__)
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:xdist", "-p", "no:cacheprovider",
         "-o", "addopts=", f"{here}::test_the_golden_run", "-k", "weighted-sum"],
        env=env, cwd=here.parents[2], capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    if done.returncode < 0:  # e.g. SIGILL: those kernels do not run on this CPU
        pytest.skip(f"OpenBLAS's {blas} kernels do not run here (signal {-done.returncode})")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "2 passed" in done.stdout
