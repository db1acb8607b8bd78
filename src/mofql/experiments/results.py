"""The finished runs of a sweep folder as the report and its figures read them.

:func:`load_results` reads a sweep folder (or an archive of one) into :class:`RunResult`
records; the helpers compute what the report's tables, claims and figures share: a run's cell of
the grid, its hypervolume at a common reference point, and that reference (the paper's rule).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mofql.files import read_json
from mofql.pareto import hypervolume, nondominated_mask


@dataclass
class RunResult:
    """What the report needs of one finished run."""

    name: str
    folder: Path
    config: dict[str, Any]
    seed_index: int
    returns: np.ndarray
    curve: dict[int, float] = field(default_factory=dict)
    learning_seconds: float = math.nan

    @property
    def key(self) -> tuple[float, float, int, int]:
        return cell_key(self.config)


def cell_key(config: dict[str, Any]) -> tuple[float, float, int, int]:
    """The cell of the grid a run's config belongs to: (gamma, tau, H, K_max)."""
    c = config
    return (float(c["gamma"]), float(c["tau"]), int(c["H"]), int(c["K_max"]))


def load_results(out: str | Path) -> tuple[dict[str, Any], list[RunResult]]:
    """The sweep's plan and its finished runs (those with a result.json)."""
    folder = Path(out)
    plan = read_json(folder / "plan.json")
    runs = []
    for spec in plan["runs"]:
        run_dir = folder / "runs" / spec["run"]
        if not (run_dir / "result.json").is_file():
            continue
        result = read_json(run_dir / "result.json")
        with open(run_dir / "front.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        n_obj = sum(1 for k in rows[0] if k.startswith("return_"))
        returns = np.array([[float(r[f"return_{k}"]) for k in range(n_obj)] for r in rows])
        curve = {}
        with open(run_dir / "history.csv", newline="") as fh:
            for r in csv.DictReader(fh):
                if r.get("hypervolume"):
                    curve[int(r["epoch"])] = float(r["hypervolume"])
        runs.append(
            RunResult(
                name=spec["run"], folder=run_dir, config=spec["config"],
                seed_index=int(spec["seed_index"]), returns=returns, curve=curve,
                learning_seconds=learning_seconds(result),
            )
        )  # fmt: skip
    return plan, runs


def learning_seconds(result: dict[str, Any]) -> float:
    """A run's seconds of learning without the first epoch's loading or compiling of kernels.

    Its environment steps at the rate of the other epochs (``steps_per_second``, which leaves
    the first epoch out); the recorded ``training_seconds`` where that rate is missing.
    """
    steps = float(result.get("env_steps", math.nan))
    rate = float(result.get("steps_per_second", math.nan))
    if math.isfinite(steps) and math.isfinite(rate) and rate > 0:
        return steps / rate
    return float(result.get("training_seconds", math.nan))


def common_reference(runs: Iterable[RunResult]) -> np.ndarray:
    """The paper's rule: the componentwise minimum of every evaluated return, minus 0.01."""
    stacked = np.vstack([r.returns for r in runs])
    ref: np.ndarray = stacked.min(axis=0) - 0.01
    return ref


def strictly_dominated(returns: np.ndarray) -> np.ndarray:
    """Which rows some other row dominates (>= everywhere, > somewhere)."""
    ge = np.all(returns[None, :, :] >= returns[:, None, :], axis=2)
    gt = np.any(returns[None, :, :] > returns[:, None, :], axis=2)
    out: np.ndarray = np.any(ge & gt, axis=1)
    return out


def run_hypervolume(run: RunResult, ref: np.ndarray) -> float:
    front = run.returns[nondominated_mask(run.returns)]
    return hypervolume(front, ref)


def close(a: float, b: float) -> bool:
    """Whether two grid values (a gamma or a tau read back from JSON) are the same value."""
    return abs(a - b) < 1e-9
