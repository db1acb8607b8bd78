"""Learned controllers as people and other fuzzy tools read them.

A global policy of MOFQL is a zero-order Takagi-Sugeno controller: one IF-THEN rule per cell of
the input grid, whose consequent is one action of the action set. :class:`Controller` holds
that controller with names for its inputs and their linguistic terms, and writes it as a rule
table and in the formats of other fuzzy-logic tools (:mod:`mofql.export`).

Names come from the environment where it declares them: ``observation_names`` (one name per
input) and ``observation_terms`` (per input, a mapping from a number of terms K to K names);
otherwise inputs are ``x0, x1, ...`` and terms ``T0, T1, ...`` (crisp states ``S0, S1, ...``).

The controller's output, for a continuous action, is sum_l Phi_l(x) a_l (2): the firing
strengths of a triangular partition (shoulders at both ends) sum to one, so this is also the
weighted average. For a Discrete action space the rules vote: the action with the largest
summed firing strength wins (the lowest index on ties).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mofql._validation import BoolArray, FloatArray, IntArray, check_format
from mofql.fuzzy import CrispPartition, RuleBase, partition_from_dict

CONTROLLER_FORMAT = "mofql-controller"
CONTROLLER_FORMAT_VERSION = 1
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def identifier(text: str, fallback: str) -> str:
    """``text`` as a name every target format accepts: letters, digits and underscores, not
    starting with a digit (other characters become underscores)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", text.strip())
    if not name or not _IDENTIFIER.fullmatch(name):
        name = f"{fallback}_{name}" if name else fallback
    return name


def _declared_names(env: Any, rule_base: RuleBase) -> tuple[list[str], list[list[str]]]:
    unwrapped = getattr(env, "unwrapped", env)
    names = list(getattr(unwrapped, "observation_names", None) or [])
    terms_by_input = list(getattr(unwrapped, "observation_terms", None) or [])
    inputs: list[str] = []
    terms: list[list[str]] = []
    for i, part in enumerate(rule_base.partitions):
        inputs.append(identifier(names[i], f"x{i}") if i < len(names) else f"x{i}")
        declared: Mapping[int, Sequence[str]] = (
            terms_by_input[i] if i < len(terms_by_input) and terms_by_input[i] else {}
        )
        words = declared.get(part.size)
        if words is not None and len(words) == part.size:
            terms.append([identifier(w, f"T{j}") for j, w in enumerate(words)])
        else:
            prefix = "S" if isinstance(part, CrispPartition) else "T"
            terms.append([f"{prefix}{j}" for j in range(part.size)])
    return inputs, terms


