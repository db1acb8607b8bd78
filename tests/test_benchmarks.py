"""The baseline benchmark script runs end to end (tiny budgets) and prints its tables."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("mo_gymnasium")

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def test_baseline_benchmark_prints_a_table_per_environment(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_baselines

    envs = list(bench_baselines.ENVS)
    monkeypatch.setattr(
        sys,
        "argv",
        ["bench_baselines.py", "--epochs", "2", "--seeds", "1", "--envs", ",".join(envs)],
    )
    bench_baselines.main()
    out = capsys.readouterr().out
    for env_id in envs:
        assert f"### {env_id} (" in out
    # Every table has a MOFQL row and a weighted-sum row; the known fronts get their own row,
    # deterministic ones a policy-tracking row, and a number in the off-the-hull column.
    assert out.count("| MOFQL, angle extraction | 0 |") == len(envs)
    assert out.count("| weighted-sum FQL (") == len(envs)
    assert out.count("| true front |") == 2
    assert out.count("| MOFQL, policy tracking | 0 |") == 2
    assert "scored by the mean reward per step" in out


def test_baseline_benchmark_rejects_an_unknown_environment(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_baselines

    monkeypatch.setattr(sys, "argv", ["bench_baselines.py", "--envs", "no-such-env-v0"])
    with pytest.raises(SystemExit):
        bench_baselines.main()
    assert "unknown env(s) no-such-env-v0" in capsys.readouterr().err
