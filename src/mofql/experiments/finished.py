"""A finished run folder read back: the record that repeats it (``mofql train --from``) and
its policies replayed (``mofql evaluate``, ``mofql rules``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mofql.agents import MOFQL, MOFQLConfig
from mofql.agents.config import MAX_POLICIES
from mofql.agents.environment import give_properties
from mofql.agents.persistence import checkpoint_path
from mofql.agents.policy import default_reference, evaluate_policies, given_reference
from mofql.envs import ReachAvoidEnv
from mofql.files import read_json


def evaluate_run(
    folder: str | Path,
    *,
    choice: dict[str, Any] | None = None,
    sweep_angles: int | None = None,
    ref: Any = None,
) -> dict[str, Any]:
    """Reload a run's model (or, for a run stopped before its results, its checkpoint), replay
    its policies, and return the front and hypervolume.

    Args:
        folder: the run folder.
        choice: evaluate one policy only: the keyword arguments of :func:`chosen_policy`.
        sweep_angles: evaluate this many trade-offs evenly spaced from 0 to 90 degrees (two
            objectives), and plot their returns beside the run's front (``sweep-angles.png``).
        ref: the hypervolume reference point; default the run's (summary.json), else the
            default one (:func:`~mofql.agents.policy.default_reference`).
    """
    path = Path(folder)
    agent = MOFQL.load(path)
    gamma = float(agent.config.gamma)
    # A run killed before its results were written (or a model saved from Python) has no
    # summary: the default reference point then scores it, as 'rules' and 'export' need none.
    summary: dict[str, Any] = {}
    if (path / "summary.json").exists():
        summary = read_json(path / "summary.json")
    if ref is not None:
        ref = given_reference(np.asarray(ref).reshape(-1), agent.n_objectives)
    elif summary:
        ref = summary["reference_point"]
    else:
        ref = default_reference(agent.env, gamma, agent.config.ref_margin)
    plot = None
    if choice is not None:
        evaluation = evaluate_policies(agent.env, [chosen_policy(agent, **choice)], gamma, ref=ref)
    elif sweep_angles is not None:
        if not 2 <= sweep_angles <= MAX_POLICIES:
            raise ValueError(
                f"--sweep-angles takes N from 2 to {MAX_POLICIES:,} (one policy per trade-off, as "
                f"n_policies), got {sweep_angles:,}"
            )
        if agent.n_objectives != 2:
            raise ValueError(
                f"--sweep-angles needs two objectives; this run has {agent.n_objectives}: "
                "give --weights"
            )
        angles = np.linspace(0.0, math.pi / 2, sweep_angles)
        evaluation = evaluate_policies(agent.env, agent.global_policies(angles=angles), gamma,
                                       ref=ref)  # fmt: skip
        try:
            from mofql import plots

            plot = str(plots.plot_fronts(
                {"the run's readout": agent.evaluate(ref=ref).returns,
                 f"{sweep_angles} trade-offs": evaluation.returns},
                path / "sweep-angles.png", title="Returns of evenly spaced trade-offs",
            ))  # fmt: skip
        except ModuleNotFoundError as exc:
            plot = f"skipped: {exc}"
    else:
        evaluation = agent.evaluate(ref=ref)
    return {
        "returns": evaluation.returns,
        "on_front": evaluation.on_front,
        "same_as": evaluation.same_as,
        "hypervolume": evaluation.hypervolume,
        "reference_point": evaluation.ref,
        "labels": list(evaluation.labels),
        "recorded_hypervolume": summary.get("hypervolume"),
        "interrupted": bool(summary.get("interrupted", False)),
        "epochs": summary.get("epochs"),
        "readout_of_run": choice is None and sweep_angles is None,
        "summary": bool(summary),
        # A run stopped before its results (killed): its checkpoint's epochs, which were read.
        "checkpoint_epochs": agent.epochs_trained if checkpoint_path(path) else None,
        "plot": plot,
    }


def chosen_policy(
    agent: MOFQL, policy: int | None = None, angle: float | None = None, weights: str | None = None
) -> Any:
    """The policy the command-line flags name: ``--angle`` in degrees (0 to 90), ``--weights``
    as ``W1,W2,...``, else ``--policy`` (default 0)."""
    if angle is not None:
        if not 0.0 <= angle <= 90.0:
            raise ValueError(f"--angle must lie in [0, 90] degrees, got {angle:g}")
        return agent.policy(angle=math.radians(angle))
    if weights is not None:
        try:
            values = [float(v) for v in weights.split(",")]
        except ValueError:
            raise ValueError(
                f"--weights must be numbers separated by commas, got {weights!r}"
            ) from None
        return agent.policy(weights=values)
    return agent.policy(index=0 if policy is None else policy)


def read_run_record(path: str | Path, env: gym.Env[Any, Any] | None = None) -> dict[str, Any]:
    """The arguments of :func:`train_run` that a run's ``config.json`` records: ``config``,
    ``seed``, ``env``, ``partitions``, ``actions``, ``ref``, ``eval_every`` and ``preset``.

    ``path`` is the run folder or its config.json; ``env``, if given, is the environment instead
    of the one the record names (needed where it names none: an environment made in Python
    without a registered id). Raises ValueError naming the file and the entry that is missing
    or wrong.
    """
    from mofql.envs import REACH_AVOID_ID, make_env
    from mofql.fuzzy.rulebases import rule_base_from_dict

    p = Path(path)
    if p.is_dir():
        p = p / "config.json"
    record = read_json(p)
    if not isinstance(record, dict) or record.get("agent") != "MOFQL" or "config" not in record:
        raise ValueError(f"{p} is not the config.json of a mofql train run")
    missing = [k for k in ("seed", "rule_base", "eval_every") if k not in record]
    if missing:
        raise ValueError(
            f"{p} does not record {', '.join(missing)} (written by an older mofql?): it cannot "
            "be repeated exactly"
        )
    try:
        config = MOFQLConfig.from_dict(record["config"])
        rule_base = rule_base_from_dict(record["rule_base"])
        values = record.get("action_values")
        actions = None if values is None else np.asarray(values, dtype=np.float64)
        env_entry = record.get("env")
        if env is None:
            if env_entry is None:
                raise ValueError(
                    "the run's environment is not recorded (it was made in Python, with no "
                    "registered id): give that environment (env=...)"
                )
            kwargs = dict(env_entry.get("kwargs", {}))
            env = (
                ReachAvoidEnv(**kwargs)
                if env_entry["id"] == REACH_AVOID_ID
                else make_env(env_entry["id"], **kwargs)
            )
        given = {
            name: entry["value"]
            for name, entry in (record.get("env_properties") or {}).items()
            if entry["from"] == "given"
        }
        if given:
            env = give_properties(env, **given)
        seed = record["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    except KeyError as exc:
        raise ValueError(f"{p}: the entry {exc} is missing") from None
    except (TypeError, ValueError, gym.error.Error) as exc:
        raise ValueError(f"{p}: {exc}") from None
    return {
        "config": config,
        "seed": seed,
        "env": env,
        "partitions": rule_base,
        "actions": actions,
        "ref": record.get("ref"),
        "eval_every": record["eval_every"],
        "preset": record.get("preset"),
    }