@dataclass(frozen=True, eq=False)
class Controller:
    """A learned zero-order Takagi-Sugeno controller with named inputs and terms.

    Attributes:
        rule_base: the input partitions and the rule grid.
        rule_actions: the action index of each rule, shape (M,).
        action_values: the action set, shape (|A|, d) (for a Discrete space, the indices).
        discrete: whether the rules vote for a Discrete action (else the output is the sum of
            the firing-weighted consequents).
        input_names: one name per input.
        term_names: per input, one name per membership function.
        output_names: one name per output dimension.
        label: what the controller is (e.g. the trade-off it was extracted for).
    """

    rule_base: RuleBase
    rule_actions: IntArray
    action_values: FloatArray
    discrete: bool
    input_names: tuple[str, ...]
    term_names: tuple[tuple[str, ...], ...]
    output_names: tuple[str, ...] = ("u",)
    label: str = ""

    def __post_init__(self) -> None:
        actions = np.asarray(self.rule_actions, dtype=np.int64)
        values = np.asarray(self.action_values, dtype=np.float64)
        if values.ndim == 1:
            values = values[:, None]
        if actions.shape != (self.rule_base.n_rules,):
            raise ValueError(
                f"rule_actions must have shape ({self.rule_base.n_rules},), got {actions.shape}"
            )
        if len(values) < 1 or actions.min() < 0 or actions.max() >= len(values):
            raise ValueError(f"rule_actions must lie in [0, {len(values) - 1}]")
        if len(self.input_names) != self.rule_base.n_inputs:
            raise ValueError(f"expected {self.rule_base.n_inputs} input names")
        for i, (names, part) in enumerate(
            zip(self.term_names, self.rule_base.partitions, strict=True)
        ):
            if len(names) != part.size:
                raise ValueError(f"input {i} needs {part.size} term names, got {len(names)}")
        if len(self.output_names) != values.shape[1]:
            raise ValueError(f"expected {values.shape[1]} output names")
        object.__setattr__(self, "rule_actions", actions)
        object.__setattr__(self, "action_values", values)

    @classmethod
    def from_policy(cls, policy: Any, env: Any = None) -> Controller:
        """The controller of a :class:`~mofql.agents.policy.FuzzyPolicy`, named from ``env``."""
        inputs, terms = _declared_names(env, policy.rule_base)
        d = policy.action_values.shape[1]
        unwrapped = getattr(env, "unwrapped", env)
        declared = list(getattr(unwrapped, "action_names", None) or [])
        outputs = [identifier(declared[k], f"u{k}") if k < len(declared) else
                   ("u" if d == 1 else f"u{k}") for k in range(d)]  # fmt: skip
        return cls(
            policy.rule_base, policy.rule_actions, policy.action_values, policy.discrete,
            tuple(inputs), tuple(tuple(t) for t in terms), tuple(outputs), policy.label,
        )  # fmt: skip

    # ---- evaluation (plain numpy: the reference the exports are checked against) ----------

    def memberships(self, i: int, value: float) -> FloatArray:
        """The membership of ``value`` in each term of input ``i``."""
        part = self.rule_base.partitions[i]
        if isinstance(part, CrispPartition):
            mu = np.zeros(part.size)
            s = round(value)
            if s == value and 0 <= s < part.size:
                mu[s] = 1.0
            return mu
        return triangular_memberships(np.asarray(part.centres), value)

    def firing(self, x: Any) -> FloatArray:
        """Phi_l(x) of every rule (the product of its terms' memberships), shape (M,)."""
        values = np.asarray(x, dtype=np.float64).reshape(-1)
        if values.shape != (self.rule_base.n_inputs,):
            raise ValueError(f"expected {self.rule_base.n_inputs} inputs, got {values.shape}")
        phi = np.ones(1)
        for i, v in enumerate(values):
            phi = np.outer(phi, self.memberships(i, float(v))).reshape(-1)
        return phi

    def output(self, x: Any) -> FloatArray:
        """The controller's output at ``x``: shape (d,); the winning action index (as a float)
        for a Discrete action."""
        phi = self.firing(x)
        if self.discrete:
            votes = np.bincount(self.rule_actions, weights=phi, minlength=len(self.action_values))
            return np.array([float(np.argmax(votes))])
        return phi @ self.action_values[self.rule_actions]

    # ---- rules in words ------------------------------------------------------------------

    def antecedent(self, rule: int) -> str:
        """Rule ``rule``'s IF part in words, e.g. ``x0 is T1 and x1 is T3``."""
        terms = self.rule_base.mf_indices(rule)
        return " and ".join(
            f"{name} is {self.term_names[i][j]}"
            for i, (name, j) in enumerate(zip(self.input_names, terms, strict=True))
        )

    def consequent(self, rule: int) -> str:
        """Rule ``rule``'s THEN part: the output value(s), or the action for a vote."""
        a = int(self.rule_actions[rule])
        if self.discrete:
            return f"action {int(self.action_values[a, 0])}"
        return ", ".join(
            f"{name} = {value:.6g}"
            for name, value in zip(self.output_names, self.action_values[a], strict=True)
        )

    # ---- the JSON schema -----------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The whole controller as JSON-ready data (the schema of docs/controllers.md)."""
        return {
            "format": CONTROLLER_FORMAT,
            "format_version": CONTROLLER_FORMAT_VERSION,
            "label": self.label,
            "inputs": [
                {"name": name, "partition": part.to_dict(), "terms": list(terms)}
                for name, part, terms in zip(
                    self.input_names, self.rule_base.partitions, self.term_names, strict=True
                )
            ],
            "outputs": list(self.output_names),
            "discrete": self.discrete,
            "actions": self.action_values.tolist(),
            "rules": [
                {"terms": list(self.rule_base.mf_indices(r)), "action": int(a)}
                for r, a in enumerate(self.rule_actions)
            ],
        }

    @classmethod
    def from_dict(cls, data: Any) -> Controller:
        """Inverse of :meth:`to_dict`; raises ValueError saying what is wrong."""
        check_format(data, CONTROLLER_FORMAT, CONTROLLER_FORMAT_VERSION, "controller")
        try:
            inputs = data["inputs"]
            rule_base = RuleBase([partition_from_dict(i["partition"]) for i in inputs])
            actions = np.zeros(rule_base.n_rules, dtype=np.int64)
            seen = np.zeros(rule_base.n_rules, dtype=bool)
            for rule in data["rules"]:
                index = rule_base.rule_index(rule["terms"])
                if seen[index]:
                    raise ValueError(f"rule {rule['terms']} is given twice")
                seen[index] = True
                actions[index] = int(rule["action"])
            if not seen.all():
                raise ValueError(
                    f"{int((~seen).sum())} of the {rule_base.n_rules} rules are missing"
                )
            return cls(
                rule_base, actions, np.asarray(data["actions"], dtype=np.float64),
                bool(data["discrete"]), tuple(str(i["name"]) for i in inputs),
                tuple(tuple(str(t) for t in i["terms"]) for i in inputs),
                tuple(str(o) for o in data["outputs"]), str(data.get("label", "")),
            )  # fmt: skip
        except KeyError as exc:
            raise ValueError(f"the controller has no entry {exc}") from None
        except TypeError as exc:
            raise ValueError(f"the controller has a value of the wrong type ({exc})") from None


