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


#: The pages whose examples are doctests: the README and every docs page with a ``pycon`` block.
DOC_PAGES = [README, *sorted((ROOT / "docs").rglob("*.md"))]


def _doctest_pages() -> list[Path]:
    return [page for page in DOC_PAGES if "```pycon\n" in page.read_text()]


def test_readme_is_one_screen_of_plain_text() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= 150
    assert "```pycon\n" in text, "the README shows the API in a doctest"


def test_examples_are_doctests_that_pass(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every example of the README and the docs is a doctest: it runs and prints what the page
    shows."""
    monkeypatch.chdir(tmp_path)  # the examples write files (agent.save)
    pages = _doctest_pages()
    assert len(pages) >= 4
    attempted = 0
    for page in pages:
        text = page.read_text()
        assert "```python" not in text, f"{page.name}: examples are written as doctests (```pycon)"
        result = doctest.testfile(
            str(page), module_relative=False, optionflags=doctest.NORMALIZE_WHITESPACE,
            verbose=False,
        )  # fmt: skip
        assert result.failed == 0, page
        attempted += result.attempted
    assert attempted >= 30


def test_the_api_reference_renders_every_public_name() -> None:
    import mofql

    pages = "".join(page.read_text() for page in (ROOT / "docs" / "api").glob("*.md"))
    rendered = set(re.findall(r"^::: mofql\.(\w+)$", pages, flags=re.M))
    public = set(mofql.__all__) - {"__version__"}
    assert public - rendered == set(), "public names missing from docs/api"
    assert rendered - public == set(), "docs/api renders names mofql does not export"


def test_the_docstrings_examples_are_doctests_that_pass() -> None:
    """The examples of the docstrings (which the API reference renders) run and print what
    they show."""
    import importlib
    import pkgutil

    import mofql

    attempted = 0
    for info in pkgutil.walk_packages(mofql.__path__, "mofql."):
        if info.name.endswith(".__main__"):  # runs the command line when imported
            continue
        module = importlib.import_module(info.name)
        source = Path(module.__file__ or "").read_text() if module.__file__ else ""
        if ">>>" not in source:
            continue
        result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert result.failed == 0, info.name
        attempted += result.attempted
    assert attempted >= 10
