"""Learned controllers as people and other fuzzy tools read them.

A global policy of MOFQL is a zero-order Takagi-Sugeno controller: one IF-THEN rule per cell of
the input grid, whose consequent is one action of the action set. The policy object
(:class:`~mofql.agents.controller.FuzzyPolicy`, also named :class:`Controller` here) carries
names for its inputs, terms and outputs; this module lists its rules as a table (with the
Q-vectors training left behind them) and draws its control surface; :mod:`mofql.export` writes
it in the formats of other fuzzy-logic tools.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from mofql._validation import BoolArray, FloatArray
from mofql.agents.controller import CONTROLLER_FORMAT, FuzzyPolicy, identifier
from mofql.fuzzy import CrispPartition
from mofql.fuzzy.placed import PlacedRules

#: The controller is the policy object itself (one class, two names).
Controller = FuzzyPolicy

__all__ = ["CONTROLLER_FORMAT", "Controller", "format_rule_table", "identifier", "rule_table"]


def visited_rules(agent: Any) -> BoolArray:
    """Which rules training updated: some action's Q-set moved from the initial {0} (or, with
    the visits step size, was counted)."""
    table = agent.table
    counts = np.asarray(table.counts)
    sets = np.asarray(table.sets)
    moved = np.any(counts != 1, axis=1) | np.any(sets[:, :, 0, :] != 0.0, axis=(1, 2))
    moved |= np.any(np.asarray(table.visits) > 0, axis=1)
    by_rule: BoolArray = moved[table.rows()]
    return by_rule


def rule_table(
    agent: Any,
    controller: Controller,
    *,
    visited_only: bool = False,
    where: Mapping[str, str] | None = None,
) -> list[dict[str, Any]]:
    """One row per rule of ``controller`` (a policy of ``agent``): its number, antecedent in
    words, consequent, whether training visited it, and the non-dominated Q-vectors of the
    action it takes. ``where`` keeps the rules whose input ``name`` is term ``term``."""
    filters: dict[int, int] = {}
    rb = controller.rule_base
    placed = isinstance(rb, PlacedRules)
    if placed and where:
        raise ValueError("rules placed where the agent went have centres, not terms: no --where")
    for name, term in (where or {}).items():
        if name not in controller.input_names:
            raise ValueError(
                f"no input {name!r}; the inputs are {', '.join(controller.input_names)}"
            )
        i = controller.input_names.index(name)
        if term not in controller.term_names[i]:
            raise ValueError(
                f"input {name} has no term {term!r}; its terms are "
                f"{', '.join(controller.term_names[i])}"
            )
        filters[i] = controller.term_names[i].index(term)
    visited = visited_rules(agent)
    rows = []
    # A pool of placed rules lists the rules placed so far (the others never fire).
    n_rules = rb.placed if isinstance(rb, PlacedRules) else rb.n_rules
    for rule in range(n_rules):
        if filters:
            terms = controller.rule_grid().mf_indices(rule)
            if any(terms[i] != j for i, j in filters.items()):
                continue
        if visited_only and not visited[rule]:
            continue
        action = int(controller.rule_actions[rule])
        rows.append({
            "rule": rule,
            "if": controller.antecedent(rule),
            "then": controller.consequent(rule),
            "action": action,
            "visited": bool(visited[rule]),
            "q_vectors": agent.q_set(rule, action).tolist(),
        })  # fmt: skip
    return rows


def format_rule_table(rows: Sequence[Mapping[str, Any]], fmt: str = "markdown") -> str:
    """Rows of :func:`rule_table` as a Markdown table or CSV."""

    def vectors(q: Sequence[Sequence[float]]) -> str:
        return "; ".join("(" + ", ".join(f"{v:.4g}" for v in vec) + ")" for vec in q)

    def extremes(q: Sequence[Sequence[float]]) -> str:
        # The table stays readable: a set's two ends (its vectors are sorted by objective 1
        # with two objectives); the CSV holds every vector.
        if len(q) <= 2:
            return vectors(q)
        return f"{len(q)} vectors, {vectors([q[0]])} to {vectors([q[-1]])}"

    header = ["rule", "if", "then", "visited", "Q-vectors of the action"]
    body = [[str(r["rule"]), r["if"], r["then"], "yes" if r["visited"] else "no",
             extremes(r["q_vectors"])] for r in rows]  # fmt: skip
    if fmt == "csv":
        import csv
        import io

        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["rule", "if", "then", "action", "visited", "q_vectors"])
        for r in rows:
            writer.writerow([r["rule"], r["if"], r["then"], r["action"], r["visited"],
                             vectors(r["q_vectors"])])  # fmt: skip
        return buf.getvalue()
    if fmt != "markdown":
        raise ValueError(f"unknown table format {fmt!r}; expected markdown or csv")
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(["---"] * len(header)) + " |"]
    lines += ["| " + " | ".join(cells) + " |" for cells in body]
    return "\n".join(lines) + "\n"


def control_surface(
    controller: Controller,
    x_input: int,
    y_input: int,
    fixed: Mapping[int, float] | None = None,
    n: int = 101,
    output: int = 0,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The controller's output over a grid of two inputs, the others held fixed.

    Args:
        x_input, y_input: the two inputs varied, over their partitions' ranges.
        fixed: values of the other inputs; by default the middle centre of each.
        n: grid points per axis.
        output: which output dimension.

    Returns:
        (xs, ys, z), z[j, i] the output at (xs[i], ys[j]).
    """
    k = controller.rule_base.n_inputs
    if k < 2 or x_input == y_input or not (0 <= x_input < k and 0 <= y_input < k):
        raise ValueError(f"choose two different inputs of the {k}")
    point = np.zeros(k)
    for i, part in enumerate(controller.rule_grid().partitions):
        centres = part.centres
        point[i] = centres[len(centres) // 2]
    for i, v in (fixed or {}).items():
        point[i] = v
    axes = []
    for i in (x_input, y_input):
        c = controller.rule_grid().partitions[i].centres
        if isinstance(controller.rule_grid().partitions[i], CrispPartition):
            axes.append(np.arange(len(c), dtype=np.float64))
        else:
            axes.append(np.linspace(c[0], c[-1], n))
    xs, ys = axes
    z = np.empty((len(ys), len(xs)))
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            point[x_input], point[y_input] = x, y
            z[j, i] = controller.output(point)[output]
    return xs, ys, z
