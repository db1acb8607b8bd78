"""Readable controllers: rule tables, a policy for any trade-off, and exports that other code
evaluates to the same outputs as mofql's controller."""

from __future__ import annotations

import csv
import inspect
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from command_line import run_mofql
from fuzzylite_engines import FUZZYLITE, fuzzylite_outputs, one_at_a_time
from mofql import MOFQL, MOFQLConfig, ReachAvoidEnv
from mofql.agents.policy import FuzzyPolicy
from mofql.controllers import Controller, format_rule_table, rule_table, visited_rules
from mofql.export import export, load_controller, to_fll, to_python
from mofql.fuzzy import CrispPartition, RuleBase, TriangularPartition
from mofql.fuzzy import kernels as fuzzy_kernels


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    """``python -m mofql ARGS``: the real command, in a process of its own."""
    return subprocess.run([sys.executable, "-m", "mofql", *args], capture_output=True, text=True)


def random_inputs(rule_base: RuleBase, n: int, seed: int = 0) -> np.ndarray:
    """Inputs over and beyond every partition (the shoulders and past them), with some exactly
    on the centres."""
    rng = np.random.default_rng(seed)
    columns = []
    for part in rule_base.partitions:
        c = np.asarray(part.centres)
        span = c[-1] - c[0]
        x = rng.uniform(c[0] - 0.3 * span, c[-1] + 0.3 * span, n)
        x[: n // 10] = rng.choice(c, n // 10)
        columns.append(x)
    return np.stack(columns, axis=1)


def dense_output(policy: FuzzyPolicy, x: np.ndarray) -> np.ndarray:
    """(2) written out: every rule's firing strength as the product of its terms' memberships
    (each computed from the centres by the triangle's formula), times its action."""
    rb = policy.rule_grid()
    out = np.zeros(policy.action_values.shape[1])
    for rule in range(rb.n_rules):
        phi = 1.0
        for part, j, v in zip(rb.partitions, rb.mf_indices(rule), x, strict=True):
            c = np.asarray(part.centres)
            left = c[j - 1] if j > 0 else -np.inf
            right = c[j + 1] if j + 1 < len(c) else np.inf
            if v <= c[j]:
                phi *= 1.0 if j == 0 else max(0.0, (v - left) / (c[j] - left))
            else:
                phi *= 1.0 if j + 1 == len(c) else max(0.0, (right - v) / (right - c[j]))
        out += phi * policy.action_values[policy.rule_actions[rule]]
    return out


def test_the_policy_is_the_takagi_sugeno_output_of_its_rules(game_agent: MOFQL) -> None:
    for policy in game_agent.global_policies()[::3]:
        controller = Controller.from_policy(policy, game_agent.env)
        assert isinstance(controller, FuzzyPolicy) and controller.label == policy.label
        for x in random_inputs(policy.rule_base, 200):
            np.testing.assert_array_equal(controller.output(x), policy.output(x))
            np.testing.assert_allclose(policy.output(x), dense_output(policy, x), atol=1e-12)
            phi = policy.firing(x)
            assert phi.shape == (policy.rule_base.n_rules,) and phi.sum() == pytest.approx(1.0)


def test_a_crisp_input_outside_its_states_is_refused(tmp_path: Path) -> None:
    rb = RuleBase([CrispPartition(3), TriangularPartition.from_range(0.0, 1.0, 3)])
    policy = FuzzyPolicy(rb, np.arange(9) % 2, np.array([[-1.0], [1.0]]), False)
    module = tmp_path / "crisp.py"
    export(policy, "python", module)
    sys.path.insert(0, str(tmp_path))
    try:
        exported = __import__("crisp")
    finally:
        sys.path.remove(str(tmp_path))
    for bad in ([3.0, 0.5], [1.5, 0.5], [-1.0, 0.5]):
        with pytest.raises(ValueError, match=r"x\[0\] is a discrete input: it must be an integer"):
            policy.output(bad)
        with pytest.raises(ValueError, match=r"x\[0\] must be an integer state in \[0, 2\]"):
            exported.output(bad)
    assert exported.output([2.0, 0.5]) == policy.output([2.0, 0.5])


def test_names_come_from_the_environment_or_are_generic() -> None:
    game = ReachAvoidEnv()
    agent = MOFQL(game, MOFQLConfig(epochs=1))
    c = Controller.from_policy(agent.global_policies()[0], game)
    assert c.input_names == ("angle_to_pit", "angle_to_target", "distance_to_target")
    assert c.term_names[1] == ("behind_right", "right", "ahead", "left", "behind_left")
    assert c.output_names == ("steering",)
    assert c.antecedent(0) == (
        "angle_to_pit is behind_right and angle_to_target is behind_right and "
        "distance_to_target is very_near"
    )
    rb = RuleBase([TriangularPartition.from_range(0, 1, 4), CrispPartition(3)])
    plain = Controller.from_policy(
        FuzzyPolicy(rb, np.zeros(12, dtype=np.int64), np.array([[0.0], [1.0]]), False), None
    )
    assert plain.input_names == ("x0", "x1") and plain.term_names[1] == ("S0", "S1", "S2")
    assert plain.antecedent(11) == "x0 is T3 and x1 is S2"


def test_the_rule_table_lists_every_rule_once_with_the_policys_action(game_agent: MOFQL) -> None:
    policy = game_agent.global_policies()[3]
    controller = Controller.from_policy(policy, game_agent.env)
    rows = rule_table(game_agent, controller)
    assert [r["rule"] for r in rows] == list(range(125))
    for r in rows:
        a = int(policy.rule_actions[r["rule"]])
        assert r["action"] == a
        assert r["then"] == f"steering = {policy.action_values[a, 0]:.6g}"
        np.testing.assert_array_equal(r["q_vectors"], game_agent.q_set(r["rule"], a))
    visited = visited_rules(game_agent)
    assert 0 < visited.sum() < 125  # 30 epochs visit some rules, not all
    only = rule_table(game_agent, controller, visited_only=True)
    assert [r["rule"] for r in only] == list(np.flatnonzero(visited))
    ahead = rule_table(game_agent, controller, where={"angle_to_target": "ahead"})
    assert len(ahead) == 25 and all("angle_to_target is ahead" in r["if"] for r in ahead)
    with pytest.raises(ValueError, match="no input 'speed'"):
        rule_table(game_agent, controller, where={"speed": "fast"})
    with pytest.raises(ValueError, match="has no term 'sideways'"):
        rule_table(game_agent, controller, where={"angle_to_target": "sideways"})
    table = list(csv.DictReader(io.StringIO(format_rule_table(rows, "csv"))))
    assert len(table) == 125 and table[0]["if"] == rows[0]["if"]


def test_a_policy_for_any_trade_off(game_agent: MOFQL) -> None:
    angles, _, _ = game_agent.extraction_directions()
    for k, (angle, extracted) in enumerate(zip(angles, game_agent.global_policies(), strict=True)):
        np.testing.assert_array_equal(game_agent.policy(angle=angle).rule_actions,
                                      extracted.rule_actions)  # fmt: skip
        np.testing.assert_array_equal(game_agent.policy(k).rule_actions, extracted.rule_actions)
        w = [math.cos(angle), math.sin(angle)]
        np.testing.assert_array_equal(game_agent.policy(weights=w).rule_actions,
                                      extracted.rule_actions)  # fmt: skip
    for bad in ({}, {"index": 0, "angle": 0.1}):
        with pytest.raises(ValueError, match="exactly one"):
            game_agent.policy(**bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="policy index must be in"):
        game_agent.policy(10)
    with pytest.raises(ValueError, match="non-negative"):
        game_agent.policy(weights=[-1, 1])
    with pytest.raises(ValueError, match="non-negative"):
        game_agent.policy(weights=[1, 1, 1])


def test_json_round_trip(game_agent: MOFQL, tmp_path: Path) -> None:
    controller = Controller.from_policy(game_agent.global_policies()[5], game_agent.env)
    path = tmp_path / "c.json"
    export(controller, "json", path)
    back = load_controller(path)
    assert back.to_dict() == controller.to_dict()
    for x in random_inputs(controller.rule_base, 300):
        assert back.output(x)[0] == controller.output(x)[0]
    data = json.loads(path.read_text())
    data["rules"].pop()
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="1 of the 125 rules are missing"):
        load_controller(path)
    path.write_text(json.dumps({"format": "something else"}))
    with pytest.raises(ValueError, match="not a mofql controller"):
        load_controller(path)
    path.write_text(json.dumps({**controller.to_dict(), "format_version": 99}))
    with pytest.raises(ValueError, match="controller format version 99; this mofql reads"):
        load_controller(path)


