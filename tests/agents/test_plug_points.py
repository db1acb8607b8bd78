"""The plug points, each exercised by adding a toy kind: a rule base (its compiled firing found
by its bundle's type), a Q-table layout (its rows allocated as rules are visited), a readout,
and a preset."""

from __future__ import annotations

import subprocess
import sys
from collections import namedtuple
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from numba import njit

from mofql import MOFQL, MOFQLConfig
from mofql.agents import readouts
from mofql.agents.policy import Evaluation, scored
from mofql.agents.presets import PRESETS, preset_config
from mofql.agents.qtables import QTABLE_LAYOUTS
from mofql.controllers import visited_rules
from mofql.fuzzy.rulebases import RULE_BASE_KINDS, RuleBaseKind, compiled_firing
from mofql.kernels.bundles import QTable
from mofql.options import MOFQL_OPTIONS, OptionError
from toy_envs import LineEnv

# ---- a rule base: equal intervals of one input, each a rule of strength 1 ------------------

IntervalGrid = namedtuple("IntervalGrid", ["low", "width", "n"])


@compiled_firing(IntervalGrid)
@njit(cache=True)
def fire_intervals(grid: Any, x: Any, index: Any, strength: Any) -> int:
    index[0] = min(max(int((x[0] - grid.low) / grid.width), 0), grid.n - 1)
    strength[0] = 1.0
    return 1


class IntervalRules:
    """A toy rule base: ``n`` equal intervals of [low, high], the state's interval fires."""

    def __init__(self, low: float, high: float, n: int) -> None:
        self.low, self.high = float(low), float(high)
        self.n_inputs, self.n_rules, self.max_fired = 1, int(n), 1
        self.grid = IntervalGrid(self.low, (self.high - self.low) / n, int(n))

    def interval(self, x: float) -> int:
        return min(max(int((x - self.grid.low) / self.grid.width), 0), self.n_rules - 1)

    def fire(self, x: Any) -> tuple[Any, Any]:
        return np.array([self.interval(float(np.asarray(x).reshape(-1)[0]))]), np.ones(1)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "intervals", "low": self.low, "high": self.high, "n": self.n_rules}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> IntervalRules:
        return cls(data["low"], data["high"], data["n"])


class IntervalObservation(gym.ObservationWrapper[Any, Any, Any]):
    """The same line, observed as the index of the interval the state is in."""

    def __init__(self, env: gym.Env[Any, Any], rules: IntervalRules) -> None:
        super().__init__(env)
        self.rules = rules
        self.observation_space = spaces.Discrete(rules.n_rules)

    def observation(self, observation: Any) -> int:
        return self.rules.interval(float(observation[0]))


