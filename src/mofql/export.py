"""A learned controller in the formats other tools read (``mofql export``).

- ``json``: the whole controller in mofql's schema (:meth:`Controller.to_dict`), which
  :func:`load_controller` reads back;
- ``python``: a standalone module that evaluates the controller with numpy alone, by the
  source of mofql's own firing and output kernels;
- ``fll``: the FuzzyLite Language, a Takagi-Sugeno engine (product AND, weighted average) that
  fuzzylite and pyfuzzylite load;
- ``fis``: MATLAB's Fuzzy Logic Toolbox, a Sugeno system (AndMethod prod, DefuzzMethod wtaver):
  shoulders are ``trapmf`` with an infinite side, crisp states ``trimf`` peaking at the state;
- ``fcl``: IEC 61131-7 Fuzzy Control Language: point-list terms, singleton outputs, ``COGS``
  (the weighted average of singletons) with ``ACCU : BSUM`` (the activations of a term add up;
  they never exceed 1, the firing strengths summing to 1).

:func:`read_fis` and :func:`read_fcl` read back what :func:`to_fis` and :func:`to_fcl` write
(the round trip is exact), so that each file can be checked without the tools it is for.

Numbers are written with 17 significant digits, so that an exported controller gives the same
outputs as mofql's to the last bits of rounding. A Discrete action space's vote (the action
with the largest summed firing strength) has no counterpart in FLL, FIS or FCL, which refuse
it; nor has a placed rule base's "the k nearest rules" in FIS or FCL (FLL's Highest k has).
"""

from __future__ import annotations

import inspect
import json
from pathlib import Path
from typing import Any

import numpy as np

from mofql import export_fll as fll
from mofql.controllers import Controller
from mofql.export_fll import num as _num
from mofql.files import atomic_write_text, read_json
from mofql.fuzzy import CrispPartition, RuleBase
from mofql.fuzzy import kernels as fuzzy_kernels
from mofql.fuzzy.placed import PlacedRules, fire_placed
from mofql.kernels import step

FORMATS = ("json", "python", "fll", "fis", "fcl")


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
    part = controller.rule_grid().partitions[i]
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
    part = controller.rule_grid().partitions[i]
    if isinstance(part, CrispPartition):
        return 0.0, float(part.size - 1)
    return part.centres[0], part.centres[-1]


def to_fll(controller: Controller) -> str:
    """The controller in the FuzzyLite Language (placed rules: :mod:`mofql.export_fll`)."""
    _no_vote(controller, "FLL")
    if isinstance(controller.rule_base, PlacedRules):
        return fll.placed_fll(controller, controller.rule_base)
    lines = ["Engine: mofql_controller", f"description: {controller.label or 'mofql policy'}"]
    for i, name in enumerate(controller.input_names):
        lo, hi = _input_range(controller, i)
        lines += [f"InputVariable: {name}", "  enabled: true", f"  range: {_num(lo)} {_num(hi)}",
                  "  lock-range: false"]  # fmt: skip
        lines += [f"  term: {term} {shape}" for term, shape in _term_shapes(controller, i)]
    lines += fll.output_lines(controller) + fll.rule_block_head("General")
    for rule, action in enumerate(controller.rule_actions):
        then = " and ".join(f"{name} is a{action}" for name in controller.output_names)
        lines.append(f"  rule: if {controller.antecedent(rule)} then {then}")
    return "\n".join(lines) + "\n"


# The parts of the Python export that both kinds of rule base share: the module's head (its
# own words follow), then the consequents, the kernels and the output's first lines, then its
# last lines; each kind fills the tables and the firing between them.
_PY_HEAD = '''"""A fuzzy controller learned by mofql{label}; it needs numpy alone.

    from {module} import output
    output([x0, x1, ...])  # the action (for a vote: the action index)

Inputs: {inputs}. Outputs: {outputs}.
'''
_PY_CONSEQUENTS = '''# Rule r's consequent is ACTIONS[RULE_ACTIONS[r]].
RULE_ACTIONS = np.array({rule_actions}, dtype=np.int64)
ACTIONS = np.array({actions}, dtype=float)
DISCRETE = {discrete}


{kernels}

def output(x):
    """The controller's output at the input vector x."""
    x = np.asarray(x, dtype=float).reshape(-1)
'''
_PY_OUTPUT = """    out = np.empty(ACTIONS.shape[1])
    controller_output(strength, count, RULE_ACTIONS[index[:count]], ACTIONS, DISCRETE, out)
    return out
"""

