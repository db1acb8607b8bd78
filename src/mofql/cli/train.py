"""``mofql train``: its flags (the hyper-parameters' from the options registry), the run they
describe, and how the library's refusals are said in flags."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Any

from mofql.agents.config import MOFQLConfig
from mofql.agents.presets import PRESETS, default_preset, preset_config
from mofql.agents.qtables import FUZZY_K_MAX_BY_OBJECTIVES
from mofql.agents.spaces import PLACED_BEYOND, reward_dimension
from mofql.cli._args import count_or_auto, path, positive_int, real, reference_point
from mofql.fuzzy.placed import DEFAULT_FIRED, DEFAULT_MAX_RULES, DEFAULT_RADIUS
from mofql.options import MOFQL_OPTIONS, ArgumentNeededError, OptionError


def _option_flags(*fields: str) -> tuple[tuple[str, str, Any, str], ...]:
    """The flags of these options of the registry (mofql.options), with their choices."""
    rows = []
    for field in fields:
        option = MOFQL_OPTIONS[field]
        if option.flag is not None:
            text = f"{option.summary}: {', '.join(option.choices)}"
            if option.auto_doc is not None:
                text += f"; auto: {option.auto_doc}"
            rows.append((option.flag, field, str, text))
    return tuple(rows)


# The flags of ``mofql train`` that set a config field: (flag, field, type, what it is).
CONFIG_FLAGS: tuple[tuple[str, str, Any, str], ...] = (
    ("--gamma", "gamma", real, "discount factor"),
    ("--tau", "tau", real, "softmax inverse temperature"),
    (
        "--H",
        "H",
        positive_int,
        "global Q-functions (direction lines: H with two objectives, the simplex lattice of "
        "H - 1 divisions beyond; at most 10,000 lines)",
    ),
    (
        "--kmax",
        "K_max",
        count_or_auto,
        "Q-vectors kept per rule and action (auto: all the "
        "non-dominated ones on a crisp deterministic table, the sets starting at 30 and "
        "doubling as they fill while sets and scratch fit in 64 MiB; 30 on other crisp "
        "tables; on a fuzzy table by the objectives, "
        + ", ".join(f"{k} for {n}" for n, k in FUZZY_K_MAX_BY_OBJECTIVES.items())
        + " or more; the sets take rules x actions x K_max x objectives x 8 bytes, as "
        "summary.json's q_table says; the update's scratch may take at most 4 GiB)",
    ),
    ("--epochs", "epochs", positive_int, "budget in episodes"),
    ("--steps", "steps", positive_int, "budget in env steps, instead of --epochs"),
    ("--alpha0", "alpha_0", real, "first learning rate"),
    ("--alpha-end", "alpha_end", real, "last (or least) learning rate"),
    ("--epsilon", "epsilon", real, "exploration rate of the epsilon selectors"),
    ("--epsilon-end", "epsilon_end", real, "the rate epsilon falls to over the budget"),
    *_option_flags("selector", "pairing", "td_error", "step_size"),
    ("--visit-power", "visit_power", real, "exponent p of the visits schedule, alpha0/n^p"),
    (
        "--ref-margin",
        "ref_margin",
        real,
        "the default hypervolume reference's distance below the lowest possible return, "
        "as a share of each reward's range (ignored with --ref)",
    ),
    *_option_flags("targets", "extraction", "readout"),
)
#: The flag of each config field that has one.
FLAG_OF = {field: flag for flag, field, _, _ in CONFIG_FLAGS}


def _preset_values(field: str) -> str:
    """A flag's value in each preset, for its help."""
    values = []
    for name, preset in PRESETS.items():
        value = preset.get(field, getattr(MOFQLConfig(), field))
        if field == "epochs" and preset.get("steps") is not None:
            value = "by --steps"  # a step budget replaces the episode count
        values.append(f"{name}: {'none' if value is None else value}")
    return "; ".join(values)


