"""Input checks shared by the public functions.

Every public function validates its arguments once, here, and hands plain contiguous float64
arrays to the compiled kernels. Errors are ``ValueError`` with a message that names the argument
and says what was expected.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def as_float_array(values: Any, name: str) -> FloatArray:
    try:
        arr = np.asarray(values)
    except Exception as exc:  # ragged nested lists and the like
        raise ValueError(f"{name} must be an array of numbers ({exc})") from None
    if arr.dtype == np.bool_ or not (
        np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)
    ):
        raise ValueError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=np.float64)


def as_points(values: Any, name: str = "points", *, allow_empty: bool = True) -> FloatArray:
    """Return ``values`` as a finite float64 array of shape (m, n), n >= 1."""
    arr = as_float_array(values, name)
    if arr.ndim != 2:
        raise ValueError(
            f"{name} must be a 2-D array of shape (m, n_objectives), got {arr.ndim}-D "
            f"shape {arr.shape}"
        )
    if arr.shape[1] < 1:
        raise ValueError(f"{name} must have at least one objective (column), got shape {arr.shape}")
    if not allow_empty and arr.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one vector, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or infinity)")
    return arr


def as_vector(
    values: Any, name: str, *, size: int | None = None, allow_empty: bool = False
) -> FloatArray:
    """Return ``values`` as a finite float64 array of shape (size,)."""
    arr = as_float_array(values, name)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got {arr.ndim}-D shape {arr.shape}")
    if size is not None and arr.shape[0] != size:
        raise ValueError(f"{name} must have {size} entries, got {arr.shape[0]}")
    if not allow_empty and arr.shape[0] == 0:
        raise ValueError(f"{name} must not be empty")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or infinity)")
    return arr


def as_real(value: Any, name: str, *, minimum: float | None = None) -> float:
    """Return ``value`` as a finite float, optionally bounded below (inclusive)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out}")
    if minimum is not None and out < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {out}")
    return out


def as_count(value: Any, name: str, *, minimum: int = 1) -> int:
    """Return ``value`` as an int >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    out = int(value)
    if out < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {out}")
    return out


def check_format(data: Any, marker: str, version: int, kind: str, where: str = "") -> None:
    """Refuse a JSON document that is not a mofql ``kind`` (its "format" is not ``marker``) or
    not of format ``version``; ``where`` (the file it came from) starts the message."""
    if not isinstance(data, dict) or data.get("format") != marker:
        subject = f"{where} is not" if where else "not"
        raise ValueError(f"{subject} a mofql {kind} (no '{marker}' marker)")
    if data.get("format_version") != version:
        subject = f"{where} has {kind}" if where else kind
        raise ValueError(
            f"{subject} format version {data.get('format_version')}; this mofql reads "
            f"version {version}"
        )