PYTHON_TEMPLATE = (
    _PY_HEAD
    + '''
The functions below are mofql's own firing (3) and output (2), the code its agents run compiled.
"""

import numpy as np

TRIANGULAR = {triangular}
CRISP = {crisp}
# The rule grid: every input's centres end to end, the offsets into them, each input's kind and
# the strides of the rule numbering (rule = sum_i term_i * STRIDES[i]).
CENTRES = np.array({centres}, dtype=float)
OFFSETS = np.array({offsets}, dtype=np.int64)
KINDS = np.array({kinds}, dtype=np.int64)
STRIDES = np.array({strides}, dtype=np.int64)
MAX_FIRED = {max_fired}
'''
    + _PY_CONSEQUENTS
    + """    if x.shape != (len(KINDS),):
        raise ValueError(f"expected {{len(KINDS)}} inputs, got {{x.shape}}")
    for i in range(len(KINDS)):
        size = OFFSETS[i + 1] - OFFSETS[i]
        if KINDS[i] == CRISP and (x[i] != int(x[i]) or not 0 <= x[i] < size):
            raise ValueError(f"x[{{i}}] must be an integer state in [0, {{size - 1}}]")
    index = np.empty(MAX_FIRED, dtype=np.int64)
    strength = np.empty(MAX_FIRED)
    count = fire(x, CENTRES, OFFSETS, KINDS, STRIDES, index, strength)
"""
    + _PY_OUTPUT
)

PLACED_PYTHON_TEMPLATE = (
    _PY_HEAD
    + '''
Its rules were placed where the agent went: each input vector fires its FIRED nearest rules
(in units of the inputs' ranges) with normalised Gaussian strengths. The functions below are
mofql's own firing and output (2), the code its agents run compiled.
"""

import math
from collections import namedtuple

import numpy as np

PlacedGrid = namedtuple(
    "PlacedGrid",
    ["low", "scale", "centres", "count", "radius2", "spread", "fired", "placing", "u"],
)
# The inputs' lows and 1 / (high - low), the rules' centres in those units, the squared radius,
# 1 / (2 radius^2) and how many rules fire; it places no rule (placing 0).
CENTRES = np.array({centres}, dtype=float)
GRID = PlacedGrid(
    np.array({low}, dtype=float), np.array({scale}, dtype=float), CENTRES,
    np.array([len(CENTRES)], dtype=np.int64), {radius2!r}, {spread!r}, {fired},
    np.zeros(1, dtype=np.int64), np.zeros(CENTRES.shape[1]),
)
'''
    + _PY_CONSEQUENTS
    + """    if x.shape != (CENTRES.shape[1],):
        raise ValueError(f"expected {{CENTRES.shape[1]}} inputs, got {{x.shape}}")
    index = np.empty(GRID.fired, dtype=np.int64)
    strength = np.empty(GRID.fired)
    count = fire_placed(GRID, x, index, strength)
"""
    + _PY_OUTPUT
)


def _plain_source(kernel: Any) -> str:
    """A compiled kernel's Python source without its decorators."""
    lines = inspect.getsource(kernel.py_func).splitlines()
    while lines[0].startswith("@"):
        lines.pop(0)
    return "\n".join(lines) + "\n"


def to_python(controller: Controller, module: str = "controller") -> str:
    """A standalone Python module (numpy only) whose ``output(x)`` is the controller's: the
    source of mofql's firing and output kernels, run as plain Python over the controller's
    tables."""
    if isinstance(controller.rule_base, PlacedRules):
        return _placed_python(controller, controller.rule_base, module)
    rb = controller.rule_grid("a python export")
    kernels = (fuzzy_kernels.fire, fuzzy_kernels.blend, fuzzy_kernels.vote,
               step.controller_output)  # fmt: skip
    return PYTHON_TEMPLATE.format(
        label=f" ({controller.label})" if controller.label else "",
        module=module,
        inputs=", ".join(controller.input_names),
        outputs=", ".join(controller.output_names),
        triangular=fuzzy_kernels.TRIANGULAR,
        crisp=fuzzy_kernels.CRISP,
        centres=repr([float(c) for c in rb.centres]),
        offsets=repr(rb.offsets.tolist()),
        kinds=repr(rb.kinds.tolist()),
        strides=repr(rb.strides.tolist()),
        max_fired=rb.max_fired,
        rule_actions=repr([int(a) for a in controller.rule_actions]),
        actions=repr(controller.action_values.tolist()),
        discrete=repr(controller.discrete),
        kernels="\n\n".join(_plain_source(k) for k in kernels),
    )


