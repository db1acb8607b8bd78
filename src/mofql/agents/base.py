"""What the fuzzy agents share: space set-up, the episode loop (in :mod:`mofql.agents.learning`),
history, save and load."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, ClassVar, Self

import gymnasium as gym
import numpy as np

from mofql._validation import FloatArray
from mofql.agents import ranges
from mofql.agents.flatten import flat_observations
from mofql.agents.history import Callback, History
from mofql.agents.learning import run_epochs
from mofql.agents.persistence import (
    MODEL_FORMAT,
    MODEL_FORMAT_VERSION,
    env_record,
    read_model,
    reading,
    recorded_env,
    versions,
    write_model,
)
from mofql.agents.policy import Evaluation, observed_scoring, reference_for
from mofql.agents.rollout import rollout
from mofql.agents.spaces import (
    ACTIONS,
    agent_rule_base,
    build_actions,
    env_action,
    observation_vector,
    reward_vector,
)
from mofql.fuzzy import Partition, RuleBase, crisp_inputs
from mofql.fuzzy.placed import Placed
from mofql.fuzzy.rulebases import RuleBaseKind, rule_base_from_dict
from mofql.kernels.bundles import ALPHA, EPSILON, Draws, Firing
from mofql.kernels.entries import entries_for
from mofql.kernels.step import NOT_STARTED
from mofql.options import ArgumentNeededError

UNIFORM_BUFFER = 4096


def _check_action_values(npz_path: Path, meta: dict[str, Any], arrays: dict[str, Any]) -> None:
    """A continuous controller's action values must be a finite (actions, values) table of
    floats; refused naming the file that holds them (the agent would otherwise refuse them as
    an argument, and the message would point at model.json)."""
    if meta.get("discrete_actions", True):
        return
    values = arrays.get("action_values")
    if values is None:
        raise ValueError(f"{npz_path}: array 'action_values' is missing")
    if (
        values.ndim != 2
        or values.shape[0] < 2
        or not np.issubdtype(values.dtype, np.floating)
        or not np.isfinite(values).all()
    ):
        raise ValueError(
            f"{npz_path}: array 'action_values' must be a finite table of floats, one row "
            f"per action (two or more), got {values.dtype} of shape {values.shape}"
        )


class FuzzyAgent:
    """Base of the fuzzy Q-learning agents (not used directly).

    Sets up the rule base from the observation space and the action set from the action space,
    seeds everything from one seed, and runs episodes: Python steps the environment, and one
    compiled call per step does the learning (see :mod:`mofql.kernels.step`); where the
    environment offers compiled dynamics (the built-in game does), MOFQL runs the whole episode
    compiled instead (:mod:`mofql.kernels.episode`).
    """

    kind: ClassVar[str] = ""
    #: The config class of the agent (what :meth:`load` reads the recorded config as).
    config_class: ClassVar[Any] = None
    config: Any
    #: Run training episodes in one compiled loop where the environment offers compiled
    #: dynamics and the agent has a loop for them (MOFQL, :mod:`mofql.kernels.episode`); the
    #: same results as the Python loop, bit for bit. Set False to time or test the Python
    #: loop, and in a subclass whose step differs from its base's.
    compiled_episodes: bool = True
    #: Zeros of the learning reward's size (each agent makes its own): the reward of the step
    #: that begins an episode, which it does not read.
    _no_reward: FloatArray

    def __init__(
        self,
        env: gym.Env[Any, Any],
        config: Any,
        *,
        seed: int = 0,
        partitions: Sequence[Partition] | RuleBase | RuleBaseKind | Placed | None = None,
        actions: Any = None,
    ) -> None:
        if not isinstance(env, gym.Env):
            raise ValueError(f"env must be a gymnasium.Env, got {type(env).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        # A Dict, Tuple or MultiBinary observation is read as one vector (agents/flatten.py).
        env = flat_observations(env)
        self.env = env
        self.config = config
        self.seed = int(seed)
        #: The ranges of unbounded Box dimensions found by trying the environment, where no
        #: actions or partitions are given (agents/ranges.py); empty where none was needed.
        self.ranges = ranges.FoundRanges()
        trying = time.perf_counter()
        if actions is None and ranges.unbounded_dimensions(env.action_space):
            found = ranges.find_action_ranges(env)
            if found is None:
                raise ArgumentNeededError(
                    "actions", "values",
                    "the action Box has an infinite bound, and trying the environment found no "
                    "value beyond which its step stops changing (up to "
                    f"2^{ranges.MAX_DOUBLING} from the bound): give {{arg}}", ACTIONS,
                )  # fmt: skip
            self.ranges.action = found
        self.action_values, self.discrete = build_actions(
            env.action_space, config.n_actions, actions, self.ranges.action
        )
        if (partitions is None or isinstance(partitions, Placed)) and ranges.unbounded_dimensions(
            env.observation_space
        ):
            self.ranges.observation = ranges.find_observation_ranges(env, self._random_action)
        if self.ranges.action or self.ranges.observation:
            self.ranges.seconds = time.perf_counter() - trying
        self.rule_base = agent_rule_base(
            env.observation_space, config.n_memberships, partitions, self.ranges.observation
        )
        # The crisp inputs, whose states each observation must respect.
        self._crisp = crisp_inputs(self.rule_base)
        # The compiled entry points for this rule base (cached on disk for mofql's own kinds).
        self._entries = entries_for(self.rule_base.grid)
        env_seed, rng_seed = np.random.SeedSequence(self.seed).generate_state(2)
        self.env_seed = int(env_seed)
        self.rng = np.random.default_rng(int(rng_seed))
        self.epochs_trained = 0
        self.steps_trained = 0
        self._env_seeded = False
        rb = self.rule_base
        self._draws_per_step = 2 * rb.max_fired
        self._uniforms = np.zeros(max(UNIFORM_BUFFER, 4 * self._draws_per_step))
        self._upos = np.array([len(self._uniforms)], dtype=np.int64)  # empty until first use
        self.firing = Firing(
            index=np.zeros(rb.max_fired, dtype=np.int64),
            strength=np.zeros(rb.max_fired),
            choice=np.zeros(rb.max_fired, dtype=np.int64),
            count=np.zeros(1, dtype=np.int64),
            next_index=np.zeros(rb.max_fired, dtype=np.int64),
            next_strength=np.zeros(rb.max_fired),
        )
        self.draws = Draws(self._uniforms, self._upos)
        # The episode's learning and exploration rates (set by learn), read by the compiled
        # step from this array; the controller's output, written by the step.
        self._rates = np.zeros(2)
        self._out = np.zeros(self.action_values.shape[1])
        #: The config the agent runs, every "auto" option resolved (MOFQL resolves its own;
        #: FQL's take no "auto"): the schedules are read from it.
        self.resolved = config
        self.alpha = float(config.alpha_0)  # every schedule's first rate
        self.epsilon = float(config.epsilon_at(0, 0))
        self.last_history = History()  # of the latest learn() call, as far as it got
        self._state: Any = None  # the compiled step's StepState: step_state()

    def _random_action(self, rng: np.random.Generator) -> Any:
        """One of the action set's actions drawn uniformly, as the environment takes it."""
        values = self.action_values[rng.integers(len(self.action_values))]
        return env_action(values, self.env.action_space, self.discrete)

    @property
    def alpha(self) -> float:
        """The learning rate of the episode being trained (set by :meth:`learn`)."""
        return float(self._rates[ALPHA])

    @alpha.setter
    def alpha(self, value: float) -> None:
        self._rates[ALPHA] = value

    @property
    def epsilon(self) -> float:
        """The exploration rate of the episode being trained (set by :meth:`learn`)."""
        return float(self._rates[EPSILON])

    @epsilon.setter
    def epsilon(self, value: float) -> None:
        self._rates[EPSILON] = value

    @property
    def output(self) -> FloatArray:
        """The controller's output at the current state, written by the learning step (the
        action index for a Discrete action space). Read-only."""
        view = self._out.view()
        view.flags.writeable = False
        return view

    def step_state(self) -> Any:
        """The compiled step's :class:`~mofql.kernels.bundles.StepState`, made on first use and
        kept: it holds the agent's own arrays (Q-values, firing, draws, rates, output), so
        that learning changes what they hold and never the state itself."""
        if self._state is None:
            self._state = self._make_state()
        return self._state

    def _ensure_uniforms(self) -> None:
        """Top up the uniform buffer so that one step's draws are there (kernels read it).

        The unread values move to the front and new ones from ``self.rng`` follow, so the
        kernels consume the Generator's stream in order, as if they drew from it directly.
        """
        pos = int(self._upos[0])
        size = len(self._uniforms)
        if size - pos >= self._draws_per_step:
            return
        left = size - pos
        self._uniforms[:left] = self._uniforms[pos:]
        self._uniforms[left:] = self.rng.random(size - left)
        self._upos[0] = 0

    def crisp_table(self) -> bool:
        """Whether every input is crisp: one rule fires at a time, with strength 1."""
        return len(self._crisp) == self.rule_base.n_inputs

    def _vector(self, obs: Any) -> FloatArray:
        """An observation as the rule base's input vector; a crisp input that is not one of its
        states is refused (the compiled firing would read past the rules)."""
        x = observation_vector(obs, self.rule_base.n_inputs)
        for i, part in self._crisp:
            if not part.holds(x[i]):
                raise ValueError(
                    f"the environment returned {x[i]:g} for observation dimension {i}, a "
                    f"discrete input whose states are 0 to {part.size - 1}: outside its "
                    "observation space"
                )
        return x

    # ---- one step at a time, for a loop of the caller's own ------------------------------

    def begin_episode(self, observation: Any) -> Any:
        """Start an episode at ``observation``, in a loop of your own instead of
        :meth:`learn`: fire the rules there and choose their actions. Returns the action for
        the environment (also in :attr:`output`, the controller's value).

        The learning and exploration rates are :attr:`alpha` and :attr:`epsilon` as they are
        set (:meth:`learn` sets them per episode from the config's schedules); the counters
        and the history are :meth:`learn`'s alone.
        """
        self._begin(self._vector(observation))
        return env_action(self._out, self.env.action_space, self.discrete)

    def learn_step(
        self, observation: Any, reward: Any, terminated: bool, truncated: bool = False
    ) -> Any:
        """Learn from the environment's answer to the last action (its next ``observation``,
        ``reward`` and ends), as one step of :meth:`learn` does. Returns the next action, or
        None when the episode is over; a terminal step bootstraps nothing."""
        x = self._vector(observation)
        done = bool(terminated) or bool(truncated)
        self._step(x, self._learning_reward(reward_vector(reward)), bool(terminated), done)
        return None if done else env_action(self._out, self.env.action_space, self.discrete)

    # ---- hooks of the concrete agents ---------------------------------------------------

    def _make_state(self) -> Any:
        """The compiled step's StepState over the agent's arrays (see :meth:`step_state`)."""
        raise NotImplementedError

    def _begin(self, x: FloatArray) -> None:
        """Begin an episode at state ``x``: the learning step from no fired rules
        (:data:`~mofql.kernels.step.NOT_STARTED`) fires there and writes the first action into
        :attr:`output`, learning nothing (its reward, :attr:`_no_reward`, is not read)."""
        self.step_state()
        self.firing.count[0] = NOT_STARTED
        self._step(x, self._no_reward, False, False)

    def _step(self, x: FloatArray, reward: FloatArray, terminated: bool, done: bool) -> None:
        """Learn from the transition to ``x`` and, unless ``done``, write the next action
        into :attr:`output`."""
        raise NotImplementedError

    def _learning_reward(self, reward: FloatArray) -> FloatArray:
        return reward

    def mean_q_size(self) -> float:
        """The mean number of vectors per Q-set, recorded in the history at every episode (1
        for a learner that keeps one vector per rule and action)."""
        return 1.0

    def kernels_pending(self) -> bool:
        """Whether this process has yet to compile (or load from numba's cache) the step: the
        first :meth:`learn` then takes seconds before its first step."""
        return False

    def uses_compiled_episode(self) -> bool:
        """Whether :meth:`learn` runs whole episodes in compiled code (the environment offers
        compiled dynamics and :attr:`compiled_episodes` allows them), not the Python loop."""
        return self._compiled_episode() is not None

    def _on_learned(self) -> None:
        """Called after training changed the Q-values (e.g. to drop cached policies)."""

    def _arrays(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _restore_arrays(self, arrays: dict[str, np.ndarray], path: str | Path) -> None:
        """Copy the agent's own arrays from a model's (checked against the agent's shapes)."""
        raise NotImplementedError

    def _extra_json(self) -> dict[str, Any]:
        return {}

    # ---- training -----------------------------------------------------------------------

    def _scored(
        self, env: gym.Env[Any, Any], ref: Any, run: Callable[[Any], Evaluation]
    ) -> Evaluation:
        """``run(ref)``, the evaluation of this agent's policies on ``env`` against ``ref``, or
        where it is None against the default reference at the config's discount and
        ``ref_margin``; where the returns have no lower bound (a reward unbounded below, or
        gamma 1), against the reference ``mofql train`` takes there, a tenth of the evaluated
        returns' range below the lowest (:func:`~mofql.agents.policy.observed_reference`)."""
        gamma, margin = float(self.config.gamma), self.config.ref_margin
        point, stand_in = reference_for(env, gamma, margin, ref)
        evaluation = run(point)
        return observed_scoring(evaluation, env, gamma, margin) if stand_in else evaluation

    def learn(
        self,
        epochs: int | None = None,
        *,
        steps: int | None = None,
        callback: Callback | None = None,
        callback_every: int = 1,
        progress: bool = False,
    ) -> History:
        """Train for ``epochs`` episodes or ``steps`` env steps (default: the rest of the
        config's budget, ``config.steps`` if set, else ``config.epochs``).

        The learning rate of an episode follows the config's schedule (see
        :func:`mofql.agents.config.schedule_alpha`); past the config's budget it keeps its last
        value. With a step budget the episode running when the budget is reached is cut there
        and learned from as a truncation. The agent writes no files and logs nothing.

        Args:
            epochs: episodes to run now.
            steps: env steps to run now (not with ``epochs``).
            callback: called as ``callback(agent, epoch, row)`` after every ``callback_every``
                epochs and after the last one, ``row`` being the epoch's history entry; if it
                returns False, training stops there.
            callback_every: the callback's period in epochs, >= 1.
            progress: show a progress bar on stderr.

        Returns:
            The history of the epochs run by this call. It is also kept as ``last_history``,
            for a caller whose call a Ctrl-C or SIGTERM cut short: such a signal never lands
            inside an epoch's bookkeeping (it waits for its end), so ``last_history`` holds
            every epoch that finished, the progress bar's count, and the agent's counters agree.
        """
        return run_epochs(self, epochs, steps, callback, callback_every, progress)

    def _python_episode(self, obs: Any, limit: int) -> tuple[int, FloatArray, FloatArray]:
        """Run the episode begun by ``_begin`` at ``obs`` (its first action in ``output``) through
        the env's Python ``step``, learning at every step, until it ends or ``limit`` steps are
        run (-1: no limit). Returns the steps run and the undiscounted and discounted
        returns."""
        env = self.env
        out = self._out

        def act(_: Any) -> Any:
            return env_action(out, env.action_space, self.discrete)

        def learn(obs: Any, reward: FloatArray, terminated: bool, done: bool) -> None:
            x = self._vector(obs)
            self._step(x, self._learning_reward(reward), terminated, done)

        episode = rollout(env, act, float(self.config.gamma), obs=obs,
                          max_steps=None if limit < 0 else limit, observe=learn)  # fmt: skip
        return episode.steps, episode.returns, episode.discounted

    def _compiled_episode(
        self,
    ) -> Callable[[FloatArray, FloatArray, int], tuple[int, FloatArray, FloatArray]] | None:
        """A function ``(x, out, limit)`` that begins an episode at ``x`` as :meth:`_begin`
        does and runs it as :meth:`_python_episode` does, in compiled code, where the agent has
        one for its environment and :attr:`compiled_episodes` allows it (None: the Python
        loop)."""
        return None

    # ---- persistence --------------------------------------------------------------------

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``<path>.npz`` (arrays) and ``<path>.json`` (config, seed, versions, env).

        Returns:
            The two files written.
        """
        return write_model(path, *self.model_parts())

    def model_parts(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """What :meth:`save` writes, the model's metadata and its arrays (which a checkpoint
        of a run also holds): everything that, with the environment, makes the agent again,
        its random streams included."""
        arrays = {
            "action_values": self.action_values,
            "uniforms": self._uniforms,
            "uniforms_position": self._upos,
            **self._arrays(),
        }
        meta = {
            "format": MODEL_FORMAT,
            "format_version": MODEL_FORMAT_VERSION,
            "agent": self.kind,
            "config": self.config.to_dict(),
            "seed": self.seed,
            "epochs_trained": self.epochs_trained,
            "steps_trained": self.steps_trained,
            "env_seeded": self._env_seeded,
            "rng_state": self.rng.bit_generator.state,
            "rule_base": self.rule_base.to_dict(),
            "discrete_actions": self.discrete,
            "env": env_record(self.env),
            "versions": versions(),
            **self._extra_json(),
        }
        return meta, arrays

    @classmethod
    def load(cls, path: str | Path, env: gym.Env[Any, Any] | None = None) -> Self:
        """Load an agent written by :meth:`save`, or the one a run's checkpoint holds.

        Args:
            path: the stem (or either file, or a run folder holding ``model.npz`` and
                ``model.json``, or a checkpoint: the file, or a run folder that holds one and
                no model).
            env: the environment; by default made again from the recorded id and arguments.
        """
        meta, arrays, npz_path, json_path = read_model(path, cls.kind)
        return cls.from_model_parts(meta, arrays, env, npz_path, json_path)

    @classmethod
    def from_model_parts(
        cls,
        meta: dict[str, Any],
        arrays: dict[str, np.ndarray],
        env: gym.Env[Any, Any] | None,
        npz_path: Path,
        json_path: Path,
    ) -> Self:
        """The agent :meth:`model_parts` describes (as read from ``npz_path`` and
        ``json_path``, which a refusal names), checked array by array."""
        _check_action_values(npz_path, meta, arrays)
        with reading(json_path):
            agent = cls(
                recorded_env(meta, env),
                cls.config_class.from_dict(meta["config"]),
                seed=int(meta["seed"]),
                partitions=rule_base_from_dict(meta["rule_base"]),
                actions=None if meta["discrete_actions"] else arrays["action_values"],
                **cls._load_arguments(meta, arrays),
            )
            agent._restore_arrays(arrays, npz_path)
            agent._restore_common(meta, arrays)
        return agent

    @classmethod
    def _load_arguments(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> dict[str, Any]:
        """The constructor's arguments, besides the common ones, that a model records."""
        return {}

    def _restore_common(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        for name in ("epochs_trained", "steps_trained"):
            value = meta.get(name, 0)  # older models have no steps_trained: 0
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be a whole number >= 0, got {value!r}")
        self.epochs_trained = int(meta["epochs_trained"])
        self.steps_trained = int(meta.get("steps_trained", 0))
        self._env_seeded = bool(meta.get("env_seeded", self.epochs_trained > 0))
        self.rng.bit_generator.state = meta["rng_state"]
        uniforms = arrays.get("uniforms")
        position = arrays.get("uniforms_position")
        if uniforms is None and position is None:
            # Written before the buffer existed: its Generator state is all there is, which is
            # an empty buffer.
            self._upos[0] = len(self._uniforms)
            return
        if uniforms is None or position is None or uniforms.shape != self._uniforms.shape:
            raise ValueError("the model's random-stream buffer is incomplete or has the wrong size")
        self._uniforms[...] = uniforms
        self._upos[...] = position
