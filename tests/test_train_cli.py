"""``mofql train`` and ``mofql evaluate`` end to end, and their bad-argument exits."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mofql.cli import main


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mofql", *args], capture_output=True, text=True)


def test_train_writes_every_file_and_evaluate_reproduces(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code = main(["train", "--epochs", "3", "--H", "3", "--kmax", "6", "--eval-every", "2",
                 "--seed", "5", "--out", str(out), "--quiet"])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "hypervolume" in printed and "steps/s" in printed
    for name in ("config.json", "history.csv", "front.csv", "model.npz", "model.json",
                 "summary.json", "front.png", "trajectories.png", "convergence.png"):  # fmt: skip
        assert (out / name).is_file(), name
    config = json.loads((out / "config.json").read_text())
    assert config["config"]["H"] == 3 and config["config"]["K_max"] == 6 and config["seed"] == 5
    with open(out / "history.csv") as fh:
        history = list(csv.DictReader(fh))
    assert [int(r["epoch"]) for r in history] == [0, 1, 2]
    assert history[0]["hypervolume"] == "" and float(history[1]["hypervolume"]) > 0
    with open(out / "front.csv") as fh:
        front = list(csv.DictReader(fh))
    assert len(front) == 10 and {r["on_front"] for r in front} <= {"True", "False"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env_steps"] == sum(int(r["steps"]) for r in history)
    assert summary["reference_point"] == pytest.approx([-2.5, -2.5])
    assert summary["hypervolume"] == pytest.approx(float(history[2]["hypervolume"]))
    # evaluate reloads the model and replays the same front.
    assert main(["evaluate", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"hypervolume {summary['hypervolume']:.6g}" in text
    assert "note:" not in text
    returns = np.array([[float(r["return_0"]), float(r["return_1"])] for r in front])
    assert np.isfinite(returns).all()


def test_train_refuses_a_non_empty_folder(tmp_path: Path) -> None:
    (tmp_path / "old.txt").write_text("keep me")
    proc = run_cli("train", "--epochs", "1", "--out", str(tmp_path), "--quiet")
    assert proc.returncode == 2 and "not empty" in proc.stderr
    assert (tmp_path / "old.txt").read_text() == "keep me"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--gamma", "2"], "gamma must lie in"),
        (["--tau", "-1"], "tau"),
        (["--H", "0"], "H must be >= 1"),
        (["--kmax", "0"], "K_max"),
        (["--epochs", "x"], "expected an integer"),
        (["--selector", "best"], "selector must be one of"),
        (["--pairing", "odd"], "pairing"),
        (["--seed", "-3"], "seed"),
        (["--bogus"], "unrecognized arguments"),
    ],
)
def test_train_bad_arguments_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    proc = run_cli("train", *args, "--out", str(tmp_path / "x"), "--quiet")
    assert proc.returncode == 2
    assert message in proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "x").exists()


def test_evaluate_bad_folder_exit_2(tmp_path: Path) -> None:
    proc = run_cli("evaluate", str(tmp_path / "missing"))
    assert proc.returncode == 2 and "does not exist" in proc.stderr
    assert "Traceback" not in proc.stderr
