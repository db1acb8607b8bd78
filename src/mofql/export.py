"""A learned controller in the formats other tools read (``mofql export``).

- ``json``: the whole controller in mofql's schema (:meth:`Controller.to_dict`), which
  :func:`load_controller` reads back;
- ``python``: a standalone module that evaluates the controller with numpy alone;
- ``fll``: the FuzzyLite Language, a Takagi-Sugeno engine (product AND, weighted average) that
  fuzzylite and pyfuzzylite load.

Numbers are written with 17 significant digits, so that an exported controller gives the same
outputs as mofql's to the last bits of rounding. A Discrete action space's vote (the action
with the largest summed firing strength) has no counterpart in FLL: that format refuses it.
"""

from __future__ import annotations

import json
from pathlib import Path

from mofql._io import atomic_write_text, read_json
from mofql.controllers import Controller
from mofql.fuzzy import CrispPartition

FORMATS = ("json", "python", "fll")


def _num(value: float) -> str:
    return repr(float(value))


def to_json(controller: Controller) -> str:
    return json.dumps(controller.to_dict(), indent=2) + "\n"


def load_controller(path: str | Path) -> Controller:
    """Read a controller written by ``mofql export --format json``."""
    try:
        return Controller.from_dict(read_json(path))
    except ValueError as exc:
        message = str(exc)
        raise ValueError(message if str(path) in message else f"{path}: {message}") from None


def _term_shapes(controller: Controller, i: int) -> list[tuple[str, str]]:
    """(name, FLL term) of every membership function of input ``i``."""
    part = controller.rule_base.partitions[i]
    names = controller.term_names[i]
    if isinstance(part, CrispPartition):
        return [(n, f"Rectangle {_num(s - 0.5)} {_num(s + 0.5)}") for s, n in enumerate(names)]
    c = part.centres
    if len(c) == 1:
        return [(names[0], "Constant 1.0")]
    shapes = [(names[0], f"Ramp {_num(c[1])} {_num(c[0])}")]  # a falling ramp: the shoulder
    for j in range(1, len(c) - 1):
        shapes.append((names[j], f"Triangle {_num(c[j - 1])} {_num(c[j])} {_num(c[j + 1])}"))
    shapes.append((names[-1], f"Ramp {_num(c[-2])} {_num(c[-1])}"))
    return shapes


def _input_range(controller: Controller, i: int) -> tuple[float, float]:
    part = controller.rule_base.partitions[i]
    if isinstance(part, CrispPartition):
        return 0.0, float(part.size - 1)
    return part.centres[0], part.centres[-1]


def to_fll(controller: Controller) -> str:
    """The controller in the FuzzyLite Language."""
    if controller.discrete:
        raise ValueError(
            "a Discrete action's vote cannot be written in FLL: export it as json or python"
        )
    lines = ["Engine: mofql_controller", f"description: {controller.label or 'mofql policy'}"]
    for i, name in enumerate(controller.input_names):
        lo, hi = _input_range(controller, i)
        lines += [f"InputVariable: {name}", "  enabled: true", f"  range: {_num(lo)} {_num(hi)}",
                  "  lock-range: false"]  # fmt: skip
        lines += [f"  term: {term} {shape}" for term, shape in _term_shapes(controller, i)]
    values = controller.action_values
    for k, name in enumerate(controller.output_names):
        lines += [f"OutputVariable: {name}", "  enabled: true",
                  f"  range: {_num(values[:, k].min())} {_num(values[:, k].max())}",
                  "  lock-range: false", "  aggregation: none",
                  "  defuzzifier: WeightedAverage TakagiSugeno", "  default: nan",
                  "  lock-previous: false"]  # fmt: skip
        lines += [f"  term: a{a} Constant {_num(values[a, k])}" for a in range(len(values))]
    lines += ["RuleBlock: rules", "  enabled: true", "  conjunction: AlgebraicProduct",
              "  disjunction: none", "  implication: none", "  activation: General"]  # fmt: skip
    for rule, action in enumerate(controller.rule_actions):
        then = " and ".join(f"{name} is a{action}" for name in controller.output_names)
        lines.append(f"  rule: if {controller.antecedent(rule)} then {then}")
    return "\n".join(lines) + "\n"


PYTHON_TEMPLATE = '''"""A fuzzy controller learned by mofql{label}; it needs numpy alone.

    from {module} import output
    output([x0, x1, ...])  # the action (for a vote: the action index)

Inputs: {inputs}. Outputs: {outputs}.
"""

import numpy as np

# Per input: ("triangular", centres) with shoulders at both ends, or ("crisp", n_states).
PARTITIONS = {partitions}
# Rule r's membership of input i is TERMS[r][i]; its consequent is ACTIONS[RULE_ACTIONS[r]].
TERMS = {terms}
RULE_ACTIONS = {rule_actions}
ACTIONS = {actions}
DISCRETE = {discrete}


def memberships(kind, data, value):
    if kind == "crisp":
        mu = np.zeros(data)
        s = int(round(value))
        if s == value and 0 <= s < data:
            mu[s] = 1.0
        return mu
    c = np.asarray(data, dtype=float)
    mu = np.zeros(len(c))
    if len(c) == 1 or value <= c[0]:
        mu[0] = 1.0
    elif value >= c[-1]:
        mu[-1] = 1.0
    else:
        j = int(np.searchsorted(c, value, side="right")) - 1
        right = (value - c[j]) / (c[j + 1] - c[j])
        mu[j], mu[j + 1] = 1.0 - right, right
    return mu


def output(x):
    """The controller's output at the input vector x."""
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.shape != (len(PARTITIONS),):
        raise ValueError(f"expected {{len(PARTITIONS)}} inputs, got {{x.shape}}")
    mu = [memberships(kind, data, float(v)) for (kind, data), v in zip(PARTITIONS, x)]
    phi = np.ones(1)
    for m in mu:
        phi = np.outer(phi, m).reshape(-1)
    actions = np.asarray(ACTIONS, dtype=float)
    rule_actions = np.asarray(RULE_ACTIONS)
    if DISCRETE:
        votes = np.bincount(rule_actions, weights=phi, minlength=len(actions))
        return np.array([float(np.argmax(votes))])
    return phi @ actions[rule_actions]
'''


def to_python(controller: Controller, module: str = "controller") -> str:
    """A standalone Python module (numpy only) whose ``output(x)`` is the controller's."""
    partitions = [
        ("crisp", p.size) if isinstance(p, CrispPartition) else ("triangular", list(p.centres))
        for p in controller.rule_base.partitions
    ]
    rb = controller.rule_base
    return PYTHON_TEMPLATE.format(
        label=f" ({controller.label})" if controller.label else "",
        module=module,
        inputs=", ".join(controller.input_names),
        outputs=", ".join(controller.output_names),
        partitions=repr(partitions),
        terms=repr([list(rb.mf_indices(r)) for r in range(rb.n_rules)]),
        rule_actions=repr([int(a) for a in controller.rule_actions]),
        actions=repr(controller.action_values.tolist()),
        discrete=repr(controller.discrete),
    )


def export(controller: Controller, fmt: str, path: str | Path | None = None) -> str:
    """The controller in format ``fmt`` (one of :data:`FORMATS`), written to ``path`` if given."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    if fmt == "json":
        text = to_json(controller)
    elif fmt == "python":
        module = Path(path).stem if path is not None else "controller"
        text = to_python(controller, module)
    else:
        text = to_fll(controller)
    if path is not None:
        atomic_write_text(path, text)
    return text
