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
from pathlib import Path
from typing import Any

import numpy as np

from mofql import FQL, MOFQL, FQLConfig, MOFQLConfig, hypervolume
from mofql.agents.policy import evaluate_policies
from mofql.agents.tracking import evaluate_tracking
from mofql.envs import make_env
from mofql.experiments.specs import parse_actions, parse_partition
from mofql.metrics import convex_hull_supported, igd
from mofql.pareto import nondominated

# Per environment: the partition and action specs of ``mofql train``, the discount, the
# hypervolume reference, MOFQL's H, the default number of MOFQL episodes, and how returns are
# read: "known" fronts come from the environment, "tracking" adds policy tracking (deterministic
# environments only), "per_step" scores the undiscounted mean reward per step (the scale of
# water-reservoir's antiutopia).
ENVS: dict[str, dict[str, Any]] = {
    "deep-sea-treasure-concave-v0": {"partition": "crisp", "gamma": 0.95, "ref": (0.0, -50.0),
                                     "H": 9, "epochs": 2000, "known": True, "tracking": True},
    "deep-sea-treasure-v0": {"partition": "crisp", "gamma": 0.95, "ref": (0.0, -50.0),
                             "H": 9, "epochs": 2000, "known": True, "tracking": True},
    "water-reservoir-v0": {"partition": "0:200:5", "actions": "0,25,50,75,100", "gamma": 0.9,
                           "ref": (-2.5, -11.0), "H": 9, "epochs": 2000, "per_step": True},
    "mo-mountaincar-timemove-v0": {"partition": "9", "gamma": 0.99, "ref": (-100.0, -100.0),
                                   "H": 9, "epochs": 2000},
    "mo-mountaincar-v0": {"partition": "9", "gamma": 0.99, "ref": (-100.0, -100.0, -100.0),
                          "H": 4, "epochs": 500},
}  # fmt: skip


def fql_within_budget(env: Any, weights: np.ndarray, config: FQLConfig, budget: int,
                      seed: int, partitions: Any, actions: Any = None) -> list[FQL]:  # fmt: skip
    """One FQL per weight, each trained until it has used budget / len(weights) steps."""
    per_run = budget // len(weights)
    seeds = np.random.SeedSequence(seed).generate_state(len(weights))
    agents = []
    for w, s in zip(weights, seeds, strict=True):
        agent = FQL(
            make_env(env), config, seed=int(s), weights=w, partitions=partitions, actions=actions
        )
        used = 0
        while used < per_run:
            used += sum(agent.learn(1).steps)
        agents.append(agent)
    return agents


def front_points(returns: np.ndarray) -> np.ndarray:
    return np.unique(np.round(nondominated(returns), 9), axis=0)


def reach_avoid_rows(epochs: int, seeds: int, plots: Path | None = None) -> None:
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
        if seed == 0:
            sets = {"MOFQL": result.returns, "weighted-sum FQL": evaluation.returns}
            save_plot(plots, "reach-avoid", sets, f"reach-avoid, seed 0, {epochs} epochs")
        print(f"| weighted-sum FQL ({len(weights)} weights) | {seed} | "
              f"{evaluation.hypervolume:.3f} | {len(front_points(evaluation.returns))} | "
              f"{budget:,} | {seconds:.0f} |")  # fmt: skip


def scored_returns(
    env_id: str, policies: list[Any], setting: dict[str, Any], episodes: int
) -> np.ndarray:
    """The policies' returns as the benchmark scores them (see ENVS)."""
    if setting.get("per_step"):
        env = make_env(env_id)
        horizon = int(env.unwrapped.time_limit)
        ref = np.array(setting["ref"]) * horizon
        evaluation = evaluate_policies(env, policies, 1.0, ref=ref, episodes=episodes)
        return np.asarray(evaluation.returns) / horizon
    evaluation = evaluate_policies(
        make_env(env_id), policies, setting["gamma"], ref=setting["ref"], episodes=episodes
    )
    return np.asarray(evaluation.returns)


def save_plot(plots: Path | None, name: str, sets: dict[str, np.ndarray], title: str) -> None:
    """Seed 0's fronts, overlaid, as ``plots/name.png`` (when --plots is given)."""
    if plots is None:
        return
    from mofql.plots import plot_fronts

    plots.mkdir(parents=True, exist_ok=True)
    plot_fronts(sets, plots / f"{name}.png", title=title)


