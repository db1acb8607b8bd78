"""``mofql evaluate``, ``rules``, ``export`` and ``plot-policy``: reading a trained run."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from mofql.cli._args import path, positive_int, real, reference_point
from mofql.options import ArgumentNeededError


def policy_flags(command: argparse.ArgumentParser, policy_help: str) -> Any:
    """The flags that choose one policy of a run (see ``chosen_policy`` in
    :mod:`mofql.experiments.train`), as a mutually exclusive group."""
    group = command.add_mutually_exclusive_group()
    group.add_argument("--policy", type=positive_int, default=None, help=policy_help)
    group.add_argument("--angle", type=real, default=None,
                       help="the policy for this trade-off, in degrees (0 to 90)")  # fmt: skip
    group.add_argument("--weights", default=None,
                       help="the policy for these objective weights, W1,W2,...")  # fmt: skip
    return group


def add_commands(sub: Any) -> list[argparse.ArgumentParser]:
    """Add ``evaluate``, ``rules``, ``export`` and ``plot-policy``; return their parsers."""
    evaluate = sub.add_parser(
        "evaluate", help="reload a run's model, replay its policies, print front and HV"
    )
    evaluate.add_argument("run", help="a folder written by 'mofql train'")
    evaluate.add_argument(
        "--ref",
        default=None,
        help="hypervolume reference point, e.g. --ref=-200,-200 (default: the run's, else the "
        "lowest possible return)",
    )
    chosen = policy_flags(evaluate, "evaluate only the K-th extracted policy")
    chosen.add_argument(
        "--sweep-angles", type=positive_int, default=None, metavar="N",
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
        policy_flags(command, "the K-th extracted policy (default 0)")
    rules.add_argument("--format", default="markdown", help="markdown (default) or csv")
    rules.add_argument("--visited", action="store_true", help="only rules training visited")
    rules.add_argument(
        "--where", action="append", default=[], metavar="INPUT=TERM",
        help="only rules whose INPUT is TERM (repeatable)",
    )  # fmt: skip
    from mofql.export import FORMATS

    export.add_argument("--format", required=True, help="one of: " + ", ".join(FORMATS))
    export.add_argument(
        "--out", type=path, default=None, help="the file to write (default: stdout)"
    )
    plot_policy.add_argument("--x", default=None, help="the input across (default the first)")
    plot_policy.add_argument("--y", default=None, help="the input up (default the second)")
    plot_policy.add_argument(
        "--at", action="append", default=[], metavar="INPUT=VALUE",
        help="the value of an input not drawn (default its middle centre; repeatable)",
    )  # fmt: skip
    plot_policy.add_argument(
        "--out", type=path, default=None, help="the PNG (default RUN/policy-K.png)"
    )
    return [evaluate, rules, export, plot_policy]


def run_evaluate(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.experiments.finished import evaluate_run

    try:
        choice = None
        if args.policy is not None or args.angle is not None or args.weights is not None:
            choice = {"policy": args.policy, "angle": args.angle, "weights": args.weights}
        ref = None if args.ref is None else reference_point(args.ref)
        result = evaluate_run(args.run, choice=choice, sweep_angles=args.sweep_angles, ref=ref)
    except ArgumentNeededError as exc:
        parser.error(exc.said_with("--ref") if exc.field == "ref" else str(exc))
    except ValueError as exc:
        parser.error(str(exc))
    returns = result["returns"]
    header = "  ".join(f"return_{k:<6}" for k in range(returns.shape[1]))
    # As wide as the longest label (a tracked policy's names its target return).
    width = max([12, *(len(label) for label in result["labels"])])
    print(f"policy  {'direction':{width}s}  {header}  on front")
    for i, (label, ret, on, same) in enumerate(
        zip(result["labels"], returns, result["on_front"], result["same_as"], strict=True)
    ):
        values = "  ".join(f"{v:12.6f}" for v in ret)
        # A policy whose return an earlier one has: named, so the front's points are read once.
        shared = f" (the return of {same})" if same != i else ""
        print(f"{i:6d}  {label:{width}s}  {values}  {'yes' if on else 'no'}{shared}")
    ref_text = ", ".join(f"{v:g}" for v in result["reference_point"])
    print(f"hypervolume {result['hypervolume']:.6g} (reference ({ref_text}))")
    if result["checkpoint_epochs"] is not None:
        epochs = result["checkpoint_epochs"]
        print(f"note: the run stopped before writing its results: this is its checkpoint after "
              f"{epochs} epochs (`mofql train --resume` continues it)")  # fmt: skip
    elif not result["summary"] and args.ref is None:
        print("note: the folder has no summary.json (the run did not finish writing its "
              "results): the reference point is the default one")  # fmt: skip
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
    from mofql.experiments.finished import chosen_policy

    folder = Path(args.run)
    if not (folder / "model.json").is_file():
        raise ValueError(f"{folder} is not a run folder of 'mofql train' (no model.json)")
    agent = MOFQL.load(folder)
    policy = chosen_policy(agent, args.policy, args.angle, args.weights)
    return agent, policy, policy.named(agent.env)


def run_rules(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from mofql.controllers import format_rule_table, rule_table
    from mofql.fuzzy.placed import PlacedRules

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
        rb = controller.rule_base
        listed = (
            f"{rb.placed} rules placed" if isinstance(rb, PlacedRules) else f"{rb.n_rules} rules"
        )
        print(f"Policy {controller.label}: {len(rows)} of {listed}")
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
    "evaluate": run_evaluate,
    "rules": run_rules,
    "export": run_export,
    "plot-policy": run_plot_policy,
}