def _placed_python(controller: Controller, rb: PlacedRules, module: str) -> str:
    grid = rb.grid
    kernels = (fire_placed, fuzzy_kernels.blend, fuzzy_kernels.vote, step.controller_output)
    return PLACED_PYTHON_TEMPLATE.format(
        label=f" ({controller.label})" if controller.label else "",
        module=module,
        inputs=", ".join(controller.input_names),
        outputs=", ".join(controller.output_names),
        centres=repr(grid.centres[: rb.placed].tolist()),
        low=repr(grid.low.tolist()),
        scale=repr(grid.scale.tolist()),
        radius2=float(grid.radius2),
        spread=float(grid.spread),
        fired=int(grid.fired),
        rule_actions=repr([int(a) for a in controller.rule_actions[: rb.placed]]),
        actions=repr(controller.action_values.tolist()),
        discrete=repr(controller.discrete),
        kernels="\n\n".join(_plain_source(k) for k in kernels),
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
    elif fmt == "fll":
        text = to_fll(controller)
    elif fmt == "fis":
        text = to_fis(controller)
    else:
        text = to_fcl(controller)
    if path is not None:
        atomic_write_text(path, text)
    return text


def _no_vote(controller: Controller, fmt: str) -> None:
    if controller.discrete:
        raise ValueError(
            f"a Discrete action's vote cannot be written in {fmt}: export it as json or python"
        )


def _no_placed(controller: Controller, fmt: str) -> None:
    if isinstance(controller.rule_base, PlacedRules):
        raise ValueError(
            f"{fmt} cannot say that a state fires only its {controller.rule_base.fired} nearest "
            "placed rules: export this controller as fll, json or python"
        )


def _fis_num(value: float) -> str:
    if value == float("inf"):
        return "inf"
    if value == float("-inf"):
        return "-inf"
    return _num(value)


def _fis_mfs(controller: Controller, i: int) -> list[tuple[str, str, list[float]]]:
    """(name, MATLAB membership type, parameters) of every term of input ``i``."""
    inf = float("inf")
    part = controller.rule_grid().partitions[i]
    names = controller.term_names[i]
    if isinstance(part, CrispPartition):
        return [(n, "trimf", [s - 1.0, float(s), s + 1.0]) for s, n in enumerate(names)]
    c = list(part.centres)
    if len(c) == 1:
        return [(names[0], "trapmf", [-inf, -inf, inf, inf])]
    mfs = [(names[0], "trapmf", [-inf, -inf, c[0], c[1]])]
    mfs += [(names[j], "trimf", [c[j - 1], c[j], c[j + 1]]) for j in range(1, len(c) - 1)]
    mfs.append((names[-1], "trapmf", [c[-2], c[-1], inf, inf]))
    return mfs


def to_fis(controller: Controller) -> str:
    """The controller as a MATLAB Fuzzy Logic Toolbox ``.fis`` file (a Sugeno system)."""
    _no_vote(controller, "fis")
    _no_placed(controller, "FIS")
    rb = controller.rule_grid("FIS")
    values = controller.action_values
    lines = ["[System]", "Name='mofql_controller'", "Type='sugeno'", "Version=2.0",
             f"NumInputs={rb.n_inputs}", f"NumOutputs={values.shape[1]}",
             f"NumRules={rb.n_rules}", "AndMethod='prod'", "OrMethod='probor'",
             "ImpMethod='prod'", "AggMethod='sum'", "DefuzzMethod='wtaver'"]  # fmt: skip
    for i, name in enumerate(controller.input_names):
        lo, hi = _input_range(controller, i)
        mfs = _fis_mfs(controller, i)
        lines += ["", f"[Input{i + 1}]", f"Name='{name}'", f"Range=[{_num(lo)} {_num(hi)}]",
                  f"NumMFs={len(mfs)}"]  # fmt: skip
        lines += [f"MF{j + 1}='{n}':'{kind}',[{' '.join(_fis_num(v) for v in params)}]"
                  for j, (n, kind, params) in enumerate(mfs)]  # fmt: skip
    for k, name in enumerate(controller.output_names):
        lines += ["", f"[Output{k + 1}]", f"Name='{name}'",
                  f"Range=[{_num(values[:, k].min())} {_num(values[:, k].max())}]",
                  f"NumMFs={len(values)}"]  # fmt: skip
        lines += [f"MF{a + 1}='a{a}':'constant',[{_num(values[a, k])}]"
                  for a in range(len(values))]  # fmt: skip
    lines += ["", "[Rules]"]
    for rule, action in enumerate(controller.rule_actions):
        terms = " ".join(str(j + 1) for j in rb.mf_indices(rule))
        outs = " ".join(str(int(action) + 1) for _ in controller.output_names)
        lines.append(f"{terms}, {outs} (1) : 1")
    return "\n".join(lines) + "\n"


def to_fcl(controller: Controller) -> str:
    """The controller in IEC 61131-7 Fuzzy Control Language."""
    _no_vote(controller, "fcl")
    _no_placed(controller, "FCL")
    values = controller.action_values
    lines = ["FUNCTION_BLOCK mofql_controller", "", "VAR_INPUT"]
    lines += [f"    {name} : REAL;" for name in controller.input_names]
    lines += ["END_VAR", "", "VAR_OUTPUT"]
    lines += [f"    {name} : REAL;" for name in controller.output_names]
    lines += ["END_VAR"]
    for i, name in enumerate(controller.input_names):
        part = controller.rule_grid().partitions[i]
        lines += ["", f"FUZZIFY {name}"]
        names = controller.term_names[i]
        if isinstance(part, CrispPartition):
            points = [[(s - 1.0, 0.0), (float(s), 1.0), (s + 1.0, 0.0)] for s in range(part.size)]
        else:
            c = list(part.centres)
            if len(c) == 1:
                points = [[(c[0], 1.0)]]
            else:
                points = [[(c[0], 1.0), (c[1], 0.0)]]
                points += [[(c[j - 1], 0.0), (c[j], 1.0), (c[j + 1], 0.0)]
                           for j in range(1, len(c) - 1)]  # fmt: skip
                points.append([(c[-2], 0.0), (c[-1], 1.0)])
        for term, pts in zip(names, points, strict=True):
            shape = " ".join(f"({_num(x)}, {_num(y)})" for x, y in pts)
            lines.append(f"    TERM {term} := {shape};")
        lo, hi = _input_range(controller, i)
        lines += [f"    RANGE := ({_num(lo)} .. {_num(hi)});", "END_FUZZIFY"]
    for k, name in enumerate(controller.output_names):
        lines += ["", f"DEFUZZIFY {name}"]
        lines += [f"    TERM a{a} := {_num(values[a, k])};" for a in range(len(values))]
        lines += ["    METHOD : COGS;", "    DEFAULT := 0.0;",
                  f"    RANGE := ({_num(values[:, k].min())} .. {_num(values[:, k].max())});",
                  "END_DEFUZZIFY"]  # fmt: skip
    lines += ["", "RULEBLOCK rules", "    AND : PROD;", "    ACCU : BSUM;"]
    for rule, action in enumerate(controller.rule_actions):
        # Keywords are case-insensitive in IEC 61131; fuzzylite reads rules in lower case only.
        then = ", ".join(f"{name} is a{action}" for name in controller.output_names)
        lines.append(f"    RULE {rule + 1} : if {controller.antecedent(rule)} then {then};")
    lines += ["END_RULEBLOCK", "", "END_FUNCTION_BLOCK"]
    return "\n".join(lines) + "\n"


def read_fis(text: str) -> Controller:
    """Read a ``.fis`` file written by :func:`to_fis` back into a controller (exactly)."""
    from mofql.fuzzy import TriangularPartition

    sections: dict[str, dict[str, str]] = {}
    rules: list[str] = []
    current = ""
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            continue
        if line.startswith("[") and line.endswith("]"):
            current = line[1:-1]
            sections[current] = {}
            continue
        if current == "Rules":
            rules.append(line)
            continue
        key, _, value = line.partition("=")
        sections[current][key] = value
    system = sections["System"]
    if system.get("Type") != "'sugeno'":
        raise ValueError("only Sugeno systems are read")

    def mfs(section: dict[str, str]) -> list[tuple[str, str, list[float]]]:
        out = []
        for j in range(int(section["NumMFs"])):
            name, _, rest = section[f"MF{j + 1}"].partition(":")
            kind, _, params = rest.partition(",")
            numbers = [float(v) for v in params.strip("[]").split()]
            out.append((name.strip("'"), kind.strip("'"), numbers))
        return out

    partitions: list[Any] = []
    inputs, terms = [], []
    for i in range(int(system["NumInputs"])):
        section = sections[f"Input{i + 1}"]
        shapes = mfs(section)
        inputs.append(section["Name"].strip("'"))
        terms.append(tuple(n for n, _, _ in shapes))
        if all(kind == "trimf" for _, kind, _ in shapes):
            partitions.append(CrispPartition(len(shapes)))
        elif len(shapes) == 1:
            low = float(section["Range"].strip("[]").split()[0])
            partitions.append(TriangularPartition([low]))
        else:
            centres = [shapes[0][2][2]] + [p[1] for _, _, p in shapes[1:-1]] + [shapes[-1][2][1]]
            partitions.append(TriangularPartition(centres))
    outputs, columns = [], []
    for k in range(int(system["NumOutputs"])):
        section = sections[f"Output{k + 1}"]
        outputs.append(section["Name"].strip("'"))
        columns.append([p[0] for _, _, p in mfs(section)])
    rb = RuleBase(partitions)
    actions = np.zeros(rb.n_rules, dtype=np.int64)
    for line in rules:
        antecedent, _, rest = line.partition(",")
        index = rb.rule_index([int(v) - 1 for v in antecedent.split()])
        actions[index] = int(rest.split("(")[0].split()[0]) - 1
    return Controller(rb, actions, np.array(columns, dtype=np.float64).T, False,
                      input_names=tuple(inputs), term_names=tuple(terms),
                      output_names=tuple(outputs))  # fmt: skip


def read_fcl(text: str) -> Controller:
    """Read an FCL file written by :func:`to_fcl` back into a controller (exactly)."""
    import re

    from mofql.fuzzy import TriangularPartition

    inputs = re.findall(r"FUZZIFY (\w+)\n(.*?)END_FUZZIFY", text, flags=re.S)
    outputs = re.findall(r"DEFUZZIFY (\w+)\n(.*?)END_DEFUZZIFY", text, flags=re.S)
    partitions: list[Any] = []
    terms = []
    for _, body in inputs:
        shapes = re.findall(r"TERM (\w+) := (.*?);", body)
        terms.append(tuple(n for n, _ in shapes))
        points = [[tuple(float(v) for v in p.split(","))
                   for p in re.findall(r"\(([^)]*)\)", shape)] for _, shape in shapes]  # fmt: skip
        if all(len(p) == 3 and p[1][1] == 1.0 and p[1][0] == s for s, p in enumerate(points)):
            partitions.append(CrispPartition(len(points)))
        elif len(points) == 1:
            partitions.append(TriangularPartition([points[0][0][0]]))
        else:
            centres = [points[0][0][0]] + [p[1][0] for p in points[1:-1]] + [points[-1][1][0]]
            partitions.append(TriangularPartition(centres))
    columns = [[float(v) for _, v in re.findall(r"TERM (\w+) := ([^;]*);", body)]
               for _, body in outputs]  # fmt: skip
    rb = RuleBase(partitions)
    actions = np.zeros(rb.n_rules, dtype=np.int64)
    names = [n for n, _ in inputs]
    for antecedent, consequent in re.findall(r"RULE \d+ : if (.*?) then (.*?);", text):
        picked = dict(re.findall(r"(\w+) is (\w+)", antecedent))
        index = rb.rule_index([terms[i].index(picked[n]) for i, n in enumerate(names)])
        actions[index] = int(re.findall(r"is a(\d+)", consequent)[0])
    return Controller(rb, actions, np.array(columns, dtype=np.float64).T, False,
                      input_names=tuple(names), term_names=tuple(terms),
                      output_names=tuple(n for n, _ in outputs))  # fmt: skip
