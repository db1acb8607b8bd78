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

from hypothesis import HealthCheck, settings

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
# The tests' shared helpers (toy_envs, reference) for the tests of every layer's folder.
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
