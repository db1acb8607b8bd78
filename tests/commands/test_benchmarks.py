"""The baseline benchmark script runs end to end (tiny budgets) and prints its tables."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mo_gymnasium")

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


#: Environments whose table is checked in the slow suite only: on a cold cache
#: mo-mountaincar-v0's table took about 30 s, half of it compiling kernels no other default
#: test needs (docs/performance.md, "Against the targets of issue #20"); the checks are the
#: same for every env.
SLOW_TABLES = ("mo-mountaincar-v0",)


def _bench_envs() -> list[object]:
    sys.path.insert(0, str(BENCHMARKS))
    try:
        import bench_baselines
    finally:
        sys.path.remove(str(BENCHMARKS))
    return [
        pytest.param(env_id, marks=pytest.mark.slow) if env_id in SLOW_TABLES else env_id
        for env_id in bench_baselines.ENVS
    ]


# One test per environment (each compiles its own kernels, so the suite's processes share them
# out evenly).
@pytest.mark.parametrize("env_id", _bench_envs())
def test_baseline_benchmark_prints_a_table_per_environment(
    env_id: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
) -> None:  # fmt: skip
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_baselines

    gammas = bench_baselines.ENVS[env_id]["gammas"]
    tables = len(gammas)
    out_dir = tmp_path / "out"
    argv = ["bench_baselines.py", "--scale", "0.001", "--seeds", "1", "--envs", env_id,
            "--out", str(out_dir)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    bench_baselines.main()
    out = capsys.readouterr().out
    assert out.count(f"### {env_id} (") == tables
    dst = env_id.startswith("deep-sea")
    # Every table has both presets and the weighted sums; PQL needs --peer.
    methods = ("MOFQL paper", "MOFQL front", "weighted-sum FQL (10 weights)",
               "weighted-sum FQL, constant alpha (10 weights)")  # fmt: skip
    for method in methods:
        # A seed row and a summary row, and the presets a discovery row per DST table.
        extra = tables if dst and method.startswith("MOFQL") else 0
        assert out.count(f"| {method} | ") == 2 * tables + extra
    assert "PQL" not in out
    assert out.count("True points found at each checkpoint") == (tables if dst else 0)
    assert ("scored by the mean reward per step" in out) == (env_id == "water-reservoir-v0")
    rows = json.loads((out_dir / "results.json").read_text())
    assert len(rows) == 4 * tables
    assert {r["method"] for r in rows} == set(methods)
    assert {r["env"] for r in rows} == {env_id}
    if dst:
        assert all(r["HV ratio"] is not None and r["true points"] is not None for r in rows)
        assert all(r["env steps"] == 200 for r in rows)  # 200,000 steps scaled
    name = bench_baselines.file_name(env_id)
    for gamma in gammas:
        assert (out_dir / f"{name}-gamma{gamma:g}.png").stat().st_size > 0
        if dst:
            assert (out_dir / f"discovery-{name}-gamma{gamma:g}.png").stat().st_size > 0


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


def test_baseline_benchmark_runs_a_subset_of_methods(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_baselines

    argv = ["bench_baselines.py", "--scale", "0.001", "--seeds", "2", "--envs",
            "deep-sea-treasure-v0", "--gammas", "0.99", "--methods", "fql-constant"]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    bench_baselines.main()
    out = capsys.readouterr().out
    assert "MOFQL" not in out.split("### ")[1].split("| method | gamma | seeds")[0]
    assert out.count("| weighted-sum FQL, constant alpha (10 weights) | 0.99 | 1 |") == 1
    assert "(10 weights) | 0.99 | 1 | " in out and "| 200 |" in out  # the step budget, scaled
    monkeypatch.setattr(sys, "argv", ["bench_baselines.py", "--methods", "best"])
    with pytest.raises(SystemExit):
        bench_baselines.main()
    assert "--methods: choose from paper, front, fql, fql-constant, pql" in capsys.readouterr().err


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


def test_the_suite_benchmark_prints_a_table_per_env_and_says_what_could_not_run(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_suite

    out = tmp_path / "suite.json"
    envs = "deep-sea-treasure-concave-v0,four-room-v0"
    argv = ["bench_suite.py", "--envs", envs, "--seeds", "1", "--scale", "0.001", "--out", str(out)]
    monkeypatch.setattr(sys, "argv", argv)
    bench_suite.main()
    text = capsys.readouterr().out
    assert "### deep-sea-treasure-concave-v0 (gamma 0.99, reference (-1.24, -100.01): the " \
        "lowest possible return less 0.01 of the reward range; fixed start, deterministic, " \
        "10 known points)" in text  # fmt: skip
    assert "### four-room-v0 (gamma 0.99" in text
    rows = {(r["env"], r["method"]): r for r in json.loads(out.read_text())}
    assert set(rows) == {(e, m) for e in envs.split(",") for m in bench_suite.METHODS}
    dst = rows["deep-sea-treasure-concave-v0", "MOFQL defaults"]
    assert dst["failed"] == 0 and len(dst["hv"]) == 1 and dst["reached"][0] >= 1
    # A crisp table's values stay within the possible returns (the own TD error's bound).
    assert dst["value_check"][0]["outside"] == 0 and not dst["value_check"][0]["diverged"]
    # PQL needs its own venv; weighted-sum FQL's dense table cannot hold four-room, so the same
    # crisp states are learned in a dict: each says so.
    assert (
        rows["four-room-v0", "PQL (MORL-Baselines)"]["note"] == "RuntimeError: not run: no --peer"
    )
    fql = rows["four-room-v0", "weighted-sum FQL"]
    assert fql["failed"] == 0 and fql["note"] == "tabular: FQL's dense table does not fit"
    assert len(fql["hv"]) == 1
    assert rows["four-room-v0", "MOFQL defaults"]["failed"] == 0
    # The summary: one line per env, the HV as a ratio of the known front's where there is one.
    bench_suite.summary([out])
    lines = capsys.readouterr().out.splitlines()
    dst = next(line for line in lines if line.startswith("| deep-sea-treasure-concave-v0"))
    from mofql import hypervolume
    from mofql.envs import make_env

    truth = make_env("deep-sea-treasure-concave-v0").unwrapped.pareto_front(gamma=0.99)
    true_hv = hypervolume(np.asarray(truth, dtype=float), np.array([-1.24, -100.01]))
    ratio = 100 * rows["deep-sea-treasure-concave-v0", "MOFQL defaults"]["hv"][0] / true_hv
    assert dst.startswith(f"| deep-sea-treasure-concave-v0 (gamma 0.99) | 1 | {ratio:.1f} %, all ")
    assert "failed: RuntimeError: not run: no --peer" in dst
    assert any(line.startswith("| four-room-v0 (gamma 0.99) | 1 | ") for line in lines)


def test_a_budget_set_for_the_suite_is_the_one_run_and_scaled_as_the_defaults_are(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_suite

    # --set steps=N replaces the preset's budget (it once collided with it), and --scale
    # multiplies it as it does the default one.
    for scale, steps in ((1.0, 300), (0.5, 150)):
        run = bench_suite.run_mofql("deep-sea-treasure-concave-v0", {}, 0.99, 0, scale, 1,
                                    {"steps": 300})  # fmt: skip
        assert run["steps"] == steps


def test_the_suite_benchmark_names_an_env_it_cannot_make_in_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_suite

    def missing(env_id: str, **kwargs: object) -> None:
        raise ValueError(f"environment {env_id!r} needs a package that is not installed")

    monkeypatch.setattr(bench_suite, "make_env", missing)
    assert bench_suite.suite_row("mo-lunar-lander-v3", 1, 0.001, None, 1.0) == []
    assert "not run: ValueError: environment 'mo-lunar-lander-v3' needs a package" in (
        capsys.readouterr().out
    )
    monkeypatch.setattr(sys, "argv", ["bench_suite.py", "--envs", "no-such-env-v0"])
    with pytest.raises(SystemExit):
        bench_suite.main()
    assert "unknown row(s) no-such-env-v0" in capsys.readouterr().err


def test_the_suites_tabular_weighted_sum_learns_each_weights_best_choice(
    monkeypatch: pytest.MonkeyPatch,
) -> None:

    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_suite

    from toy_envs import ChoiceEnv

    monkeypatch.setattr(bench_suite, "make_env", lambda env_id, **kwargs: ChoiceEnv())
    weights = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]])
    config = bench_suite.ws_config(0.9, 3000, len(weights))
    run = bench_suite.run_tabular("choice", {}, config, 0, weights, 1, 0.0)
    # One decision: each weight's best action ((1, 0), (0, 1), and for equal weights the
    # extremes' 0.5 beats (0.4, 0.4)'s 0.4).
    assert run["returns"][:2].tolist() == [[1.0, 0.0], [0.0, 1.0]]
    assert run["returns"][2].tolist() in ([1.0, 0.0], [0.0, 1.0])
    assert run["steps"] == 3 * 1000


def test_the_suite_benchmark_runs_mofql_alone_with_a_changed_option(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import bench_suite

    for bad in ("pairing", "no_such_field=1"):
        monkeypatch.setattr(sys, "argv", ["bench_suite.py", "--set", bad])
        with pytest.raises(SystemExit):
            bench_suite.main()
        assert "--set takes FIELD=VALUE with a field of MOFQLConfig" in capsys.readouterr().err
    out = tmp_path / "suite.json"
    argv = ["bench_suite.py", "--envs", "deep-sea-treasure-concave-v0", "--seeds", "1",
            "--scale", "0.001", "--mofql-only", "--set", "K_max=5", "--set", "ref_margin=0.02",
            "--out", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    bench_suite.main()
    (row,) = json.loads(out.read_text())
    assert row["method"] == "MOFQL, K_max=5, ref_margin=0.02" and row["failed"] == 0
    assert "| MOFQL, K_max=5, ref_margin=0.02 | 1 (0) |" in capsys.readouterr().out
