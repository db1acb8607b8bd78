"""Q-table layouts, the compiled side: where in the table's arrays a rule's Q-sets live.

A :class:`~mofql.kernels.bundles.QTable` holds its sets as rows: ``sets`` (rows, actions,
K_max, objectives), ``counts`` and ``visits`` (rows, actions); the first ``counts[r, a]``
vectors of ``sets[r, a]`` are a Q-set. Which row holds rule l is the layout's, said by data
rather than by code, so that every layout runs the same cached kernels:

- ``rows`` empty: a row per rule, the rule's own (the paper's table, allocated at once);
- ``rows`` of one entry per rule: rule l's row is ``rows[l]``, or, while that is -1 (the rule
  never updated), row 0, which keeps the initial set {0} and is never written. The update
  takes the next free row, ``used[0]``, for such a rule. Whoever makes the table leaves room:
  an update may take as many rows as rules fire at one state.

The Python side of a layout (making its arrays, saving them, naming it) is
:mod:`mofql.agents.qtables`.
"""

from __future__ import annotations

from numba import njit

__all__ = ["q_row"]


@njit(cache=True, error_model="numpy")
def q_row(q, rule, write):
    """The row of ``q``'s arrays that holds rule ``rule``'s Q-sets: to read (``write`` False)
    or to update (True, which takes a free row for a rule that has none yet)."""
    rows = q.rows
    if rows.shape[0] == 0:
        return rule
    row = rows[rule]
    if row >= 0:
        return row
    if not write:
        return 0
    row = q.used[0]
    q.used[0] = row + 1
    rows[rule] = row
    return row
