"""MOFQL against weighted-sum scalarised FQL on environments with known fronts.

    python benchmarks/bench_baselines.py [--epochs 2000] [--seeds 3]

For each environment and seed: MOFQL for ``--epochs`` episodes, then weighted-sum FQL with as
many weight vectors as MOFQL extracts policies, sharing the same total number of environment
steps. Printed per method: hypervolume, number of distinct front points, IGD to the true front
(where the environment knows it), and wall time; for Deep Sea Treasure also how many of the
method's front points are true front points that no weighted sum can reach (off the convex
hull). MOFQL's front is read out both by the paper's per-rule angle extraction and by policy
tracking (``mofql.agents.tracking``). Results are printed as Markdown tables, whichever way
they come out.
"""

from __future__ import annotations

import argparse
import time
import warnings
from typing import Any

import numpy as np

from mofql import FQL, MOFQL, FQLConfig, MOFQLConfig, hypervolume
from mofql.agents.policy import evaluate_policies
from mofql.agents.tracking import evaluate_tracking
from mofql.experiments.specs import make_env, parse_partition
from mofql.metrics import convex_hull_supported, igd
from mofql.pareto import nondominated

ENVS: dict[str, dict[str, Any]] = {
    "deep-sea-treasure-concave-v0": {"partition": "crisp", "gamma": 0.95, "ref": (0.0, -50.0)},
    "deep-sea-treasure-v0": {"partition": "crisp", "gamma": 0.95, "ref": (0.0, -50.0)},
}


def fql_within_budget(env: Any, weights: np.ndarray, config: FQLConfig, budget: int,
                      seed: int, partitions: Any) -> list[FQL]:  # fmt: skip
    """One FQL per weight, each trained until it has used budget / len(weights) steps."""
    per_run = budget // len(weights)
    seeds = np.random.SeedSequence(seed).generate_state(len(weights))
    agents = []
    for w, s in zip(weights, seeds, strict=True):
        agent = FQL(make_env(env), config, seed=int(s), weights=w, partitions=partitions)
        used = 0
        while used < per_run:
            used += sum(agent.learn(1).steps)
        agents.append(agent)
    return agents


def front_points(returns: np.ndarray) -> np.ndarray:
    return np.unique(np.round(nondominated(returns), 9), axis=0)


