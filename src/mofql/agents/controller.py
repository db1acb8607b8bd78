"""The one policy object: a deterministic fuzzy controller, with names for people and files.

A global policy of MOFQL (Section 4.5) is a zero-order Takagi-Sugeno controller: rule ``l``
always outputs action ``rule_actions[l]``, and the output at ``x`` is U(x) = sum_l Phi_l(x) a_l
(2), or, for a Discrete action space, the vote of the rules (the action of largest summed firing
strength, the lowest index on ties). The readouts return it, evaluation runs it, the rule
tables and exports (:mod:`mofql.controllers`, :mod:`mofql.export`) read it. It fires through the
rule base's compiled firing, the one the agent learns with.

Names come from the environment where it declares them (:meth:`FuzzyPolicy.named`):
``observation_names`` (one per input), ``observation_terms`` (per input, a mapping from a number
of terms K to K names) and ``action_names``; otherwise inputs are ``x0, x1, ...``, terms
``T0, T1, ...`` (crisp states ``S0, S1, ...``) and outputs ``u`` (``u0, u1, ...`` for several).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from mofql._validation import FloatArray, IntArray, check_format
from mofql.agents.spaces import env_action, observation_vector
from mofql.fuzzy import CrispPartition, RuleBase, crisp_inputs, partition_from_dict
from mofql.fuzzy.placed import PlacedRules
from mofql.fuzzy.rulebases import RuleBaseKind
from mofql.kernels.entries import entries_for

__all__ = ["CONTROLLER_FORMAT", "FuzzyPolicy", "identifier"]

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


@dataclasses.dataclass(frozen=True, eq=False)
class FuzzyPolicy:
    """A deterministic fuzzy controller: rule ``l`` always outputs action ``rule_actions[l]``.

    Attributes:
        rule_base: the rule base (the grid, or another kind: :mod:`mofql.fuzzy.rulebases`).
        rule_actions: one action index per rule, shape (M,).
        action_values: the action set, shape (|A|, d) (for a Discrete space, the indices).
        discrete: whether the rules vote for a Discrete action (else the output is the sum of
            the firing-weighted consequents).
        label: what the policy is, e.g. the trade-off it was extracted for.
        input_names: one name per input (default ``x0, x1, ...``).
        term_names: per input of a grid, one name per membership function (default ``T0, ...``,
            crisp states ``S0, ...``); empty for other kinds of rule base.
        output_names: one name per output dimension (default ``u``, or ``u0, u1, ...``).
    """

    rule_base: RuleBase | RuleBaseKind
    rule_actions: IntArray
    action_values: FloatArray
    discrete: bool
    label: str = ""
    input_names: tuple[str, ...] = ()
    term_names: tuple[tuple[str, ...], ...] = ()
    output_names: tuple[str, ...] = ()
    _index: IntArray = dataclasses.field(init=False, repr=False)
    _strength: FloatArray = dataclasses.field(init=False, repr=False)
    _crisp: tuple[tuple[int, CrispPartition], ...] = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        rb = self.rule_base
        actions = np.ascontiguousarray(self.rule_actions, dtype=np.int64)
        values = np.ascontiguousarray(self.action_values, dtype=np.float64)
        if values.ndim == 1:
            values = values[:, None]
        if actions.shape != (rb.n_rules,):
            raise ValueError(f"rule_actions must have shape ({rb.n_rules},), got {actions.shape}")
        if len(values) < 1 or actions.min() < 0 or actions.max() >= len(values):
            raise ValueError(f"rule_actions must lie in [0, {len(values) - 1}]")
        partitions = getattr(rb, "partitions", None)
        inputs = self.input_names or tuple(f"x{i}" for i in range(rb.n_inputs))
        terms = self.term_names
        if not terms and partitions is not None:
            terms = tuple(_generic_terms(p) for p in partitions)
        d = values.shape[1]
        outputs = self.output_names or (("u",) if d == 1 else tuple(f"u{k}" for k in range(d)))
        if len(inputs) != rb.n_inputs:
            raise ValueError(f"expected {rb.n_inputs} input names, got {len(inputs)}")
        if partitions is not None:
            if len(terms) != len(partitions):
                raise ValueError(f"expected term names for {len(partitions)} inputs")
            for i, (names, part) in enumerate(zip(terms, partitions, strict=True)):
                if len(names) != part.size:
                    raise ValueError(f"input {i} needs {part.size} term names, got {len(names)}")
        if len(outputs) != d:
            raise ValueError(f"expected {d} output names, got {len(outputs)}")
        for name, value in (
            ("rule_actions", actions), ("action_values", values), ("input_names", tuple(inputs)),
            ("term_names", tuple(tuple(t) for t in terms)), ("output_names", tuple(outputs)),
            ("_index", np.empty(rb.max_fired, dtype=np.int64)),
            ("_strength", np.empty(rb.max_fired)), ("_crisp", crisp_inputs(rb)),
        ):  # fmt: skip
            object.__setattr__(self, name, value)

    # ---- the controller's output ---------------------------------------------------------

    def output(self, obs: Any) -> FloatArray:
        """The controller output for one observation, shape (d,) (the action index for votes)."""
        x = observation_vector(obs, self.rule_base.n_inputs)
        for i, part in self._crisp:
            part.check(x[i], f"x[{i}]")
        out = np.empty(self.action_values.shape[1])
        entries_for(self.rule_base.grid).policy_output(
            x, self.rule_base.grid, self.rule_actions, self.action_values, self.discrete,
            self._index, self._strength, out,
        )  # fmt: skip
        return out

    def predict(self, obs: Any, action_space: gym.Space[Any] | None = None) -> Any:
        """The action for ``obs``: an int for a Discrete space, else an array.

        With ``action_space`` the array is cast and shaped for it.
        """
        out = self.output(obs)
        if self.discrete:
            return int(out[0])
        if action_space is not None:
            return env_action(out, action_space, False)
        return out

    def firing(self, x: Any) -> FloatArray:
        """Phi_l(x) of every rule, shape (M,): the rule base's firing, mostly zeros."""
        index, strength = self.rule_base.fire(x)
        phi = np.zeros(self.rule_base.n_rules)
        phi[index] = strength
        return phi

    # ---- names ----------------------------------------------------------------------------

    def named(self, env: Any) -> FuzzyPolicy:
        """This policy with the names ``env`` declares (generic names for what it does not)."""
        unwrapped = getattr(env, "unwrapped", env)
        declared = list(getattr(unwrapped, "observation_names", None) or [])
        inputs = [identifier(declared[i], f"x{i}") if i < len(declared) else f"x{i}"
                  for i in range(self.rule_base.n_inputs)]  # fmt: skip
        terms_by_input = list(getattr(unwrapped, "observation_terms", None) or [])
        terms = []
        for i, part in enumerate(getattr(self.rule_base, "partitions", ())):
            by_count: Mapping[int, Sequence[str]] = (
                terms_by_input[i] if i < len(terms_by_input) and terms_by_input[i] else {}
            )
            words = by_count.get(part.size)
            if words is not None and len(words) == part.size:
                terms.append(tuple(identifier(w, f"T{j}") for j, w in enumerate(words)))
            else:
                terms.append(_generic_terms(part))
        d = self.action_values.shape[1]
        said = list(getattr(unwrapped, "action_names", None) or [])
        outputs = [identifier(said[k], f"u{k}") if k < len(said) else
                   ("u" if d == 1 else f"u{k}") for k in range(d)]  # fmt: skip
        return dataclasses.replace(
            self, input_names=tuple(inputs), term_names=tuple(terms), output_names=tuple(outputs)
        )

    @classmethod
    def from_policy(cls, policy: FuzzyPolicy, env: Any = None) -> FuzzyPolicy:
        """``policy.named(env)``: the policy with the environment's names."""
        return policy.named(env)

    # ---- rules in words --------------------------------------------------------------------

    def rule_grid(self, what: str = "this") -> RuleBase:
        """The rule base as a grid (one partition per input), which the rule tables and the
        file formats need; ValueError for another kind, naming ``what`` needed it."""
        if not isinstance(self.rule_base, RuleBase):
            raise ValueError(
                f"{what} needs a grid rule base (one partition per input); this policy's is "
                f"{type(self.rule_base).__name__}"
            )
        return self.rule_base

    def antecedent(self, rule: int) -> str:
        """Rule ``rule``'s IF part in words, e.g. ``x0 is T1 and x1 is T3`` (for a rule placed
        where the agent went, its centre: ``x0 near 0.25 and x1 near -1.5``)."""
        if isinstance(self.rule_base, PlacedRules):
            centre = self.rule_base.centre(rule)
            return " and ".join(
                f"{name} near {value:.4g}"
                for name, value in zip(self.input_names, centre, strict=True)
            )
        terms = self.rule_grid("a rule in words").mf_indices(rule)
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

    # ---- the JSON schema (docs/controllers.md) ---------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The whole controller as JSON-ready data (the schema of docs/controllers.md)."""
        if isinstance(self.rule_base, PlacedRules):
            return self._placed_dict(self.rule_base)
        rb = self.rule_grid("the controller schema")
        return {
            "format": CONTROLLER_FORMAT,
            "format_version": CONTROLLER_FORMAT_VERSION,
            "label": self.label,
            "inputs": [
                {"name": name, "partition": part.to_dict(), "terms": list(terms)}
                for name, part, terms in zip(
                    self.input_names, rb.partitions, self.term_names, strict=True
                )
            ],
            "outputs": list(self.output_names),
            "discrete": self.discrete,
            "actions": self.action_values.tolist(),
            "rules": [
                {"terms": list(rb.mf_indices(r)), "action": int(a)}
                for r, a in enumerate(self.rule_actions)
            ],
        }

    def _placed_dict(self, rb: PlacedRules) -> dict[str, Any]:
        # Rules placed where the agent went: their centres (in units of the inputs' ranges)
        # and how they fire, and the actions of the rules placed (the pool's others never fire).
        placed = rb.to_dict()
        return {
            "format": CONTROLLER_FORMAT,
            "format_version": CONTROLLER_FORMAT_VERSION,
            "label": self.label,
            "inputs": [{"name": name} for name in self.input_names],
            "outputs": list(self.output_names),
            "discrete": self.discrete,
            "actions": self.action_values.tolist(),
            "placed": {k: placed[k] for k in ("low", "high", "radius", "fired", "centres")},
            "rules": [{"action": int(a)} for a in self.rule_actions[: rb.placed]],
        }

    @classmethod
    def _from_placed_dict(cls, data: Any) -> FuzzyPolicy:
        spec = data["placed"]
        centres = np.asarray(spec["centres"], dtype=np.float64)
        rules = data["rules"]
        if len(rules) != len(centres):
            raise ValueError(f"{len(centres)} rules are placed but {len(rules)} have actions")
        rb = PlacedRules(spec["low"], spec["high"], spec["radius"], spec["fired"],
                         max(len(centres), int(spec["fired"])), centres=centres)  # fmt: skip
        actions = np.zeros(rb.n_rules, dtype=np.int64)
        actions[: len(rules)] = [int(rule["action"]) for rule in rules]
        return cls(
            rb, actions, np.asarray(data["actions"], dtype=np.float64), bool(data["discrete"]),
            str(data.get("label", "")), input_names=tuple(str(i["name"]) for i in data["inputs"]),
            output_names=tuple(str(o) for o in data["outputs"]),
        )  # fmt: skip

    @classmethod
    def from_dict(cls, data: Any) -> FuzzyPolicy:
        """Inverse of :meth:`to_dict`; raises ValueError saying what is wrong."""
        check_format(data, CONTROLLER_FORMAT, CONTROLLER_FORMAT_VERSION, "controller")
        try:
            if "placed" in data:
                return cls._from_placed_dict(data)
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
                bool(data["discrete"]), str(data.get("label", "")),
                input_names=tuple(str(i["name"]) for i in inputs),
                term_names=tuple(tuple(str(t) for t in i["terms"]) for i in inputs),
                output_names=tuple(str(o) for o in data["outputs"]),
            )  # fmt: skip
        except KeyError as exc:
            raise ValueError(f"the controller has no entry {exc}") from None
        except TypeError as exc:
            raise ValueError(f"the controller has a value of the wrong type ({exc})") from None


def _generic_terms(part: Any) -> tuple[str, ...]:
    prefix = "S" if isinstance(part, CrispPartition) else "T"
    return tuple(f"{prefix}{j}" for j in range(part.size))
