"""The options registry: every named choice of the agents, in one place.

An *option* is a config field whose value is one of a few names: the selector, the TD targets,
the pairing, the TD error, the pruning, the step size, the extraction and the readout. Each
has one :class:`Option` here, with its values (in the order of the codes the compiled step
branches on), a line of documentation per value, the ``mofql train`` flag that sets it, and,
where it takes "auto", how "auto" resolves from what is known of the environment
(:class:`EnvFacts`). Everything else reads this table: the configs validate against it, the
command line builds its flags and help from it, the kernels take their codes from it, and
:func:`mofql.agents.resolve.resolve` replaces every "auto" by its value for an environment.

To add a value to an option: append it to the option's values here (a new code), and write
what it does where the option is implemented (docs/extending.md). To add an option: a new
entry, a config field of the same name, and its implementation.

Validation errors of the configs are :class:`OptionError`, which carries the field, so that
the command line can name the flag.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

__all__ = [
    "AUTO",
    "FQL_OPTIONS",
    "MOFQL_OPTIONS",
    "ArgumentNeededError",
    "EnvFacts",
    "Option",
    "OptionError",
]

#: The value of an option that the agent resolves per environment.
AUTO = "auto"


class OptionError(ValueError):
    """A config value refused, with the config ``field`` it is about."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class ArgumentNeededError(OptionError):
    """A refusal that giving an argument answers (an observation space that needs explicit
    partitions, an action space that needs an explicit action set).

    The message says what to give through ``{arg}`` in ``template``, spelled as the Python API
    takes it; ``need`` names what is asked for, so that another interface (the command line)
    can say it its own way with :meth:`said_with`.
    """

    def __init__(self, field: str, need: str, template: str, python: str) -> None:
        super().__init__(field, template.format(arg=python))
        self.need = need
        self.template = template

    def said_with(self, arg: str) -> str:
        """The message with the argument spelled ``arg``."""
        return self.template.format(arg=arg)


@dataclass(frozen=True)
class EnvFacts:
    """What "auto" resolves from: what is known of an environment (its declared properties,
    :mod:`mofql.agents.environment`), its number of objectives, whether the agent's rule base
    is a crisp table (every input a crisp partition: one rule per discrete state), and whether
    its rules are placed where the agent goes (:mod:`mofql.fuzzy.placed`, the default beyond a
    grid's size)."""

    deterministic: bool
    fixed_start: bool
    n_objectives: int
    crisp: bool = False
    placed: bool = False


@dataclass(frozen=True)
class Option:
    """One named choice of a config.

    Attributes:
        field: the config field.
        flag: the ``mofql train`` flag that sets it (None: no flag).
        summary: what the option decides, a few words (the flag's help).
        docs: each value and what it does, in code order (a value's code is its position).
        auto: how "auto" resolves, or None where the option takes no "auto".
        auto_doc: the same in words (for ``--help`` and the docs); required with ``auto``.
    """

    field: str
    flag: str | None
    summary: str
    docs: Mapping[str, str]
    auto: Callable[[EnvFacts, Mapping[str, str]], str] | None = None
    auto_doc: str | None = None

    def __post_init__(self) -> None:
        if (self.auto is None) != (self.auto_doc is None):
            raise ValueError(f"option {self.field}: give auto and auto_doc together")

    @property
    def values(self) -> tuple[str, ...]:
        """The values, in code order ("auto" not among them)."""
        return tuple(self.docs)

    @property
    def choices(self) -> tuple[str, ...]:
        """What the config field accepts: the values, and "auto" where it resolves."""
        return (*self.values, AUTO) if self.auto is not None else self.values

    @property
    def codes(self) -> Mapping[str, int]:
        """Value -> the code the compiled step branches on."""
        return MappingProxyType({name: k for k, name in enumerate(self.docs)})

    def code(self, value: str) -> int:
        """The code of ``value`` (a resolved value, not "auto")."""
        if value not in self.docs:
            raise OptionError(self.field, f"{self.field} has no value {value!r}")
        return self.values.index(value)

    def check(self, value: object) -> None:
        """Refuse a value the field does not accept, naming the field and the choices."""
        if value not in self.choices:
            raise OptionError(
                self.field, f"{self.field} must be one of {', '.join(self.choices)}; got {value!r}"
            )

    def resolve(self, value: str, facts: EnvFacts, config: Mapping[str, str]) -> str:
        """``value`` with "auto" resolved for an environment of these ``facts`` (``config``
        holds the other options' values, resolved before this one where it depends on them)."""
        if value != AUTO or self.auto is None:
            return value
        return self.auto(facts, config)


def _pairing_auto(facts: EnvFacts, config: Mapping[str, str]) -> str:
    # Matched pairing where the targets do not jump (deterministic transitions: the nearest
    # vector follows the same continuation) and beyond two objectives (rank pairing needs a
    # two-objective front's order); rank pairing on noisy transitions.
    return "matched" if facts.deterministic or facts.n_objectives != 2 else "rank"


def _targets_auto(facts: EnvFacts, config: Mapping[str, str]) -> str:
    # The whole front, but for more than two objectives on rules placed where the agent goes
    # (the default where a grid would be too large): there each whole-front target is a sum
    # over the fired rules' fronts by the n-objective set kernels, most of a step's cost, and
    # the H lines of (22) cost a fraction of it (docs/benchmarks.md has the speeds and HVs).
    # Two-objective fronts are summed by a sorted sweep, cheaply, and learned more there.
    return "angle" if facts.placed and facts.n_objectives > 2 else "front"


