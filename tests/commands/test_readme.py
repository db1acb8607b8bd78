"""The README stays true: its test command is CI's, and its examples print what it shows."""

from __future__ import annotations

import doctest
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
CI = ROOT / ".ci" / "run"

pytestmark = pytest.mark.skipif(
    not (README.exists() and CI.exists()), reason="needs a source checkout"
)


def test_ci_runs_the_readme_test_command() -> None:
    ci_lines = [line for line in CI.read_text().splitlines() if line.startswith("python3 -m venv")]
    assert len(ci_lines) == 1
    quick_start = README.read_text().split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", quick_start, flags=re.S)
    commands = [line for block in blocks for line in block.splitlines() if line.strip()]
    assert ci_lines[0] in commands
    assert len(commands) == 2, "the quick start is exactly two commands"


def test_readme_examples_are_doctests_that_pass(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every example of the README is a doctest: it runs and prints what the README shows."""
    monkeypatch.chdir(tmp_path)  # the examples write files (agent.save)
    text = README.read_text()
    assert "```python" not in text, "examples are written as doctests (```pycon)"
    assert len(re.findall(r"```pycon\n", text)) >= 3
    result = doctest.testfile(
        str(README), module_relative=False, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False
    )
    assert result.attempted >= 20
    assert result.failed == 0
