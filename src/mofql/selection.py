"""Action-selection scores: the normalised hypervolumes (19) and the softmax (18).

The compiled kernels (``*_kernel``) are what the learning loop calls for one rule's actions; the
public functions validate and accept one row of scores (shape (|A|,)) or a batch of rows (shape
(rules, |A|)), each row treated on its own.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from mofql._validation import FloatArray, as_float_array, as_real

__all__ = ["normalize_hypervolumes", "softmax"]


@njit(cache=True, error_model="numpy")
def normalize_hypervolumes_kernel(hvs: FloatArray, out: FloatArray) -> None:
    """(19): c_i = (HV_i + 2|min HV| + 0.01) / sum_k (HV_k + 2|min HV| + 0.01)."""
    # Loops, not hvs.min() and (tau * scores).max(): the same values, and numba's array
    # reductions cost a first run a few tenths of a second of compiling.
    low = hvs[0]
    for i in range(1, hvs.shape[0]):
        if hvs[i] < low:
            low = hvs[i]
    shift = 2.0 * abs(low) + 0.01
    total = 0.0
    for i in range(hvs.shape[0]):
        out[i] = hvs[i] + shift
        total += out[i]
    for i in range(hvs.shape[0]):
        out[i] /= total


@njit(cache=True, error_model="numpy")
def softmax_kernel(scores: FloatArray, tau: float, out: FloatArray) -> None:
    """(18): Pr(a_i) = exp(tau c_i) / sum_k exp(tau c_k), computed without overflow."""
    top = tau * scores[0]
    for i in range(1, scores.shape[0]):
        if tau * scores[i] > top:
            top = tau * scores[i]
    total = 0.0
    for i in range(scores.shape[0]):
        out[i] = math.exp(tau * scores[i] - top)
        total += out[i]
    for i in range(scores.shape[0]):
        out[i] /= total


def _rows(values: Any, name: str) -> FloatArray:
    arr = as_float_array(values, name)
    if arr.ndim not in (1, 2):
        raise ValueError(
            f"{name} must be 1-D (one rule's actions) or 2-D (rules x actions), "
            f"got {arr.ndim}-D shape {arr.shape}"
        )
    if arr.shape[-1] == 0 or arr.size == 0:
        raise ValueError(f"{name} must hold at least one action, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or infinity)")
    return arr


def normalize_hypervolumes(hvs: Any) -> FloatArray:
    """Normalised hypervolumes of an action set, eq. (19) of the paper.

    Args:
        hvs: hypervolume of each action, shape (|A|,) or (rules, |A|).

    Returns:
        Scores of the same shape; each row is positive and sums to 1.

    Notes:
        c_i = (HV_i + 2|min_k HV_k| + 0.01) / sum_j (HV_j + 2|min_k HV_k| + 0.01).
    """
    arr = _rows(hvs, "hvs")
    flat = arr.reshape(-1, arr.shape[-1])
    out = np.empty_like(flat)
    for r in range(flat.shape[0]):
        normalize_hypervolumes_kernel(flat[r], out[r])
    return out.reshape(arr.shape)


def softmax(scores: Any, tau: Any) -> FloatArray:
    """Selection probabilities of eq. (18): softmax of ``tau * scores``.

    Args:
        scores: shape (|A|,) or (rules, |A|), e.g. from :func:`normalize_hypervolumes`.
        tau: the inverse temperature, tau >= 0; tau = 0 gives the uniform distribution and a
            larger tau favours the best-scored action.

    Returns:
        Probabilities of the same shape; each row sums to 1.
    """
    arr = _rows(scores, "scores")
    t = as_real(tau, "tau", minimum=0.0)
    flat = arr.reshape(-1, arr.shape[-1])
    out = np.empty_like(flat)
    for r in range(flat.shape[0]):
        softmax_kernel(flat[r], t, out[r])
    return out.reshape(arr.shape)
