"""Compiled kernels chosen by the type of a bundle: the registries behind
:func:`mofql.kernels.dynamics.compiled_move` and :func:`mofql.fuzzy.rulebases.compiled_firing`.

A kernel registered for a namedtuple class is found when a caller is compiled, from the numba
type of the bundle it is given (a named tuple type knows its ``instance_class``), so the caller
itself stays cacheable and compiles only the kernels its runs use.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def registrar(registry: dict[type, Any], bundle_class: type, what: str) -> Callable[[Any], Any]:
    """A decorator that registers an ``@njit`` kernel in ``registry`` for ``bundle_class``."""
    if not (isinstance(bundle_class, type) and issubclass(bundle_class, tuple)):
        raise TypeError(f"the {what} class must be a namedtuple class, got {bundle_class!r}")

    def register(kernel: Any) -> Any:
        if not hasattr(kernel, "py_func"):
            raise TypeError(f"a {what} kernel must be a numba @njit function")
        registry[bundle_class] = kernel
        return kernel

    return register


def registered(registry: dict[type, Any], numba_type: Any) -> Any:
    """The kernel registered for the class of a bundle of this numba type, or None."""
    return registry.get(getattr(numba_type, "instance_class", type(None)))
