"""The step's rules fix what numba compiles: a kernel made by ``by_variants`` compiles only the
implementation the rules choose, the rules read as constants in compiled code, and an agent's
rules are its config's codes."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from numba import njit, typeof
from numba.core import event

from mofql import MOFQL, MOFQLConfig
from mofql.kernels.qtable import TARGET_CODES
from mofql.kernels.selectors import SELECTOR_CODES
from mofql.kernels.update import PAIRING_CODES, PRUNING_CODES
from mofql.kernels.variants import StepVariants, by_variants
from toy_envs import ChoiceEnv


@njit
def _plus(rules, x, y):
    return x + y


@njit
def _times(rules, x, y):
    return x * y


_combine = by_variants("combine", lambda r: _times if r.targets == 1 else _plus)


@njit
def _run(rules, x, y):
    return _combine(rules, x, y), rules.selector, rules.two_objectives


def _compiled_during(call: Callable[[], object]) -> set[str]:
    """The names of the Python functions numba compiled during ``call()``."""
    with event.install_recorder("numba:compile") as recorder:
        call()
    return {ev.data["dispatcher"].py_func.__name__ for _, ev in recorder.buffer if ev.is_start}


def test_a_kernel_chosen_by_the_rules_compiles_only_the_chosen_implementation() -> None:
    first = _compiled_during(lambda: _run(StepVariants(targets=1, selector=3), 3.0, 4.0))
    assert "_times" in first and "_plus" not in first
    assert _run(StepVariants(targets=1, selector=3), 3.0, 4.0) == (12.0, 3, True)
    second = _compiled_during(lambda: _run(StepVariants(two_objectives=False), 3.0, 4.0))
    assert "_plus" in second and "_times" not in second
    assert _run(StepVariants(two_objectives=False), 3.0, 4.0) == (7.0, 0, False)
    # One compiled caller per combination of rules.
    assert len(_run.signatures) == 2


@njit
def _spread(rules, *args):
    return 0.0


_spreading = by_variants("spreading", lambda r: _spread)


@njit
def _run_spreading(rules, x):
    return _spreading(rules, x)


def test_a_chosen_function_with_star_args_is_refused_by_name() -> None:
    # numba would hand such a function its arguments as one tuple.
    with pytest.raises(Exception, match="spreading: the chosen _spread takes \\*args"):
        _run_spreading(StepVariants(), 1.0)


@njit
def _first(x, y):
    return x


_first_of = by_variants("first_of", lambda r: _first, pass_variants=False)


@njit
def _run_first(rules, x, y):
    return _first_of(rules, x, y)


def test_a_kernel_chosen_without_the_variants_gets_the_other_arguments() -> None:
    assert _run_first(StepVariants(), 2.5, 4.0) == 2.5


def test_the_kernel_refuses_a_call_from_python() -> None:
    with pytest.raises(NotImplementedError, match="<intrinsic combine> is not usable"):
        _combine(StepVariants(), 1.0, 2.0)


@pytest.mark.parametrize(
    "given",
    [{"selector": -1}, {"targets": 1.0}, {"pairing": True}, {"two_objectives": 1}],
)
def test_rules_take_codes_only(given: dict[str, object]) -> None:
    with pytest.raises(ValueError, match="StepVariants"):
        StepVariants(**given)  # type: ignore[arg-type]


def test_an_agents_rules_are_its_configs_codes() -> None:
    config = MOFQLConfig(selector="direction-greedy", targets="front", pairing="matched")
    agent = MOFQL(ChoiceEnv(rewards=[(1.0, 0.0), (0.0, 1.0)]), config, seed=0)
    assert agent.step_variants() == StepVariants(
        selector=SELECTOR_CODES["direction-greedy"], targets=TARGET_CODES["front"],
        pairing=PAIRING_CODES["matched"], pruning=PRUNING_CODES["crowding"],
        two_objectives=True,
    )  # fmt: skip
    three = MOFQL(ChoiceEnv(rewards=[(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]), seed=0)
    assert three.step_variants().two_objectives is False
    # The rules survive a round trip through compiled code (numba boxes them from the type).
    assert njit(lambda r: r)(agent.step_variants()) == agent.step_variants()


def test_each_combination_of_rules_is_one_numba_type() -> None:
    # Typed at every call from Python (once per episode): equal rules give the very same type
    # (made once), different rules different types.
    a = StepVariants(selector=4, targets=1)
    assert typeof(a) is typeof(StepVariants(selector=4, targets=1))
    assert typeof(a) != typeof(StepVariants(selector=4, targets=1, pairing=2))
    assert typeof(a).variants == a


@njit
def _parts(rules):
    return rules.for_selection, rules.for_targets, rules.for_update


def test_each_part_of_the_step_gets_only_the_rules_it_depends_on() -> None:
    rules = StepVariants(selector=4, targets=1, pairing=2, pruning=0, two_objectives=False)
    selection, targets, update = _parts(rules)
    assert selection == StepVariants(selector=4, two_objectives=False)
    assert targets == StepVariants(targets=1, two_objectives=False)
    assert update == StepVariants(pairing=2, pruning=0, two_objectives=False)
    # Two runs that differ only in their selector hand the update the same rules (one compile).
    assert _parts(StepVariants(selector=1, targets=1, pairing=2, two_objectives=False))[2] == update
