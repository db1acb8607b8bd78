"""Every hand-made mutant of tools/mutants.py still applies: its scope (a function or class
found by name in the syntax tree) exists, its original text occurs exactly once there (as
written, or, for a one-line mutant, with whitespace ignored, so that a reformat does not retire
it), and the mutated file still parses. A mutant whose text no longer
matches would be reported as "not applied" only when someone runs the (slow) mutation tool, and
the rule it guards would go unchecked."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
import mutants  # noqa: E402


@pytest.mark.parametrize("k", range(len(mutants.MUTANTS)))
def test_each_mutant_applies_once(k: int) -> None:
    path, scope, original, mutated, what, _ = mutants.MUTANTS[k]
    text = (ROOT / "src" / "mofql" / path).read_text()
    changed, matches = mutants.mutated_text(text, scope, original, mutated)
    where = f"{path}:{scope}" if scope else path
    assert matches != -1, f"mutant {k} ({what}): no {scope} in {path}"
    assert changed is not None, f"mutant {k} ({what}) matches {matches} times in {where}"
    assert changed != text
    ast.parse(changed)  # a mutant is a wrong rule, not a syntax error


def test_a_reflowed_line_still_takes_its_mutant() -> None:
    # A formatter splits a long condition over lines inside its brackets: the one-line mutant
    # still finds it, and the file it makes still parses (its indentation left alone).
    text = (
        "def f(a, b, c):\n"
        "    fast = (\n        a\n        and b\n        and c\n    )\n"
        "    return fast\n"
    )
    changed, matches = mutants.mutated_text(
        text, "f", "    fast = (a and b and c)", "    fast = (a and c)"
    )
    assert matches == 1 and changed is not None
    assert "fast = (a and c)" in changed
    ast.parse(changed)
    # Several lines must match as written: their indentation is what they say.
    assert mutants.mutated_text(text, "f", "a\nand b", "a")[0] is None


def test_a_mutant_is_anchored_by_its_function() -> None:
    # The same line in two functions: the scope says which one the mutant changes, the
    # functions may move, and a scope that is gone is reported as such.
    text = "def f(x):\n    return x + 1\n\n\nclass C:\n    def g(self, x):\n        return x + 1\n"
    changed, matches = mutants.mutated_text(text, "C.g", "return x + 1", "return x - 1")
    assert matches == 1 and changed is not None
    assert "    return x + 1\n" in changed and "        return x - 1\n" in changed
    assert changed.count("\n") == text.count("\n")
    assert mutants.mutated_text(text, "", "return x + 1", "return x")[1] == 2
    assert mutants.mutated_text(text, "C.h", "return x + 1", "return x") == (None, -1)
