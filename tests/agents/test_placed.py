"""Rules placed where the agent goes (mofql.fuzzy.placed): the bounded firing, placing only
while learning, the defaults by observation size, learning, saving and the command line."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gymnasium import spaces

from command_line import run_mofql
from fuzzylite_engines import FUZZYLITE, fuzzylite_outputs, one_at_a_time
from mofql import MOFQL
from mofql.agents.controller import FuzzyPolicy
from mofql.agents.presets import preset_config
from mofql.agents.spaces import PLACED_BEYOND, agent_rule_base
from mofql.controllers import Controller
from mofql.experiments.specs import parse_partition
from mofql.export import load_controller, to_fcl, to_fis, to_fll
from mofql.fuzzy import RuleBase, TriangularPartition
from mofql.fuzzy.placed import Placed, PlacedRules, fire_placed
from mofql.fuzzy.rulebases import rule_base_from_dict
from mofql.pareto import hypervolume, nondominated_mask
from toy_envs import TwoGoals


def _placing_fire(rules: PlacedRules, x: Any) -> tuple[np.ndarray, np.ndarray]:
    index = np.zeros(rules.fired, dtype=np.int64)
    strength = np.zeros(rules.fired)
    with rules.placing():
        m = fire_placed(rules.grid, np.asarray(x, dtype=np.float64), index, strength)
    return index[:m], strength[:m]


def test_the_firing_is_bounded_normalised_and_nearest_first_on_a_10d_space() -> None:
    rng = np.random.default_rng(0)
    low, high = -np.ones(10), np.arange(1.0, 11.0)
    rules = PlacedRules(low, high, radius=0.3, fired=5, max_rules=40)
    for _ in range(600):
        x = low + rng.random(10) * (high - low)
        index, strength = _placing_fire(rules, x)
        assert 1 <= len(index) <= 5
        assert abs(strength.sum() - 1.0) < 1e-12 and np.all(np.diff(strength) <= 0)
        # The fired rules are the nearest, in range units, ties to the lower rule number.
        u = (x - low) / (high - low)
        d2 = ((rules.grid.centres[: rules.placed] - u) ** 2).mean(axis=1)
        nearest = np.lexsort((np.arange(rules.placed), d2))[: len(index)]
        np.testing.assert_array_equal(index, nearest)
        # Gaussian memberships of width radius, relative to one another.
        np.testing.assert_allclose(
            strength / strength[0], np.exp(-(d2[index] - d2[index[0]]) / (2 * 0.3**2)), rtol=1e-12
        )
    assert rules.placed == 40  # random states of ten dimensions fill the pool; it stops there


def test_a_rule_is_placed_only_beyond_the_radius_and_only_while_placing() -> None:
    rules = PlacedRules([0.0, 0.0], [10.0, 10.0], radius=0.1, fired=3, max_rules=50)
    assert rules.placed == 1 and np.allclose(rules.centres, [[5.0, 5.0]])
    index, strength = rules.fire([9.0, 9.0])  # reading: no rule placed
    assert rules.placed == 1 and index.tolist() == [0] and strength.tolist() == [1.0]
    _placing_fire(rules, [5.5, 5.5])  # RMS distance 0.05 in range units: within the radius
    assert rules.placed == 1
    index, strength = _placing_fire(rules, [9.0, 9.0])  # 0.4 away: a rule of its own
    assert rules.placed == 2 and np.allclose(rules.centres[1], [9.0, 9.0])
    np.testing.assert_array_equal(rules.centre(1), rules.centres[1])
    assert index.tolist() == [1, 0] and strength[0] > 0.99
    np.testing.assert_array_equal(rules.fire([9.0, 9.0])[0], [1, 0])


@pytest.mark.parametrize("fired", [1, 2, 3])
def test_rules_at_equal_distances_fire_in_rule_order(fired: int) -> None:
    centres = [[0.5, 0.5], [0.75, 0.5], [0.25, 0.5], [0.5, 0.25]]  # distances exact in binary
    rules = PlacedRules([0, 0], [1, 1], radius=0.5, fired=fired, centres=centres)
    index, _ = rules.fire([0.5, 0.375])  # rules 0 and 3 nearest, then 1 and 2, each pair tied
    assert index.tolist() == [0, 3, 1][:fired]
    index, _ = rules.fire([0.5, 0.5])
    assert index.tolist() == [0, 1, 2][:fired]


def test_bad_requests_and_specs_are_refused_by_name() -> None:
    for kwargs, words in (
        ({"radius": 0.0}, "radius must be a number in (0, 1]"),
        ({"radius": 1.5}, "radius must be a number in (0, 1]"),
        ({"fired": 0}, "fired must be an integer >= 1"),
        ({"max_rules": 2.5}, "max_rules must be an integer >= 1"),
        ({"fired": 8, "max_rules": 4}, "fired (8) must be at most max_rules (4)"),
        ({"max_rules": 10**12}, "max_rules must be at most 100,000,000"),
    ):
        with pytest.raises(ValueError, match=None) as err:
            Placed(**kwargs)
        assert words in str(err.value)
    box = spaces.Box(0.0, 1.0, shape=(3,))
    assert parse_partition("placed", box) == Placed()
    assert parse_partition("placed:0.2:3:500", box) == Placed(0.2, 3, 500)
    for spec, words in (
        ("placed:0", "--partition 'placed:0': radius must be a number in (0, 1]"),
        ("placed:0.2:x", "--partition 'placed:0.2:x' FIRED: expected a whole number"),
        ("placed:0.2:3:4:5", "expected placed[:RADIUS[:FIRED[:MAX_RULES]]]"),
    ):
        with pytest.raises(ValueError) as err:
            parse_partition(spec, box)
        assert words in str(err.value)
    with pytest.raises(ValueError, match="centres must be 1 to 4 rows of 2 values"):
        PlacedRules([0, 0], [1, 1], max_rules=4, centres=np.zeros((5, 2)))


def test_the_default_rule_base_is_placed_only_where_the_grid_would_be_too_large() -> None:
    wide = spaces.Box(-1.0, 1.0, shape=(7,))  # 5^7 = 78,125 triangle rules
    assert 5**7 > PLACED_BEYOND >= 5**5
    placed = agent_rule_base(wide, 5, None)
    assert isinstance(placed, PlacedRules) and placed.max_fired == Placed().fired
    np.testing.assert_array_equal(placed.low, -np.ones(7))
    assert isinstance(agent_rule_base(spaces.Box(-1.0, 1.0, shape=(5,)), 5, None), RuleBase)
    # Given partitions and tables of crisp states stay grids.
    assert isinstance(agent_rule_base(wide, 2, None), RuleBase)  # 2^7 rules
    table = spaces.MultiDiscrete([12] * 7)  # 12^7 crisp states
    assert isinstance(agent_rule_base(table, 5, None), RuleBase)


def _front(agent: MOFQL) -> np.ndarray:
    returns = np.unique(np.round(agent.evaluate().returns, 9), axis=0)
    return returns[nondominated_mask(returns)]


@pytest.mark.parametrize("dims", [1, 2])
def test_placed_rules_find_the_two_goals_at_least_as_well_as_the_grid(dims: int) -> None:
    # The front is {(gamma^4, 0), (0, gamma^4)}; at this budget neither rule base reaches both
    # corners, and the placed rules come closer (the same seed, so the same draws to begin).
    # The same TD targets on both (auto gives the whole front with two objectives anyway).
    config = preset_config("front", n_objectives=2, gamma=0.9, steps=5000, targets="front")
    fronts = {}
    for name, partitions in (("grid", None), ("placed", Placed())):
        agent = MOFQL(TwoGoals(dims), config, seed=1, partitions=partitions)
        agent.learn()
        fronts[name] = _front(agent)
        assert type(agent.rule_base) is (RuleBase if partitions is None else PlacedRules)
    ref = np.array([-0.1, -0.1])
    assert hypervolume(fronts["placed"], ref) > hypervolume(fronts["grid"], ref)
    assert np.all(fronts["placed"] <= 0.9**4 + 1e-12)  # no return beyond the true front
    if dims == 1:
        assert [0.9**4, 0.0] in np.round(fronts["placed"], 9).tolist()


def test_learning_places_rules_and_reading_out_does_not(tmp_path: Path) -> None:
    config = preset_config("front", n_objectives=2, gamma=0.9, steps=800)
    agent = MOFQL(TwoGoals(2), config, seed=3, partitions=Placed(radius=0.05, max_rules=200))
    agent.learn()
    placed = agent.rule_base.placed
    assert 1 < placed < 200
    # The history's mean set size is over the rules placed, not the pool's empty rows.
    assert agent.mean_q_size() == agent.counts[:placed].mean() > agent.counts.mean()
    assert agent.last_history.mean_q_size[-1] == agent.mean_q_size()
    agent.evaluate()
    agent.global_policies()[0].output(np.array([0.93, 0.07]))
    assert agent.rule_base.placed == placed
    # Saved and loaded with its rules; learning on from both gives the same table.
    agent.save(tmp_path / "model")
    loaded = MOFQL.load(tmp_path / "model", env=TwoGoals(2))
    assert isinstance(loaded.rule_base, PlacedRules) and loaded.rule_base.placed == placed
    np.testing.assert_array_equal(loaded.rule_base.centres, agent.rule_base.centres)
    np.testing.assert_array_equal(loaded.q_sets, agent.q_sets)
    agent.learn(steps=300)
    loaded.learn(steps=300)
    assert loaded.rule_base.placed == agent.rule_base.placed
    np.testing.assert_array_equal(loaded.q_sets, agent.q_sets)
    again = rule_base_from_dict(agent.rule_base.to_dict())
    np.testing.assert_array_equal(again.centres, agent.rule_base.centres)


def test_train_with_placed_rules_through_the_command_line(tmp_path: Path) -> None:
    out = tmp_path / "run"
    done = run_mofql("train", "--env", "mo-mountaincarcontinuous-v0", "--steps", "600",
                     "--partition", "placed:0.2:3:200", "--no-plots", "--quiet", "--out",
                     str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    agent = MOFQL.load(out)
    assert isinstance(agent.rule_base, PlacedRules) and agent.rule_base.fired == 3
    assert agent.rule_base.placed > 1
    rules = json.loads((out / "summary.json").read_text())["rule_base"]
    assert rules == {"kind": "placed", "rules": 200, "fired_at_most": 3, "radius": 0.2,
                     "placed": agent.rule_base.placed, "full": False}  # fmt: skip
    again = run_mofql("train", "--from", str(out), "--no-plots", "--quiet", "--out",
                      str(tmp_path / "again"))  # fmt: skip
    assert again.returncode == 0, again.stderr
    repeat = MOFQL.load(tmp_path / "again")
    np.testing.assert_array_equal(repeat.q_sets, agent.q_sets)
    # The rule table lists the rules placed, each by its centre.
    table = run_mofql("rules", str(out))
    assert table.returncode == 0, table.stderr
    lines = [line for line in table.stdout.splitlines() if line.startswith("| ") and "near" in line]
    assert len(lines) == agent.rule_base.placed
    centre = agent.rule_base.centres[1]
    assert f"| 1 | x0 near {centre[0]:.4g} and x1 near {centre[1]:.4g} |" in table.stdout
    where = run_mofql("rules", str(out), "--where", "x0=T1")
    assert where.returncode == 2 and "centres, not terms" in where.stderr
    # The Python export runs mofql's own placed firing: the same output at every state.
    exported = tmp_path / "placed_controller.py"
    assert (
        run_mofql("export", str(out), "--format", "python", "--out", str(exported)).returncode == 0
    )
    spec = importlib.util.spec_from_file_location("placed_controller", exported)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    policy = agent.global_policies()[0]
    rng = np.random.default_rng(5)
    low, high = agent.rule_base.low, agent.rule_base.high
    for x in low + rng.random((300, 2)) * (high - low):
        np.testing.assert_array_equal(module.output(x), policy.output(x))
    # The JSON schema carries the centres and how they fire: read back, the same outputs.
    as_json = tmp_path / "placed_controller.json"
    assert run_mofql("export", str(out), "--format", "json", "--out", str(as_json)).returncode == 0
    controller = load_controller(as_json)
    assert isinstance(controller.rule_base, PlacedRules)
    assert controller.rule_base.placed == agent.rule_base.placed
    for x in low + rng.random((300, 2)) * (high - low):
        np.testing.assert_array_equal(controller.output(x), policy.output(x))
    # FLL says "the k nearest" by its Highest k activation: pyfuzzylite gives the same outputs.
    fll = tmp_path / "placed_controller.fll"
    assert run_mofql("export", str(out), "--format", "fll", "--out", str(fll)).returncode == 0
    fl = pytest.importorskip("fuzzylite")
    engine = fl.FllImporter().from_string(fll.read_text())
    xs = low + rng.random((100, 2)) * (high - low)
    np.testing.assert_allclose(one_at_a_time(engine, ("x0", "x1"), xs),
                               [policy.output(x)[0] for x in xs], rtol=0, atol=1e-9)  # fmt: skip
    for fmt in ("fis", "fcl"):
        refused = run_mofql("export", str(out), "--format", fmt)
        assert refused.returncode == 2, refused.stderr
        assert "nearest placed rules: export this controller as fll, json or python" in (
            refused.stderr
        )


def test_a_run_on_placed_rules_resumes_from_its_checkpoint_bit_for_bit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The checkpoint carries the rules placed so far: without them the resumed run would fire
    # other rules from the first step on.
    from mofql.experiments import checkpoint
    from mofql.experiments.train import resume_run, train_run

    config = preset_config("front", n_objectives=2, gamma=0.9, epochs=120, steps=None)
    placed = Placed(radius=0.05, max_rules=200)
    train_run(tmp_path / "straight", config, env=TwoGoals(2), partitions=placed, eval_every=40,
              plots=False)  # fmt: skip
    real_save = checkpoint.save

    def save_then_stop(*args: Any) -> None:
        real_save(*args)
        raise KeyboardInterrupt

    monkeypatch.setattr(checkpoint, "save", save_then_stop)
    stopped = tmp_path / "stopped"
    with pytest.raises(KeyboardInterrupt):
        train_run(stopped, config, env=TwoGoals(2), partitions=placed, eval_every=40,
                  plots=False, checkpoint_every=5)  # fmt: skip
    monkeypatch.setattr(checkpoint, "save", real_save)
    at_stop = MOFQL.load(stopped / checkpoint.CHECKPOINT_NAME, env=TwoGoals(2))
    assert at_stop.rule_base.placed > 1
    resume_run(stopped, env=TwoGoals(2), plots=False)
    straight = MOFQL.load(tmp_path / "straight", env=TwoGoals(2))
    resumed = MOFQL.load(stopped, env=TwoGoals(2))
    assert resumed.rule_base.placed > at_stop.rule_base.placed
    np.testing.assert_array_equal(resumed.rule_base.centres, straight.rule_base.centres)
    np.testing.assert_array_equal(resumed.q_sets, straight.q_sets)
    np.testing.assert_array_equal(resumed.counts, straight.counts)
    assert (stopped / "front.csv").read_text() == (tmp_path / "straight" / "front.csv").read_text()


def test_a_damaged_placed_controller_file_is_refused_saying_what_is_wrong(tmp_path: Path) -> None:
    rules = PlacedRules([0, 0], [1, 1], centres=[[0.5, 0.5], [0.9, 0.1]])
    good = Controller(rules, np.array([1, 0] + [0] * (rules.n_rules - 2)), np.eye(2), True)
    data = good.to_dict()
    assert data["rules"] == [{"action": 1}, {"action": 0}] and len(data["placed"]["centres"]) == 2
    for edit, words in (
        (lambda d: d["rules"].pop(), "2 rules are placed but 1 have actions"),
        (lambda d: d["placed"].pop("centres"), "the controller has no entry 'centres'"),
        (lambda d: d["placed"].update(radius=0), "radius must be a number in (0, 1]"),
    ):
        damaged = json.loads(json.dumps(data))
        edit(damaged)
        path = tmp_path / "c.json"
        path.write_text(json.dumps(damaged))
        with pytest.raises(ValueError) as err:
            load_controller(path)
        assert words in str(err.value) and str(path) in str(err.value)


def test_the_fll_of_placed_rules_fires_the_same_rules_in_fuzzylite(tmp_path: Path) -> None:
    """Each placed rule is a product of Gaussians and ``Highest k`` keeps the k nearest: the
    same outputs as mofql's controller in pyfuzzylite and, where it is installed, in
    fuzzylite's own command line. The third input is one value, so each rule's term there is
    its constant factor (the first rule's centre sits at the middle of every input)."""
    fl = pytest.importorskip("fuzzylite")
    rules = PlacedRules([0.0, -1.0, 2.0], [1.0, 1.0, 2.0], radius=0.15, fired=4, max_rules=500)
    rng = np.random.default_rng(0)
    for x in rng.random((400, 3)) * [1.0, 2.0, 0.0] + [0.0, -1.0, 2.0]:
        _placing_fire(rules, x)
    assert rules.placed > 10
    policy = FuzzyPolicy(rules, rng.integers(0, 5, rules.n_rules),
                         np.linspace(-1.0, 1.0, 5).reshape(5, 1), False)  # fmt: skip
    controller = Controller.from_policy(policy, None)
    text = to_fll(controller)
    assert "activation: Highest 4" in text
    xs = rng.random((300, 3)) * [1.4, 2.4, 0.0] + [-0.2, -1.2, 2.0]  # beyond the ends too
    expected = np.array([controller.output(x)[0] for x in xs])
    engine = fl.FllImporter().from_string(text)
    # One at a time: pyfuzzylite's Highest activation takes no arrays.
    got = one_at_a_time(engine, controller.input_names, xs)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    if FUZZYLITE is not None:
        path = tmp_path / "p.fll"
        path.write_text(text)
        np.testing.assert_allclose(fuzzylite_outputs(path, "fll", xs, tmp_path)[:, 0], expected,
                                   rtol=0, atol=1e-9)  # fmt: skip
    for write in (to_fis, to_fcl):
        with pytest.raises(ValueError, match="only its 4 nearest placed rules"):
            write(controller)


def test_the_front_preset_takes_the_lines_on_placed_rules_beyond_two_objectives() -> None:
    """targets "auto": the H lines where the rules are placed and there are more than two
    objectives (minecart's 7 inputs and 3 objectives), the whole front on a grid of the same
    environment and on placed rules with two objectives."""
    gym = pytest.importorskip("gymnasium")
    pytest.importorskip("mo_gymnasium")
    env = gym.make("minecart-deterministic-v0")
    config = preset_config("front", n_objectives=3, gamma=0.98)
    assert config.targets == "auto"
    placed = MOFQL(env, config, seed=0)
    assert isinstance(placed.rule_base, PlacedRules) and placed.resolved.targets == "angle"
    assert placed.scratch.q_star.shape[0] == placed.weights.shape[0]  # one target per line
    grid = MOFQL(env, config, seed=0, partitions=[TriangularPartition.from_range(0.0, 1.0, 2)] * 7)
    assert isinstance(grid.rule_base, RuleBase) and grid.resolved.targets == "front"
    two = MOFQL(TwoGoals(2), preset_config("front", gamma=0.9), seed=0, partitions=Placed())
    assert two.resolved.targets == "front"
