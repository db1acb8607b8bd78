"""The step's rules fix what numba compiles: a kernel made by ``by_rules`` compiles only the
implementation the rules choose, the rules read as constants in compiled code, and an agent's
rules are its config's codes."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from numba import njit, typeof
from numba.core import event

from mofql import MOFQL, MOFQLConfig
from mofql.agents.qtable import TARGET_RULES
from mofql.agents.rules import StepRules, by_rules
from mofql.agents.selectors import SELECTION_RULES
from mofql.agents.update import PAIRING_RULES, PRUNING_RULES
from toy_envs import ChoiceEnv


@njit
def _plus(rules, x, y):
    return x + y


@njit
def _times(rules, x, y):
    return x * y


_combine = by_rules("combine", lambda r: _times if r.targets == 1 else _plus)


@njit
def _run(rules, x, y):
    return _combine(rules, x, y), rules.selector, rules.two_objectives


def _compiled_during(call: Callable[[], object]) -> set[str]:
    """The names of the Python functions numba compiled during ``call()``."""
    with event.install_recorder("numba:compile") as recorder:
        call()
    return {ev.data["dispatcher"].py_func.__name__ for _, ev in recorder.buffer if ev.is_start}


def test_a_kernel_chosen_by_the_rules_compiles_only_the_chosen_implementation() -> None:
    first = _compiled_during(lambda: _run(StepRules(targets=1, selector=3), 3.0, 4.0))
    assert "_times" in first and "_plus" not in first
    assert _run(StepRules(targets=1, selector=3), 3.0, 4.0) == (12.0, 3, True)
    second = _compiled_during(lambda: _run(StepRules(two_objectives=False), 3.0, 4.0))
    assert "_plus" in second and "_times" not in second
    assert _run(StepRules(two_objectives=False), 3.0, 4.0) == (7.0, 0, False)
    # One compiled caller per combination of rules.
    assert len(_run.signatures) == 2


def test_the_kernel_refuses_a_call_from_python() -> None:
    with pytest.raises(TypeError, match="combine runs inside compiled code only"):
        _combine(StepRules(), 1.0, 2.0)


@pytest.mark.parametrize(
    "given",
    [{"selector": -1}, {"targets": 1.0}, {"pairing": True}, {"two_objectives": 1}],
)
def test_rules_take_codes_only(given: dict[str, object]) -> None:
    with pytest.raises(ValueError, match="StepRules"):
        StepRules(**given)  # type: ignore[arg-type]


def test_an_agents_rules_are_its_configs_codes() -> None:
    config = MOFQLConfig(selector="direction-greedy", targets="front", pairing="matched")
    agent = MOFQL(ChoiceEnv(rewards=[(1.0, 0.0), (0.0, 1.0)]), config, seed=0)
    assert agent.step_rules() == StepRules(
        selector=SELECTION_RULES["direction-greedy"], targets=TARGET_RULES["front"],
        pairing=PAIRING_RULES["matched"], pruning=PRUNING_RULES["crowding"],
        two_objectives=True,
    )  # fmt: skip
    three = MOFQL(ChoiceEnv(rewards=[(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]), seed=0)
    assert three.step_rules().two_objectives is False
    # The rules survive a round trip through compiled code (numba boxes them from the type).
    assert njit(lambda r: r)(agent.step_rules()) == agent.step_rules()


def test_each_combination_of_rules_is_one_numba_type() -> None:
    # Typed at every call from Python (once per episode): equal rules give the very same type
    # (made once), different rules different types.
    a = StepRules(selector=4, targets=1)
    assert typeof(a) is typeof(StepRules(selector=4, targets=1))
    assert typeof(a) != typeof(StepRules(selector=4, targets=1, pairing=2))
    assert typeof(a).rules == a


@njit
def _parts(rules):
    return rules.for_selection, rules.for_targets, rules.for_update


def test_each_part_of_the_step_gets_only_the_rules_it_depends_on() -> None:
    rules = StepRules(selector=4, targets=1, pairing=2, pruning=0, two_objectives=False)
    selection, targets, update = _parts(rules)
    assert selection == StepRules(selector=4, two_objectives=False)
    assert targets == StepRules(targets=1, two_objectives=False)
    assert update == StepRules(pairing=2, pruning=0, two_objectives=False)
    # Two runs that differ only in their selector hand the update the same rules (one compile).
    assert _parts(StepRules(selector=1, targets=1, pairing=2, two_objectives=False))[2] == update
