"""The rules a learning step runs, fixed when numba compiles it.

Which selection rule, TD targets, pairing and pruning a run uses, and whether it has two
objectives, are decided once per agent. Read as numbers at run time, they would make numba
compile every rule's code for every run, used or not (most of a first run's compile time;
docs/performance.md, "Cold start"). So they travel as the *type* of one small value,
:class:`StepRules`, kept in the :class:`~mofql.agents.state.StepState`: numba compiles the step
once for each combination of rules it meets, and caches each on disk.

Inside compiled code the rules are read in two ways:

- as constants, ``rules.selector`` and the other fields (numba folds a branch on them away
  after compiling both sides: for cheap branches);
- through a kernel made by :func:`by_rules`, which picks one implementation when the step is
  compiled, so that only that one is compiled at all: for the costly ones (an n-objective
  hypervolume, the whole-front targets, the general update path).

The step hands each of its parts only the rules that part depends on (:data:`PARTS`), so that
runs which differ elsewhere share its compiled code.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from numba import types
from numba.extending import (
    NativeValue,
    box,
    intrinsic,
    models,
    overload,
    overload_attribute,
    register_model,
    typeof_impl,
    unbox,
)

__all__ = ["StepRules", "by_rules"]


@dataclass(frozen=True)
class StepRules:
    """The rule codes of one agent's step (the tables that name them:
    :data:`mofql.agents.selectors.SELECTION_RULES`, :data:`mofql.agents.qtable.TARGET_RULES`,
    :data:`mofql.agents.update.PAIRING_RULES`, :data:`mofql.agents.update.PRUNING_RULES`),
    whether the Q-vectors have two objectives (the sorted two-objective kernels) or more, and
    whether the TD error is the blended one (:data:`mofql.agents.update.TD_ERRORS`)."""

    selector: int = 0
    targets: int = 0
    pairing: int = 0
    pruning: int = 0
    two_objectives: bool = True
    blended: bool = False

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            kind = bool if name in ("two_objectives", "blended") else int
            if type(value) is not kind or (kind is int and value < 0):
                raise ValueError(f"StepRules.{name} must be a {kind.__name__} code, got {value!r}")


class StepRulesType(types.Type):
    """numba's type of a :class:`StepRules`: the rules themselves, so that each combination is
    a type of its own (and a compiled step of its own)."""

    def __init__(self, rules: StepRules) -> None:
        self.rules = rules
        fields = ", ".join(f"{k}={v}" for k, v in asdict(rules).items())
        super().__init__(name=f"StepRules({fields})")


@functools.cache
def _rules_type(rules: StepRules) -> StepRulesType:
    return StepRulesType(rules)


@typeof_impl.register(StepRules)
def _typeof_rules(value: StepRules, context: Any) -> StepRulesType:
    # numba types every argument of every call from Python, and a StepRules is passed to
    # new_step_state once per episode: one type per combination of rules, made once (making
    # it copies the fields: 25 us, against 1.3 us for the cached type).
    return _rules_type(value)


# The value carries nothing at run time: everything is in its type.
register_model(StepRulesType)(models.OpaqueModel)


@unbox(StepRulesType)
def _unbox_rules(typ: StepRulesType, obj: Any, c: Any) -> Any:
    return NativeValue(c.context.get_dummy_value())


@box(StepRulesType)
def _box_rules(typ: StepRulesType, value: Any, c: Any) -> Any:
    return c.pyapi.unserialize(c.pyapi.serialize_object(typ.rules))


def _constant_field(name: str) -> None:
    @overload_attribute(StepRulesType, name)
    def _field(rules):
        value = getattr(rules.rules, name)

        def constant(rules):
            return value

        return constant


for _name in StepRules.__dataclass_fields__:
    _constant_field(_name)


#: The parts of the step and the rules each depends on: ``rules.for_selection`` and the others
#: are the rules with every other field at its default. A kernel given a part is compiled once
#: for all the runs that agree on that part (the update of two runs that differ only in their
#: selector is compiled once).
PARTS = {
    "for_selection": ("selector", "two_objectives"),
    "for_targets": ("targets", "two_objectives"),
    "for_update": ("pairing", "pruning", "two_objectives", "blended"),
}


def _part(name: str, kept: tuple[str, ...]) -> None:
    @intrinsic
    def project(typingctx, rules):
        if not isinstance(rules, StepRulesType):
            return None
        part = StepRulesType(StepRules(**{f: getattr(rules.rules, f) for f in kept}))

        def codegen(context, builder, signature, args):
            return context.get_dummy_value()

        return part(rules), codegen

    @overload_attribute(StepRulesType, name)
    def _attribute(rules):
        def get(rules):
            return project(rules)  # type: ignore[call-arg]  # numba passes the typing context

        return get


for _name, _kept in PARTS.items():
    _part(_name, _kept)


def by_rules(name: str, choose: Callable[[StepRules], Any]) -> Callable[..., Any]:
    """A kernel ``name(rules, *args)`` that runs ``choose(rules)(rules, *args)``, ``choose``
    picking a compiled function by the rules when the caller is compiled.

    Only the chosen function is compiled; the caller stays cacheable. The kernel can be called
    from compiled code only.
    """

    def kernel(rules: Any, *args: Any) -> Any:
        raise TypeError(f"{name} runs inside compiled code only (a kernel chosen by the rules)")

    kernel.__name__ = kernel.__qualname__ = name

    # Not strict: the chosen function itself is the implementation (its own parameter names,
    # not the stub's *args), so no wrapper is compiled around it.
    @overload(kernel, strict=False, jit_options={"error_model": "numpy"})
    def _chosen(rules: Any, *args: Any) -> Any:
        if not isinstance(rules, StepRulesType):
            return None
        return choose(rules.rules).py_func

    return kernel