def add_commands(sub: Any) -> list[argparse.ArgumentParser]:
    """Add ``train`` to the subcommands; return its parser."""
    train = sub.add_parser(
        "train",
        help="train MOFQL (the reach-avoid game, or any --env) and write a result folder",
        description="Train MOFQL on the paper's reach-avoid game (the paper's "
        "hyper-parameters) or on any Gymnasium / MO-Gymnasium environment given by --env "
        "(the front preset), and write config, history, front, model, summary and plots. "
        "Each flag's help gives its value in both presets: the paper preset's are the "
        "paper's (Section 5.1), the front preset's the discount MORL work runs these "
        "environments at (0.99) and the rules benchmarked in docs/benchmarks.md; 'auto' "
        "resolves from the spaces and from trying the environment, as config.json records.",
    )
    # Every hyper-parameter flag defaults to the preset's value, so each is stated once.
    train.add_argument(
        "--preset",
        default=None,
        help="hyper-parameters to start from: " + ", ".join(PRESETS)
        + " (default: paper for the reach-avoid game, front for any other --env)",
    )  # fmt: skip
    for flag, field, kind, what in CONFIG_FLAGS:
        train.add_argument(
            flag, dest=field, type=kind, default=None, help=f"{what} ({_preset_values(field)})"
        )
    train.add_argument("--seed", type=positive_int, default=None, help="the run's seed (0)")
    train.add_argument(
        "--eval-every",
        type=positive_int,
        default=None,
        help="epochs between HV measurements of the convergence curve (default: up to 40 "
        "measurements over the budget, every epochs/40 epochs or steps/40 env steps, one "
        "skipped where measuring would take over a tenth of the run's time and over 1 s; 0: at "
        "the end only)",
    )
    train.add_argument(
        "--env", default=None, help="a Gymnasium / MO-Gymnasium id (default: the reach-avoid game)"
    )
    train.add_argument(
        "--env-property",
        dest="env_properties",
        action="append",
        default=None,
        metavar="NAME=BOOL",
        help="say what the environment is instead of probing it: fixed_start=true|false, "
        "deterministic=true|false (repeatable; default: what it declares, else probed by "
        "3 seeded resets and 500 random steps on each of two copies)",
    )
    train.add_argument(
        "--partition",
        default=None,
        help="per observation dimension, ';'-separated: N, LOW:HIGH:N or crisp (one item: all); "
        "or placed[:RADIUS[:FIRED[:MAX_RULES]]]: rules placed where the agent goes (defaults "
        f"{DEFAULT_RADIUS:g}, {DEFAULT_FIRED}, {DEFAULT_MAX_RULES}). Default: crisp sets for a "
        "table of integer states, else 5 triangles per dimension, or placed rules where those "
        f"would make over {PLACED_BEYOND:,} rules",
    )
    train.add_argument(
        "--actions", default=None, help="K evenly spaced values, or a list V1,V2,... (Box actions)"
    )
    train.add_argument(
        "--ref",
        default=None,
        help="hypervolume reference point, e.g. --ref=-200,-200 (default: the lowest possible "
        "return, less --ref-margin)",
    )
    train.add_argument(
        "--from",
        dest="from_record",
        default=None,
        metavar="CONFIG",
        help="repeat the run a config.json (or its folder) records; other flags change it",
    )
    train.add_argument(
        "--out", type=path, default=None, help="result folder (default runs/<date>-seed<S>)"
    )
    train.add_argument(
        "--resume",
        type=path,
        default=None,
        metavar="DIR",
        help="continue the run in DIR from its checkpoint (after a kill, a crash or Ctrl-C) to "
        "the result it would have had uninterrupted; takes no other flag but --quiet, "
        "--no-plots and the checkpoint flags",
    )
    train.add_argument(
        "--checkpoint-every",
        type=positive_int,
        default=None,
        metavar="N",
        help="write checkpoint.npz every N epochs (default: by time only)",
    )
    train.add_argument(
        "--checkpoint-seconds",
        type=real,
        default=None,
        metavar="S",
        help="write checkpoint.npz after S seconds since the last (default 60; 0: not by time); "
        "either way never sooner than 20 times the last one's writing time",
    )
    train.add_argument("--force", action="store_true", help="write into a non-empty folder")
    train.add_argument("--no-plots", action="store_true", help="do not draw the PNG figures")
    train.add_argument("--quiet", action="store_true", help="no progress bar")

    return [train]