def run_module(module: Path, inputs: np.ndarray) -> np.ndarray:
    """Evaluate an exported module in a fresh interpreter that has never imported mofql."""
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); "
        f"import {module.stem} as c; assert 'mofql' not in sys.modules; "
        "xs = json.load(sys.stdin); print(json.dumps([list(c.output(x)) for x in xs]))"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(module.parent)],
                          input=json.dumps(inputs.tolist()), capture_output=True,
                          text=True)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return np.array(json.loads(proc.stdout))


def test_the_python_module_runs_alone_and_agrees(game_agent: MOFQL, tmp_path: Path) -> None:
    controller = Controller.from_policy(game_agent.global_policies()[7], game_agent.env)
    module = tmp_path / "policy7.py"
    export(controller, "python", module)
    xs = random_inputs(controller.rule_base, 3000, seed=1)
    expected = np.array([controller.output(x) for x in xs])
    # The module runs mofql's own firing and output code, so it agrees to the last bit.
    np.testing.assert_array_equal(run_module(module, xs), expected)
    text = module.read_text()
    for kernel in (fuzzy_kernels.fire, fuzzy_kernels.blend, fuzzy_kernels.vote):
        body = inspect.getsource(kernel.py_func).split(":\n", 1)[1]
        assert body in text


def test_a_vote_controller_exports_as_python_and_json_but_not_fll(tmp_path: Path) -> None:
    rb = RuleBase([CrispPartition(4), TriangularPartition.from_range(0.0, 1.0, 3)])
    rng = np.random.default_rng(3)
    policy = FuzzyPolicy(rb, rng.integers(0, 3, rb.n_rules), np.array([[0.0], [1.0], [2.0]]),
                         True)  # fmt: skip
    controller = Controller.from_policy(policy, None)
    xs = np.c_[rng.integers(0, 4, 500), rng.uniform(-0.5, 1.5, 500)]
    for x in xs:
        assert controller.output(x)[0] == policy.output(x)[0]
    module = tmp_path / "vote.py"
    export(controller, "python", module)
    np.testing.assert_array_equal(run_module(module, xs)[:, 0], [policy.output(x)[0] for x in xs])
    assert load_controller(Path(export(controller, "json", tmp_path / "v.json") and
                                tmp_path / "v.json")).discrete  # fmt: skip
    with pytest.raises(ValueError, match="cannot be written in FLL"):
        to_fll(controller)


