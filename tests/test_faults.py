"""Faults and interruptions, injected into the real command line in subprocesses.

Every fault must end in one line on stderr (no traceback), the documented exit status
(2: bad input; 1: a fault of the environment, such as a read-only disk; 130 / 143: SIGINT /
SIGTERM), nothing lost on disk, and a rerun of the same command that finishes the work.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from mofql._io import write_json

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args: str, **kwargs: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mofql", *args], capture_output=True, text=True, **kwargs
    )  # type: ignore[call-overload, no-any-return]


def one_line(stderr: str) -> str:
    """The single line a fault prints (asserting there is one, and no traceback)."""
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


def test_result_files_get_the_umask_mode(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        path = write_json(tmp_path / "a.json", {"x": 1})
        assert stat.S_IMODE(path.stat().st_mode) == 0o644
        os.umask(0o077)
        path = write_json(tmp_path / "b.json", {"x": 1})
        assert stat.S_IMODE(path.stat().st_mode) == 0o600
    finally:
        os.umask(old)
