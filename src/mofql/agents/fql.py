"""Single-objective fuzzy Q-learning (Section 3.1, eq. 4 to 10), and the weighted-sum baseline
built on it."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mofql._validation import FloatArray, as_points
from mofql.agents.base import FuzzyAgent
from mofql.agents.config import FQLConfig
from mofql.agents.policy import Evaluation, FuzzyPolicy, evaluate_policies
from mofql.agents.spaces import reward_space
from mofql.fuzzy import Partition, RuleBase
from mofql.fuzzy.placed import Placed
from mofql.fuzzy.rulebases import RuleBaseKind
from mofql.kernels import step as kernels
from mofql.kernels.bundles import FQLParams
from mofql.kernels.variants import StepVariants
from mofql.options import FQL_OPTIONS

#: FQL's step reads no MOFQL variants; its StepState carries the default ones.
NO_VARIANTS = StepVariants()


class FQL(FuzzyAgent):
    """Fuzzy Q-learning with one scalar q(l, a) per rule and action (eq. 4 to 10).

    With ``weights`` and a vector-reward environment it learns from the weighted sum
    r = w . r_vec: weighted-sum scalarised FQL, one policy per run.

    Args:
        env: a Gymnasium environment with a Box or Discrete observation space.
        config: hyper-parameters.
        seed: the one seed of everything random.
        weights: scalarisation weights, one per objective; None for a scalar reward.
        partitions: as for :class:`mofql.MOFQL`.
        actions: as for :class:`mofql.MOFQL`.
    """

    kind = "FQL"
    config_class = FQLConfig
    config: FQLConfig

    def __init__(
        self,
        env: gym.Env[Any, Any],
        config: FQLConfig | None = None,
        *,
        seed: int = 0,
        weights: Any = None,
        partitions: Sequence[Partition] | RuleBase | RuleBaseKind | Placed | None = None,
        actions: Any = None,
    ) -> None:
        cfg = FQLConfig() if config is None else config
        if not isinstance(cfg, FQLConfig):
            raise ValueError(f"config must be an FQLConfig, got {type(cfg).__name__}")
        super().__init__(env, cfg, seed=seed, partitions=partitions, actions=actions)
        self.weights: FloatArray | None = None
        space = reward_space(env)
        if weights is not None:
            w = np.asarray(weights, dtype=np.float64).reshape(-1)
            if not np.all(np.isfinite(w)) or w.size == 0:
                raise ValueError(f"weights must be a non-empty finite vector, got {weights!r}")
            if space is not None and tuple(space.shape) != (w.size,):
                raise ValueError(
                    f"weights has {w.size} entries; the reward has shape {tuple(space.shape)}"
                )
            self.weights = w
        elif space is not None and (n_values := int(np.prod(space.shape))) != 1:
            # Refused here, as the command line refuses it, not at the first step.
            raise ValueError(
                f"the environment's reward has {n_values} values: give FQL weights to scalarise it"
            )
        n_rules, n_actions = self.rule_base.n_rules, self.action_values.shape[0]
        try:
            self.q = np.zeros((n_rules, n_actions))
        except MemoryError:  # FQL's table is dense: a value per rule and action
            raise ValueError(
                f"FQL's Q-table of {n_rules:,} rules and {n_actions} actions would take "
                f"{8 * n_rules * n_actions / 2**30:,.1f} GiB: give fewer rules (partitions=)"
            ) from None
        self._probs = np.zeros(self.action_values.shape[0])
        self._reward = np.zeros(1)
        self._no_reward = np.zeros(1)

    def _learning_reward(self, reward: FloatArray) -> FloatArray:
        if self.weights is None:
            if reward.shape[0] != 1:
                raise ValueError(
                    f"the environment's reward has {reward.shape[0]} values: give FQL weights "
                    "to scalarise it"
                )
            return reward
        if reward.shape[0] != self.weights.shape[0]:
            raise ValueError(
                f"reward of {reward.shape[0]} values for {self.weights.shape[0]} weights"
            )
        # Summed left to right in Python floats, one rounding per product and per sum:
        # numpy's ``weights @ reward`` is the BLAS dot, whose kernel fuses the products into
        # the sum or not by the CPU, so one seed gave different runs on different machines.
        values = reward.tolist()
        weights = self.weights.tolist()
        total = weights[0] * values[0]
        for i in range(1, len(weights)):
            total += weights[i] * values[i]
        self._reward[0] = total
        return self._reward

    def params(self) -> FQLParams:
        """The hyper-parameters as the compiled step takes them (``rates`` is the agent's own
        array of the episode's alpha and epsilon)."""
        cfg = self.config
        return FQLParams(
            gamma=float(cfg.gamma),
            tau=float(cfg.tau),
            rates=self._rates,
            selector=FQL_OPTIONS["selector"].code(cfg.selector),
            action_values=self.action_values,
            discrete=bool(self.discrete),
        )

    def _make_state(self) -> Any:
        return self._entries.new_step_state(
            self.rule_base.grid, self.q, self.params(), self.firing, self.draws, self._probs,
            self._out, NO_VARIANTS,
        )  # fmt: skip

    def kernels_pending(self) -> bool:
        return kernels.not_yet_compiled(self._entries.fql_step)

    def _step(self, x: FloatArray, reward: FloatArray, terminated: bool, done: bool) -> None:
        self._ensure_uniforms()
        self._entries.fql_step(x, float(reward[0]), terminated, done, self._state)

    def greedy_policy(self) -> FuzzyPolicy:
        """Each rule's action of largest q (the lowest on ties)."""
        label = (
            "greedy"
            if self.weights is None
            else ("w=(" + ", ".join(f"{v:.3f}" for v in self.weights) + ")")
        )
        return FuzzyPolicy(
            self.rule_base, np.argmax(self.q, axis=1), self.action_values, self.discrete, label
        )

    def predict(self, obs: Any) -> Any:
        """The greedy action for ``obs``."""
        return self.greedy_policy().predict(obs, self.env.action_space)

    def evaluate(
        self, env: gym.Env[Any, Any] | None = None, *, ref: Any = None, episodes: int | None = None
    ) -> Evaluation:
        """The greedy policy's discounted return vector (and its one-point front); ``ref``
        defaults as :meth:`MOFQL.evaluate`'s does."""
        game = self.env if env is None else env
        policy, gamma = self.greedy_policy(), float(self.config.gamma)
        return self._scored(
            game, ref, lambda r: evaluate_policies(game, [policy], gamma, ref=r, episodes=episodes)
        )

    def _arrays(self) -> dict[str, np.ndarray]:
        out = {"q": self.q}
        if self.weights is not None:
            out["weights"] = self.weights
        return out

    def _restore_arrays(self, arrays: dict[str, np.ndarray], path: str | Path) -> None:
        if "q" not in arrays or arrays["q"].shape != self.q.shape:
            raise ValueError(f"{path}: array 'q' is missing or has the wrong shape")
        q = arrays["q"]
        if not np.issubdtype(q.dtype, np.floating) or not np.isfinite(q).all():
            raise ValueError(f"{path}: array 'q' must hold finite floats")
        self.q[...] = q

    @classmethod
    def _load_arguments(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> dict[str, Any]:
        return {"weights": arrays.get("weights")}


def weighted_sum_fql(
    env: gym.Env[Any, Any],
    weights: Any,
    config: FQLConfig | None = None,
    *,
    seed: int = 0,
    progress: bool = False,
    **agent_kwargs: Any,
) -> list[FQL]:
    """Train one weighted-sum scalarised FQL per weight vector: the scalarisation baseline.

    Each run gets its own copy of ``env`` and a child seed of
    ``numpy.random.SeedSequence(seed)``, so runs are independent and reproducible.

    Args:
        env: a vector-reward environment (copied per run).
        weights: array of shape (W, n_objectives).
        config: the FQL hyper-parameters of every run.
        seed: the root seed.
        progress: show a progress bar per run.
        agent_kwargs: passed to :class:`FQL` (partitions, actions).

    Returns:
        The W trained agents, in the order of ``weights``; ``agent.greedy_policy()`` is each
        one's policy.
    """
    w = as_points(weights, "weights", allow_empty=False)
    children = np.random.SeedSequence(seed).generate_state(len(w))
    agents = []
    for row, child in zip(w, children, strict=True):
        agent = FQL(copy.deepcopy(env), config, seed=int(child), weights=row, **agent_kwargs)
        agent.learn(progress=progress)
        agents.append(agent)
    return agents
