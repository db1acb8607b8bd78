"""Compiled kernels of the fuzzy inference system (numba, nopython mode, cached).

A rule base is described by flat arrays (see :class:`mofql.fuzzy.RuleBase`): the membership
centres of all inputs laid end to end, ``offsets`` into them, the ``kinds`` of the inputs
(:data:`TRIANGULAR` or :data:`CRISP`) and the mixed-radix ``strides`` of the rule numbering.
No input checking happens here.
"""

from __future__ import annotations

from collections import namedtuple

from numba import njit

TRIANGULAR = 0
CRISP = 1

#: A rule base as the compiled code takes it: every input's membership centres end to end,
#: ``offsets`` into them (one more than inputs), each input's kind (:data:`TRIANGULAR` or
#: :data:`CRISP`) and the mixed-radix ``strides`` of the rule numbering.
RuleGrid = namedtuple("RuleGrid", ["centres", "offsets", "kinds", "strides"])


@njit(cache=True, error_model="numpy")
def fire(x, centres, offsets, kinds, strides, out_index, out_strength):
    """Sparse firing of (3): write the fired rules' indices and strengths, return their count.

    Each triangular input has at most two non-zero memberships, (j, 1 - t) and (j + 1, t) with
    t = (x - c_j) / (c_{j+1} - c_j); beyond the end centres the shoulder gives membership 1. A
    crisp input fires its own state alone. The fired rules are the product of the inputs'
    non-zero memberships, written in ascending rule order; strengths are normalised to sum 1.
    ``out_index`` and ``out_strength`` need room for 2**n_inputs entries.
    """
    n = x.shape[0]
    count = 1
    out_index[0] = 0
    out_strength[0] = 1.0
    for i in range(n):
        lo = offsets[i]
        size = offsets[i + 1] - lo
        stride = strides[i]
        j = 0
        mu_low = 1.0
        mu_high = 0.0
        if kinds[i] == CRISP:
            j = int(x[i])
        elif size == 1 or x[i] <= centres[lo]:
            j = 0
        elif x[i] >= centres[lo + size - 1]:
            j = size - 1
        else:
            c = centres[lo : lo + size]
            # The last centre at or below x (c[0] < x < c[-1] here): what
            # np.searchsorted(c, x, side="right") - 1 gives, by a scan of the few centres,
            # which compiles in a fraction of the time numba's searchsorted takes.
            j = 0
            while c[j + 1] <= x[i]:
                j += 1
            t = (x[i] - c[j]) / (c[j + 1] - c[j])
            mu_high = t
            mu_low = 1.0 - t
            if mu_low == 0.0:  # t rounded to 1: only the upper function fires
                j += 1
                mu_low = 1.0
                mu_high = 0.0
        if mu_high == 0.0:
            for e in range(count):
                out_index[e] += j * stride
                out_strength[e] *= mu_low
        else:
            # Split every fired rule in two, from the back so nothing is overwritten.
            for e in range(count - 1, -1, -1):
                base = out_index[e]
                s = out_strength[e]
                out_index[2 * e] = base + j * stride
                out_strength[2 * e] = s * mu_low
                out_index[2 * e + 1] = base + (j + 1) * stride
                out_strength[2 * e + 1] = s * mu_high
            count *= 2
    # A product of tiny memberships can underflow to 0: such a rule has not fired.
    kept = 0
    total = 0.0
    for e in range(count):
        if out_strength[e] > 0.0:
            out_index[kept] = out_index[e]
            out_strength[kept] = out_strength[e]
            total += out_strength[e]
            kept += 1
    for e in range(kept):
        out_strength[e] /= total
    return kept


@njit(cache=True, error_model="numpy")
def blend(strength, count, rows, table, out):
    """Takagi-Sugeno output (2): out = sum over the ``count`` fired rules of Phi_e * table[rows[e]]
    (``rows[e]`` the fired rule itself for per-rule consequents, or its chosen action)."""
    d = table.shape[1]
    for k in range(d):
        out[k] = 0.0
    for e in range(count):
        for k in range(d):
            out[k] += strength[e] * table[rows[e], k]


@njit(cache=True, error_model="numpy")
def vote(strength, count, actions, n_actions):
    """Discrete output: the action of largest total firing strength over the ``count`` fired
    rules (``actions[e]`` the action of fired rule e), lowest index on ties."""
    # Each action's total summed in the rules' order, without an array of totals (the same
    # sums; no allocation per step, and numba's np.zeros is not compiled for it).
    best = 0
    best_total = 0.0
    for a in range(n_actions):
        total = 0.0
        for e in range(count):
            if actions[e] == a:
                total += strength[e]
        if a == 0 or total > best_total:
            best = a
            best_total = total
    return best
