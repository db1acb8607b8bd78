"""The command line: the examples job and its error handling."""

from __future__ import annotations

import subprocess
import sys

import pytest

from mofql.cli import main


def test_examples_print_the_papers_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    assert "V*(s1) = [[2.9, 15.4], [14.3, 11.9], [13.4, 13.7]]" in out
    assert "G*_l = [[10, 1], [9, 7], [8, 8]]" in out
    assert "[[3, 5], [6, 6], [8, 4], [5, 8], [8, 9], [10, 7]]" in out
    assert "0.25273" in out


def test_no_command_runs_the_default_job(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 0
    assert "Table 1" in capsys.readouterr().out


def test_bad_arguments_exit_2_with_one_line() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "mofql", "--no-such-flag"], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "error" in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = subprocess.run(
        [sys.executable, "-m", "mofql", "nonsense"], capture_output=True, text=True
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
