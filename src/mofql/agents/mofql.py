"""The multi-objective fuzzy Q-learning agent (Algorithm 1 of the paper)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mofql._validation import FloatArray, IntArray
from mofql.agents import extraction
from mofql.agents.base import FuzzyAgent
from mofql.agents.config import MOFQLConfig
from mofql.agents.environment import compiled_dynamics
from mofql.agents.policy import (
    Evaluation,
    FuzzyPolicy,
)
from mofql.agents.qtables import (
    auto_layout,
    make_q_table,
    scratch_shapes,
    widened_k_max,
    workspace_rows,
)
from mofql.agents.readouts import READOUTS
from mofql.agents.resolve import resolution, resolve, sets_grow
from mofql.agents.spaces import reward_dimension
from mofql.fuzzy import Partition, RuleBase
from mofql.fuzzy.placed import Placed, PlacedRules
from mofql.fuzzy.rulebases import RuleBaseKind
from mofql.kernels import episode
from mofql.kernels import step as kernels
from mofql.kernels.bundles import MOFQLParams, MOFQLScratch
from mofql.kernels.entries import entries_for
from mofql.kernels.qtable import global_set, nearest_action
from mofql.kernels.variants import StepVariants
from mofql.options import MOFQL_OPTIONS
from mofql.pareto import direction_angles, simplex_lattice, unit_vectors
from mofql.pareto.workspace import new_workspace, workspace_bytes

#: The most direction lines (H for two objectives, the simplex lattice's points beyond) a
#: MOFQL agent takes.
MAX_LINES = 10_000
#: The most bytes the update's scratch arrays and workspace may take.
SCRATCH_MEMORY = 4 * 2**30


class MOFQL(FuzzyAgent):
    """Multi-objective fuzzy Q-learning: a fuzzy controller whose rules hold Q-vector sets.

    For every rule l and action a, q(l, a) is a set of at most K_max non-dominated Q-vectors,
    initialised to {0}. Each step chooses an action per fired rule by hypervolume softmax,
    applies the Takagi-Sugeno output (2), and updates the fired rules' chosen Q-sets toward H
    global Q-functions (20)-(26). After training, :meth:`global_policies` reads out a front of
    deterministic controllers, one per direction (Section 4.5).

    Args:
        env: a Gymnasium environment with a vector reward (``reward_space``, MO-Gymnasium's
            contract) and a Box or Discrete observation space.
        config: hyper-parameters; the paper's by default.
        seed: the one seed of everything random (exploration and the environment's resets).
        partitions: one partition per observation dimension, a whole rule base, or
            :class:`~mofql.fuzzy.placed.Placed` (rules placed where the agent goes); by default
            ``config.n_memberships`` triangular functions over each Box dimension's bounds, or
            placed rules where that grid would have more than
            :data:`~mofql.agents.spaces.PLACED_BEYOND` rules.
        actions: the action set for a Box action space, shape (|A|, d) or (|A|,); by default
            ``config.n_actions`` values evenly spaced over a one-value Box.
        recorded: the options' values to run with instead of resolving "auto" from the
            environment (what a saved model records; :meth:`load` passes it).
        q_table: the Q-table's layout, a name of :data:`mofql.agents.qtables.QTABLE_LAYOUTS`
            (``"dense"``: a row per rule, the paper's table; ``"sparse"``: rows allocated as
            rules are first updated), or ``"auto"``: dense unless the table is crisp and its
            sets grow or would take more than :data:`~mofql.agents.qtables.DENSE_MEMORY`
            (:func:`~mofql.agents.qtables.auto_layout`).

    Examples:
        >>> import mofql
        >>> env = mofql.ReachAvoidEnv()
        >>> agent = mofql.MOFQL(env, mofql.MOFQLConfig(epochs=2), seed=0)
        >>> history = agent.learn()
        >>> len(agent.global_policies())
        10
    """

    kind = "MOFQL"
    config_class = MOFQLConfig
    config: MOFQLConfig
    resolved: MOFQLConfig

    def __init__(
        self,
        env: gym.Env[Any, Any],
        config: MOFQLConfig | None = None,
        *,
        seed: int = 0,
        partitions: Sequence[Partition] | RuleBase | RuleBaseKind | Placed | None = None,
        actions: Any = None,
        recorded: Mapping[str, Any] | None = None,
        q_table: str = "auto",
    ) -> None:
        cfg = MOFQLConfig() if config is None else config
        if not isinstance(cfg, MOFQLConfig):
            raise ValueError(f"config must be a MOFQLConfig, got {type(cfg).__name__}")
        n_obj = reward_dimension(env)
        super().__init__(env, cfg, seed=seed, partitions=partitions, actions=actions)
        #: The config with every "auto" option resolved for the environment and the rule base,
        #: or as ``recorded`` says (the resolution a saved model records; load passes it). The
        #: config itself is kept as given; save() records both.
        self.resolved = self._resolve(env, recorded)
        #: Whether the sets widen as they fill (K_max "auto" where they are exact,
        #: :func:`~mofql.agents.resolve.sets_grow`): ``resolved.K_max`` is then as far as
        #: they have grown.
        self.sets_grow = sets_grow(cfg, env, recorded, crisp=self.crisp_table())
        self._can_widen = self.sets_grow
        self.n_objectives = n_obj
        self._no_reward = np.zeros(n_obj)
        rb = self.rule_base
        n_act = self.action_values.shape[0]
        k_max = int(self.resolved.K_max)
        if q_table == "auto":
            q_table = auto_layout(rb.n_rules, n_act, k_max, n_obj, self.crisp_table(),
                                  grows=self.sets_grow)  # fmt: skip
        #: The Q-table (:mod:`mofql.agents.qtables`); :attr:`q_sets`, :attr:`counts` and
        #: :attr:`visits` are its arrays, by row (for the dense layout the row is the rule).
        self.table = make_q_table(q_table, rb.n_rules, n_act, k_max, n_obj)
        self._entries = entries_for(rb.grid, self.q_table)
        self._check_line_count(cfg.H)
        self.angles, self.weights = self._directions(cfg.H)
        self._fixed_ref = np.zeros(n_obj)
        if cfg.selection_ref is not None:
            if len(cfg.selection_ref) != n_obj:
                raise ValueError(
                    f"selection_ref has {len(cfg.selection_ref)} entries; the environment has "
                    f"{n_obj} objectives"
                )
            self._fixed_ref[:] = cfg.selection_ref
        self.scratch = self._new_scratch(k_max)
        if cfg.selector == "direction-greedy":
            self._draws_per_step += n_obj  # the episode's direction, drawn at its start
        self._policies: list[FuzzyPolicy] | None = None
        self._variants = self.step_variants()

    def _new_scratch(self, k_max: int) -> MOFQLScratch:
        # The update's scratch arrays for sets of k_max vectors. The targets of an update: the
        # H lines, or (front targets) up to K_max vectors.
        n_act, n_obj = self.action_values.shape[0], self.n_objectives
        front = self.resolved.targets == "front"
        h = k_max if front else self.weights.shape[0]
        per_row = k_max if self.resolved.pairing == "literal" else 1
        shapes = scratch_shapes(k_max, h, per_row, n_act, n_obj)
        rows = workspace_rows(k_max, h, n_act, front)
        needed = 8 * sum(math.prod(shape) for shape in shapes.values()) + workspace_bytes(rows)
        if needed > SCRATCH_MEMORY:
            raise ValueError(
                f"the update's scratch for K_max {k_max:,}, {h:,} targets per update and "
                f"{n_act:,} actions would take {needed / 2**30:,.1f} GiB (at most "
                f"{SCRATCH_MEMORY / 2**30:g} GiB): a smaller K_max (--kmax) or H (--H), or "
                "fewer actions (--actions), make it fit"
            )
        return MOFQLScratch(
            union=np.zeros(shapes["union"]),
            owner=np.zeros(shapes["owner"], dtype=np.int64),
            scores=np.zeros(n_act),
            probs=np.zeros(n_act),
            q_star=np.zeros(shapes["q_star"]),
            candidates=np.zeros(shapes["candidates"]),
            work=new_workspace(workspace_rows(k_max, h, n_act, front)),
            direction_angle=np.zeros(1),
            direction_weight=np.zeros((1, n_obj)),
        )

    def _widen_full_sets(self) -> None:
        # A set holding K_max vectors may have been cut. Widened, its next update keeps them
        # all: with exact sets an update replaces the set by the backup of its successors'.
        k_max = int(self.resolved.K_max)
        if int(self.counts.max()) < k_max:
            return
        wider = widened_k_max(k_max, self.table.capacity, self.action_values.shape[0],
                              self.n_objectives)  # fmt: skip
        if wider is None:  # the memory bound: from here the sets are cut to K_max
            self._can_widen = False
            return
        self.table.widen(wider)
        self.resolved = dataclasses.replace(self.resolved, K_max=wider)
        self.scratch = self._new_scratch(wider)
        self._state = self._make_state()
        self._policies = None

    def _check_line_count(self, H: int) -> None:
        # Every step computes a global Q-function per line, and a readout a policy per line:
        # the count is checked before the lattice of lines is built.
        n = self.n_objectives
        lines = H if n <= 2 or H == 1 else math.comb(H - 1 + n - 1, n - 1)
        if lines > MAX_LINES:
            raise ValueError(
                f"H {H:,} gives {lines:,} direction lines with {n} objectives; at most "
                f"{MAX_LINES:,} are allowed (each step computes a global Q-function per line): "
                "choose a smaller H (--H)"
            )

    def _directions(self, H: int) -> tuple[FloatArray, FloatArray]:
        """The H lines of (21): angles for two objectives, simplex weights beyond."""
        n = self.n_objectives
        if n == 2:
            angles = direction_angles(H)
            return angles, unit_vectors(angles)
        if n < 2:
            raise ValueError(f"MOFQL needs at least two objectives, the environment has {n}")
        weights = np.full((1, n), 1.0 / n) if H == 1 else simplex_lattice(n, H - 1)
        return np.zeros(weights.shape[0]), weights

    # ---- the learning step ----------------------------------------------------------------

    def params(self) -> MOFQLParams:
        """The hyper-parameters as the compiled step takes them (``rates`` is the agent's own
        array of the episode's alpha and epsilon)."""
        cfg = self.config
        return MOFQLParams(
            gamma=float(cfg.gamma),
            tau=float(cfg.tau),
            rates=self._rates,
            k_max=int(self.resolved.K_max),
            use_fixed_ref=cfg.selection_ref is not None,
            fixed_ref=self._fixed_ref,
            angles=self.angles,
            weights=self.weights,
            action_values=self.action_values,
            discrete=bool(self.discrete),
            visit_power=float(cfg.visit_power) if self.resolved.step_size == "visits" else 0.0,
            alpha_floor=float(cfg.alpha_end),
        )

    def step_variants(self) -> StepVariants:
        """The variant codes the compiled step runs (and is compiled for), those of the
        :attr:`resolved` config."""
        cfg = self.resolved

        def code(field: str) -> int:
            return MOFQL_OPTIONS[field].code(getattr(cfg, field))

        return StepVariants(
            selector=code("selector"),
            targets=code("targets"),
            pairing=code("pairing"),
            pruning=code("pruning"),
            two_objectives=self.n_objectives == 2,
            blended=cfg.td_error == "blended",
        )

    def _make_state(self) -> Any:
        return self._entries.new_step_state(
            self.rule_base.grid, self.q_table, self.params(), self.firing, self.draws,
            self.scratch, self._out, self._variants,
        )  # fmt: skip

    def _env_episode(self) -> tuple[Any, Any] | None:
        """The environment's compiled dynamics and the compiled episode over them, where the
        environment offers them and :attr:`compiled_episodes` allows it (else None)."""
        # A table or sets that grow need Python between steps (reserve, widen), which the
        # compiled loop never visits.
        allowed = self.compiled_episodes and not (self.table.grows or self.sets_grow)
        dynamics = compiled_dynamics(self.env) if allowed else None
        if dynamics is None:
            return None
        return dynamics, entries_for(
            self.rule_base.grid, self.q_table, dynamics.spec
        ).mofql_env_episode

    def kernels_pending(self) -> bool:
        found = self._env_episode()
        kernel = self._entries.mofql_step if found is None else found[1]
        return kernels.not_yet_compiled(kernel)

    def _compiled_episode(
        self,
    ) -> Callable[[FloatArray, FloatArray, int], tuple[int, FloatArray, FloatArray]] | None:
        found = self._env_episode()
        if found is None:
            return None
        (spec, env_state, record), run_episode = found

        def run(x: FloatArray, out: FloatArray, limit: int) -> tuple[int, FloatArray, FloatArray]:
            # The loop begins the episode at x itself, with the draws _begin would have.
            self._ensure_uniforms()
            state = self.step_state()
            tally = episode.new_tally(env_state, self.n_objectives, limit, self._draws_per_step, x)
            while True:
                status, rows = run_episode(spec, env_state, state, tally)
                if record is not None and rows:
                    record(tally.trace[:rows])
                if status == episode.NEEDS_DRAWS:
                    self._ensure_uniforms()
                elif status == episode.BAD_ACTION:
                    shown = out[0] if out.shape[0] == 1 else out
                    raise ValueError(f"action must be finite, got {shown}")
                elif status == episode.ENDED:
                    return int(tally.counters[episode.STEPS]), tally.ret, tally.disc

        return run

    @property
    def q_sets(self) -> FloatArray:
        """The Q-table's sets by row, shape (rows, actions, K_max, objectives) (read-only use)."""
        return self.table.sets

    @property
    def counts(self) -> IntArray:
        """How many vectors of each set are used, shape (rows, actions)."""
        return self.table.counts

    @property
    def visits(self) -> FloatArray:
        """The firing strengths summed over each set's updates, shape (rows, actions)."""
        return self.table.visits

    @property
    def q_table(self) -> Any:
        """The Q-table as the compiled kernels take it (:class:`~mofql.kernels.bundles.QTable`)."""
        return self.table.bundle

    def _step(self, x: FloatArray, reward: FloatArray, terminated: bool, done: bool) -> None:
        if self.table.grows and self.table.reserve(self.rule_base.max_fired):
            self._state = self._make_state()  # the same state over the table's new arrays
        self._ensure_uniforms()
        if reward.shape[0] != self.n_objectives:
            raise ValueError(
                f"the environment returned a reward of {reward.shape[0]} values; its "
                f"reward_space has {self.n_objectives}"
            )
        self._entries.mofql_step(x, reward, terminated, done, self._state)
        if done and self._can_widen:
            self._widen_full_sets()

    def mean_q_size(self) -> float:
        """The mean number of non-dominated vectors over all Q-sets (every rule's, whatever
        the layout; of a pool of placed rules, the rules placed so far)."""
        rb = self.rule_base
        if isinstance(rb, PlacedRules):
            counts = np.asarray(self.table.counts)[self.table.rows()[: rb.placed]]
            return int(counts.sum()) / counts.size
        return self.table.mean_count()

    def _on_learned(self) -> None:
        self._policies = None

    # ---- reading the sets out ---------------------------------------------------------------

    def q_set(self, rule: int, action: int) -> FloatArray:
        """A copy of q(rule, action), shape (m, n_objectives)."""
        if not 0 <= rule < self.rule_base.n_rules or not 0 <= action < self.counts.shape[1]:
            raise ValueError(f"no rule {rule} / action {action} in this agent")
        row = self.table.row(rule)
        return self.q_sets[row, action, : self.counts[row, action]].copy()

    def nearest_action(self, rule: int, target: FloatArray) -> int:
        """The action whose q(rule, a) holds the vector nearest ``target`` (a float64 vector
        of n_objectives; squared distance, on ties the lower action)."""
        return int(nearest_action(self.q_table, rule, target))

    def global_set(self, rule: int) -> tuple[FloatArray, Any]:
        """G*_l of (20): the rule's non-dominated union, and the action owning each vector."""
        if not 0 <= rule < self.rule_base.n_rules:
            raise ValueError(f"rule must be in [0, {self.rule_base.n_rules - 1}], got {rule}")
        front, owner = global_set(self.q_table, rule, self.scratch.union, self.scratch.owner)
        return front.copy(), owner.copy()

    def extraction_directions(self) -> tuple[FloatArray, FloatArray, list[str]]:
        """The default policy directions: (angles, weights, labels) (Section 4.5)."""
        return extraction.default_directions(self)

    def global_policies(self, angles: Any = None, weights: Any = None) -> list[FuzzyPolicy]:
        """Extract one deterministic policy per direction (Section 4.5).

        For each rule, the vector of G*_l chosen for the direction (by the config's
        ``extraction`` method: the direction choice of (21) by default) names the rule's action:
        the action whose Q-set holds it (the lowest one if several do).

        Args:
            angles: extraction angles in radians (two objectives); default the config's.
            weights: extraction weight vectors (more than two objectives); default the
                config's simplex lattice.
        """
        if angles is None and weights is None and self._policies is not None:
            return self._policies
        policies = extraction.extract_policies(self, angles, weights)
        if angles is None and weights is None:
            self._policies = policies
        return policies

    def policy(
        self, index: int | None = None, *, angle: float | None = None, weights: Any = None
    ) -> FuzzyPolicy:
        """One deterministic policy: the ``index``-th of :meth:`global_policies`, or the one
        extracted for any trade-off, ``angle`` in radians (two objectives) or ``weights`` (any
        number), by the same rule as the extraction. Give exactly one of the three."""
        return extraction.one_policy(self, index, angle, weights)

    def pairing(self) -> str:
        """The pairing the step runs: the config's, "auto" resolved (:mod:`mofql.options`)."""
        return self.resolved.pairing

    def td_error(self) -> str:
        """The TD error the step runs: the config's, "auto" resolved."""
        return self.resolved.td_error

    def readout(self, env: gym.Env[Any, Any] | None = None) -> str:
        """The readout :meth:`evaluate` uses on ``env`` (default the agent's): the config's,
        "auto" resolved for that environment; "tracking" where it does not apply is refused."""
        if env is None:
            return self.resolved.readout
        return self._resolve(env).readout

    def _resolve(
        self, env: gym.Env[Any, Any], recorded: Mapping[str, Any] | None = None
    ) -> MOFQLConfig:
        # The config resolved for ``env`` and this agent's rule base and actions.
        placed = isinstance(self.rule_base, PlacedRules)
        return resolve(self.config, env, recorded, crisp=self.crisp_table(), placed=placed)

    def predict(self, obs: Any, policy: int = 0) -> Any:
        """The action of global policy ``policy`` (index into :meth:`global_policies`)."""
        policies = self.global_policies()
        if not 0 <= policy < len(policies):
            raise ValueError(f"policy must be in [0, {len(policies) - 1}], got {policy}")
        return policies[policy].predict(obs, self.env.action_space)

    def evaluate(
        self, env: gym.Env[Any, Any] | None = None, *, ref: Any = None, episodes: int | None = None
    ) -> Evaluation:
        """Discounted returns of the learned policies, their front and hypervolume (Section 5.1).

        The policies are those of the config's ``readout`` (:mod:`mofql.agents.readouts`):
        the global policies (angle), or one tracking run per vector of the start state's G*
        (tracking; ``episodes`` is 1, the environment being deterministic). ``ref`` defaults
        to :func:`~mofql.agents.policy.default_reference` with the config's ``ref_margin`` or,
        where the returns have no lower bound, to the observed reference ``mofql train`` takes
        (see :meth:`~mofql.agents.base.FuzzyAgent._scored`); ``Evaluation.ref`` says which.
        """
        game = self.env if env is None else env
        readout = READOUTS[self.readout(env)]
        return self._scored(game, ref, lambda r: readout(self, game, ref=r, episodes=episodes))

    # ---- persistence --------------------------------------------------------------------

    def _arrays(self) -> dict[str, np.ndarray]:
        return self.table.arrays()

    def _extra_json(self) -> dict[str, Any]:
        return {"resolved": resolution(self.resolved, self.sets_grow), "q_table": self.table.name}

    @classmethod
    def _load_arguments(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> dict[str, Any]:
        # Models written before the resolution was recorded resolve it again; before the
        # layout was recorded, every table was dense.
        return {"recorded": meta.get("resolved"), "q_table": meta.get("q_table", "dense")}

    def _restore_arrays(self, arrays: dict[str, np.ndarray], path: str | Path) -> None:
        self.table.restore(arrays, path)
