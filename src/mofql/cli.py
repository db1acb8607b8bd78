"""The ``mofql`` command line: a thin layer over the functions a Python user calls."""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import sys
import time
import warnings
from collections.abc import Sequence
from typing import Any, NoReturn

import numpy as np

from mofql import pareto, selection
from mofql._interrupt import exit_status, interrupted_message, terminate_as_interrupt
from mofql._version import __version__
from mofql.agents.config import MOFQLConfig
from mofql.agents.presets import PRESETS, default_preset, preset_config
from mofql.agents.spaces import reward_dimension
from mofql.options import MOFQL_OPTIONS, OptionError


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _fmt(points: np.ndarray) -> str:
    return "[" + ", ".join("[" + ", ".join(f"{v:g}" for v in row) + "]" for row in points) + "]"


def run_examples() -> int:
    """Print the paper's worked examples as this library computes them."""
    gamma = 0.9
    print("Worked examples of the paper, computed by mofql (objectives maximised)\n")

    print("Example 2: V*(s1) = ND(union of r + gamma V*(s')), gamma = 0.9")
    v2 = pareto.nondominated([[1, 6], [8, 1], [9, 1]])
    v3 = pareto.nondominated([[6, 7], [8, 4], [7, 1]])
    v4 = pareto.nondominated([[5, 3], [7, 1], [6, 3]])
    union = np.vstack(
        [
            pareto.set_add([[2, 10]], gamma * v2),
            pareto.set_add([[7, 1]], gamma * v3),
            pareto.set_add([[8, 11]], gamma * v4),
        ]
    )
    print(f"  V*(s2) = {_fmt(v2)}   V*(s3) = {_fmt(v3)}   V*(s4) = {_fmt(v4)}")
    print(f"  V*(s1) = {_fmt(pareto.nondominated(union))}")
    print("  (the paper prints dominated vectors here; see docs/paper-notes.md)\n")

    print("Example 3: G*_l = ND(union of q(l, a))")
    q = np.array([[10, 1], [9, 3], [5, 4], [6, 1], [8, 3], [2, 4], [9, 7], [8, 8]], float)
    print(f"  G*_l = {_fmt(pareto.nondominated(q))}\n")

    print("Equation (24): V (+) W")
    print(f"  {_fmt(pareto.set_add([[2, 3], [4, 6]], [[1, 2], [4, 3], [6, 1]]))}\n")

    print("Table 1: hypervolume softmax over four actions, tau = 2")
    hvs = np.array([0.37115, 0.47256, 0.41032, 0.29698])
    c = selection.normalize_hypervolumes(hvs)
    p = selection.softmax(c, 2.0)
    print("  action  hypervolume  normalised  probability")
    for name, h, ci, pi in zip("abcd", hvs, c, p, strict=True):
        print(f"  {name:6}  {h:11.5f}  {ci:10.5f}  {pi:11.5f}")
    print("  (the paper's caption says tau = 1.0; its numbers are those of tau = 2.0)")
    return 0


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    return value