def reach_avoid_rows(epochs: int, seeds: int) -> None:
    """The paper's game: no known front, so HV and front size only (reference (-2.5, -2.5))."""
    from mofql.envs import REACH_AVOID_ID

    ref = np.array([-2.5, -2.5])
    print(f"\n### reach-avoid (gamma = 0.8, reference (-2.5, -2.5), {epochs} MOFQL epochs)\n")
    print("| method | seed | HV | front points | env steps | seconds |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for seed in range(seeds):
        t0 = time.perf_counter()
        agent = MOFQL(make_env(REACH_AVOID_ID), MOFQLConfig(epochs=epochs), seed=seed)
        budget = int(sum(agent.learn().steps))
        result = agent.evaluate(ref=ref)
        seconds = time.perf_counter() - t0
        print(f"| MOFQL, angle extraction | {seed} | {result.hypervolume:.3f} | "
              f"{len(front_points(result.returns))} | {budget:,} | {seconds:.0f} |")  # fmt: skip
        angles = np.linspace(0, np.pi / 4, len(agent.global_policies()))
        weights = np.c_[np.cos(angles), np.sin(angles)]
        t0 = time.perf_counter()
        fql_config = FQLConfig(gamma=0.8, epochs=epochs, selector="epsilon-greedy", epsilon=0.1)
        agents = fql_within_budget(REACH_AVOID_ID, weights, fql_config, budget, seed, None)
        policies = [a.greedy_policy() for a in agents]
        evaluation = evaluate_policies(make_env(REACH_AVOID_ID), policies, 0.8, ref=ref)
        seconds = time.perf_counter() - t0
        print(f"| weighted-sum FQL ({len(weights)} weights) | {seed} | "
              f"{evaluation.hypervolume:.3f} | {len(front_points(evaluation.returns))} | "
              f"{budget:,} | {seconds:.0f} |")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=2000)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument(
        "--reach-avoid-epochs", type=int, default=0, help="also run the game (0: skip it)"
    )
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    if args.reach_avoid_epochs > 0:
        reach_avoid_rows(args.reach_avoid_epochs, args.seeds)
    for env_id, setting in ENVS.items():
        env = make_env(env_id)
        gamma = setting["gamma"]
        partitions = parse_partition(setting["partition"], env.observation_space)
        truth = np.array(env.unwrapped.pareto_front(gamma=gamma), dtype=float)
        hull = convex_hull_supported(truth)
        concave = {tuple(np.round(p, 9)) for p in truth[~hull]}
        ref = np.array(setting["ref"])
        ref_text = "(" + ", ".join(f"{v:g}" for v in ref) + ")"
        print(f"\n### {env_id} (gamma = {gamma}, reference {ref_text}, {len(truth)} true "
              f"front points, {len(concave)} of them off the convex hull)\n")  # fmt: skip
        header = "| method | seed | HV | front points | IGD | off the hull | env steps | seconds |"
        print(header)
        print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
        true_hv = hypervolume(truth, ref)
        print(f"| true front | | {true_hv:.2f} | {len(truth)} | 0 | {len(concave)} | | |")
        for seed in range(args.seeds):
            config = MOFQLConfig(gamma=gamma, epochs=args.epochs, H=9, K_max=30, tau=2.0,
                                 alpha_0=0.1, alpha_end=0.01)  # fmt: skip
            t0 = time.perf_counter()
            agent = MOFQL(make_env(env_id), config, seed=seed, partitions=partitions)
            history = agent.learn()
            budget = int(sum(history.steps))
            result = agent.evaluate(ref=ref, episodes=1)
            seconds = time.perf_counter() - t0
            pts = front_points(result.returns)
            off = sum(tuple(p) in concave for p in pts)
            print(f"| MOFQL, angle extraction | {seed} | {result.hypervolume:.2f} | {len(pts)} | "
                  f"{igd(pts, truth):.3f} | {off} | {budget:,} | {seconds:.1f} |")  # fmt: skip
            tracked = evaluate_tracking(agent, ref=ref)
            pts = front_points(tracked.returns)
            off = sum(tuple(p) in concave for p in pts)
            print(f"| MOFQL, policy tracking | {seed} | {tracked.hypervolume:.2f} | {len(pts)} | "
                  f"{igd(pts, truth):.3f} | {off} | {budget:,} | |")  # fmt: skip
            n_weights = len(agent.global_policies())
            weights = np.array(
                [[np.cos(a), np.sin(a)] for a in np.linspace(0, np.pi / 2, n_weights)]
            )
            t0 = time.perf_counter()
            fql_config = FQLConfig(gamma=gamma, epochs=args.epochs, selector="epsilon-greedy",
                                   epsilon=0.1, alpha_0=0.1, alpha_end=0.01)  # fmt: skip
            agents = fql_within_budget(env_id, weights, fql_config, budget, seed, partitions)
            policies = [a.greedy_policy() for a in agents]
            evaluation = evaluate_policies(make_env(env_id), policies, gamma, ref=ref, episodes=1)
            seconds = time.perf_counter() - t0
            pts = front_points(evaluation.returns)
            off = sum(tuple(p) in concave for p in pts)
            name = f"weighted-sum FQL ({n_weights} weights)"
            print(f"| {name} | {seed} | {evaluation.hypervolume:.2f} | {len(pts)} | "
                  f"{igd(pts, truth):.3f} | {off} | {budget:,} | {seconds:.1f} |")  # fmt: skip


if __name__ == "__main__":
    main()