def test_fll_evaluates_the_same_in_pyfuzzylite(game_agent: MOFQL) -> None:
    fl = pytest.importorskip("fuzzylite")
    for k in (0, 9):
        controller = Controller.from_policy(game_agent.global_policies()[k], game_agent.env)
        engine = fl.FllImporter().from_string(to_fll(controller))
        inputs = [engine.input_variable(n) for n in controller.input_names]
        out = engine.output_variable("steering")
        xs = random_inputs(controller.rule_base, 1000, seed=k)  # 2000 in all
        expected = np.array([controller.output(x)[0] for x in xs])
        # pyfuzzylite takes a whole array per input (its vectorised engine) ...
        for variable, column in zip(inputs, np.asarray(xs, dtype=float).T, strict=True):
            variable.value = column
        engine.process()
        np.testing.assert_allclose(np.asarray(out.value).reshape(-1), expected, rtol=0, atol=1e-9)
        # ... and one value at a time, as a controller in a loop would feed it.
        one_by_one = one_at_a_time(engine, controller.input_names, xs[:40])
        for value, want in zip(one_by_one, expected[:40], strict=True):
            assert value == pytest.approx(want, abs=1e-9)


def test_fll_of_a_crisp_input(tmp_path: Path) -> None:
    fl = pytest.importorskip("fuzzylite")
    rb = RuleBase([CrispPartition(3), TriangularPartition([0.0, 0.25, 1.0])])
    rng = np.random.default_rng(5)
    policy = FuzzyPolicy(rb, rng.integers(0, 2, rb.n_rules), np.array([[-1.5], [2.0]]), False)
    controller = Controller.from_policy(policy, None)
    engine = fl.FllImporter().from_string(to_fll(controller))
    for s in range(3):
        for v in rng.uniform(-0.5, 1.5, 50):
            engine.input_variable("x0").value = float(s)
            engine.input_variable("x1").value = float(v)
            engine.process()
            value = float(np.asarray(engine.output_variable("u").value).reshape(-1)[0])
            assert value == pytest.approx(policy.output([s, v])[0], abs=1e-9)


