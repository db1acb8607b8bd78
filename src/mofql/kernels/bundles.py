"""The learning step's data model: what the compiled step works on, as named bundles.

A fuzzy Q-learner's state is a handful of bundles (namedtuples of arrays and scalars, which
numba compiles as structs):

- :class:`~mofql.fuzzy.kernels.RuleGrid`, the rule base as flat arrays
  (``RuleBase.grid``);
- :class:`QTable`, MOFQL's Q-sets: ``sets[l, a, :counts[l, a]]`` is q(l, a);
- :class:`Firing`, the rules fired at the current state with their strengths and chosen
  actions, and the rules fired at the next one;
- :class:`Draws`, the uniform random numbers the step consumes, drawn in advance by the agent
  from its numpy Generator (the same stream as drawing one value at a time);
- :class:`MOFQLParams` / :class:`FQLParams`, the hyper-parameters by name (FQL's selector
  code included);
- :class:`~mofql.kernels.variants.StepVariants`, MOFQL's variant codes, which fix what numba
  compiles (the tables that name them are :data:`mofql.kernels.selectors.SELECTOR_CODES`,
  :data:`mofql.kernels.qtable.TARGET_CODES`, :data:`mofql.kernels.update.PAIRING_CODES` and
  :data:`mofql.kernels.update.PRUNING_CODES`);
- :class:`MOFQLScratch`, the buffers of one step, with the two-objective
  :class:`~mofql.pareto.workspace.Workspace`.

From Python the step is entered through one :class:`StepState` (a numba structref holding the
bundles), because numba unboxes one structref much faster than the same arrays one by one or as
a tuple (docs/performance.md has the figures).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

from numba import njit, types
from numba.experimental import structref

from mofql.fuzzy.kernels import RuleGrid

__all__ = [
    "ALPHA",
    "EPSILON",
    "Draws",
    "FQLParams",
    "Firing",
    "MOFQLParams",
    "MOFQLScratch",
    "QTable",
    "RuleGrid",
    "StepState",
    "new_step_state",
]


#: MOFQL's Q-table, by rows: ``sets`` of shape (rows, actions, K_max, objectives) and
#: ``counts`` of shape (rows, actions); the first ``counts[r, a]`` vectors of ``sets[r, a]``
#: are the Q-set of the rule whose row is r and action a. ``visits`` (rows, actions) sums the
#: firing strengths of a set's updates, for the visit-count step size (kept at 0 by the other
#: schedules). ``rows`` and ``used`` are the layout: empty ``rows`` for a row per rule, else
#: each rule's row (-1 before its first update) and ``used[0]`` the rows taken
#: (:mod:`mofql.kernels.layouts`).
QTable = namedtuple("QTable", ["sets", "counts", "visits", "rows", "used"])

#: The rules fired at the current state (``index``, ``strength``, their chosen action
#: ``choice``, and how many: ``count[0]``) and at the next state (``next_index``,
#: ``next_strength``). Each has room for the 2^n rules that can fire.
Firing = namedtuple(
    "Firing", ["index", "strength", "choice", "count", "next_index", "next_strength"]
)

#: Uniform draws in [0, 1): the step reads ``uniforms[position[0]]`` and advances ``position``.
Draws = namedtuple("Draws", ["uniforms", "position"])

#: Where the episode's rates are in ``params.rates``: the learning rate and the exploration
#: rate. They change at every episode (the schedules of :mod:`mofql.agents.config`), so they
#: live in an array the agent writes, and everything else in the state stays as it was made.
ALPHA, EPSILON = 0, 1

#: MOFQL's hyper-parameters as the step uses them (its variants, which fix what is compiled,
#: are the StepState's ``variants``). ``rates`` holds the episode's learning and exploration
#: rates (:data:`ALPHA`, :data:`EPSILON`); ``fixed_ref`` is the selection reference point,
#: used when ``use_fixed_ref``; ``angles`` (two objectives) or ``weights`` (more) are the H
#: lines of (21); ``action_values`` the action set, combined by vote when ``discrete``. With
#: ``visit_power`` p > 0 (the visit-count step size) an update of q(l, a) steps by
#: phi max(alpha_floor, alpha / max(1, n)^p), n = ``visits[l, a]``.
MOFQLParams = namedtuple(
    "MOFQLParams",
    ["gamma", "tau", "rates", "k_max", "use_fixed_ref", "fixed_ref", "angles", "weights",
     "action_values", "discrete", "visit_power", "alpha_floor"],
)  # fmt: skip

#: FQL's hyper-parameters: as :class:`MOFQLParams`, with the FQL selector codes.
FQLParams = namedtuple(
    "FQLParams", ["gamma", "tau", "rates", "selector", "action_values", "discrete"]
)

#: One MOFQL step's buffers: a rule's ``union`` of Q-sets and the action ``owner`` of each row,
#: per-action ``scores`` and ``probs``, the H global Q-functions ``q_star`` of (22), the
#: ``candidates`` of the general update, the two-objective workspace ``work``, and the
#: episode's exploration direction of the direction-greedy selector (``direction_angle`` (1,)
#: for two objectives, ``direction_weight`` (1, n) beyond).
MOFQLScratch = namedtuple(
    "MOFQLScratch",
    ["union", "owner", "scores", "probs", "q_star", "candidates", "work", "direction_angle",
     "direction_weight"],
)  # fmt: skip


@structref.register
class StepStateType(types.StructRef):
    """The numba type of :class:`StepState`."""

    def preprocess_fields(self, fields: Any) -> Any:
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class StepState(structref.StructRefProxy):
    """Everything one learning step reads and writes, as one object for the compiled step.

    Fields: ``grid`` (:class:`~mofql.fuzzy.kernels.RuleGrid`), ``q`` (a :class:`QTable` for
    MOFQL, the (rules, actions) array of q-values for FQL), ``params``, ``firing``
    (:class:`Firing`), ``draws`` (:class:`Draws`), ``scratch`` (:class:`MOFQLScratch`, or the
    probabilities buffer for FQL) and ``out``, the controller's output. The arrays are shared
    with the agent, not copied: an agent makes its state once and changes only what the arrays
    hold (the rates of each episode among them). ``variants``
    (:class:`~mofql.kernels.variants.StepVariants`) are the variant codes the step is compiled
    for (FQL's step does not read them).
    """


structref.define_proxy(
    StepState, StepStateType,
    ["grid", "q", "params", "firing", "draws", "scratch", "out", "variants"],
)  # fmt: skip


@njit(cache=True, error_model="numpy")
def new_step_state(grid, q, params, firing, draws, scratch, out, variants):
    """A :class:`StepState` of these bundles (compiled, so that making one is cached too)."""
    return StepState(grid, q, params, firing, draws, scratch, out, variants)