def _real(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _option_flags(*fields: str) -> tuple[tuple[str, str, Any, str], ...]:
    """The flags of these options of the registry (mofql.options), with their choices."""
    rows = []
    for field in fields:
        option = MOFQL_OPTIONS[field]
        if option.flag is not None:
            rows.append((option.flag, field, str, f"{option.summary}: {', '.join(option.choices)}"))
    return tuple(rows)


# The flags of ``mofql train`` that set a config field: (flag, field, type, what it is).
CONFIG_FLAGS: tuple[tuple[str, str, Any, str], ...] = (
    ("--gamma", "gamma", _real, "discount factor"),
    ("--tau", "tau", _real, "softmax inverse temperature"),
    ("--H", "H", _positive_int, "global Q-functions"),
    ("--kmax", "K_max", _positive_int, "Q-vectors kept"),
    ("--epochs", "epochs", _positive_int, "budget in episodes"),
    ("--steps", "steps", _positive_int, "budget in env steps, instead of --epochs"),
    ("--alpha0", "alpha_0", _real, "first learning rate"),
    ("--alpha-end", "alpha_end", _real, "last (or least) learning rate"),
    ("--epsilon", "epsilon", _real, "exploration rate of the epsilon selectors"),
    ("--epsilon-end", "epsilon_end", _real, "the rate epsilon falls to over the budget"),
    *_option_flags("selector", "pairing", "td_error", "step_size"),
    ("--visit-power", "visit_power", _real, "exponent p of the visits schedule, alpha0/n^p"),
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


def _policy_flags(command: argparse.ArgumentParser, policy_help: str) -> Any:
    """The flags that choose one policy of a run (see ``chosen_policy`` in
    :mod:`mofql.experiments.train`), as a mutually exclusive group."""
    group = command.add_mutually_exclusive_group()
    group.add_argument("--policy", type=_positive_int, default=None, help=policy_help)
    group.add_argument("--angle", type=_real, default=None,
                       help="the policy for this trade-off, in degrees (0 to 90)")  # fmt: skip
    group.add_argument("--weights", default=None,
                       help="the policy for these objective weights, W1,W2,...")  # fmt: skip
    return group


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mofql",
        description="Multi-objective fuzzy Q-learning for continuous state and action spaces.",
    )
    parser.add_argument("--version", action="version", version=f"mofql {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.add_parser("examples", help="print the paper's worked examples as mofql computes them")

    train = sub.add_parser(
        "train",
        help="train MOFQL (the reach-avoid game, or any --env) and write a result folder",
        description="Train MOFQL on the paper's reach-avoid game (the paper's "
        "hyper-parameters) or on any Gymnasium / MO-Gymnasium environment given by --env "
        "(the front preset), and write config, history, front, model, summary and plots.",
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
    train.add_argument("--seed", type=_positive_int, default=None, help="the run's seed (0)")
    train.add_argument(
        "--eval-every",
        type=_positive_int,
        default=None,
        help="epochs between HV measurements (50; 0: at the end only)",
    )
    train.add_argument(
        "--env", default=None, help="a Gymnasium / MO-Gymnasium id (default: the reach-avoid game)"
    )
    train.add_argument(
        "--partition",
        default=None,
        help="per observation dimension, ';'-separated: N, LOW:HIGH:N or crisp (one item: all)",
    )
    train.add_argument(
        "--actions", default=None, help="K evenly spaced values, or a list V1,V2,... (Box actions)"
    )
    train.add_argument(
        "--ref",
        default=None,
        help="hypervolume reference point, e.g. --ref=-200,-200 (default: the lowest return)",
    )
    train.add_argument(
        "--from",
        dest="from_record",
        default=None,
        metavar="CONFIG",
        help="repeat the run a config.json (or its folder) records; other flags change it",
    )
    train.add_argument("--out", default=None, help="result folder (default runs/<date>-seed<S>)")
    train.add_argument("--force", action="store_true", help="write into a non-empty folder")
    train.add_argument("--no-plots", action="store_true", help="do not draw the PNG figures")
    train.add_argument("--quiet", action="store_true", help="no progress bar")

    sweep = sub.add_parser(
        "sweep",
        help="run a grid of configurations x seeds (resumable), locally or on Dask",
        description="Run every configuration of a sweep file times its seeds, each into its "
        "own folder under OUT/runs, with a summary table OUT/summary.csv. Running the same "
        "command again finishes only what is missing.",
    )
    sweep.add_argument("config", help="the sweep file (TOML), e.g. configs/smoke.toml")
    sweep.add_argument("--out", required=True, help="the sweep folder")
    sweep.add_argument(
        "--workers", type=_positive_int, default=None, help="local processes (default: all cores)"
    )
    sweep.add_argument("--scheduler", default=None, help="a Dask scheduler, tcp://HOST:PORT")
    sweep.add_argument(
        "--scheduler-timeout",
        type=_real,
        default=10.0,
        metavar="SECONDS",
        help="how long to keep trying to reach the scheduler (default 10)",
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")

    report = sub.add_parser(
        "report", help="turn a sweep folder into report.md with the paper's tables and figures"
    )
    report.add_argument("sweep", help="a folder written by 'mofql sweep' or 'mofql archive'")
    report.add_argument(
        "--out", default=None, help="where report.md and figures/ go (default: the sweep folder)"
    )

    archive = sub.add_parser(
        "archive",
        help="copy a sweep's results without per-epoch histories and most models (resumable)",
        description="Write the results of a sweep folder into a compact folder that "
        "'mofql report' reads and that a copy of resumes the sweep: per finished run its "
        "config, result, front and evaluated history rows, and only the models the report's "
        "figures draw. Archiving again into the same folder merges.",
    )
    archive.add_argument("sweep", help="a folder written by 'mofql sweep'")
    archive.add_argument("--out", required=True, help="the archive folder (new, or an archive)")

    evaluate = sub.add_parser(
        "evaluate", help="reload a run's model, replay its policies, print front and HV"
    )
    evaluate.add_argument("run", help="a folder written by 'mofql train'")
    chosen = _policy_flags(evaluate, "evaluate only the K-th extracted policy")
    chosen.add_argument(
        "--sweep-angles", type=_positive_int, default=None, metavar="N",
        help="evaluate N evenly spaced trade-offs (0 to 90 degrees) and plot them by the front",
    )  # fmt: skip
    rules = sub.add_parser(
        "rules",
        help="print a learned policy as its table of IF-THEN rules",
        description="Print one policy of a trained run as a rule table: each rule's IF part "
        "in words, its action, whether training visited it, and the Q-vectors of that action.",
    )
    export = sub.add_parser(
        "export",
        help="write a learned policy as json, a standalone python module or FLL (fuzzylite)",
    )
    plot_policy = sub.add_parser(
        "plot-policy",
        help="draw a learned policy's control surface (and, for the game, its field)",
    )
    for command in (rules, export, plot_policy):
        command.add_argument("run", help="a folder written by 'mofql train'")
        _policy_flags(command, "the K-th extracted policy (default 0)")
    rules.add_argument("--format", default="markdown", help="markdown (default) or csv")
    rules.add_argument("--visited", action="store_true", help="only rules training visited")
    rules.add_argument(
        "--where", action="append", default=[], metavar="INPUT=TERM",
        help="only rules whose INPUT is TERM (repeatable)",
    )  # fmt: skip
    from mofql.export import FORMATS

    export.add_argument("--format", required=True, help="one of: " + ", ".join(FORMATS))
    export.add_argument("--out", default=None, help="the file to write (default: stdout)")
    plot_policy.add_argument("--x", default=None, help="the input across (default the first)")
    plot_policy.add_argument("--y", default=None, help="the input up (default the second)")
    plot_policy.add_argument(
        "--at", action="append", default=[], metavar="INPUT=VALUE",
        help="the value of an input not drawn (default its middle centre; repeatable)",
    )  # fmt: skip
    plot_policy.add_argument("--out", default=None, help="the PNG (default RUN/policy-K.png)")
    for command in (train, sweep, report, archive, evaluate, rules, export, plot_policy):
        command.set_defaults(subparser=command)
    return parser


def _train_arguments(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    """The arguments of ``train_run`` the flags give (with ``--from``: the recorded run's,
    changed by the flags given), and the preset's name."""
    from mofql.experiments.train import read_run_record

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
            "eval_every": 50,
        }
    if args.seed is not None:
        run["seed"] = args.seed
    if args.eval_every is not None:
        run["eval_every"] = args.eval_every
    if args.partition is not None or args.actions is not None:
        from mofql.envs import ReachAvoidEnv
        from mofql.experiments.specs import parse_actions, parse_partition

        probe = run["env"] or ReachAvoidEnv()
        if args.partition is not None:
            run["partitions"] = parse_partition(args.partition, probe.observation_space)
        if args.actions is not None:
            run["actions"] = parse_actions(args.actions, probe.action_space)
    if args.ref is not None:
        try:
            run["ref"] = [float(v) for v in args.ref.split(",")]
        except ValueError:
            raise ValueError(
                f"--ref must be numbers separated by commas, got {args.ref!r}"
            ) from None
    return run, preset


#: The library's words for what to give, and the flags that give it (in this order).
# The arguments of the spaces' refusals, as mofql train takes them.
_FLAG_WORDS = (
    ("(partitions=...)", "(--partition LOW:HIGH:N, e.g. 0:200:5 for 5 triangles on [0, 200])"),
    ("infinite bound: give the action set explicitly",
     "infinite bound: give --actions as values, e.g. --actions 0,25,50,75,100"),
    ("give the action set explicitly (actions=...)", "give --actions"),
    ("give partitions=...", "give --partition"),
)  # fmt: skip


def train_message(error: Exception | str) -> str:
    """A library error as ``mofql train`` says it: naming the flags instead of the arguments.

    A refused config value (:class:`~mofql.options.OptionError`) names its field first: the
    field's flag follows it where it is not the field's own name (``K_max (--kmax)``)."""
    message = str(error)
    field = getattr(error, "field", None)
    if isinstance(error, OptionError) and field in FLAG_OF:
        if FLAG_OF[error.field] == "--" + error.field.replace("_", "-"):
            return message
        if message.startswith(error.field):
            head, tail = error.field, message[len(error.field) :]
            return f"{head} ({FLAG_OF[error.field]}){tail}"
        return f"{message} ({FLAG_OF[error.field]})"
    for words, flag in _FLAG_WORDS:
        message = message.replace(words, flag)
    return message


def run_train(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.experiments.train import train_run

    try:
        run, preset = _train_arguments(args)
        out = args.out or f"runs/{time.strftime('%Y%m%d-%H%M%S')}-seed{run['seed']}"
        summary = train_run(
            out,
            progress=not args.quiet,
            plots=not args.no_plots,
            force=args.force,
            preset=preset,
            **run,
        )
    except ValueError as exc:
        parser.error(train_message(exc))
    ref_text = ", ".join(f"{v:g}" for v in summary["reference_point"])
    print(f"wrote {out} (preset {preset}, readout {summary['readout']})")
    print(
        f"hypervolume {summary['hypervolume']:.6g} (reference ({ref_text})), "
        f"{summary['policies_on_front']}/{summary['policies']} policies on the front"
    )
    print(
        f"{summary['env_steps']:,} env steps in {summary['training_seconds']:.1f} s "
        f"({summary['steps_per_second']:,.0f} steps/s; the first epoch, "
        f"{summary['first_epoch_seconds']:.1f} s, includes loading or compiling the kernels)"
    )
    plots = summary.get("plots")
    if isinstance(plots, str):
        print(f"plots {plots}")
    return 0


def run_sweep_command(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.experiments.sweep import run_sweep

    try:
        counts = run_sweep(
            args.config,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            scheduler_timeout=args.scheduler_timeout,
            progress=not args.quiet,
        )
    except ValueError as exc:  # SweepError, or an unreadable file in the sweep folder
        parser.error(str(exc))
    print(
        f"{counts['runs']} runs: {counts['already_done']} were done, {counts['done']} done now, "
        f"{counts['failed']} failed; summary in {args.out}/summary.csv"
    )
    return 1 if counts["failed"] else 0


def run_report(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.experiments.report import make_report

    try:
        path = make_report(args.sweep, args.out)
    except ValueError as exc:
        parser.error(str(exc))
    print(f"wrote {path} and {path.parent / 'figures'}/")
    return 0


def run_archive(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.experiments.archive import archive_sweep

    try:
        counts = archive_sweep(args.sweep, args.out)
    except ValueError as exc:
        parser.error(str(exc))
    print(
        f"{args.out}: {counts['archived'] + counts['kept']} of {counts['runs']} runs "
        f"({counts['archived']} from {args.sweep}, {counts['kept']} kept), "
        f"{counts['models']} models for the figures"
    )
    if counts["missing_models"]:
        print(f"note: {counts['missing_models']} figure runs have no model in either folder")
    return 0


def run_evaluate(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.experiments.train import evaluate_run

    try:
        if args.sweep_angles is not None and args.sweep_angles < 2:
            raise ValueError(f"--sweep-angles needs N >= 2, got {args.sweep_angles}")
        choice = None
        if args.policy is not None or args.angle is not None or args.weights is not None:
            choice = {"policy": args.policy, "angle": args.angle, "weights": args.weights}
        result = evaluate_run(args.run, choice=choice, sweep_angles=args.sweep_angles)
    except ValueError as exc:
        parser.error(str(exc))
    returns = result["returns"]
    header = "  ".join(f"return_{k:<6}" for k in range(returns.shape[1]))
    # As wide as the longest label (a tracked policy's names its target return).
    width = max([12, *(len(label) for label in result["labels"])])
    print(f"policy  {'direction':{width}s}  {header}  on front")
    for i, (label, ret, on) in enumerate(
        zip(result["labels"], returns, result["on_front"], strict=True)
    ):
        values = "  ".join(f"{v:12.6f}" for v in ret)
        print(f"{i:6d}  {label:{width}s}  {values}  {'yes' if on else 'no'}")
    ref = ", ".join(f"{v:g}" for v in result["reference_point"])
    print(f"hypervolume {result['hypervolume']:.6g} (reference ({ref}))")
    if result["interrupted"]:
        print(f"note: the run was interrupted after {result['epochs']} epochs")
    recorded = result["recorded_hypervolume"]
    if result["readout_of_run"] and recorded is not None and recorded != result["hypervolume"]:
        print(f"note: the run recorded {recorded:.6g}")
    if result.get("plot"):
        print(f"plot {result['plot']}")
    return 0


#: What ``rules`` and ``export`` say of a run whose front was read out by tracking.
TRACKING_NOTE = (
    "a policy of the angle extraction: this run's front.csv was read out by tracking, whose "
    "policies follow a return vector and are no rule table"
)


def _chosen_controller(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    """The run's agent, the policy the flags choose, and its controller."""
    from pathlib import Path

    from mofql.agents import MOFQL
    from mofql.controllers import Controller
    from mofql.experiments.train import chosen_policy

    folder = Path(args.run)
    if not (folder / "model.json").is_file():
        raise ValueError(f"{folder} is not a run folder of 'mofql train' (no model.json)")
    agent = MOFQL.load(folder / "model")
    policy = chosen_policy(agent, args.policy, args.angle, args.weights)
    return agent, policy, Controller.from_policy(policy, agent.env)


def run_rules(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.controllers import format_rule_table, rule_table

    try:
        if args.format not in ("markdown", "csv"):
            raise ValueError(f"--format must be markdown or csv, got {args.format!r}")
        where = {}
        for item in args.where:
            name, sep, term = item.partition("=")
            if not sep or not name or not term:
                raise ValueError(f"--where takes INPUT=TERM, got {item!r}")
            where[name.strip()] = term.strip()
        agent, _, controller = _chosen_controller(args)
        rows = rule_table(agent, controller, visited_only=args.visited, where=where)
    except ValueError as exc:
        parser.error(str(exc))
    if args.format == "markdown":
        print(f"Policy {controller.label}: {len(rows)} of {controller.rule_base.n_rules} rules")
        if agent.readout() == "tracking":
            print(f"({TRACKING_NOTE})")
        print()
    print(format_rule_table(rows, args.format), end="")
    return 0


def run_export(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.export import FORMATS, export

    try:
        if args.format not in FORMATS:
            raise ValueError(f"--format must be one of {', '.join(FORMATS)}, got {args.format!r}")
        agent, _, controller = _chosen_controller(args)
        text = export(controller, args.format, args.out)
    except ValueError as exc:
        parser.error(str(exc))
    if agent.readout() == "tracking":
        print(f"note: {TRACKING_NOTE}", file=sys.stderr)
    if args.out is None:
        print(text, end="")
    else:
        print(f"wrote {args.out} (policy {controller.label}, {args.format})")
    return 0


def run_plot_policy(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from pathlib import Path

    try:
        agent, policy, controller = _chosen_controller(args)
        names: tuple[str, ...] = controller.input_names

        def index(name: str, flag: str) -> int:
            if name not in names:
                raise ValueError(f"{flag}: no input {name!r}; the inputs are {', '.join(names)}")
            return names.index(name)

        if len(names) < 2:
            raise ValueError("a control surface needs two inputs; this controller has one")
        x_input = 0 if args.x is None else index(args.x, "--x")
        y_input = (1 if x_input != 1 else 0) if args.y is None else index(args.y, "--y")
        if x_input == y_input:
            raise ValueError("--x and --y must be different inputs")
        fixed = {}
        for item in args.at:
            name, sep, value = item.partition("=")
            if not sep:
                raise ValueError(f"--at takes INPUT=VALUE, got {item!r}")
            try:
                number = float(value)
            except ValueError:
                raise ValueError(f"--at {item!r}: the value must be a number") from None
            fixed[index(name.strip(), "--at")] = number
        if args.angle is not None:
            label = f"angle{args.angle:g}"
        elif args.weights is not None:
            label = "weights" + args.weights.replace(",", "_")
        else:
            label = str(0 if args.policy is None else args.policy)
        out = Path(args.out) if args.out else Path(args.run) / f"policy-{label}.png"
        from mofql import plots

        plots.plot_policy(controller, out, x_input=x_input, y_input=y_input, fixed=fixed,
                          policy=policy, env=agent.env)  # fmt: skip
    except ValueError as exc:
        parser.error(str(exc))
    print(f"wrote {out}")
    return 0


COMMANDS = {
    "plot-policy": run_plot_policy,
    "rules": run_rules,
    "export": run_export,
    "train": run_train,
    "evaluate": run_evaluate,
    "sweep": run_sweep_command,
    "report": run_report,
    "archive": run_archive,
}


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _plain_warnings() -> None:
    """Print warnings without colour codes (Gymnasium colours its own) where stderr is not a
    terminal: a log file should not hold escape sequences."""
    if getattr(warnings.formatwarning, "_mofql_plain", False):
        return
    original = warnings.formatwarning

    def plain(message: Warning | str, *args: Any, **kwargs: Any) -> str:
        return _ANSI.sub("", original(message, *args, **kwargs))

    plain._mofql_plain = True  # type: ignore[attr-defined]
    warnings.formatwarning = plain


def describe_os_error(exc: OSError) -> str:
    """An OSError in a few words: the file and the cause (no errno numbers)."""
    cause = exc.strerror or str(exc) or type(exc).__name__
    if exc.filename is not None:
        return f"{exc.filename}: {cause}"
    return cause


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command. Exit status: 0 done, 1 a fault of the environment (an OSError: a
    read-only or full disk, a missing permission) or failed sweep runs, 2 bad input, 130 / 143
    interrupted by SIGINT / SIGTERM; every failure is one line on stderr."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not sys.stderr.isatty():
        _plain_warnings()
    # MO-Gymnasium's own spaces cast their float64 bounds to float32 and say so at every make:
    # nothing a user of mofql can act on.
    warnings.filterwarnings(
        "ignore", message=".*precision lowered by casting", category=UserWarning
    )
    if args.command in (None, "examples"):
        return run_examples()
    command = args.subparser
    try:
        with terminate_as_interrupt():
            return COMMANDS[args.command](args, command)
    except KeyboardInterrupt as exc:
        print(f"{command.prog}: {interrupted_message(exc)}", file=sys.stderr)
        return exit_status(exc)
    except BrokenPipeError:
        # The reader went away (``mofql rules RUN | head``): stop quietly, as a filter does.
        # Python would try again to flush stdout at exit and complain: point it at devnull.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + 13  # SIGPIPE
    except OSError as exc:
        print(f"{command.prog}: error: {describe_os_error(exc)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