def env_rows(
    env_id: str, setting: dict[str, Any], epochs: int, seeds: int, plots: Path | None = None
) -> None:
    """One table: MOFQL (and policy tracking where it applies) against weighted-sum FQL."""
    env = make_env(env_id)
    gamma = setting["gamma"]
    partitions = parse_partition(setting["partition"], env.observation_space)
    actions = parse_actions(setting["actions"], env.action_space) if "actions" in setting else None
    ref = np.array(setting["ref"])
    episodes = 1 if setting.get("known") else 5
    truth = concave = None
    title = f"gamma = {gamma}, reference ({', '.join(f'{v:g}' for v in ref)}), {epochs} epochs"
    if setting.get("known"):
        truth = np.array(env.unwrapped.pareto_front(gamma=gamma), dtype=float)
        hull = convex_hull_supported(truth)
        concave = {tuple(np.round(p, 9)) for p in truth[~hull]}
        title += f", {len(truth)} true front points, {len(concave)} of them off the convex hull"
    if setting.get("per_step"):
        title += ", scored by the mean reward per step"
    print(f"\n### {env_id} ({title})\n")
    print("| method | seed | HV | front points | IGD | off the hull | env steps | seconds |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    if truth is not None:
        print(f"| true front | | {hypervolume(truth, ref):.2f} | {len(truth)} | 0 | "
              f"{len(concave or ())} | | |")  # fmt: skip

    def row(name: str, seed: int, returns: np.ndarray, budget: int, seconds: float | None) -> None:
        pts = front_points(returns)
        hv = hypervolume(pts, ref) if len(pts) else 0.0
        dist = f"{igd(pts, truth):.3f}" if truth is not None else ""
        off = str(sum(tuple(p) in concave for p in pts)) if concave is not None else ""
        sec = f"{seconds:.1f}" if seconds is not None else ""
        print(f"| {name} | {seed} | {hv:.3f} | {len(pts)} | {dist} | {off} | {budget:,} | {sec} |")

    for seed in range(seeds):
        config = MOFQLConfig(gamma=gamma, epochs=epochs, H=setting["H"], K_max=30, tau=2.0,
                             alpha_0=0.1, alpha_end=0.01)  # fmt: skip
        t0 = time.perf_counter()
        agent = MOFQL(make_env(env_id), config, seed=seed, partitions=partitions, actions=actions)
        budget = int(sum(agent.learn().steps))
        seconds = time.perf_counter() - t0
        policies = agent.global_policies()
        mofql_returns = scored_returns(env_id, policies, setting, episodes)
        row("MOFQL, angle extraction", seed, mofql_returns, budget, seconds)
        if setting.get("tracking"):
            row("MOFQL, policy tracking", seed, evaluate_tracking(agent, ref=ref).returns,
                budget, None)  # fmt: skip
        weights = agent.extraction_directions()[1]
        t0 = time.perf_counter()
        fql_config = FQLConfig(gamma=gamma, epochs=epochs, selector="epsilon-greedy",
                               epsilon=0.1, alpha_0=0.1, alpha_end=0.01)  # fmt: skip
        agents = fql_within_budget(env_id, weights, fql_config, budget, seed, partitions,
                                   actions)  # fmt: skip
        seconds = time.perf_counter() - t0
        returns = scored_returns(env_id, [a.greedy_policy() for a in agents], setting, episodes)
        row(f"weighted-sum FQL ({len(weights)} weights)", seed, returns, budget, seconds)
        if seed == 0:
            sets = {} if truth is None else {"true front": truth}
            sets.update({"MOFQL": mofql_returns, "weighted-sum FQL": returns})
            save_plot(plots, env_id, sets, f"{env_id}, seed 0, {epochs} epochs")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--epochs", type=int, default=0, help="MOFQL episodes for every env (0: each env's own)"
    )
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument(
        "--envs", default=",".join(ENVS), help="comma-separated subset of: " + ", ".join(ENVS)
    )
    parser.add_argument(
        "--reach-avoid-epochs", type=int, default=0, help="also run the game (0: skip it)"
    )
    parser.add_argument(
        "--plots", type=Path, default=None, help="write seed 0's fronts as PNGs into this folder"
    )
    args = parser.parse_args()
    chosen = [e.strip() for e in args.envs.split(",") if e.strip()]
    unknown = [e for e in chosen if e not in ENVS]
    if unknown:
        parser.error(f"unknown env(s) {', '.join(unknown)}; choose from {', '.join(ENVS)}")
    if args.epochs < 0 or args.seeds < 1:
        parser.error("--epochs must be >= 0 and --seeds >= 1")
    warnings.simplefilter("ignore")
    if args.reach_avoid_epochs > 0:
        reach_avoid_rows(args.reach_avoid_epochs, args.seeds, args.plots)
    for env_id in chosen:
        setting = ENVS[env_id]
        env_rows(env_id, setting, args.epochs or setting["epochs"], args.seeds, args.plots)


if __name__ == "__main__":
    main()
