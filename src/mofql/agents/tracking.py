"""Policy tracking: follow a chosen return vector through the episode (after Pareto Q-learning).

The per-rule angle extraction of the paper (Section 4.5) gives every rule its action on its own,
which in a tabular world can mix trade-offs along the way. Tracking instead picks a target
vector V at the start state and, at every step, takes the action whose Q-set holds the vector
nearest to V, then updates the target to what is left to collect: V <- (V - r) / gamma. This
is meant for deterministic environments with crisp (tabular) states, where each state fires one
rule; with fuzzy inputs the rule of largest firing strength stands for the state.

Where the transitions are noisy, a tracked policy's return is a random variable, and a learned
vector may promise what the environment does not keep: :func:`evaluate_monte_carlo` measures
every candidate (each tracked vector, and the angle extraction's policies) by the mean of seeded
episodes and keeps those whose mean is non-dominated, one per distinct return.
"""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym
import numpy as np

from mofql._validation import FloatArray, as_points
from mofql.agents.policy import (
    Evaluation,
    TrainedAgent,
    evaluate_policies,
    evaluation_seeds,
    first_of_each,
    scored,
)
from mofql.agents.rollout import rollout
from mofql.agents.spaces import env_action, observation_vector
from mofql.pareto import choose_directions, nondominated_mask

#: The longest episode a tracked policy is followed for.
MAX_STEPS = 10_000
#: Episodes per candidate policy of :func:`evaluate_monte_carlo` by default.
MONTE_CARLO_EPISODES = 20
#: The most rules for which :func:`evaluate_monte_carlo` adds the angle extraction's policies
#: (global policies list an action per rule).
ANGLE_CANDIDATE_RULES = 10_000_000


def _dominant_rule(agent: TrainedAgent, obs: Any) -> int:
    index, strength = agent.rule_base.fire(observation_vector(obs, agent.rule_base.n_inputs))
    return int(index[int(np.argmax(strength))])


def _copy(agent: TrainedAgent, env: gym.Env[Any, Any] | None) -> gym.Env[Any, Any]:
    # Tracking runs on a copy, so that the caller's environment is left as it was.
    return copy.deepcopy(agent.env if env is None else env)


def _start_front_in(agent: TrainedAgent, probe: gym.Env[Any, Any]) -> FloatArray:
    obs, _ = probe.reset()
    front, _ = agent.global_set(_dominant_rule(agent, obs))
    return front


def start_front(agent: TrainedAgent, env: gym.Env[Any, Any] | None = None) -> FloatArray:
    """G* of the start state's rule: every trade-off the agent believes it can reach."""
    return _start_front_in(agent, _copy(agent, env))


def default_targets(agent: TrainedAgent, env: gym.Env[Any, Any] | None = None) -> FloatArray:
    """The start state's G* vectors chosen by the extraction directions (one per direction,
    duplicates removed): the same trade-offs the angle extraction aims at."""
    front = start_front(agent, env)
    angles, weights, _ = agent.extraction_directions()
    chosen = choose_directions(front, angles, weights)
    return np.unique(front[chosen], axis=0)


def target_label(target: FloatArray) -> str:
    """How a tracked policy is named: its target return vector."""
    return "track (" + ", ".join(f"{v:.4g}" for v in target) + ")"


def track(
    agent: TrainedAgent,
    target: Any,
    env: gym.Env[Any, Any] | None = None,
    *,
    max_steps: int = MAX_STEPS,
    seed: int | None = None,
) -> tuple[FloatArray, int]:
    """Run one episode following ``target`` (the environment reset with ``seed``); return its
    discounted return and its length."""
    goal = np.asarray(target, dtype=np.float64).reshape(-1)
    if goal.shape != (agent.n_objectives,) or not np.all(np.isfinite(goal)):
        raise ValueError(f"target must be {agent.n_objectives} finite values")
    return _track_in(agent, goal, _copy(agent, env), max_steps, seed)


