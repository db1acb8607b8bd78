"""MOFQL's two presets against weighted-sum FQL and Pareto Q-learning, on known fronts.

    python benchmarks/bench_baselines.py [--seeds 5] [--first-seed 0] [--envs ...]
                                         [--out docs/benchmarks] [--peer PYTHON] [--scale 1.0]

Per environment, discount and seed: MOFQL with the ``paper`` preset and with the ``front``
preset (each as ``mofql train --env ID --preset P`` would set it up), weighted-sum scalarised
FQL (10 weight vectors sharing the ``front`` run's env steps), and, on the Deep Sea Treasure
maps, MORL-Baselines' Pareto Q-learning (PQL), run in its own virtual environment
(``benchmarks/peers/setup_pql.sh``; ``--peer`` names its python, and without it PQL is left
out). Every row is printed as it comes out, as Markdown; ``--out`` also writes the first seed's
fronts and, on the Deep Sea Treasure maps, the discovery curves (true points found against env
steps, averaged over the seeds) as PNGs, and every row as ``results.json``.

Columns: HV (mofql's exact hypervolume), HV ratio and true points found (within 1e-3; known
fronts only), IGD (mofql.metrics.igd, the mean distance from each true point to the nearest
found one), EUM (expected utility over MORL-Baselines' 100 equally spaced weights, computed by
MORL-Baselines itself, so only with ``--peer``), cardinality (distinct non-dominated points),
training steps/s (read-outs excluded) and the run's wall seconds (read-outs included).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from mofql import FQL, MOFQL, FQLConfig, hypervolume
from mofql.agents.policy import evaluate_policies
from mofql.agents.presets import preset_config
from mofql.envs import REACH_AVOID_ID, make_env
from mofql.experiments.specs import parse_actions, parse_partition
from mofql.metrics import igd
from mofql.pareto import nondominated

PEER_WORKER = Path(__file__).resolve().parent / "peers" / "pql_worker.py"
FOUND_TOLERANCE = 1e-3  # PQL's returns are float32; its own tracking tolerance is 1e-3
DST = {"ref": (0.0, -50.0), "gammas": (0.95, 0.99), "known": True, "pql": True,
       "budget": {"steps": 200_000}, "checkpoints": 10}  # fmt: skip

# A mountain-car episode that never reaches the goal runs 200 steps: time return
# -(1 - 0.99^200) / 0.01 = -86.6. A policy whose (mean) time return is above reached the goal.
MOUNTAIN_CAR_GOAL = -(1 - 0.99**200) / 0.01 + 1e-6

# Per environment: the observation partition and action specs ``mofql train`` would be given
# (the problem's description, the same for every method), the discounts, the hypervolume
# reference, the budget of the MOFQL runs ({"steps": N} or {"epochs": N}; None: each preset's
# own), and how returns are scored ("per_step": the undiscounted mean reward per step, the
# scale of water-reservoir's antiutopia; otherwise the discounted return).
ENVS: dict[str, dict[str, Any]] = {
    "deep-sea-treasure-concave-v0": DST,
    "deep-sea-treasure-v0": DST,
    "mo-mountaincar-timemove-v0": {"partition": "9", "gammas": (0.99,), "ref": (-100.0, -100.0),
                                   "budget": {"epochs": 2000}, "goal": MOUNTAIN_CAR_GOAL},
    # The 3-objective car runs each preset's own budget, as `mofql train --env ID` does (it ran
    # 500 episodes, about 100,000 steps, until 2026-12-17).
    "mo-mountaincar-v0": {"partition": "9", "gammas": (0.99,),
                          "ref": (-100.0, -100.0, -100.0), "budget": None,
                          "goal": MOUNTAIN_CAR_GOAL},
    "water-reservoir-v0": {"partition": "0:200:5", "actions": "0,25,50,75,100", "gammas": (0.9,),
                           "ref": (-2.5, -11.0), "budget": {"epochs": 2000}, "per_step": True},
    REACH_AVOID_ID: {"gammas": (0.8,), "ref": (-2.5, -2.5), "budget": None},
}  # fmt: skip

COLUMNS = ("method", "gamma", "seed", "HV", "HV ratio", "true points", "IGD", "EUM",
           "cardinality", "goal", "env steps", "steps/s", "seconds")  # fmt: skip


class Setup:
    """One environment and discount: what every method is given."""

    def __init__(self, env_id: str, gamma: float, scale: float) -> None:
        self.env_id, self.gamma = env_id, gamma
        self.setting = ENVS[env_id]
        env = make_env(env_id)
        spec = self.setting
        self.partitions = (
            parse_partition(spec["partition"], env.observation_space)
            if "partition" in spec
            else None
        )
        self.actions = (
            parse_actions(spec["actions"], env.action_space) if "actions" in spec else None
        )
        self.ref = np.array(spec["ref"], dtype=float)
        # MO-Gymnasium's pareto_front(gamma) discounts the undiscounted front's points, some of
        # which the discount makes dominated (4 of 10 on deep-sea-treasure-v0 at 0.95): the
        # true front is what is left non-dominated.
        self.truth = (
            nondominated(np.array(env.unwrapped.pareto_front(gamma=gamma), dtype=float))
            if spec.get("known")
            else None
        )
        budget = spec["budget"]
        self.budget = (
            None if budget is None else {k: max(1, int(v * scale)) for k, v in budget.items()}
        )
        self.scale = scale

    def config(self, preset: str, **given: Any) -> Any:
        """The preset's config with this setup's discount and budget (or the preset's own
        budget, scaled, where the setting has none)."""
        if self.budget is not None:
            budget: dict[str, Any] = dict(self.budget)
        else:
            own = preset_config(preset, n_objectives=len(self.ref))
            budget = ({"steps": max(1, int(own.steps * self.scale))} if own.steps is not None
                      else {"epochs": max(1, int(own.epochs * self.scale))})  # fmt: skip
        if "epochs" in budget:
            budget["steps"] = None  # an episode budget replaces the preset's step budget
        n = len(self.ref)
        return preset_config(preset, n_objectives=n, gamma=self.gamma, **{**budget, **given})

    def score(self, agent: Any, policies: list[Any] | None = None) -> np.ndarray:
        """The returns the benchmark scores: the agent's readout, or the given policies'."""
        if self.setting.get("per_step"):
            env = make_env(self.env_id)
            horizon = int(env.unwrapped.time_limit)
            chosen = agent.global_policies() if policies is None else policies
            evaluation = evaluate_policies(env, chosen, 1.0, ref=self.ref * horizon, episodes=5)
            return np.asarray(evaluation.returns) / horizon
        if policies is not None:
            return np.asarray(evaluate_policies(make_env(self.env_id), policies, self.gamma,
                                                ref=self.ref).returns)  # fmt: skip
        return np.asarray(agent.evaluate(ref=self.ref).returns)


def file_name(env_id: str) -> str:
    """An env id as a file name (namespaced ids hold a slash)."""
    return env_id.replace("/", "-")


def front_points(returns: np.ndarray) -> np.ndarray:
    if len(returns) == 0:
        return returns
    return np.unique(np.round(nondominated(returns), 9), axis=0)


def true_found(points: np.ndarray, truth: np.ndarray | None) -> int | None:
    if truth is None:
        return None
    if len(points) == 0:
        return 0
    return int(sum(np.min(np.max(np.abs(points - t), axis=1)) <= FOUND_TOLERANCE for t in truth))


def measure(setup: Setup, method: str, seed: int, returns: np.ndarray, steps: int,
            train_seconds: float, wall: float) -> dict[str, Any]:  # fmt: skip
    points = front_points(np.asarray(returns, dtype=float))
    hv = hypervolume(points, setup.ref) if len(points) else 0.0
    truth = setup.truth
    goal = setup.setting.get("goal")
    return {
        "env": setup.env_id, "method": method, "gamma": setup.gamma, "seed": seed,
        "HV": hv,
        "HV ratio": hv / hypervolume(truth, setup.ref) if truth is not None else None,
        "true points": true_found(points, truth),
        "IGD": igd(points, truth) if truth is not None and len(points) else None,
        "EUM": None,
        "cardinality": len(points),
        # Policies (all of the readout, not only the front's) reaching the goal, where one is.
        "goal": None if goal is None else int(np.sum(np.asarray(returns)[:, 0] > goal)),
        "policies": len(returns),
        "env steps": steps,
        "steps/s": steps / train_seconds if train_seconds > 0 else None,
        "seconds": wall,
        "front": points.tolist(),
    }  # fmt: skip


def cell(value: Any, column: str) -> str:
    if value is None:
        return ""
    if column in ("env steps", "steps/s"):
        return f"{value:,.0f}"
    if column in ("true points", "cardinality", "seed", "method", "goal"):
        return str(value)
    if column == "gamma":
        return f"{value:g}"
    if column == "HV ratio":
        return f"{100 * value:.2f} %"
    if column == "seconds":
        return f"{value:.1f}"
    return f"{value:.3f}"


def print_row(row: dict[str, Any]) -> None:
    print("| " + " | ".join(cell(row.get(c), c) for c in COLUMNS) + " |", flush=True)


def run_mofql(setup: Setup, preset: str, seed: int, curve: list[int] | None) -> dict[str, Any]:
    """Train one MOFQL run; with ``curve``, read the front out at every tenth of a step budget
    (at the end of the episode that crosses it) and record the true points found there."""
    config = setup.config(preset)
    started = time.perf_counter()
    agent = MOFQL(make_env(setup.env_id), config, seed=seed, partitions=setup.partitions,
                  actions=setup.actions)  # fmt: skip
    reading = [0.0]
    marks = []
    if curve is not None and config.steps is not None:
        every = config.steps / setup.setting["checkpoints"]
        marks = [round(every * (k + 1)) for k in range(setup.setting["checkpoints"])]

    def checkpoint(a: MOFQL, epoch: int, row: dict[str, Any]) -> None:
        while marks and a.steps_trained >= marks[0]:
            t0 = time.perf_counter()
            found = true_found(front_points(setup.score(a)), setup.truth)
            curve.append(found or 0)  # type: ignore[union-attr]
            marks.pop(0)
            reading[0] += time.perf_counter() - t0

    t0 = time.perf_counter()
    agent.learn(callback=checkpoint if marks else None)
    if marks and curve is not None:  # the budget ended inside the last episode
        checkpoint(agent, 0, {})
    train_seconds = time.perf_counter() - t0 - reading[0]
    returns = setup.score(agent)
    return measure(setup, f"MOFQL {preset}", seed, returns, agent.steps_trained, train_seconds,
                   time.perf_counter() - started)  # fmt: skip


#: The weighted-sum baselines: epsilon-greedy (0.1) FQL with alpha 0.1 falling to 0.01 over
#: each agent's share of the steps, or held at 0.1.
FQL_VARIANTS = {
    "fql": ("weighted-sum FQL", {"alpha_0": 0.1, "alpha_end": 0.01}),
    "fql-constant": ("weighted-sum FQL, constant alpha", {"alpha_0": 0.1,
                                                          "step_size": "constant"}),
}  # fmt: skip
METHODS = ("paper", "front", *FQL_VARIANTS, "pql")


def run_fql(setup: Setup, seed: int, weights: np.ndarray, steps: int,
            variant: str = "fql") -> dict[str, Any]:  # fmt: skip
    """One epsilon-greedy FQL per weight vector, each for an equal share of ``steps``."""
    started = time.perf_counter()
    name, rates = FQL_VARIANTS[variant]
    config = FQLConfig(gamma=setup.gamma, selector="epsilon-greedy", epsilon=0.1,
                       steps=max(1, steps // len(weights)), **rates)  # fmt: skip
    seeds = np.random.SeedSequence(seed).generate_state(len(weights))
    policies, used, train = [], 0, 0.0
    for w, s in zip(weights, seeds, strict=True):
        agent = FQL(make_env(setup.env_id), config, seed=int(s), weights=w,
                    partitions=setup.partitions, actions=setup.actions)  # fmt: skip
        t0 = time.perf_counter()
        agent.learn()
        train += time.perf_counter() - t0
        used += agent.steps_trained
        policies.append(agent.greedy_policy())
    returns = setup.score(None, policies)
    return measure(setup, f"{name} ({len(weights)} weights)", seed, returns, used,
                   train, time.perf_counter() - started)  # fmt: skip


def run_pql(setup: Setup, seed: int, peer: str, curve: list[int]) -> dict[str, Any]:
    """MORL-Baselines' PQL in the peer's python, with its own defaults for exploration
    (epsilon 1 falling to 0.1 over 100,000 steps)."""
    assert setup.budget is not None
    steps = setup.budget["steps"]
    n = setup.setting["checkpoints"]
    request = {"env": setup.env_id, "gamma": setup.gamma, "seed": seed, "ref": list(setup.ref),
               "checkpoints": [round(steps * (k + 1) / n) for k in range(n)],
               "epsilon_decay_steps": 100_000, "final_epsilon": 0.1}  # fmt: skip
    started = time.perf_counter()
    answer = peer_call(peer, "train", request)
    marks = answer["checkpoints"]
    for mark in marks:
        curve.append(
            true_found(front_points(np.array(mark["front"], dtype=float)), setup.truth) or 0
        )
    last = marks[-1]
    return measure(setup, "PQL (MORL-Baselines)", seed, np.array(last["front"], dtype=float),
                   last["steps"], last["seconds"], time.perf_counter() - started)  # fmt: skip


def peer_call(peer: str, job: str, request: dict[str, Any],
              timeout: float | None = None) -> dict[str, Any]:  # fmt: skip
    try:
        result = subprocess.run([peer, str(PEER_WORKER), job], input=json.dumps(request),
                                capture_output=True, text=True, check=False,
                                timeout=timeout)  # fmt: skip
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"the peer's {job} did not finish in {timeout:g} s") from None
    if result.returncode != 0:
        # The exception's own line first (a traceback's last), then the tail of the rest.
        lines = [line for line in result.stderr.strip().splitlines() if line.strip()]
        last = lines[-1] if lines else "no message"
        raise RuntimeError(f"the peer's {job} failed: {last}\n{result.stderr.strip()[-2000:]}")
    return dict(json.loads(result.stdout))


def add_eum(rows: list[dict[str, Any]], peer: str | None, dim: int) -> None:
    if peer is None or not rows:
        return
    answer = peer_call(peer, "metrics", {"fronts": [r["front"] for r in rows], "dim": dim})
    for row, value in zip(rows, answer["eum"], strict=True):
        row["EUM"] = value


def discovery_rows(curves: dict[str, list[list[int]]], steps: int) -> None:
    """True points found at each checkpoint, every seed."""
    n = max((len(c) for runs in curves.values() for c in runs), default=0)
    if n == 0:
        return
    marks = [round(steps * (k + 1) / n) for k in range(n)]
    print("\nTrue points found at each checkpoint (one number per seed):\n")
    print("| method | " + " | ".join(f"{m:,}" for m in marks) + " |")
    print("| --- " + "| ---: " * n + "|")
    for method, runs in curves.items():
        if runs:
            cells = [", ".join(str(run[k]) for run in runs) for k in range(n)]
            print(f"| {method} | " + " | ".join(cells) + " |")


def summary_rows(rows: list[dict[str, Any]]) -> None:
    """Mean (and min to max) over the seeds, per method."""
    print("\n| method | gamma | seeds | HV mean | HV min to max | HV ratio mean | true points "
          "(per seed) | goal (per seed) | EUM mean | steps/s mean |")  # fmt: skip
    print("| --- | ---: | ---: | ---: | ---: | ---: | --- | --- | ---: | ---: |")
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        hv = np.array([r["HV"] for r in mine])
        ratio = [r["HV ratio"] for r in mine if r["HV ratio"] is not None]
        found = [r["true points"] for r in mine if r["true points"] is not None]
        goal = [f"{r['goal']}/{r['policies']}" for r in mine if r["goal"] is not None]
        eum = [r["EUM"] for r in mine if r["EUM"] is not None]
        rate = [r["steps/s"] for r in mine if r["steps/s"] is not None]
        print(f"| {method} | {mine[0]['gamma']:g} | {len(mine)} | {hv.mean():.3f} | "
              f"{hv.min():.3f} to {hv.max():.3f} | "
              f"{f'{100 * np.mean(ratio):.2f} %' if ratio else ''} | "
              f"{', '.join(map(str, found))} | {', '.join(goal)} | "
              f"{f'{np.mean(eum):.3f}' if eum else ''} | "
              f"{np.mean(rate):,.0f} |")  # fmt: skip


def plot_discovery(out: Path, name: str, curves: dict[str, list[list[int]]], steps: int,
                   title: str) -> None:  # fmt: skip
    from mofql.plots import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for method, runs in curves.items():
        if not runs:
            continue
        values = np.array(runs, dtype=float)
        x = np.arange(1, values.shape[1] + 1) * steps / values.shape[1]
        ax.plot(x, values.mean(axis=0), marker="o", label=f"{method} (mean of {len(runs)})")
        ax.fill_between(x, values.min(axis=0), values.max(axis=0), alpha=0.15)
    ax.set_xlabel("env steps")
    ax.set_ylabel("true front points found")
    ax.set_title(title, fontsize="medium")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out / f"{name}.png", dpi=110)
    plt.close(fig)


def warm_up(setup: Setup) -> None:
    """Compile (or load) the kernels each method uses, so that no timed run pays for it."""
    for preset in ("paper", "front"):
        config = setup.config(preset, steps=50)
        MOFQL(make_env(setup.env_id), config, partitions=setup.partitions,
              actions=setup.actions).learn()  # fmt: skip
    weights = np.full(len(setup.ref), 1.0 / len(setup.ref))
    FQL(make_env(setup.env_id), FQLConfig(steps=50, selector="epsilon-greedy"), weights=weights,
        partitions=setup.partitions, actions=setup.actions).learn()  # fmt: skip


def env_table(env_id: str, gamma: float, seeds: int, scale: float, peer: str | None,
              out: Path | None, methods: tuple[str, ...] = METHODS,
              first_seed: int = 0) -> list[dict[str, Any]]:  # fmt: skip
    setup = Setup(env_id, gamma, scale)
    warm_up(setup)
    title = f"gamma = {gamma:g}, reference ({', '.join(f'{v:g}' for v in setup.ref)})"
    if setup.truth is not None:
        title += (
            f", {len(setup.truth)} true points, true HV {hypervolume(setup.truth, setup.ref):.2f}"
        )
    if setup.setting.get("per_step"):
        title += ", scored by the mean reward per step"
    print(f"\n### {env_id} ({title})\n")
    print("| " + " | ".join(COLUMNS) + " |")
    print("| --- " * 3 + "| ---: " * (len(COLUMNS) - 3) + "|")
    rows: list[dict[str, Any]] = []
    known = setup.truth is not None
    curves: dict[str, list[list[int]]] = {"MOFQL paper": [], "MOFQL front": [], "PQL": []}
    use_pql = peer is not None and setup.setting.get("pql") and "pql" in methods
    # The weighted sums' weights: MOFQL's extraction directions (the same for every seed).
    directions = MOFQL(make_env(env_id), setup.config("front"), partitions=setup.partitions,
                       actions=setup.actions).extraction_directions()[1]  # fmt: skip
    weights = (
        directions / directions.sum(axis=1, keepdims=True) if len(setup.ref) > 2 else directions
    )
    for seed in range(first_seed, first_seed + seeds):
        plotted: dict[str, np.ndarray] = {} if not known else {"true front": setup.truth}  # type: ignore[dict-item]
        mofql_steps = []
        for preset in ("paper", "front"):
            if preset not in methods:
                continue
            curve: list[int] = []
            row = run_mofql(setup, preset, seed, curve if known else None)
            if curve:
                curves[f"MOFQL {preset}"].append(curve)
            rows.append(row)
            mofql_steps.append(int(row["env steps"]))
            print_row(row)
            plotted[row["method"]] = np.array(row["front"])
        # The weighted sums share the front preset's env steps (the paper run's when the front
        # preset is not run).
        steps = mofql_steps[-1] if mofql_steps else setup.config("front").steps or 0
        if steps <= 0:
            raise SystemExit(f"{env_id}: the weighted sums need a MOFQL run for their budget")
        for variant in FQL_VARIANTS:
            if variant in methods:
                row = run_fql(setup, seed, weights, steps, variant)
                rows.append(row)
                print_row(row)
                plotted[row["method"]] = np.array(row["front"])
        if use_pql:
            curve = []
            row = run_pql(setup, seed, peer, curve)  # type: ignore[arg-type]
            curves["PQL"].append(curve)
            rows.append(row)
            print_row(row)
            plotted["PQL"] = np.array(row["front"])
        if seed == first_seed and out is not None:
            from mofql.plots import plot_fronts

            sets = {k: v for k, v in plotted.items() if len(v)}
            plot_fronts(sets, out / f"{file_name(env_id)}-gamma{gamma:g}.png",
                        title=f"{env_id}, gamma {gamma:g}, seed {seed}")  # fmt: skip
    add_eum(rows, peer, len(setup.ref))
    if peer is not None:
        print("\nWith EUM (computed by MORL-Baselines once the seeds were done):\n")
        print("| " + " | ".join(COLUMNS) + " |")
        print("| --- " * 3 + "| ---: " * (len(COLUMNS) - 3) + "|")
        for row in rows:
            print_row(row)
    summary_rows(rows)
    if known and setup.budget is not None:
        discovery_rows(curves, setup.budget["steps"])
    if out is not None and known and setup.budget is not None:
        name = f"discovery-{file_name(env_id)}-gamma{gamma:g}"
        plot_discovery(out, name, curves, setup.budget["steps"],
                       f"{env_id}, gamma {gamma:g}: true points found")  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="how many seeds")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="the first seed: --first-seed 5 --seeds 5 runs 5 to 9")  # fmt: skip
    parser.add_argument("--envs", default=",".join(ENVS),
                        help="comma-separated subset of: " + ", ".join(ENVS))  # fmt: skip
    parser.add_argument("--gammas", default=None, help="only these discounts, e.g. 0.99")
    parser.add_argument("--scale", type=float, default=1.0,
                        help="multiply every budget by this (a quick look: 0.05)")  # fmt: skip
    parser.add_argument("--peer", default=None,
                        help="python of the PQL venv (benchmarks/peers/setup_pql.sh)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=None, help="folder for PNGs and results.json")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help="comma-separated subset of: " + ", ".join(METHODS))  # fmt: skip
    args = parser.parse_args()
    chosen = [e.strip() for e in args.envs.split(",") if e.strip()]
    unknown = [e for e in chosen if e not in ENVS]
    if unknown:
        parser.error(f"unknown env(s) {', '.join(unknown)}; choose from {', '.join(ENVS)}")
    if args.seeds < 1 or args.first_seed < 0 or not 0 < args.scale <= 1:
        parser.error("--seeds must be >= 1, --first-seed >= 0 and --scale in (0, 1]")
    gammas = None if args.gammas is None else {float(g) for g in args.gammas.split(",")}
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    if not methods or any(m not in METHODS for m in methods):
        parser.error(f"--methods: choose from {', '.join(METHODS)}")
    warnings.simplefilter("ignore")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    for env_id in chosen:
        for gamma in ENVS[env_id]["gammas"]:
            if gammas is None or gamma in gammas:
                rows += env_table(env_id, gamma, args.seeds, args.scale, args.peer, args.out,
                                  methods, args.first_seed)  # fmt: skip
    if args.out is not None:
        (args.out / "results.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(f"\n{len(rows)} runs; python {sys.version.split()[0]}", flush=True)


if __name__ == "__main__":
    main()
