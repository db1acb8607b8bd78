"""The FuzzyLite Language: the parts of an engine every controller shares, and the export of a
controller whose rules were placed where the agent went (:func:`placed_fll`).

A placed rule fires with exp(-d^2 / (2 r^2)), d the RMS distance from its centre in units of
the inputs' ranges (:mod:`mofql.fuzzy.placed`). That is the product over the inputs of one
Gaussian each, with the rule's centre as its mean and r sqrt(n) times the input's range as
its width (n the number of inputs):

    exp(-(1/n) sum_i ((x_i - c_i) / range_i)^2 / (2 r^2)) = prod_i exp(-(x_i - c_i)^2 / (2 s_i^2)),
    s_i = r sqrt(n) range_i.

So each rule is written as the AND (AlgebraicProduct) of one Gaussian term per input, and the
rule block's ``Highest k`` activation keeps the k most activated rules, which are the k
nearest: the same rules, the same normalised strengths (WeightedAverage TakagiSugeno) and the
same output to rounding. An input whose range is one value is read as 0 in range units, so it
adds the same (0 - c_i)^2 to a rule's distance wherever the state is: its term is that rule's
constant factor, exp(-c_i^2 / (2 n r^2)) (1 for every rule placed at a state, whose c_i is
0). A vote (a Discrete action) has no counterpart in FLL, for placed rules as for a grid.

mofql takes the strengths relative to the nearest rule, so that they never underflow;
fuzzylite takes them as written, which underflows to no rule at all only some 39 radii from
every rule, far outside the inputs' ranges. Ties between equally near rules go to the lower
rule in mofql; fuzzylite may break them otherwise.
"""

from __future__ import annotations

import math

from mofql.controllers import Controller
from mofql.fuzzy.placed import PlacedRules


def num(value: float) -> str:
    """A number as every export writes it: 17 significant digits (its ``repr``)."""
    return repr(float(value))


def output_lines(controller: Controller) -> list[str]:
    """The output variables: one constant term per action, weighted-average defuzzified."""
    values = controller.action_values
    lines = []
    for k, name in enumerate(controller.output_names):
        lines += [f"OutputVariable: {name}", "  enabled: true",
                  f"  range: {num(values[:, k].min())} {num(values[:, k].max())}",
                  "  lock-range: false", "  aggregation: none",
                  "  defuzzifier: WeightedAverage TakagiSugeno", "  default: nan",
                  "  lock-previous: false"]  # fmt: skip
        lines += [f"  term: a{a} Constant {num(values[a, k])}" for a in range(len(values))]
    return lines


def rule_block_head(activation: str) -> list[str]:
    """The rule block's settings: product AND, and the rule activation ``activation``."""
    return ["RuleBlock: rules", "  enabled: true", "  conjunction: AlgebraicProduct",
            "  disjunction: none", "  implication: none",
            f"  activation: {activation}"]  # fmt: skip


def placed_fll(controller: Controller, rb: PlacedRules) -> str:
    """The controller with placed rules ``rb`` in the FuzzyLite Language."""
    n_inputs = rb.n_inputs
    width = rb.radius * math.sqrt(n_inputs)
    centres = rb.centres  # in the inputs' units
    spread = float(rb.grid.spread) / n_inputs  # per input, of a squared range-unit gap
    lines = ["Engine: mofql_controller", f"description: {controller.label or 'mofql policy'}"]
    for i, name in enumerate(controller.input_names):
        lo, hi = float(rb.low[i]), float(rb.high[i])
        lines += [f"InputVariable: {name}", "  enabled: true", f"  range: {num(lo)} {num(hi)}",
                  "  lock-range: false"]  # fmt: skip
        if hi > lo:
            sd = width * (hi - lo)
            lines += [f"  term: r{rule} Gaussian {num(centres[rule, i])} {num(sd)}"
                      for rule in range(rb.placed)]  # fmt: skip
        else:
            at = rb.grid.centres[: rb.placed, i]  # in range units
            lines += [f"  term: r{rule} Constant {num(math.exp(-spread * at[rule] ** 2))}"
                      for rule in range(rb.placed)]  # fmt: skip
    lines += output_lines(controller) + rule_block_head(f"Highest {rb.fired}")
    names = controller.input_names
    for rule in range(rb.placed):
        action = int(controller.rule_actions[rule])
        when = " and ".join(f"{name} is r{rule}" for name in names)
        then = " and ".join(f"{name} is a{action}" for name in controller.output_names)
        lines.append(f"  rule: if {when} then {then}")
    return "\n".join(lines) + "\n"
