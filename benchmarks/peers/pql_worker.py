"""Runs inside the peer's virtual environment (setup_pql.sh): MORL-Baselines code only.

Two jobs, each reading one JSON request on stdin and writing one JSON answer on stdout:

- ``train``: Pareto Q-learning on a registered tabular env,
  ``{"env", "gamma", "seed", "ref", "checkpoints": [steps...], "epsilon_decay_steps",
  "final_epsilon"}`` and optionally ``"kwargs"`` (the env's constructor keywords) and
  ``"episodes"`` (tracking episodes averaged per vector, default 1) ->
  ``{"checkpoints": [{"steps", "seconds", "front"}]}``. At each checkpoint the front is what
  PQL reads out (tracking every vector of its start state's set, then the non-dominated
  ones); ``seconds`` is the training time so far, without those read-outs.
- ``metrics``: MORL-Baselines' indicators of given fronts,
  ``{"fronts": [[...]], "ref", "dim"}`` -> ``{"eum": [...], "cardinality": [...]}``: expected
  utility over its 100 equally spaced weights, and the cardinality.
"""

import json
import os
import sys
import time
import warnings

warnings.filterwarnings("ignore")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "standins"))

import mo_gymnasium  # noqa: E402
import numpy as np  # noqa: E402
from morl_baselines.common.pareto import filter_pareto_dominated  # noqa: E402
from morl_baselines.common.performance_indicators import (  # noqa: E402
    cardinality,
    expected_utility,
)
from morl_baselines.common.weights import equally_spaced_weights  # noqa: E402
from morl_baselines.multi_policy.pareto_q_learning.pql import PQL  # noqa: E402


def tracked_means(agent, request, kwargs):
    """PQL's own read-out (one tracking episode per vector of the start state's set), or with
    ``"episodes": E`` the mean of E such episodes per vector, the env reset with seeds 0 to
    E - 1 first (as mofql's Monte-Carlo read-out measures its policies on noisy envs)."""
    env = mo_gymnasium.make(request["env"], **kwargs)
    episodes = int(request.get("episodes", 1))
    if episodes == 1:
        return agent._eval_all_policies(env)
    means = []
    for vec in agent.get_local_pcs(state=0):
        total = 0.0
        for k in range(episodes):
            env.reset(seed=k)  # track_policy resets again, from this seeded generator
            total = total + np.asarray(agent.track_policy(vec, env), dtype=float)
        means.append(total / episodes)
    return means


def train(request):
    kwargs = request.get("kwargs", {})
    env = mo_gymnasium.make(request["env"], **kwargs)
    ref = np.asarray(request["ref"], dtype=float)
    agent = PQL(
        env,
        ref,
        gamma=request["gamma"],
        initial_epsilon=1.0,
        epsilon_decay_steps=request["epsilon_decay_steps"],
        final_epsilon=request["final_epsilon"],
        seed=request["seed"],
        log=False,
    )
    out, seconds = [], 0.0
    for steps in request["checkpoints"]:
        started = time.perf_counter()
        agent.train(total_timesteps=steps, eval_env=env, ref_point=ref, action_eval="hypervolume")
        seconds += time.perf_counter() - started
        front = filter_pareto_dominated(tracked_means(agent, request, kwargs))
        out.append(
            {"steps": steps, "seconds": seconds, "front": [list(map(float, p)) for p in front]}
        )
    return {"checkpoints": out}


def metrics(request):
    weights = equally_spaced_weights(request["dim"], 100)
    eum, card = [], []
    for front in request["fronts"]:
        points = [np.asarray(p, dtype=float) for p in front]
        eum.append(float(expected_utility(points, weights_set=weights)) if points else None)
        card.append(float(cardinality(points)))
    return {"eum": eum, "cardinality": card}


if __name__ == "__main__":
    job = sys.argv[1]
    request = json.load(sys.stdin)
    answer = train(request) if job == "train" else metrics(request)
    json.dump(answer, sys.stdout)