def test_python_text_names_the_inputs(game_agent: MOFQL) -> None:
    text = to_python(Controller.from_policy(game_agent.global_policies()[0], game_agent.env))
    assert "angle_to_pit, angle_to_target, distance_to_target" in text
    assert "import mofql" not in text


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--policy", "10"], "policy index must be in [0, 9]"),
        (["--angle", "95"], "--angle must lie in [0, 90]"),
        (["--weights", "1,x"], "--weights must be numbers"),
        (["--weights", "1,1,1"], "non-negative"),
        (["--format", "xml"], "--format must be markdown or csv"),
        (["--where", "distance"], "--where takes INPUT=TERM"),
    ],
)
def test_bad_rules_arguments_are_one_line(game_run: Path, args: list[str], says: str) -> None:
    proc = run_mofql("rules", str(game_run), *args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], proc.stderr


def test_rules_and_export_commands(game_run: Path, tmp_path: Path) -> None:
    # Through the module entry point once; the other checks in this process.
    proc = run_cli("rules", str(game_run), "--angle", "45", "--visited")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("Policy 45.00 deg: ") and "| rule | if | then |" in proc.stdout
    done = run_mofql("export", str(game_run), "--policy", "2", "--format", "json",
                     "--out", str(tmp_path / "p.json"))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert load_controller(tmp_path / "p.json").label == "10.00 deg"  # 0 to 45 in 5s
    done = run_mofql("export", str(game_run), "--format", "xml")
    assert done.returncode == 2
    assert "--format must be one of json, python, fll, fis, fcl" in done.stderr
    done = run_mofql("rules", str(tmp_path))
    assert done.returncode == 2 and "not a run folder" in done.stderr


def test_the_control_surface_is_the_controllers_output(game_agent: MOFQL) -> None:
    from mofql.controllers import control_surface

    controller = Controller.from_policy(game_agent.global_policies()[4], game_agent.env)
    xs, ys, z = control_surface(controller, 1, 2, fixed={0: 0.7}, n=9)
    assert z.shape == (9, 9) and xs[0] == -math.pi and ys[-1] == pytest.approx(50 * math.sqrt(2))
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            assert z[j, i] == controller.output([0.7, x, y])[0]
    with pytest.raises(ValueError, match="two different inputs"):
        control_surface(controller, 1, 1)


