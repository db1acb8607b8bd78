"""Every hand-made mutant of tools/mutants.py still applies: its original text occurs exactly
once in its file. A mutant whose text no longer matches would be reported as "not applied"
only when someone runs the (slow) mutation tool, and the rule it guards would go unchecked."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import mutants  # noqa: E402


@pytest.mark.parametrize("k", range(len(mutants.MUTANTS)))
def test_each_mutant_applies_once(k: int) -> None:
    path, original, mutated, what, _ = mutants.MUTANTS[k]
    text = (ROOT / "src" / "mofql" / path).read_text()
    assert text.count(original) == 1, f"mutant {k} ({what}) matches {text.count(original)} times"
    assert mutated != original