def test_a_new_rule_base_kind_learns_as_the_grid_of_the_same_rules(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Intervals of a continuous input fire one rule each, as a crisp grid over the interval
    # index does: the same firings, draws and updates, so the same Q-sets bit for bit.
    rules = IntervalRules(0.0, 1.0, 4)
    assert isinstance(rules, RuleBaseKind)
    config = MOFQLConfig(epochs=30, H=3, K_max=6, gamma=0.9)
    toy = MOFQL(LineEnv(), config, seed=2, partitions=rules, actions=[-0.1, 0.0, 0.1])
    grid = MOFQL(IntervalObservation(LineEnv(), rules), config, seed=2, actions=[-0.1, 0.0, 0.1])
    assert toy.q_sets.shape == grid.q_sets.shape
    toy_history, grid_history = toy.learn(), grid.learn()
    np.testing.assert_array_equal(toy.q_sets, grid.q_sets)
    np.testing.assert_array_equal(toy.counts, grid.counts)
    assert toy_history.steps == grid_history.steps
    assert np.any(toy.counts > 1)  # it learned something
    # Its policies run through the same compiled firing: each state takes its interval's action.
    policy = toy.global_policies()[0]
    for x in (0.05, 0.3, 0.55, 0.99):
        action = toy.action_values[policy.rule_actions[rules.interval(x)]]
        np.testing.assert_array_equal(policy.output(np.array([x])), action)
    # Saved and loaded by its kind's name.
    monkeypatch.setitem(RULE_BASE_KINDS, "intervals", IntervalRules)
    toy.save(tmp_path / "model")
    loaded = MOFQL.load(tmp_path / "model", env=LineEnv())
    assert isinstance(loaded.rule_base, IntervalRules) and loaded.rule_base.n_rules == 4
    np.testing.assert_array_equal(loaded.q_sets, toy.q_sets)


def test_a_kind_from_outside_mofql_leaves_the_disk_cache_to_every_other_process(
    tmp_path: Path,
) -> None:
    # numba's cache index of a function lists every signature compiled for it; a bundle class
    # from this test module in the index of the cached step would make every process that
    # cannot import this module fail to load the step. The toy kind runs in-memory twins.
    toy = MOFQL(LineEnv(), MOFQLConfig(epochs=2, H=2, K_max=3), partitions=IntervalRules(0, 1, 3))
    toy.learn()
    toy.evaluate()
    script = (
        "import mofql; a = mofql.MOFQL(mofql.ReachAvoidEnv(max_steps=5), "
        "mofql.MOFQLConfig(epochs=2, H=2, K_max=3)); a.compiled_episodes = False; a.learn(); "
        "print(a.evaluate().returns.shape)"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "(10, 2)"


def test_an_unknown_rule_base_kind_is_refused_by_name(tmp_path: Path) -> None:
    toy = MOFQL(LineEnv(), MOFQLConfig(epochs=1, H=2, K_max=2), partitions=IntervalRules(0, 1, 2))
    toy.save(tmp_path / "model")  # "intervals" is not registered here
    with pytest.raises(ValueError, match="unknown rule base kind 'intervals'; the kinds are grid"):
        MOFQL.load(tmp_path / "model", env=LineEnv())


# ---- a Q-table layout: rows allocated as rules are first updated -------------------------


class SlotQTable:
    """A toy layout: a pool of rows, a rule's row taken from it when the rule is first updated
    (row 0 keeps the initial {0} of every rule not yet updated). Its pool has a row for every
    rule; a layout that grows its pool as it fills is the real use."""

    name = "slots"
    grows = False

    def __init__(self, n_rules: int, n_actions: int, k_max: int, n_objectives: int) -> None:
        self.sets = np.zeros((n_rules + 1, n_actions, k_max, n_objectives))
        self.counts = np.ones((n_rules + 1, n_actions), dtype=np.int64)
        self.visits = np.zeros((n_rules + 1, n_actions))
        self.slot = np.full(n_rules, -1, dtype=np.int64)
        self.used = np.ones(1, dtype=np.int64)
        self.capacity = n_rules + 1
        self.bundle = QTable(self.sets, self.counts, self.visits, self.slot, self.used)

    def widen(self, k_max: int) -> None:
        wider = np.zeros((*self.sets.shape[:2], k_max, self.sets.shape[3]))
        wider[:, :, : self.sets.shape[2]] = self.sets
        self.sets = wider
        self.bundle = self.bundle._replace(sets=wider)

    def mean_count(self) -> float:
        # Every rule's sets: the taken rows, and {0} for each rule without one.
        taken = int(self.used[0]) - 1
        never = (self.slot.shape[0] - taken) * self.counts.shape[1]
        return (int(self.counts[1 : 1 + taken].sum()) + never) / self.counts[1:].size

    def row(self, rule: int) -> int:
        return max(int(self.slot[rule]), 0)

    def rows(self) -> Any:
        return np.maximum(self.slot, 0)

    def arrays(self) -> dict[str, Any]:
        return {"sets": self.sets, "counts": self.counts, "visits": self.visits,
                "slot": self.slot, "used": self.used}  # fmt: skip

    def restore(self, arrays: dict[str, Any], path: Any) -> None:
        for name, mine in self.arrays().items():
            mine[...] = arrays[name]

    def reserve(self, rows: int) -> bool:
        return False  # a row for every rule from the start

    def memory_bytes(self) -> int:
        return int(self.sets.nbytes + self.counts.nbytes + self.visits.nbytes)


@pytest.fixture
def slot_layout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(QTABLE_LAYOUTS, "slots", SlotQTable)


def test_a_new_q_table_layout_learns_the_dense_tables_sets(
    slot_layout: None, tmp_path: Path
) -> None:
    config = MOFQLConfig(epochs=20, H=3, K_max=5, gamma=0.9, n_memberships=25,
                         step_size="visits")  # fmt: skip
    dense = MOFQL(LineEnv(), config, seed=3, actions=[-0.1, 0.0, 0.1])
    slots = MOFQL(LineEnv(), config, seed=3, actions=[-0.1, 0.0, 0.1], q_table="slots")
    learned = dense.learn(), slots.learn()
    assert learned[0].steps == learned[1].steps
    assert learned[0].mean_q_size == learned[1].mean_q_size
    n_rules, n_act = dense.rule_base.n_rules, dense.action_values.shape[0]
    for rule in range(n_rules):
        for a in range(n_act):
            np.testing.assert_array_equal(slots.q_set(rule, a), dense.q_set(rule, a))
    # A row was taken for each rule updated (the visit counts say which), and no more; the
    # shared row of the never-updated rules still holds {0}.
    updated = int(np.sum(dense.visits.sum(axis=1) > 0))
    assert 0 < updated < n_rules
    assert slots.table.used[0] - 1 == updated
    assert np.all(slots.counts[0] == 1) and not np.any(slots.q_sets[0])
    np.testing.assert_array_equal(visited_rules(slots), visited_rules(dense))
    # The model records the layout by name and loads it again.
    slots.save(tmp_path / "model")
    loaded = MOFQL.load(tmp_path / "model", env=LineEnv())
    assert isinstance(loaded.table, SlotQTable)
    np.testing.assert_array_equal(loaded.table.slot, slots.table.slot)
    assert [p.rule_actions.tolist() for p in loaded.global_policies()] == [
        p.rule_actions.tolist() for p in dense.global_policies()
    ]


def test_an_unknown_q_table_layout_is_refused_by_name(slot_layout: None, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown Q-table layout 'rows'; the layouts are dense"):
        MOFQL(LineEnv(), MOFQLConfig(epochs=1), q_table="rows")
    toy = MOFQL(LineEnv(), MOFQLConfig(epochs=1, H=2, K_max=2), q_table="slots")
    toy.save(tmp_path / "model")
    del QTABLE_LAYOUTS["slots"]
    with pytest.raises(ValueError, match="unknown Q-table layout 'slots'"):
        MOFQL.load(tmp_path / "model", env=LineEnv())


# ---- a readout: the first extracted policy alone -----------------------------------------


def first_policy(agent: MOFQL, env: Any, *, ref: Any = None, episodes: Any = None) -> Evaluation:
    episode_return = readouts.angle_readout(agent, env, ref=ref, episodes=episodes).returns[:1]
    return scored(episode_return, env, float(agent.config.gamma), ref, 1, ["first"])


@pytest.fixture
def first_readout() -> Any:
    readouts.register("first", "the first extracted policy alone", first_policy)
    yield
    readouts.unregister("first")


def test_a_new_readout_is_one_function_and_one_registration(first_readout: None) -> None:
    assert "first" in MOFQL_OPTIONS["readout"].choices
    agent = MOFQL(LineEnv(), MOFQLConfig(epochs=3, H=2, K_max=3, readout="first"), seed=1)
    agent.learn()
    result = agent.evaluate()
    assert result.labels == ("first",) and result.returns.shape == (1, 2)
    angle = readouts.angle_readout(agent, agent.env)
    np.testing.assert_array_equal(result.returns[0], angle.returns[0])


def test_a_readout_must_be_registered_to_be_named() -> None:
    choices = "readout must be one of angle, tracking, monte-carlo, auto"
    with pytest.raises(OptionError, match=choices):
        MOFQLConfig(readout="first")
    with pytest.raises(ValueError, match="readout 'angle' exists already"):
        readouts.register("angle", "again", first_policy)


# ---- a preset ---------------------------------------------------------------------------


def test_a_new_preset_is_one_entry(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(PRESETS, "wide", {"H": 5, "K_max": 12})
    config = preset_config("wide", gamma=0.5)
    assert (config.H, config.K_max, config.gamma) == (5, 12, 0.5)
    assert config.selector == MOFQLConfig().selector  # the rest as the paper's defaults
