"""One training run with its result folder: what ``mofql train`` does.

The agent itself writes nothing; this layer trains it, measures the hypervolume of its global
policies every few epochs against a fixed reference, and writes the run's files:

``config.json``, ``history.csv``, ``front.csv``, ``model.npz`` + ``model.json``,
``summary.json`` and, with matplotlib, ``front.png``, ``trajectories.png`` and
``convergence.png``.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mofql._io import read_json, write_csv, write_json
from mofql._version import __version__
from mofql.agents import MOFQL, Evaluation, MOFQLConfig, default_reference
from mofql.agents.base import env_record
from mofql.agents.policy import rollout
from mofql.envs import ReachAvoidEnv

RUN_FILES = ("config.json", "history.csv", "front.csv", "model.npz", "model.json", "summary.json")


def prepare_out_dir(out: str | Path, *, force: bool = False) -> Path:
    """Create the run folder; refuse to mix a new run into an old one unless ``force``."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{path} exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise ValueError(f"{path} is not empty: choose another --out, or pass --force to overwrite")
    path.mkdir(parents=True, exist_ok=True)
    return path


def policy_paths(env: gym.Env[Any, Any], agent: MOFQL) -> list[np.ndarray]:
    """The trajectory of every global policy in the reach-avoid game (from its start)."""
    probe = copy.deepcopy(env)
    game = probe.unwrapped
    if not isinstance(game, ReachAvoidEnv):
        raise ValueError("trajectories are drawn for the reach-avoid game only")
    paths = []
    for policy in agent.global_policies():
        rollout(probe, policy, agent.config.gamma)
        paths.append(game.path)
    return paths


def train_run(
    out: str | Path,
    config: MOFQLConfig,
    *,
    seed: int = 0,
    env: gym.Env[Any, Any] | None = None,
    partitions: Any = None,
    actions: Any = None,
    ref: Any = None,
    eval_every: int = 50,
    progress: bool = False,
    plots: bool = True,
    force: bool = False,
) -> dict[str, Any]:
    """Train MOFQL (on the reach-avoid game by default) and write the run's folder.

    Args:
        out: the run folder (created; must be empty unless ``force``).
        config: the agent's hyper-parameters.
        seed: the run's seed.
        env: the environment; the default reach-avoid game if None.
        partitions, actions: passed to :class:`mofql.MOFQL` (needed for unbounded spaces).
        ref: the hypervolume reference point; default the lowest possible return,
            reward_space.low / (1 - gamma), which needs a bounded reward space.
        eval_every: measure the global policies' hypervolume every this many epochs (and at
            the end), for the convergence curve; 0 measures at the end only.
        progress: show a progress bar.
        plots: draw the PNG figures (needs matplotlib).
        force: allow writing into a non-empty folder.

    Returns:
        The summary (also written to ``summary.json``).
    """
    if isinstance(eval_every, bool) or not isinstance(eval_every, int) or eval_every < 0:
        raise ValueError(f"eval_every must be an integer >= 0, got {eval_every!r}")
    ref_given = ref
    game = ReachAvoidEnv() if env is None else env
    agent = MOFQL(game, config, seed=seed, partitions=partitions, actions=actions)
    if ref is None:
        ref = default_reference(game, config.gamma)
    else:
        ref = np.asarray(ref, dtype=np.float64)
        if ref.shape != (agent.n_objectives,) or not np.all(np.isfinite(ref)):
            raise ValueError(f"the reference point needs {agent.n_objectives} finite values")
    folder = prepare_out_dir(out, force=force)
    write_json(
        folder / "config.json",
        {"agent": "MOFQL", "config": config.to_dict(), "seed": seed, "env": env_record(game),
         "mofql": __version__},
    )  # fmt: skip

    curve: dict[int, float] = {}

    def measure(a: MOFQL, epoch: int, row: dict[str, Any]) -> None:
        curve[epoch] = a.evaluate(ref=ref).hypervolume

    started = time.perf_counter()
    history = agent.learn(
        callback=measure,
        callback_every=eval_every if eval_every > 0 else sys.maxsize,
        progress=progress,
    )
    train_seconds = time.perf_counter() - started
    learn_seconds = float(sum(history.seconds))
    evaluation = agent.evaluate(ref=ref)

    rows = history.rows()
    for row in rows:
        row["hypervolume"] = curve.get(row["epoch"], "")
    columns = list(rows[0]) if rows else ["epoch"]
    write_csv(folder / "history.csv", rows, columns)
    write_front(folder / "front.csv", agent, evaluation)
    agent.save(folder / "model")
    steps = int(sum(history.steps))
    summary = {
        "hypervolume": evaluation.hypervolume,
        "reference_point": evaluation.ref.tolist(),
        "reference_rule": "reward_space.low / (1 - gamma): the lowest possible return"
        if ref_given is None
        else "given",
        "policies": len(evaluation.returns),
        "policies_on_front": int(evaluation.on_front.sum()),
        "readout": agent.readout(),
        "epochs": agent.epochs_trained,
        "env_steps": steps,
        "training_seconds": learn_seconds,
        "wall_seconds": train_seconds,
        # The first epoch also compiles (or loads) the kernels: the rate leaves it out.
        "first_epoch_seconds": float(history.seconds[0]) if len(history) else math.nan,
        "steps_per_second": _rate(history.steps, history.seconds),
        "seed": seed,
    }
    write_json(folder / "summary.json", summary)
    if plots:
        summary["plots"] = draw_run_plots(folder, agent, evaluation, curve, game)
    return summary


