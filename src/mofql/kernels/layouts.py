"""Q-table layouts, the compiled side: where in the table's arrays a rule's Q-sets live.

A :class:`~mofql.kernels.bundles.QTable` holds its sets as rows: ``sets`` (rows, actions,
K_max, objectives), ``counts`` and ``visits`` (rows, actions); the first ``counts[r, a]``
vectors of ``sets[r, a]`` are a Q-set. Which row holds rule l is the layout's, said by data
rather than by code, so that every layout runs the same cached kernels:

- ``rows`` empty: a row per rule, the rule's own (the paper's table, allocated at once);
- ``rows`` of one entry per rule (``used`` of one entry): rule l's row is ``rows[l]``, or,
  while that is -1 (the rule never updated), row 0, which keeps the initial set {0} and is
  never written. The update takes the next free row, ``used[0]``, for such a rule.
- ``rows`` a hashed map (``used`` of two entries: the rows taken and the rules stored), for
  rule bases too large for an entry per rule: ``rows`` holds ``2 S`` values, S a power of two,
  slot s the pair (rule, row) at ``rows[2 s]`` and ``rows[2 s + 1]`` (rule -1: an empty slot);
  a rule is looked for from the slot its hash names onwards (:func:`hashed_row`). As above, a
  rule not stored reads row 0 and is given the next free row when first updated.

Whoever makes the table leaves room: an update may take as many rows as rules fire at one
state, and a hashed map must keep an empty slot.

The Python side of a layout (making its arrays, saving them, naming it) is
:mod:`mofql.agents.qtables`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["EMPTY", "hashed_row", "q_row", "store_pairs"]

#: The rule of an empty slot of a hashed map.
EMPTY = -1

# Fibonacci hashing: the rule times 2^64 / golden ratio, modulo 2^64.
_SPREAD = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True, error_model="numpy")
def q_row(q, rule, write):
    """The row of ``q``'s arrays that holds rule ``rule``'s Q-sets: to read (``write`` False)
    or to update (True, which takes a free row for a rule that has none yet)."""
    rows = q.rows
    if rows.shape[0] == 0:
        return rule
    if q.used.shape[0] == 2:
        return hashed_row(rows, q.used, rule, write)
    row = rows[rule]
    if row >= 0:
        return row
    if not write:
        return 0
    row = q.used[0]
    q.used[0] = row + 1
    rows[rule] = row
    return row


@njit(cache=True, error_model="numpy")
def _slot(rows, rule):
    """The slot of the hashed map ``rows`` that holds ``rule``, or the empty slot where it would
    go: linear probing from the slot its hash names (Fibonacci hashing, the high bits)."""
    mask = rows.shape[0] // 2 - 1
    slot = np.int64((np.uint64(rule) * _SPREAD) >> np.uint64(32)) & mask
    while rows[2 * slot] != rule and rows[2 * slot] != EMPTY:
        slot = (slot + 1) & mask
    return slot


@njit(cache=True, error_model="numpy")
def hashed_row(rows, used, rule, write):
    """:func:`q_row` in a hashed map ``rows``: the rule's row, row 0 for a rule not stored (to
    read), or a new row stored for it (to update, ``write`` True)."""
    slot = _slot(rows, rule)
    if rows[2 * slot] == rule:
        return rows[2 * slot + 1]
    if not write:
        return 0
    row = used[0]
    used[0] = row + 1
    used[1] += 1
    rows[2 * slot] = rule
    rows[2 * slot + 1] = row
    return row


@njit(cache=True, error_model="numpy")
def store_pairs(rows, rules, table_rows):
    """Store the pairs (``rules[i]``, ``table_rows[i]``) in the empty hashed map ``rows`` (for a
    map made larger, or read back from a file); the rules must be distinct."""
    for i in range(rules.shape[0]):
        slot = _slot(rows, rules[i])
        rows[2 * slot] = rules[i]
        rows[2 * slot + 1] = table_rows[i]
