"""Agent configurations: frozen, validated dataclasses that serialise to JSON."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any, ClassVar, Self

from mofql.options import (
    AUTO,
    FQL_OPTIONS,
    MOFQL_OPTIONS,
    ONE_PER_TARGET_PAIRINGS,
    Option,
    OptionError,
)

# The names each option takes come from the options registry (mofql.options).
SELECTORS = MOFQL_OPTIONS["selector"].choices
PAIRINGS = MOFQL_OPTIONS["pairing"].choices
ERRORS = MOFQL_OPTIONS["td_error"].choices
PRUNINGS = MOFQL_OPTIONS["pruning"].choices
TARGETS = MOFQL_OPTIONS["targets"].choices
READOUTS = MOFQL_OPTIONS["readout"].choices
FQL_SELECTORS = FQL_OPTIONS["selector"].choices


def _check_real(name: str, value: Any, low: float, high: float, *, open_low: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise OptionError(name, f"{name} must be a number, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > low if open_low else v >= low) and v <= high
    if not ok:
        bracket = "(" if open_low else "["
        upper = "inf)" if high == math.inf else f"{high:g}]"
        raise OptionError(name, f"{name} must lie in {bracket}{low:g}, {upper}, got {value!r}")


def _check_int(name: str, value: Any, low: int, high: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise OptionError(name, f"{name} must be an integer, got {value!r}")
    if value < low:
        raise OptionError(name, f"{name} must be >= {low}, got {value}")
    if high is not None and value > high:
        raise OptionError(name, f"{name} must be at most {high:,}, got {value:,}")


#: The most policies a readout extracts (each is rolled out to be scored).
MAX_POLICIES = 10_000


def _check_learning_rates(alpha_0: Any, alpha_end: Any) -> None:
    _check_real("alpha_0", alpha_0, 0.0, 1.0, open_low=True)
    _check_real("alpha_end", alpha_end, 0.0, 1.0, open_low=True)
    if alpha_end > alpha_0:
        raise OptionError(
            "alpha_end",
            f"alpha_end must be <= alpha_0 (0 < alpha_end <= alpha_0), got "
            f"alpha_end={alpha_end}, alpha_0={alpha_0}",
        )


def learning_rate(alpha_0: float, alpha_end: float, epochs: int, epoch: int) -> float:
    """Geometric decay from alpha_0 at epoch 0 to alpha_end at epoch epochs - 1 (the paper's "0.01
    decays to 0.0001"; docs/paper-notes.md, Learning rate)."""
    if epochs == 1:
        return float(alpha_0)
    return float(alpha_0 * (alpha_end / alpha_0) ** (epoch / (epochs - 1)))


def constant_rate(alpha_0: float, alpha_end: float, epochs: int, epoch: int) -> float:
    """alpha_0 in every epoch (alpha_end is not used)."""
    return float(alpha_0)


#: Step-size schedules: name (``step_size`` of the configs, :data:`mofql.options.MOFQL_OPTIONS`)
#: -> the learning rate of an epoch, as a function of (alpha_0, alpha_end, epochs, epoch). To
#: add one, name it in the registry, write the function and name it here.
STEP_SIZES: dict[str, Callable[[float, float, int, int], float]] = {
    "geometric": learning_rate,
    "constant": constant_rate,
    # Per rule and action, in the compiled update: alpha_0 / n^visit_power (MOFQL only).
    "visits": constant_rate,
}
#: The schedules FQL runs (the visit-count one lives in MOFQL's update).
FQL_STEP_SIZES = FQL_OPTIONS["step_size"].values


def step_schedule(name: str) -> Callable[[float, float, int, int], float]:
    """The schedule of a resolved ``step_size`` ("auto" is refused: it resolves for an
    environment, in the agent's ``resolved`` config)."""
    if name not in STEP_SIZES:
        raise ValueError(
            f"step_size {name!r} has no schedule of its own: it resolves for an environment "
            "(read the agent's resolved config)"
        )
    return STEP_SIZES[name]


def _check_steps(steps: Any) -> None:
    if steps is not None:
        _check_int("steps", steps, 1)


def schedule_alpha(config: Any, epoch: int, steps_done: int) -> float:
    """The learning rate of an episode by the config's schedule.

    With an episode budget (``steps`` None) the schedule runs over the epochs: epoch e of E.
    With a step budget it runs over the env steps: an episode starting after s of S steps gets
    the rate the schedule gives "epoch" s of S. Past the budget the last value is kept.
    """
    total, done = _budget_position(config, epoch, steps_done)
    return step_schedule(config.step_size)(config.alpha_0, config.alpha_end, total, done)


def _budget_position(config: Any, epoch: int, steps_done: int) -> tuple[int, int]:
    """(budget, position in it, at most budget - 1): in episodes, or in env steps when the
    config has a step budget."""
    total, done = (config.epochs, epoch) if config.steps is None else (config.steps, steps_done)
    return total, min(done, total - 1)


def _progress(config: Any, epoch: int, steps_done: int) -> float:
    """How far through its budget a run is, in [0, 1]."""
    total, done = _budget_position(config, epoch, steps_done)
    return 1.0 if total <= 1 else done / (total - 1)


def schedule_epsilon(config: Any, epoch: int, steps_done: int) -> float:
    """The exploration rate of an episode: ``epsilon`` throughout, or, with ``epsilon_end``
    set, linear from ``epsilon`` at the start of the budget to ``epsilon_end`` at its end."""
    if config.epsilon_end is None:
        return float(config.epsilon)
    share = _progress(config, epoch, steps_done)
    return float(config.epsilon + (config.epsilon_end - config.epsilon) * share)


def _check_epsilon_end(value: Any) -> None:
    if value is not None:
        _check_real("epsilon_end", value, 0.0, 1.0)


@dataclass(frozen=True)
class LearningConfig:
    """What the configs of both agents hold: the discount, the exploration, the learning rate
    and its schedule, the budget and the default grid (Section 3.1; MOFQL's Algorithm 1 uses
    the same). Each agent's config adds its own fields and names its options' registry.

    Attributes:
        gamma: discount factor, in [0, 1].
        tau: inverse temperature of the softmax selector, >= 0; 0 is uniform.
        alpha_0, alpha_end: the learning rate decays geometrically from alpha_0 in the first
            epoch to alpha_end in the last; 0 < alpha_end <= alpha_0 <= 1.
        epochs: number of episodes, >= 1 (the budget when ``steps`` is None).
        selector: the action selector, a name of the agent's options registry.
        epsilon: exploration rate of the epsilon-greedy selectors, in [0, 1].
        n_memberships: triangular membership functions per continuous input, >= 1 (used when no
            partitions are given to the agent).
        n_actions: values evenly spaced over a one-dimensional Box action space, >= 1 (used
            when no action set is given).
        step_size: the learning rate's schedule, a name of :data:`STEP_SIZES`: "geometric"
            (the paper's decay, above), "constant" (alpha_0 throughout) or "visits" (each rule
            and action learns with its own rate, see :class:`MOFQLConfig`).
        steps: a budget of environment steps instead of episodes, >= 1, or None. When set,
            training runs until that many env steps (the last episode is cut there, as a
            truncation), ``epochs`` is not used, and the step-size schedule runs over the steps.
        epsilon_end: None keeps ``epsilon`` throughout; a rate in [0, 1] makes the exploration
            rate fall linearly from ``epsilon`` at the start of the budget (episodes or steps)
            to ``epsilon_end`` at its end (beyond the paper).
        ref_margin: how far below the lowest possible return the default hypervolume
            reference lies, as a share of each objective's reward range, >= 0
            (:func:`mofql.agents.policy.bound_reference`). 0 (the paper's rule) puts the
            reference on the lowest return, where a policy with the least of one objective adds
            no volume; the front preset's 0.01 counts every policy (beyond the paper).
    """

    #: The agent's options (:mod:`mofql.options`), each checked against its field.
    OPTIONS: ClassVar[Mapping[str, Option]] = FQL_OPTIONS

    gamma: float = 0.8
    tau: float = 2.0
    alpha_0: float = 0.01
    alpha_end: float = 1e-4
    epochs: int = 2000
    selector: str = "softmax"
    epsilon: float = 0.1
    n_memberships: int = 5
    n_actions: int = 5
    step_size: str = "geometric"
    steps: int | None = None
    epsilon_end: float | None = None
    ref_margin: float = 0.0

    def __post_init__(self) -> None:
        _check_real("gamma", self.gamma, 0.0, 1.0)
        _check_real("tau", self.tau, 0.0, math.inf)
        _check_learning_rates(self.alpha_0, self.alpha_end)
        _check_int("epochs", self.epochs, 1)
        _check_steps(self.steps)
        for option in self.OPTIONS.values():
            option.check(getattr(self, option.field))
        _check_real("epsilon", self.epsilon, 0.0, 1.0)
        _check_epsilon_end(self.epsilon_end)
        _check_real("ref_margin", self.ref_margin, 0.0, math.inf)
        _check_int("n_memberships", self.n_memberships, 1)
        _check_int("n_actions", self.n_actions, 1)

    def alpha(self, epoch: int) -> float:
        """The learning rate of epoch ``epoch`` (0-based) by the ``step_size`` schedule (the
        paper's: alpha_0 (alpha_end/alpha_0)^(e/(E-1)))."""
        return step_schedule(self.step_size)(self.alpha_0, self.alpha_end, self.epochs, epoch)

    def alpha_at(self, epoch: int, steps_done: int) -> float:
        """The learning rate of an episode starting after ``epoch`` episodes and ``steps_done``
        env steps, see :func:`schedule_alpha`."""
        return schedule_alpha(self, epoch, steps_done)

    def epsilon_at(self, epoch: int, steps_done: int) -> float:
        """The exploration rate of that episode, see :func:`schedule_epsilon`."""
        return schedule_epsilon(self, epoch, steps_done)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: every field by name, tuples as lists."""
        out = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in out.items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of :meth:`to_dict`; unknown fields are refused by name."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(
                f"unknown {cls.__name__} field(s): {', '.join(unknown)}; "
                f"known: {', '.join(sorted(names))}"
            )
        values: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in data.items()
        }
        return cls(**values)


@dataclass(frozen=True)
class MOFQLConfig(LearningConfig):
    """Hyper-parameters of MOFQL (Algorithm 1, Sections 4 and 5.1). Defaults are the paper's.

    ``gamma``, ``alpha_0``, ``alpha_end``, ``epochs``, ``epsilon``, ``epsilon_end``,
    ``n_memberships``, ``n_actions`` and ``steps`` are as in :class:`LearningConfig`.

    Attributes:
        tau: inverse temperature of the hypervolume softmax (18), >= 0; 0 is uniform.
        H: number of global Q-functions (direction lines) of (21)-(22), >= 1. With more than
            two objectives the directions are the simplex lattice with H - 1 partitions.
        K_max: most Q-vectors kept per rule and action, >= 1, or "auto" (the front
            preset's): 30, and on a crisp table with deterministic transitions every
            non-dominated vector, the sets widening as they fill (K_max doubling while the
            sets and the update's scratch fit in 64 MiB,
            :func:`mofql.agents.qtables.widened_k_max`).
        step_size: as in :class:`LearningConfig`; "visits" (beyond the paper) gives each rule
            and action its own rate max(alpha_end, alpha_0 / max(1, n)^visit_power), n the sum
            of the firing strengths of its updates so far; 1/n for visit_power 1, a sample
            average in a crisp state. "auto" (the front preset's): "constant" where the rule
            base is a crisp table and the transitions are deterministic (with alpha_0 = 1 each
            update is then the exact backup of its set), else "visits".
        visit_power: the exponent p of the "visits" step size, in (0, 1] (0.5 < p <= 1 are the
            usual conditions for stochastic approximation to converge).
        pruning: how a Q-set is cut to K_max vectors, a name of
            :data:`mofql.options.MOFQL_OPTIONS`: "crowding" (the most crowded vector
            goes first, NSGA-II's crowding distance), the only rule so far.
        extraction: how the global policies are read out of the rules, a name of
            :data:`mofql.options.MOFQL_OPTIONS`: "angle" (the paper's direction choice) or
            "weighted-sum" (linear scalarisation of each rule's normalised G*_l).
        selector: "hypervolume-softmax" (18)-(19); "epsilon-greedy" on the hypervolume;
            "cardinality" (epsilon-greedy on how many of an action's vectors are non-dominated in
            the rule's union); "pareto" (epsilon-greedy, the greedy choice uniform among the
            actions with a vector in that non-dominated union); "direction-greedy" (beyond the
            paper: each episode draws a direction, and each fired rule takes, with probability
            1 - epsilon, the action owning the vector of its G*_l chosen for it by (21), ties
            between actions holding that vector broken at random; with probability epsilon a
            uniform action).
        pairing: "row" pairs each Q-vector with its own TD error (default); "literal" reads
            the ⊕ of (26) literally and pairs every Q-vector with every row's TD error;
            "matched" (beyond the paper) moves, for each target, only the Q-vector nearest it,
            so that no candidate mixes two continuations; "rank" (beyond the paper, two
            objectives) moves, for each target, the Q-vector of the same relative rank along
            the front, so that noisy targets do not pull a whole set onto one vector;
            "assignment" (beyond the paper) moves one Q-vector per target too, the vectors
            shared out among the targets (each taking at most ceil(h / c) of the h) at the
            least summed squared distance, the same aim for any number of objectives; "auto"
            (beyond the paper) is "matched" on an environment with deterministic transitions
            (mofql.envs) or more than two objectives and "rank" elsewhere.
        td_error: what each target is compared with: "own", the rule's own Q-vector (25) (the
            paper's); "blended" (beyond the paper; with "matched" or "rank" pairing), the
            fired rules' paired Q-vectors blended by firing strength, as FQL's (9) compares
            with (7); "auto" (beyond the paper) is "blended" where the pairing resolves to
            "rank" and "own" elsewhere.
        targets: the TD targets' Q-parts at the next state: "angle", the H global Q-functions
            of (22) (the paper's); "front" (beyond the paper), the next state's whole front
            G* (the firing-weighted sum of the fired rules' fronts), cut to K_max.
        readout: how :meth:`mofql.MOFQL.evaluate` reads the front out, a name of
            :data:`mofql.options.MOFQL_OPTIONS`: "angle" (the paper's global policies),
            "tracking" (beyond the paper: follow every vector of the start state's G*; needs
            a fixed-start, deterministic environment) or "auto" (tracking where it applies,
            else angle).
        selection_ref: a fixed reference point for the selection hypervolumes; None derives one
            per rule from its Q-sets (docs/paper-notes.md, the reference point of (18)-(19)).
        n_policies: number of global policies extracted (two objectives), 1 to
            :data:`MAX_POLICIES`.
        policy_angle_max: policies are extracted at angles evenly spaced over
            [0, policy_angle_max] radians; None means pi/4 for the reach-avoid game (the paper's
            0 to 45 degrees) and pi/2 elsewhere.
        policy_partitions: with more than two objectives, policies are extracted along the
            simplex lattice with this many partitions, >= 1.
    """

    OPTIONS: ClassVar[Mapping[str, Option]] = MOFQL_OPTIONS

    selector: str = "hypervolume-softmax"
    H: int = 9
    K_max: int | str = 30
    pairing: str = "row"
    selection_ref: tuple[float, ...] | None = None
    n_policies: int = 10
    policy_angle_max: float | None = None
    policy_partitions: int = 3
    extraction: str = "angle"
    pruning: str = "crowding"
    targets: str = "angle"
    readout: str = "angle"
    visit_power: float = 1.0
    td_error: str = "own"

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_int("H", self.H, 1)
        if self.K_max != AUTO:
            _check_int("K_max", self.K_max, 1)
        one_per_target = (*ONE_PER_TARGET_PAIRINGS, AUTO)
        if self.td_error == "blended" and self.pairing not in one_per_target:
            raise OptionError(
                "td_error",
                f"td_error 'blended' pairs each target with one vector per rule: use pairing "
                f"{' or '.join(repr(n) for n in one_per_target)}, not {self.pairing!r}",
            )
        if self.selection_ref is not None:
            if not isinstance(self.selection_ref, tuple) or not self.selection_ref:
                raise OptionError(
                    "selection_ref",
                    f"selection_ref must be a tuple of numbers, got {self.selection_ref!r}",
                )
            for i, v in enumerate(self.selection_ref):
                _check_real(f"selection_ref[{i}]", v, -math.inf, math.inf)
        _check_int("n_policies", self.n_policies, 1, MAX_POLICIES)
        if self.policy_angle_max is not None:
            _check_real("policy_angle_max", self.policy_angle_max, 0.0, math.pi / 2)
        _check_int("policy_partitions", self.policy_partitions, 1)
        _check_real("visit_power", self.visit_power, 0.0, 1.0, open_low=True)


@dataclass(frozen=True)
class FQLConfig(LearningConfig):
    """Hyper-parameters of single-objective fuzzy Q-learning (Section 3.1, eq. 4 to 10): the
    fields of :class:`LearningConfig`, with ``tau`` the inverse temperature of the softmax (4)
    over the rule's q-values and ``selector`` "softmax" (4) or "epsilon-greedy" (5)."""
