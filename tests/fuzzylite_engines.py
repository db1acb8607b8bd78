"""FLL, FIS and FCL files evaluated by fuzzylite: its C++ command line (where installed) and
pyfuzzylite's engine fed one input vector at a time, as a controller in a loop would feed it."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

FUZZYLITE = shutil.which("fuzzylite")


def fuzzylite_outputs(path: Path, fmt: str, inputs: np.ndarray, tmp_path: Path) -> np.ndarray:
    """fuzzylite's own command line (C++, version 6) evaluates the engine in ``path``."""
    assert FUZZYLITE is not None
    data, out = tmp_path / "inputs.fld", tmp_path / "outputs.fld"
    np.savetxt(data, inputs, fmt="%.17g")
    proc = subprocess.run([FUZZYLITE, "-i", str(path), "-if", fmt, "-o", str(out), "-of", "fld",
                           "-d", str(data), "-decimals", "17", "-dheader", "false",
                           "-dinputs", "false"], capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 0 and "error" not in proc.stdout + proc.stderr, proc.stdout
    return np.loadtxt(out).reshape(len(inputs), -1)


def one_at_a_time(engine: Any, input_names: Sequence[str], xs: Any) -> np.ndarray:
    """A pyfuzzylite engine's first output at each row of ``xs``, one row per ``process()``."""
    inputs = [engine.input_variable(name) for name in input_names]
    out = engine.output_variables[0]
    got = []
    for x in xs:
        for variable, value in zip(inputs, x, strict=True):
            variable.value = float(value)
        engine.process()
        got.append(float(np.asarray(out.value, dtype=float).reshape(-1)[0]))
    return np.array(got)