def test_plot_policy_draws_the_surface_and_the_field(game_run: Path, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "p.png"
    proc = run_mofql("plot-policy", str(game_run), "--angle", "20", "--x", "angle_to_target",
                   "--y", "distance_to_target", "--at", "angle_to_pit=0.5",
                   "--out", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    proc = run_mofql("plot-policy", str(game_run), "--policy", "3")
    assert proc.returncode == 0 and (game_run / "policy-3.png").is_file()
    for args, says in ((["--x", "speed"], "--x: no input 'speed'"),
                       (["--x", "angle_to_pit", "--y", "angle_to_pit"], "must be different"),
                       (["--at", "angle_to_pit=left"], "the value must be a number"),
                       (["--at", "speed=1"], "--at: no input 'speed'"),
                       (["--at", "speed"], "--at takes INPUT=VALUE")):  # fmt: skip
        proc = run_mofql("plot-policy", str(game_run), *args, "--out", str(tmp_path / "x.png"))
        assert proc.returncode == 2 and says in proc.stderr.strip(), proc.stderr


def test_evaluate_one_trade_off_or_a_sweep_of_them(game_run: Path, game_agent: MOFQL) -> None:
    from mofql.experiments.finished import evaluate_run

    ref = json.loads((game_run / "summary.json").read_text())["reference_point"]
    whole = game_agent.evaluate(ref=ref)
    one = evaluate_run(game_run, choice={"policy": 4, "angle": None, "weights": None})
    np.testing.assert_array_equal(one["returns"], whole.returns[4:5])
    angle = math.degrees(game_agent.extraction_directions()[0][4])
    same = evaluate_run(game_run, choice={"policy": None, "angle": angle, "weights": None})
    np.testing.assert_array_equal(same["returns"], whole.returns[4:5])
    swept = evaluate_run(game_run, sweep_angles=7)
    assert len(swept["returns"]) == 7 and swept["labels"][-1] == "90.00 deg"
    last = game_agent.policy(angle=math.pi / 2)
    from mofql.agents.policy import evaluate_policies

    np.testing.assert_array_equal(
        swept["returns"][-1], evaluate_policies(game_agent.env, [last], 0.8, ref=ref).returns[0]
    )
    proc = run_mofql("evaluate", str(game_run), "--sweep-angles", "5")
    assert proc.returncode == 0, proc.stderr
    assert "plot " in proc.stdout and "note: the run recorded" not in proc.stdout
    for n in ("1", "1000000000"):  # one trade-off is no sweep; a billion would run for days
        proc = run_mofql("evaluate", str(game_run), "--sweep-angles", n)
        assert proc.returncode == 2 and "--sweep-angles takes N from 2 to 10,000" in proc.stderr
    proc = run_mofql("evaluate", str(game_run), "--angle", "-1")
    assert proc.returncode == 2 and "--angle must lie in [0, 90]" in proc.stderr


@pytest.mark.parametrize("fmt", ["fis", "fcl"])
def test_fis_and_fcl_read_back_exactly(game_agent: MOFQL, fmt: str) -> None:
    from mofql.export import read_fcl, read_fis, to_fcl, to_fis

    write, read = (to_fis, read_fis) if fmt == "fis" else (to_fcl, read_fcl)
    rb = RuleBase([CrispPartition(3), TriangularPartition([0.0, 0.25, 1.0])])
    crisp = Controller.from_policy(
        FuzzyPolicy(rb, np.arange(9) % 2, np.array([[-1.5], [2.0]]), False), None
    )
    for controller in (
        Controller.from_policy(game_agent.global_policies()[6], game_agent.env),
        crisp,
    ):
        back = read(write(controller))
        expected = {**controller.to_dict(), "label": ""}
        assert back.to_dict() == expected
    vote = FuzzyPolicy(rb, np.zeros(9, np.int64), np.array([[0.0], [1.0]]), True)
    with pytest.raises(ValueError, match="cannot be written in"):
        write(Controller.from_policy(vote, None))


@pytest.mark.skipif(FUZZYLITE is None, reason="fuzzylite's command line is not installed "
                    "(apt-get install fuzzylite)")  # fmt: skip
@pytest.mark.parametrize("fmt", ["fll", "fis", "fcl"])
def test_fuzzylite_evaluates_every_format_the_same(
    game_agent: MOFQL, tmp_path: Path, fmt: str
) -> None:
    controller = Controller.from_policy(game_agent.global_policies()[2], game_agent.env)
    text = export(controller, fmt)
    if fmt == "fcl":
        # fuzzylite 6 takes ACCU in DEFUZZIFY, not in the RULEBLOCK where IEC 61131-7 puts it;
        # with singletons and COGS it does not use it.
        text = text.replace("    ACCU : BSUM;\n", "")
    path = tmp_path / f"c.{fmt}"
    path.write_text(text)
    xs = random_inputs(controller.rule_base, 2000, seed=11)
    got = fuzzylite_outputs(path, fmt, xs, tmp_path)[:, 0]
    expected = np.array([controller.output(x)[0] for x in xs])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)


def test_a_grid_world_policy_reads_and_exports_as_a_vote(tmp_path: Path) -> None:
    pytest.importorskip("mo_gymnasium")
    out = tmp_path / "dst"
    proc = run_mofql("train", "--env", "deep-sea-treasure-concave-v0", "--steps", "2000",
                   "--no-plots", "--quiet", "--out", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = run_mofql("rules", str(out), "--format", "csv")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(io.StringIO(proc.stdout)))
    assert len(rows) == 144 and rows[13]["if"] == "x0 is S1 and x1 is S1"
    assert {r["then"].split()[0] for r in rows} == {"action"}
    proc = run_mofql("rules", str(out))
    assert "read out by tracking" in proc.stdout  # says which policies it shows
    module = tmp_path / "dst_policy.py"
    proc = run_mofql("export", str(out), "--format", "python", "--out", str(module))
    assert proc.returncode == 0 and "read out by tracking" in proc.stderr
    agent = MOFQL.load(out / "model")
    policy = agent.policy(0)
    cells = np.array([[r, c] for r in range(12) for c in range(12)], dtype=float)
    np.testing.assert_array_equal(run_module(module, cells)[:, 0],
                                  [policy.output(x)[0] for x in cells])  # fmt: skip
    proc = run_mofql("export", str(out), "--format", "fis")
    assert proc.returncode == 2 and "vote cannot be written in fis" in proc.stderr
