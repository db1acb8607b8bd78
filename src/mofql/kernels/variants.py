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


def by_variants(name: str, choose: Callable[[StepVariants], Any]) -> Callable[..., Any]:
    """A kernel ``name(variants, *args)`` that runs ``choose(variants)(variants, *args)``,
    ``choose`` picking a compiled function by the variants when the caller is compiled.

    Only the chosen function is compiled; the caller stays cacheable. The kernel can be called
    from compiled code only.
    """

    def kernel(variants: Any, *args: Any) -> Any:
        raise TypeError(f"{name} runs inside compiled code only (a kernel chosen by the variants)")

    kernel.__name__ = kernel.__qualname__ = name

    # Not strict: the chosen function itself is the implementation (its own parameter names,
    # not the stub's *args), so no wrapper is compiled around it.
    @overload(kernel, strict=False, jit_options={"error_model": "numpy"})
    def _chosen(variants: Any, *args: Any) -> Any:
        if not isinstance(variants, StepVariantsType):
            return None
        return choose(variants.variants).py_func

    return kernel
