"""The baseline benchmark script runs end to end (tiny budgets) and prints its tables."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("mo_gymnasium")

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def test_baseline_benchmark_prints_a_table_per_environment(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_baselines

    envs = list(bench_baselines.ENVS)
    argv = ["bench_baselines.py", "--epochs", "2", "--seeds", "1", "--envs", ",".join(envs)]
    monkeypatch.setattr(sys, "argv", [*argv, "--plots", str(tmp_path / "plots")])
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
    # Seed 0's fronts, one figure per environment.
    for env_id in envs:
        assert (tmp_path / "plots" / f"{env_id}.png").stat().st_size > 0


def test_plot_fronts_overlays_sets_and_rejects_mixed_dimensions(tmp_path: Path) -> None:
    from mofql.plots import plot_fronts

    two = {"a": [[0.0, 1.0], [1.0, 0.0], [0.2, 0.2]], "b": [[0.5, 0.5]]}
    assert plot_fronts(two, tmp_path / "two.png", title="t").stat().st_size > 0
    three = {"a": [[0.0, 1.0, 2.0], [1.0, 0.0, 0.0]], "empty": [[0.0, 0.0, 0.0]][:0]}
    with pytest.raises(ValueError, match="same n >= 2"):
        plot_fronts(three, tmp_path / "x.png")
    three["empty"] = [[0.0, 0.0, 0.0]]
    assert plot_fronts(three, tmp_path / "three.png").stat().st_size > 0
    with pytest.raises(ValueError, match="same n >= 2"):
        plot_fronts({"a": [[0.0, 1.0]], "b": [[0.0, 1.0, 2.0]]}, tmp_path / "y.png")
    with pytest.raises(ValueError, match="no sets"):
        plot_fronts({}, tmp_path / "z.png")


def test_baseline_benchmark_rejects_an_unknown_environment(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_baselines

    monkeypatch.setattr(sys, "argv", ["bench_baselines.py", "--envs", "no-such-env-v0"])
    with pytest.raises(SystemExit):
        bench_baselines.main()
    assert "unknown env(s) no-such-env-v0" in capsys.readouterr().err


def test_step_benchmark_phase_split_covers_every_phase(monkeypatch: pytest.MonkeyPatch) -> None:
    # The replay behind the phase split, on a short trajectory: every phase is timed and the
    # update paths' shares add up to one.
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_step

    agent = bench_step.game_agent(H=3, K_max=5)
    agent.learn(2)
    split, shares = bench_step.phase_split(agent, 40, 1)
    assert list(split) == [
        "env (Python)", "firing", "selection", "G*/Q*", "update's front", "prune",
    ]  # fmt: skip
    assert all(value >= 0.0 for value in split.values())
    assert set(shares) == {"cluster edges", "grouped pruning", "full merge"}
    assert sum(shares.values()) == pytest.approx(1.0)