def _rate(steps: list[int], seconds: list[float]) -> float:
    """Env steps per second, without the first epoch when there are more."""
    if len(steps) > 1:
        steps, seconds = steps[1:], seconds[1:]
    total = float(sum(seconds))
    return float(sum(steps)) / total if total > 0 else math.nan


def write_front(path: Path, agent: MOFQL, evaluation: Evaluation) -> None:
    rows = []
    for i, (ret, on) in enumerate(zip(evaluation.returns, evaluation.on_front, strict=True)):
        row: dict[str, Any] = {"policy": i, "direction": evaluation.labels[i]}
        for k, v in enumerate(ret):
            row[f"return_{k}"] = float(v)
        row["on_front"] = bool(on)
        rows.append(row)
    write_csv(path, rows, list(rows[0]))


def draw_run_plots(
    folder: Path, agent: MOFQL, evaluation: Evaluation, curve: dict[int, float], env: Any
) -> list[str] | str:
    """Draw the run's figures; return their names, or why they were skipped."""
    try:
        from mofql import plots
    except ModuleNotFoundError as exc:  # pragma: no cover - matplotlib is imported lazily below
        return f"skipped: {exc}"
    try:
        game = isinstance(env.unwrapped, ReachAvoidEnv)
        names = ("R1: reach the target", "R2: avoid the pit") if game else None
        written = [plots.plot_front(evaluation, folder / "front.png", objective_names=names).name]
        if game and agent.readout() == "angle":
            labels = [p.label for p in agent.global_policies()]
            written.append(
                plots.plot_trajectories(
                    policy_paths(env, agent), folder / "trajectories.png", env=env.unwrapped,
                    labels=labels, title="Global policies",
                ).name
            )  # fmt: skip
        if curve:
            written.append(plots.plot_convergence(curve, folder / "convergence.png").name)
    except ModuleNotFoundError as exc:
        return f"skipped: {exc}"
    return written


def evaluate_run(folder: str | Path) -> dict[str, Any]:
    """Reload a run's model, replay its policies, and return the front and hypervolume."""
    path = Path(folder)
    summary = read_json(path / "summary.json")
    agent = MOFQL.load(path / "model")
    evaluation = agent.evaluate(ref=summary["reference_point"])
    return {
        "returns": evaluation.returns,
        "on_front": evaluation.on_front,
        "hypervolume": evaluation.hypervolume,
        "reference_point": evaluation.ref,
        "labels": list(evaluation.labels),
        "recorded_hypervolume": summary.get("hypervolume"),
    }
