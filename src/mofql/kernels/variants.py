"""The variants of the learning step (which selector, TD targets, pairing, pruning, TD error),
fixed when numba compiles it.

Which variants a run uses, and whether it has two objectives, are decided once per agent. Read
as numbers at run time, they would make numba compile every variant's code for every run, used
or not (most of a first run's compile time; docs/performance.md, "Cold start"). So they travel
as the *type* of one small value, :class:`StepVariants`, kept in the
:class:`~mofql.kernels.bundles.StepState`: numba compiles the step once for each combination of
variants it meets, and caches each on disk.

Inside compiled code the variants are read in two ways:

- as constants, ``variants.selector`` and the other fields (numba folds a branch on them away
  after compiling both sides: for cheap branches);
- through a kernel made by :func:`by_variants`, which picks one implementation when the step is
  compiled, so that only that one is compiled at all: for the costly ones (an n-objective
  hypervolume, the whole-front targets, the general update path).

The step hands each of its parts only the variants that part depends on (:data:`PARTS`), so
that runs which differ elsewhere share its compiled code.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from numba import types
from numba.core.errors import TypingError
from numba.core.typing.templates import signature
from numba.extending import (
    NativeValue,
    box,
    intrinsic,
    models,
    overload_attribute,
    register_model,
    typeof_impl,
    unbox,
)

__all__ = ["StepVariants", "by_variants"]


@dataclass(frozen=True)
class StepVariants:
    """The variant codes of one agent's step (the tables that name them:
    :data:`mofql.kernels.selectors.SELECTOR_CODES`, :data:`mofql.kernels.qtable.TARGET_CODES`,
    :data:`mofql.kernels.update.PAIRING_CODES`, :data:`mofql.kernels.update.PRUNING_CODES`),
    whether the Q-vectors have two objectives (the sorted two-objective kernels) or more, and
    whether the TD error is the blended one (:data:`mofql.kernels.update.TD_ERROR_CODES`)."""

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
                raise ValueError(
                    f"StepVariants.{name} must be a {kind.__name__} code, got {value!r}"
                )


class StepVariantsType(types.Type):
    """numba's type of a :class:`StepVariants`: the variants themselves, so that each combination is
    a type of its own (and a compiled step of its own)."""

    def __init__(self, variants: StepVariants) -> None:
        self.variants = variants
        fields = ", ".join(f"{k}={v}" for k, v in asdict(variants).items())
        super().__init__(name=f"StepVariants({fields})")


@functools.cache
def _variants_type(variants: StepVariants) -> StepVariantsType:
    return StepVariantsType(variants)


@typeof_impl.register(StepVariants)
def _typeof_variants(value: StepVariants, context: Any) -> StepVariantsType:
    # numba types every argument of every call from Python, and making a type copies the
    # fields: one type per combination of variants, made once.
    return _variants_type(value)


# The value carries nothing at run time: everything is in its type.
register_model(StepVariantsType)(models.OpaqueModel)


@unbox(StepVariantsType)
def _unbox_variants(typ: StepVariantsType, obj: Any, c: Any) -> Any:
    return NativeValue(c.context.get_dummy_value())


@box(StepVariantsType)
def _box_variants(typ: StepVariantsType, value: Any, c: Any) -> Any:
    return c.pyapi.unserialize(c.pyapi.serialize_object(typ.variants))


def _constant_field(name: str) -> None:
    @overload_attribute(StepVariantsType, name)
    def _field(variants):
        value = getattr(variants.variants, name)

        def constant(variants):
            return value

        return constant


for _name in StepVariants.__dataclass_fields__:
    _constant_field(_name)


#: The parts of the step and the variants each depends on: ``variants.for_selection`` and the
#: others are the variants with every other field at its default. A kernel given a part is
#: compiled once for all the runs that agree on that part (the update of two runs that differ
#: only in their selector is compiled once).
PARTS = {
    "for_selection": ("selector", "two_objectives"),
    "for_targets": ("targets", "two_objectives"),
    "for_update": ("pairing", "pruning", "two_objectives", "blended"),
    "for_pruning": ("pruning", "two_objectives"),
    "for_sets": ("two_objectives",),
}


def _part(name: str, kept: tuple[str, ...]) -> None:
    @intrinsic
    def project(typingctx, variants):
        if not isinstance(variants, StepVariantsType):
            return None
        part = StepVariantsType(StepVariants(**{f: getattr(variants.variants, f) for f in kept}))

        def codegen(context, builder, signature, args):
            return context.get_dummy_value()

        return part(variants), codegen

    @overload_attribute(StepVariantsType, name)
    def _attribute(variants):
        def get(variants):
            return project(variants)  # type: ignore[call-arg]  # numba passes the typing context

        return get


for _name, _kept in PARTS.items():
    _part(_name, _kept)


def _parameters(function: Any) -> list[inspect.Parameter]:
    return list(inspect.signature(function.py_func).parameters.values())


def by_variants(
    name: str, choose: Callable[[StepVariants], Any], *, pass_variants: bool = True
) -> Callable[..., Any]:
    """A kernel ``name(variants, *args)`` that calls ``choose(variants)``, a compiled
    function picked by the variants when the caller is compiled: as ``chosen(variants, *args)``,
    or with ``pass_variants=False`` as ``chosen(*args)`` (a kernel that needs no variants is
    chosen as it is, without a wrapper to take them).

    Only the chosen function is compiled, as the kernel it is (numba's cache keeps it for the
    next process and for every caller with the same variants); the call adds no function of its
    own, and the caller stays cacheable. The kernel can be called from compiled code only.
    """

    def kernel(typingctx, variants, *args):
        if not isinstance(variants, StepVariantsType):
            return None
        chosen = choose(variants.variants)
        if any(p.kind is p.VAR_POSITIONAL for p in _parameters(chosen)):
            # numba would pass the extra arguments as one tuple.
            raise TypeError(f"{name}: the chosen {chosen.py_func.__name__} takes *args")
        passed = (variants, *args) if pass_variants else args
        chosen_type = typingctx.resolve_value_type(chosen)
        target = typingctx.resolve_function_type(chosen_type, passed, {})
        if target is None:
            raise TypingError(f"{name}: {chosen.py_func.__name__} does not take {passed}")

        def codegen(context, builder, sig, llargs):
            values = [builder.extract_value(llargs[1], i) for i in range(len(args))]
            if pass_variants:
                values.insert(0, llargs[0])
            values = [
                context.cast(builder, v, t, want)
                for v, t, want in zip(values, passed, target.args, strict=True)
            ]
            return context.get_function(chosen_type, target)(builder, values)

        return signature(target.return_type, variants, types.StarArgTuple.from_types(args)), codegen

    # The name numba's messages give the kernel ("<intrinsic NAME> is not usable in
    # pure-python" when called from Python).
    kernel.__name__ = kernel.__qualname__ = name
    return intrinsic(kernel)
