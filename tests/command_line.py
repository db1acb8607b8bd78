"""``mofql ARGS`` run by :func:`mofql.cli.main` in the test's own process, and the one-line
rule every refusal and fault follows.

For checks of what a command prints and the status it returns where nothing needs a process of
its own: bad arguments, reading or exporting a finished run. A new interpreter costs each such
check a second of starting up and loading the kernels. Faults (signals, a full disk, a damaged
file) and anything that must see the interpreter's real exit still run ``python -m mofql`` in a
subprocess (tests/commands/test_faults.py), as does one check per command that the module entry
point gives the same status.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass

from mofql.cli import main


@dataclass(frozen=True)
class Finished:
    """What a command left: its exit status and everything it wrote (the fields of
    :class:`subprocess.CompletedProcess` the tests read)."""

    returncode: int
    stdout: str
    stderr: str


def run_mofql(*args: str) -> Finished:
    """Run ``mofql *args`` in this process and return its status and output."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(list(args))
        except SystemExit as exc:  # argparse's exits: --help (0) and bad arguments (2)
            status = exc.code if isinstance(exc.code, int) else 1
    return Finished(status, out.getvalue(), err.getvalue())


def one_line(stderr: str) -> str:
    """The single line a refusal or a fault prints (asserting there is one, and no traceback)."""
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]
