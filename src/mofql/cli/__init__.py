"""The ``mofql`` command line: a thin layer over the functions a Python user calls.

One module per group of commands, each adding its subcommands to the parser and naming the
function that runs each: :mod:`~mofql.cli.train` (``train``), :mod:`~mofql.cli.sweeps`
(``sweep``, ``report``, ``archive``), :mod:`~mofql.cli.runs` (``evaluate``, ``rules``,
``export``, ``plot-policy``) and :mod:`~mofql.cli.examples`. This module parses, dispatches and
turns what can go wrong into one line and an exit status.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from mofql._version import __version__
from mofql.cli import runs, sweeps, train
from mofql.cli._args import Parser
from mofql.cli.examples import run_examples
from mofql.cli.train import CONFIG_FLAGS, FLAG_OF, train_message
from mofql.signals import exit_status, interrupted_message, terminate_as_interrupt

__all__ = ["CONFIG_FLAGS", "FLAG_OF", "build_parser", "describe_os_error", "main", "train_message"]

#: The command groups, in the order of ``mofql --help``.
_GROUPS = (train, sweeps, runs)
COMMANDS: dict[str, Callable[[argparse.Namespace, argparse.ArgumentParser], int]] = {
    name: run for group in _GROUPS for name, run in group.COMMANDS.items()
}


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="mofql",
        description="Multi-objective fuzzy Q-learning for continuous state and action spaces.",
    )
    parser.add_argument("--version", action="version", version=f"mofql {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.add_parser("examples", help="print the paper's worked examples as mofql computes them")
    for group in _GROUPS:
        for command in group.add_commands(sub):
            command.set_defaults(subparser=command)
    return parser


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def plain_warnings() -> None:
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
        plain_warnings()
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
