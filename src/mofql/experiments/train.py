"""One training run with its result folder: what ``mofql train`` does.

The agent itself writes nothing; this layer trains it, measures the hypervolume of its global
policies every few epochs against a fixed reference, and writes the run's files:

``config.json``, ``history.csv``, ``front.csv``, ``model.npz`` + ``model.json``,
``summary.json`` and, with matplotlib, ``front.png``, ``trajectories.png`` and
``convergence.png``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mofql._version import __version__
from mofql.agents import MOFQL, Evaluation, MOFQLConfig
from mofql.agents.environment import probe_seconds, property_sources
from mofql.agents.persistence import CHECKPOINT_NAME, env_record
from mofql.agents.policy import (
    OBSERVED_MARGIN,
    bound_reference,
    given_reference,
    observed_reference,
    scored,
)
from mofql.agents.value_range import check_values
from mofql.envs import ReachAvoidEnv
from mofql.experiments import checkpoint
from mofql.experiments.figures import draw_run_plots, write_front
from mofql.experiments.run_folder import (
    finished_run,
    prepare_out_dir,
    remove_run_files,
    settle_previous_run,
)
from mofql.files import folder_lock, read_json, write_csv, write_json
from mofql.fuzzy.placed import PlacedRules
from mofql.pareto import hypervolume, nondominated_mask


def train_run(
    out: str | Path,
    config: MOFQLConfig,
    *,
    seed: int = 0,
    env: gym.Env[Any, Any] | None = None,
    partitions: Any = None,
    actions: Any = None,
    ref: Any = None,
    eval_every: int | None = None,
    progress: bool = False,
    plots: bool = True,
    force: bool = False,
    preset: str | None = None,
    checkpoint_every: int | None = None,
    checkpoint_seconds: float | None = checkpoint.DEFAULT_SECONDS,
) -> dict[str, Any]:
    """Train MOFQL (on the reach-avoid game by default) and write the run's folder.

    ``config.json`` records everything the run was given (the config, seed, environment with
    its arguments, the rule base and action set, the reference point, ``eval_every`` and the
    preset), so that ``mofql train --from`` repeats it exactly
    (:func:`mofql.experiments.finished.read_run_record` reads it back).

    On Ctrl-C (``KeyboardInterrupt``, or SIGTERM under
    :func:`mofql.signals.terminate_as_interrupt`) the run keeps what it learned: once at
    least one epoch has finished, the model (with whatever the episode in progress had already
    learned), the history of the finished epochs, the front of the policies read out then and
    a summary marked ``"interrupted": true`` are written, without plots; before that, the folder
    is left as it was found (a new folder is removed). The interruption is then raised again,
    with a message that says which.

    Args:
        out: the run folder (created; must be empty unless ``force``).
        config: the agent's hyper-parameters.
        seed: the run's seed.
        env: the environment; the default reach-avoid game if None.
        partitions, actions: passed to :class:`mofql.MOFQL` (needed for unbounded spaces).
        ref: the hypervolume reference point; default the lowest possible return,
            reward_space.low / (1 - gamma), less the config's ``ref_margin`` of the reward's
            range, for each objective whose reward is bounded below (and gamma < 1); for any
            other, a tenth of the observed returns' range below the lowest return measured in
            the run (:func:`observed_reference`; summary.json says which rule gave each).
        eval_every: measure the global policies' hypervolume every this many epochs (and at
            the end), for the convergence curve; 0 measures at the end only; None (the
            default) measures up to :data:`MEASUREMENTS` times, evenly over the budget: every
            epochs / 40 epochs (50 for the paper's 2000), or, with a budget of steps, at every
            steps / 40 env steps, so that many short episodes do not mean many measurements;
            a measurement that would bring the time spent measuring above
            :data:`MEASURING_SHARE` of the run's time so far (and above
            :data:`MEASURING_ALLOWANCE` seconds) is skipped (summary.json counts them), so
            that read-outs slower than the training do not multiply the wait.
        progress: show a progress bar.
        plots: draw the PNG figures (needs matplotlib).
        force: allow writing into a non-empty folder (removing an earlier run's files).
        preset: the name of the preset the config came from, recorded in config.json.
        checkpoint_every, checkpoint_seconds: write ``checkpoint.npz`` every this many epochs
            (None: not by epochs) and after this many seconds (None: not by time), whichever
            comes first; never sooner after the last one than :data:`~mofql.experiments.
            checkpoint.COST_FACTOR` times its writing time (see
            :mod:`mofql.experiments.checkpoint`). :func:`resume_run` continues from it; a
            finished run removes it.

    Returns:
        The summary (also written to ``summary.json``).
    """
    if eval_every is not None and (
        isinstance(eval_every, bool) or not isinstance(eval_every, int) or eval_every < 0
    ):
        raise ValueError(f"eval_every must be an integer >= 0 or None, got {eval_every!r}")
    ref_given = None if ref is None else [float(v) for v in np.asarray(ref).reshape(-1)]
    game = ReachAvoidEnv() if env is None else env
    agent = MOFQL(game, config, seed=seed, partitions=partitions, actions=actions)
    ref = _reference_point(game, agent, ref)
    # One writer per folder: a second command writing here is refused while this one runs
    # (and a folder the lock made, left empty, goes with it).
    schedule = checkpoint.Schedule(checkpoint_every, checkpoint_seconds)
    settings = _Settings(ref, ref_given, eval_every, progress, plots, preset, schedule,
                         agent.ranges.record())  # fmt: skip
    with folder_lock(out, "mofql train"):
        folder = prepare_out_dir(out, force=force)
        _write_record(folder, agent, game, settings)
        return _guarded(folder, agent, game, settings, checkpoint.RunSoFar())


def resume_run(
    out: str | Path,
    *,
    env: gym.Env[Any, Any] | None = None,
    progress: bool = False,
    plots: bool = True,
    checkpoint_every: int | None = None,
    checkpoint_seconds: float | None = checkpoint.DEFAULT_SECONDS,
) -> dict[str, Any]:
    """Continue the run in ``out`` from its checkpoint to the end of its budget, and write its
    results as :func:`train_run` does: the model, history, front and curve are bit for bit
    those of the same run left uninterrupted (only the seconds differ). The run's config.json
    gives everything else (:func:`~mofql.experiments.finished.read_run_record`), the
    environment included unless ``env`` is given (as it must be for one made in Python with no
    registered id; it must then be the run's, in the state a new one is in).

    Raises:
        ValueError: where ``out`` holds a finished run, no checkpoint, or a damaged one.
    """
    from mofql.experiments.finished import read_run_record

    folder = Path(out)
    schedule = checkpoint.Schedule(checkpoint_every, checkpoint_seconds)
    with folder_lock(folder, "mofql train"):
        if not (folder / "config.json").is_file():
            raise ValueError(f"{folder} holds no run to resume (it has no config.json)")
        if finished_run(folder):
            raise ValueError(f"{folder} holds a finished run: there is nothing to resume")
        if not (folder / CHECKPOINT_NAME).is_file():
            raise ValueError(
                f"{folder} holds a run stopped before its first checkpoint: pass --force (with "
                "its other flags, or --from) to start it again"
            )
        run = read_run_record(folder, env)
        game = run["env"]
        agent, so_far = checkpoint.resume(folder, game)
        # The next checkpoint is due counting from the one resumed.
        schedule.last_epoch, schedule.last_time = agent.epochs_trained, time.perf_counter()
        ref_given = run["ref"]
        record = read_json(folder / "config.json")
        if "ranges_found" not in record:
            raise ValueError(f"{folder / 'config.json'}: the entry 'ranges_found' is missing")
        settings = _Settings(_reference_point(game, agent, ref_given), ref_given, run["eval_every"],
                             progress, plots, run["preset"], schedule, record["ranges_found"],
                             so_far.resumed_after)  # fmt: skip
        return _guarded(folder, agent, game, settings, so_far)


@dataclasses.dataclass
class _Settings:
    """How a run measures and writes itself (the arguments of :func:`train_run` besides the
    agent's)."""

    ref: np.ndarray
    ref_given: list[float] | None
    eval_every: int | None
    progress: bool
    plots: bool
    preset: str | None
    schedule: checkpoint.Schedule
    #: The ranges of unbounded Box dimensions found by trying the environment when the run
    #: began (a resumed run's, from its config.json: its agent is made from the record).
    ranges_found: dict[str, Any]
    #: The epochs a resumed run's checkpoint held (None: the run started in this process).
    resumed_after: int | None = None


def _reference_point(env: gym.Env[Any, Any], agent: MOFQL, ref: Any) -> np.ndarray:
    """The run's reference point: ``ref`` checked, or where it is None the lowest possible
    return less the config's margin (NaN where the returns have no lower bound, for the
    observed reference to fill in once the run has measured them)."""
    if ref is None:
        return bound_reference(env, agent.config.gamma, agent.config.ref_margin)
    return given_reference(ref, agent.n_objectives)


def _guarded(
    folder: Path,
    agent: MOFQL,
    game: gym.Env[Any, Any],
    settings: _Settings,
    so_far: checkpoint.RunSoFar,
) -> dict[str, Any]:
    try:
        return _train_into(folder, agent, game, settings, so_far)
    except OSError:
        # A write failed (a full or read-only disk): leave nothing that blocks the rerun but
        # a checkpoint, which --resume continues once the disk takes writes again.
        remove_run_files(folder, keep_checkpoint=True)
        raise
    finally:
        settle_previous_run(folder)


def _table_summary(agent: MOFQL) -> dict[str, Any]:
    table = agent.table
    return {"layout": table.name, "rows": int(table.counts.shape[0]),
            "bytes": int(table.memory_bytes()), "K_max": int(agent.resolved.K_max),
            "K_max_grows": agent.sets_grow}  # fmt: skip


def _rules_summary(agent: MOFQL) -> dict[str, Any]:
    rb = agent.rule_base
    kind = rb.kind if isinstance(rb, PlacedRules) else rb.to_dict().get("kind", "grid")
    out: dict[str, Any] = {"kind": kind, "rules": int(rb.n_rules), "fired_at_most": rb.max_fired}
    if isinstance(rb, PlacedRules):
        # How many of the pool's rules learning placed; a full pool places no more.
        out.update(placed=rb.placed, radius=rb.radius, full=rb.placed == rb.max_rules)
    return out


def _reference_rule(
    ref_given: list[float] | None, unbounded: list[int], margin: float, n_objectives: int
) -> str:
    if ref_given is not None:
        return "given"
    bound = "reward_space.low / (1 - gamma): the lowest possible return"
    if margin > 0:
        bound += f", less {margin:g} of the reward's range (ref_margin)"
    if not unbounded:
        return bound
    observed = (
        f"{OBSERVED_MARGIN:g} of the observed returns' range (1 where it is 0) below the lowest "
        "return measured in this run"
    )
    if len(unbounded) == n_objectives:
        return f"{observed}, the reward being unbounded below"
    names = ", ".join(str(k) for k in unbounded)
    return f"objective(s) {names}: {observed}, the reward being unbounded below; others: {bound}"


#: How many times a run measures its convergence curve by default, evenly over its budget.
MEASUREMENTS = 40
#: The most of a run's wall time the default schedule spends measuring the curve, beyond
#: its first :data:`MEASURING_ALLOWANCE` seconds (short runs keep their whole curve).
MEASURING_SHARE = 0.1
MEASURING_ALLOWANCE = 1.0
#: Episodes per candidate of the curve's measurements where the readout is monte-carlo (the
#: final read-out takes the readout's own, 20).
CURVE_MONTE_CARLO_EPISODES = 5


def _measurement_schedule(config: MOFQLConfig, eval_every: int | None) -> Any:
    """``due(epochs_done, steps_done)``: whether to measure the curve after this epoch."""
    if eval_every is not None:
        return lambda epochs, steps: eval_every > 0 and epochs % eval_every == 0
    if config.steps is None:
        period = max(1, round(config.epochs / MEASUREMENTS))
        return lambda epochs, steps: epochs % period == 0
    step_period = max(1, config.steps // MEASUREMENTS)
    next_at = [step_period]

    def by_steps(epochs: int, steps: int) -> bool:
        if steps < next_at[0]:
            return False
        next_at[0] = (steps // step_period + 1) * step_period
        return True

    return by_steps


def _write_record(folder: Path, agent: MOFQL, game: gym.Env[Any, Any], settings: _Settings) -> None:
    ref = settings.ref
    write_json(
        folder / "config.json",
        {"agent": "MOFQL", "config": agent.config.to_dict(), "seed": agent.seed,
         "env": env_record(game), "mofql": __version__, "preset": settings.preset,
         "rule_base": agent.rule_base.to_dict(),
         "action_values": None if agent.discrete else agent.action_values.tolist(),
         # Null for an objective whose reference is known only once the run has measured it.
         "ref": settings.ref_given,
         "reference_point": [v if np.isfinite(v) else None for v in ref.tolist()],
         "eval_every": settings.eval_every, "env_properties": property_sources(game),
         "ranges_found": settings.ranges_found},
    )  # fmt: skip


def _train_into(
    folder: Path,
    agent: MOFQL,
    game: gym.Env[Any, Any],
    settings: _Settings,
    so_far: checkpoint.RunSoFar,
) -> dict[str, Any]:
    config = agent.config
    eval_every = settings.eval_every
    # The returns of each measurement; their hypervolumes are taken once the reference point is
    # known (with a reward unbounded below, only after the last measurement).
    curve = so_far.curve
    measuring = so_far.measuring
    due = _measurement_schedule(config, eval_every)
    # The Monte-Carlo readout measures each candidate by seeded episodes: the curve, a view of
    # progress, takes fewer than the final read-out.
    curve_episodes = CURVE_MONTE_CARLO_EPISODES if agent.readout() == "monte-carlo" else None
    scratch_ref = np.nan_to_num(settings.ref)
    schedule = settings.schedule

    def rows_now(a: MOFQL) -> list[dict[str, Any]]:
        return so_far.history.rows() + a.last_history.rows()

    def record(a: MOFQL, epoch: int, row: dict[str, Any]) -> None:
        if due(a.epochs_trained, a.steps_trained):
            measure(a, epoch)
        now = time.perf_counter()
        if schedule.due(a.epochs_trained, now):
            checkpoint.save(folder, a, so_far, now - started)
            schedule.written(a.epochs_trained, now, time.perf_counter())

    def measure(a: MOFQL, epoch: int) -> None:
        if eval_every is None and measuring.taken:
            # Skipped if, costing what the last one did, it would take measuring beyond the
            # share of the time so far (and beyond the allowance).
            cost = measuring.last
            share = MEASURING_SHARE * (time.perf_counter() - started + cost)
            if measuring.seconds + cost > max(share, MEASURING_ALLOWANCE):
                measuring.skipped += 1
                return
        t0 = time.perf_counter()
        curve[epoch] = a.evaluate(ref=scratch_ref, episodes=curve_episodes).returns
        measuring.last = time.perf_counter() - t0
        measuring.seconds += measuring.last
        measuring.taken += 1

    # A resumed run's wall time goes on from the checkpoint's.
    started = time.perf_counter() - so_far.wall_seconds
    try:
        agent.learn(callback=record, progress=settings.progress)
    except KeyboardInterrupt as exc:
        # Every epoch the agent finished, also one whose callback the interruption cut off.
        rows = rows_now(agent)
        if not rows:
            remove_run_files(folder)
            raise type(exc)(
                "interrupted before the first epoch finished: nothing was kept"
            ) from None
        _write_results(folder, agent, settings, rows, curve, started, measuring,
                       interrupted=True)  # fmt: skip
        kept = checkpoint.checkpoint_epochs(folder)
        then = (
            f"`mofql train --resume {folder}` continues from its checkpoint after {kept} "
            "epochs, --force starts again"
            if kept is not None
            else "rerun with --force to start again"
        )
        raise type(exc)(
            f"interrupted after {len(rows)} epochs: {folder} keeps their model, history and "
            f"front (summary.json says interrupted); {then}"
        ) from None
    summary, evaluation, hypervolumes = _write_results(
        folder, agent, settings, rows_now(agent), curve, started, measuring
    )
    if settings.plots:
        summary["plots"] = draw_run_plots(folder, agent, evaluation, hypervolumes, game)
    # The run is finished: its results supersede the checkpoint.
    (folder / CHECKPOINT_NAME).unlink(missing_ok=True)
    return summary


def _write_results(
    folder: Path,
    agent: MOFQL,
    settings: _Settings,
    rows: list[dict[str, Any]],
    curve: dict[int, np.ndarray],
    started: float,
    measuring: checkpoint.Measuring,
    *,
    interrupted: bool = False,
) -> tuple[dict[str, Any], Evaluation, dict[int, float]]:
    """Write history.csv, front.csv, the model and summary.json of the epochs in ``rows``;
    return the summary, the evaluation it was made from and the curve's hypervolumes."""
    ref, ref_given = settings.ref, settings.ref_given
    t0 = time.perf_counter()
    evaluation = agent.evaluate(ref=np.nan_to_num(ref))
    readout = time.perf_counter() - t0
    wall = time.perf_counter() - started
    if rows:
        curve[rows[-1]["epoch"]] = evaluation.returns
    unbounded = [k for k in range(len(ref)) if not np.isfinite(ref[k])]
    if unbounded:
        seen = np.vstack([evaluation.returns, *curve.values()])
        ref = np.where(np.isfinite(ref), ref, observed_reference(seen))
    evaluation = scored(evaluation.returns, agent.env, float(agent.config.gamma), ref,
                        evaluation.episodes, evaluation.labels)  # fmt: skip
    hypervolumes = {
        epoch: hypervolume(returns[nondominated_mask(returns)], ref)
        for epoch, returns in curve.items()
    }
    table = [{**row, "hypervolume": hypervolumes.get(row["epoch"], "")} for row in rows]
    write_csv(folder / "history.csv", table, list(table[0]) if table else ["epoch"])
    write_front(folder / "front.csv", agent, evaluation)
    agent.save(folder / "model")
    steps = [int(row["steps"]) for row in rows]
    seconds = [float(row["seconds"]) for row in rows]
    check = check_values(agent)
    summary: dict[str, Any] = {
        "hypervolume": evaluation.hypervolume,
        "reference_point": evaluation.ref.tolist(),
        "reference_rule": _reference_rule(
            ref_given, unbounded, agent.config.ref_margin, agent.n_objectives
        ),
        "policies": len(evaluation.returns),
        "policies_on_front": int(evaluation.on_front.sum()),
        # The distinct returns among them (several policies may share one).
        "front_points": evaluation.front_points,
        "readout": agent.readout(),
        "epochs": len(rows),
        "env_steps": int(sum(steps)),
        "training_seconds": float(sum(seconds)),
        "wall_seconds": wall,
        # The wall time's split: measuring the convergence curve, and the final read-out.
        "measurements": measuring.taken,
        # Measurements of the default schedule left out to keep within MEASURING_SHARE.
        "measurements_skipped": measuring.skipped,
        "measuring_seconds": measuring.seconds,
        "readout_seconds": readout,
        # Trying the environment for the properties it does not declare (when it was probed).
        "probe_seconds": probe_seconds(agent.env),
        # Ranges of unbounded Box dimensions found by trying the environment (agents/ranges.py).
        "ranges_found": settings.ranges_found,
        # Observations whose MultiBinary entries held counts, read as flags (mofql.agents.flatten).
        "observations_flags_coerced": int(getattr(agent.env, "flags_coerced", 0)),
        # The Q-table: its layout, the rows it holds, the memory its arrays take (a sparse
        # table's grow with the states visited) and K_max (as far as growing sets went).
        "q_table": _table_summary(agent),
        # The rule base: its kind, its rules (a placed one's pool) and the most one state fires.
        "rule_base": _rules_summary(agent),
        # The Q-vectors against the returns the environment can give (null where the reward
        # space is unbounded): a vector outside them means the TD updates diverged.
        "value_check": None if check is None else check.to_dict(),
        # The first epoch also compiles (or loads) the kernels: the rate leaves it out.
        "first_epoch_seconds": seconds[0] if seconds else math.nan,
        "steps_per_second": _rate(steps, seconds),
        "seed": agent.seed,
    }
    if settings.resumed_after is not None:
        summary["resumed_after"] = settings.resumed_after
    if interrupted:
        summary["interrupted"] = True
    write_json(folder / "summary.json", summary)
    return summary, evaluation, hypervolumes


def _rate(steps: list[int], seconds: list[float]) -> float:
    """Env steps per second, without the first epoch when there are more."""
    if len(steps) > 1:
        steps, seconds = steps[1:], seconds[1:]
    total = float(sum(seconds))
    return float(sum(steps)) / total if total > 0 else math.nan