def triangular_memberships(centres: FloatArray, value: float) -> FloatArray:
    """Memberships of ``value`` in a triangular partition with shoulders (Section 3.1)."""
    k = len(centres)
    mu = np.zeros(k)
    if k == 1 or value <= centres[0]:
        mu[0] = 1.0
        return mu
    if value >= centres[-1]:
        mu[-1] = 1.0
        return mu
    j = int(np.searchsorted(centres, value, side="right")) - 1
    width = centres[j + 1] - centres[j]
    right = (value - centres[j]) / width
    mu[j] = 1.0 - right
    mu[j + 1] = right
    return mu


__all__ = ["CONTROLLER_FORMAT", "Controller", "identifier", "triangular_memberships"]


def visited_rules(agent: Any) -> BoolArray:
    """Which rules training updated: some action's Q-set moved from the initial {0} (or, with
    the visits step size, was counted)."""
    counts = np.asarray(agent.counts)
    sets = np.asarray(agent.q_sets)
    moved: BoolArray = np.any(counts != 1, axis=1) | np.any(sets[:, :, 0, :] != 0.0, axis=(1, 2))
    visits = getattr(agent, "visits", None)
    if visits is not None:
        moved |= np.any(np.asarray(visits) > 0, axis=1)
    return moved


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
    for rule in range(controller.rule_base.n_rules):
        terms = controller.rule_base.mf_indices(rule)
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
    for i, part in enumerate(controller.rule_base.partitions):
        centres = part.centres
        point[i] = centres[len(centres) // 2]
    for i, v in (fixed or {}).items():
        point[i] = v
    axes = []
    for i in (x_input, y_input):
        c = controller.rule_base.partitions[i].centres
        if isinstance(controller.rule_base.partitions[i], CrispPartition):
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