def _td_error_auto(facts: EnvFacts, config: Mapping[str, str]) -> str:
    # Blended with rank pairing (the noisy transitions above), and on a fuzzy table wherever the
    # pairing gives each target one vector: each rule's own error makes its vector the mean of
    # the targets over its whole support, and the mountain cars learned more with the blended
    # one (docs/benchmarks.md). Elsewhere each rule's own error: on a crisp table the two are
    # the same (one rule fires, with strength 1).
    pairing = config["pairing"]
    if pairing == "rank" or (not facts.crisp and pairing in ONE_PER_TARGET_PAIRINGS):
        return "blended"
    return "own"


def _readout_auto(facts: EnvFacts, config: Mapping[str, str]) -> str:
    # Tracking needs every reset to start the same episode; where the steps are noisy too, the
    # tracked policies are measured by seeded episodes (and the angle ones beside them).
    if not facts.fixed_start:
        return "angle"
    return "tracking" if facts.deterministic else "monte-carlo"


def _step_size_auto(facts: EnvFacts, config: Mapping[str, str]) -> str:
    # A crisp table with deterministic transitions needs no averaging: each update is then
    # the exact backup of its set, r + gamma times the next state's front (alpha_0 = 1, as the
    # front preset sets it). Firing strengths that mix states, or noisy transitions, need the
    # visit-count decay.
    return "constant" if facts.crisp and facts.deterministic else "visits"


_STEP_SIZES = {
    "geometric": "the paper's decay from alpha_0 in the first epoch to alpha_end in the last",
    "constant": "alpha_0 throughout",
    "visits": "beyond the paper: each rule and action at its own rate, "
    "max(alpha_end, alpha_0 / n^visit_power), n its summed firing strengths",
}

#: MOFQL's options, by config field, in the order they resolve. A registry: Python-side kinds
#: (a readout) may add values (:func:`mofql.agents.readouts.register`).
MOFQL_OPTIONS: dict[str, Option] = dict(
    {
        "selector": Option(
            "selector", "--selector", "exploration",
            {
                "hypervolume-softmax": "the softmax of the normalised hypervolumes (18)-(19)",
                "epsilon-greedy": "epsilon-greedy on the hypervolume",
                "cardinality": "epsilon-greedy on how many of an action's vectors are in "
                "the rule's non-dominated union",
                "pareto": "epsilon-greedy, greedy uniform among the actions with a vector in "
                "that union",
                "direction-greedy": "beyond the paper: a direction per episode, followed "
                "greedily through each rule's G*_l",
            },
        ),
        "targets": Option(
            "targets", "--targets", "TD targets at the next state",
            {
                "angle": "the H global Q-functions of (22)",
                "front": "beyond the paper: the next state's whole front, cut to K_max",
            },
            auto=_targets_auto,
            auto_doc="angle on rules placed where the agent goes with more than two "
            "objectives, else front",
        ),
        "pairing": Option(
            "pairing", "--pairing", "TD pairing",
            {
                "row": "each Q-vector with its own TD error",
                "literal": "the ⊕ of (26) read literally: every vector with every row's error",
                "matched": "beyond the paper: each target moves the vector nearest it",
                "rank": "beyond the paper (two objectives): each target moves the vector of "
                "its rank along the front",
                "assignment": "beyond the paper: each target moves one vector, the vectors "
                "shared out among the targets at least summed squared distance",
            },
            auto=_pairing_auto,
            auto_doc="matched on deterministic transitions or beyond two objectives, else rank",
        ),
        "td_error": Option(
            "td_error", "--td-error", "what a TD target is compared with",
            {
                "own": "the rule's own paired vector (25)",
                "blended": "beyond the paper: the fired rules' paired vectors blended by "
                "firing strength",
            },
            auto=_td_error_auto,
            auto_doc="blended with rank pairing, and on a fuzzy table with matched or "
            "assignment pairing; else own",
        ),
        "pruning": Option(
            "pruning", None, "how a Q-set is cut to K_max",
            {"crowding": "the most crowded vector goes first (NSGA-II's crowding distance)"},
        ),
        "step_size": Option(
            "step_size", "--step-size", "learning-rate schedule", _STEP_SIZES,
            auto=_step_size_auto,
            auto_doc="constant on a crisp table with deterministic transitions, else visits",
        ),
        "extraction": Option(
            "extraction", "--extraction", "policy extraction",
            {
                "angle": "the direction choice of (21) in each rule's G*_l",
                "weighted-sum": "the largest weighted sum of each rule's normalised G*_l",
            },
        ),
        "readout": Option(
            "readout", "--readout", "how the front is read out",
            {
                "angle": "one fuzzy controller per extraction direction (Section 4.5)",
                "tracking": "beyond the paper: follow every vector of the start state's G* "
                "(fixed start, deterministic transitions)",
                "monte-carlo": "beyond the paper: the tracking and angle policies, each the "
                "mean of 20 seeded episodes, the distinct non-dominated ones kept (fixed "
                "start, noisy transitions)",
            },
            auto=_readout_auto,
            auto_doc="with a fixed start: tracking on deterministic transitions, monte-carlo on "
            "noisy ones; else angle",
        ),
    }
)  # fmt: skip

#: The pairings that pair each TD target with one vector of the set (the blended TD error needs
#: such a pairing): named here once, for the config's check and the update kernels' codes.
ONE_PER_TARGET_PAIRINGS = ("matched", "rank", "assignment")

#: Single-objective FQL's options.
FQL_OPTIONS: dict[str, Option] = dict(
    {
        "selector": Option(
            "selector", "--selector", "exploration",
            {"softmax": "the softmax (4) of the rule's q-values", "epsilon-greedy": "(5)"},
        ),
        "step_size": Option(
            "step_size", "--step-size", "learning-rate schedule",
            {k: _STEP_SIZES[k] for k in ("geometric", "constant")},
        ),
    }
)  # fmt: skip