def _train_arguments(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    """The arguments of ``train_run`` the flags give (with ``--from``: the recorded run's,
    changed by the flags given), and the preset's name."""
    from mofql.experiments.finished import read_run_record

    if args.seed is not None and args.seed < 0:
        raise ValueError(f"seed must be >= 0, got {args.seed}")
    overrides = {field: getattr(args, field) for _, field, _, _ in CONFIG_FLAGS}
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if "epochs" in overrides and "steps" in overrides:
        raise ValueError("give --epochs or --steps, not both")
    if "epochs" in overrides:
        overrides["steps"] = None  # an episode budget replaces the preset's step budget
    if args.from_record is not None:
        for flag, value in (("--env", args.env), ("--preset", args.preset)):
            if value is not None:
                raise ValueError(f"--from repeats the recorded run: it takes no {flag}")
        run = read_run_record(args.from_record)
        run["config"] = dataclasses.replace(run["config"], **overrides)
        preset = run.pop("preset") or "recorded"
    else:
        env = None
        if args.env is not None:
            from mofql.envs import make_env

            env = make_env(args.env)
        preset = args.preset or default_preset(env)
        n_objectives = 2 if env is None else reward_dimension(env)
        run = {
            "config": preset_config(preset, n_objectives=n_objectives, **overrides),
            "seed": 0,
            "env": env,
            "partitions": None,
            "actions": None,
            "ref": None,
            "eval_every": None,
        }
    if args.env_properties:
        from mofql.envs import ReachAvoidEnv, give_properties

        if run["env"] is None:
            run["env"] = ReachAvoidEnv()
        give_properties(run["env"], **_env_properties(args.env_properties))
    if args.seed is not None:
        run["seed"] = args.seed
    if args.eval_every is not None:
        run["eval_every"] = args.eval_every
    if args.partition is not None or args.actions is not None:
        from mofql.agents.flatten import flat_observations
        from mofql.envs import ReachAvoidEnv
        from mofql.experiments.specs import parse_actions, parse_partition

        probe = flat_observations(run["env"] or ReachAvoidEnv())  # as the agent reads it
        if args.partition is not None:
            run["partitions"] = parse_partition(args.partition, probe.observation_space)
        if args.actions is not None:
            run["actions"] = parse_actions(args.actions, probe.action_space)
    if args.ref is not None:
        run["ref"] = reference_point(args.ref)
    return run, preset


_TRUTH = {"true": True, "yes": True, "1": True, "false": False, "no": False, "0": False}


def _env_properties(items: list[str]) -> dict[str, bool]:
    """``--env-property NAME=BOOL`` items as keyword arguments of ``give_properties``."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or value.strip().lower() not in _TRUTH:
            raise ValueError(
                f"--env-property takes NAME=true or NAME=false, e.g. deterministic=true; "
                f"got {item!r}"
            )
        out[name.strip()] = _TRUTH[value.strip().lower()]
    return out


#: What the spaces' refusals ask for, by (field, need), as mofql train takes it.
_GIVE = {
    ("partitions", "partitions"): "--partition",
    ("partitions", "range"): "--partition LOW:HIGH:N, e.g. 0:200:5 for 5 triangles on [0, 200]",
    ("actions", "set"): "--actions",
    ("actions", "values"): "--actions as values, e.g. --actions 0,25,50,75,100",
}


def train_message(error: Exception) -> str:
    """A library error as ``mofql train`` says it: naming the flags instead of the arguments.

    A refusal that an argument answers (:class:`~mofql.options.ArgumentNeededError`) is said with
    the flag that gives it (:data:`_GIVE`); a refused config value
    (:class:`~mofql.options.OptionError`) names its field first, and the field's flag follows
    it where it is not the field's own name (``K_max (--kmax)``)."""
    message = str(error)
    if isinstance(error, ArgumentNeededError) and (error.field, error.need) in _GIVE:
        return error.said_with(_GIVE[error.field, error.need])
    field = getattr(error, "field", None)
    if isinstance(error, OptionError) and field in FLAG_OF:
        if FLAG_OF[error.field] == "--" + error.field.replace("_", "-"):
            return message
        if message.startswith(error.field):
            head, tail = error.field, message[len(error.field) :]
            return f"{head} ({FLAG_OF[error.field]}){tail}"
        return f"{message} ({FLAG_OF[error.field]})"
    return message


def front_text(on_front: int, policies: int, points: int) -> str:
    """How many policies are on the front, and how many distinct returns they make where some
    share one."""
    text = f"{on_front}/{policies} policies on the front"
    if points < on_front:
        text += f" ({points} distinct return{'s' if points != 1 else ''})"
    return text


def wall_text(summary: dict[str, Any]) -> str:
    """The run's wall time and its split, from its summary.json."""
    skipped = summary["measurements_skipped"]
    kept_short = f", {skipped} skipped to keep measuring to a tenth of the time" if skipped else ""
    taken = summary["measurements"]
    return (
        f"wall time {summary['wall_seconds']:.1f} s: {summary['training_seconds']:.1f} s "
        f"training, {summary['measuring_seconds']:.1f} s measuring the convergence curve "
        f"({taken} read-out{'s' if taken != 1 else ''}{kept_short}), "
        f"{summary['readout_seconds']:.1f} s "
        "the final read-out"
    )


def _checkpointing(args: argparse.Namespace) -> dict[str, Any]:
    """The checkpoint arguments of ``train_run`` and ``resume_run`` the flags give."""
    from mofql.experiments.checkpoint import DEFAULT_SECONDS

    every = args.checkpoint_every
    if every is not None and every < 1:
        raise ValueError(f"--checkpoint-every must be a whole number >= 1, got {every}")
    seconds = DEFAULT_SECONDS if args.checkpoint_seconds is None else args.checkpoint_seconds
    if not (seconds >= 0 and seconds < float("inf")):
        raise ValueError(f"--checkpoint-seconds must be a number of seconds >= 0, got {seconds}")
    return {"checkpoint_every": every, "checkpoint_seconds": seconds or None}


#: What ``--resume`` takes besides itself: the run's record gives everything else.
_RESUME_TAKES = {"resume", "quiet", "no_plots", "checkpoint_every", "checkpoint_seconds"}


def _resume(args: argparse.Namespace) -> tuple[str, dict[str, Any], str]:
    from mofql.experiments.train import resume_run

    given = [
        "--" + name.replace("_", "-")
        for name, value in vars(args).items()
        if name not in _RESUME_TAKES and name not in ("command", "subparser")
        and value not in (None, False)
    ]  # fmt: skip
    if given:
        flags = ", ".join(FLAG_OF.get(g[2:].replace("-", "_"), g) for g in given)
        raise ValueError(f"--resume continues the run its folder records: it takes no {flags}")
    summary = resume_run(
        args.resume, progress=not args.quiet, plots=not args.no_plots, **_checkpointing(args)
    )
    from mofql.files import read_json

    preset = read_json(Path(args.resume) / "config.json").get("preset") or "recorded"
    return args.resume, summary, preset


def run_train(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.experiments.train import train_run

    try:
        if args.resume is not None:
            out, summary, preset = _resume(args)
        else:
            run, preset = _train_arguments(args)
            out = args.out or f"runs/{time.strftime('%Y%m%d-%H%M%S')}-seed{run['seed']}"
            summary = train_run(
                out,
                progress=not args.quiet,
                plots=not args.no_plots,
                force=args.force,
                preset=preset,
                **_checkpointing(args),
                **run,
            )
    except ValueError as exc:
        parser.error(train_message(exc))
    if summary.get("resumed_after") is not None:
        print(f"resumed {out} after {summary['resumed_after']} epochs from its checkpoint")
    ref_text = ", ".join(f"{v:g}" for v in summary["reference_point"])
    print(f"wrote {out} (preset {preset}, readout {summary['readout']})")
    print(
        f"hypervolume {summary['hypervolume']:.6g} (reference ({ref_text})), "
        f"{front_text(summary['policies_on_front'], summary['policies'], summary['front_points'])}"
    )
    print(
        f"{summary['env_steps']:,} env steps in {summary['training_seconds']:.1f} s "
        f"({summary['steps_per_second']:,.0f} steps/s; the first epoch, "
        f"{summary['first_epoch_seconds']:.1f} s, includes loading or compiling the kernels)"
    )
    print(wall_text(summary))
    from mofql.files import read_json

    properties = read_json(Path(out) / "config.json").get("env_properties")
    if properties:
        said = {True: {"fixed_start": "fixed start", "deterministic": "deterministic"},
                False: {"fixed_start": "random start", "deterministic": "stochastic"}}  # fmt: skip
        print("environment: " + ", ".join(
            f"{said[p['value']][name]} ({p['from']})" for name, p in properties.items()
        ))  # fmt: skip
    plots = summary.get("plots")
    if isinstance(plots, str):
        print(f"plots {plots}")
    diverged = divergence_text(summary.get("value_check"))
    if diverged:
        print(diverged, file=sys.stderr)
    return 0


def divergence_text(check: dict[str, Any] | None) -> str:
    """The warning for Q-vectors that diverged (summary.json's ``value_check``), or "" when
    none did or the range of returns is not known."""
    if not check or not check["diverged"]:
        return ""
    bounds = ", ".join(f"[{lo:g}, {hi:g}]" for lo, hi in zip(check["low"], check["high"],
                                                              strict=True))  # fmt: skip
    return (
        f"warning: {check['outside']:,} of {check['vectors']:,} learned Q-vectors lie outside "
        f"the returns the environment can give ({bounds}), up to {check['worst']:.3g} times "
        "the range: the TD updates diverged, and policies read out of them are unlikely to be "
        "good (their returns are measured all the same); the own TD error (--td-error own) "
        "keeps every vector inside with any pairing but literal"
    )


COMMANDS = {"train": run_train}