def _track_in(
    agent: TrainedAgent,
    goal: FloatArray,
    probe: gym.Env[Any, Any],
    max_steps: int,
    seed: int | None = None,
) -> tuple[FloatArray, int]:
    # One episode from probe.reset(seed=seed): with a fixed start and deterministic
    # transitions every reset of the same copy starts the same episode; with noisy ones the
    # seed says which.
    gamma = float(agent.config.gamma)
    target = [goal]

    def act(obs: Any) -> Any:
        best_action = agent.nearest_action(_dominant_rule(agent, obs), target[0])
        output = np.array([best_action]) if agent.discrete else agent.action_values[best_action]
        return env_action(output.astype(np.float64), probe.action_space, agent.discrete)

    def what_is_left(obs: Any, reward: FloatArray, terminated: bool, done: bool) -> None:
        if not done and gamma > 0:
            target[0] = (target[0] - reward) / gamma

    episode = rollout(probe, act, gamma, seed=seed, max_steps=max_steps, observe=what_is_left)
    return episode.discounted, episode.steps


def evaluate_tracking(
    agent: TrainedAgent,
    env: gym.Env[Any, Any] | None = None,
    *,
    targets: Any = None,
    ref: Any = None,
) -> Evaluation:
    """Discounted returns of tracking each target, their front and its hypervolume.

    Args:
        agent: a trained agent.
        env: the environment (copied, not modified); default the agent's.
        targets: the return vectors to track, shape (P, n); default every vector of the start
            state's G* (:func:`start_front`), so that the readout keeps every trade-off learned.
        ref: the hypervolume reference point; default
            :func:`~mofql.agents.policy.default_reference`.
    """
    # One copy for the whole readout, not one per target: each episode begins with a reset of
    # the fixed-start, deterministic env, so the copy is as good as new.
    probe = _copy(agent, env)
    if targets is None:
        goals = _start_front_in(agent, probe)
    else:
        goals = as_points(targets, "targets")  # finite
        if goals.shape[1] != agent.n_objectives:
            raise ValueError(f"targets must be rows of {agent.n_objectives} values")
    returns = np.array([_track_in(agent, g, probe, MAX_STEPS)[0] for g in goals])
    return scored(returns, agent.env if env is None else env, agent.config.gamma, ref, 1,
                  [target_label(g) for g in goals])  # fmt: skip


def evaluate_monte_carlo(
    agent: TrainedAgent,
    env: gym.Env[Any, Any] | None = None,
    *,
    ref: Any = None,
    episodes: int | None = None,
) -> Evaluation:
    """The distinct non-dominated policies among the candidates, by Monte-Carlo returns: for
    an environment with a fixed start and noisy transitions.

    The candidates are a tracking policy per vector of the start state's G* and the angle
    extraction's global policies (up to :data:`ANGLE_CANDIDATE_RULES` rules). Each one's
    return is the mean discounted return of ``episodes`` episodes (default
    :data:`MONTE_CARLO_EPISODES`), episode k of every candidate reset with the same seed, so
    that candidates acting alike get the same return. Kept: the candidates whose mean is
    non-dominated, the first of each distinct return.
    """
    n = MONTE_CARLO_EPISODES if episodes is None else episodes
    seeds = evaluation_seeds(n)
    game = agent.env if env is None else env
    gamma = float(agent.config.gamma)
    probe = _copy(agent, env)
    goals = _start_front_in(agent, probe)
    rows = [
        np.mean([_track_in(agent, g, probe, MAX_STEPS, seed)[0] for seed in seeds], axis=0)
        for g in goals
    ]
    labels = [target_label(g) for g in goals]
    if agent.rule_base.n_rules <= ANGLE_CANDIDATE_RULES:
        angle = evaluate_policies(game, agent.global_policies(), gamma, ref=ref, episodes=n)
        rows.extend(angle.returns)
        labels.extend(angle.labels)
    returns = np.array(rows)
    first = first_of_each(returns) == np.arange(len(returns))
    kept = np.flatnonzero(first & nondominated_mask(returns))
    return scored(returns[kept], game, gamma, ref, n, [labels[i] for i in kept])
