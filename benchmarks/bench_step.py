"""Benchmark the MOFQL learning step: throughput, cost split by phase, scaling, baseline.

Run from a checkout with the package installed:

    python benchmarks/bench_step.py            # the full report (a few minutes)
    python benchmarks/bench_step.py --quick    # fewer repeats and a smaller table

Every figure is the median over repeats. The speed-up is against the plain-numpy step of
``plain_step`` (the same results bit for bit), measured in the same run on the same
machine. Nothing here asserts a time: it prints.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numba import njit
from plain_step import PlainMOFQL

import mofql
from mofql import MOFQL, MOFQLConfig, ReachAvoidEnv
from mofql.fuzzy import TriangularPartition
from mofql.fuzzy.kernels import fire
from mofql.kernels import update2d
from mofql.kernels.bundles import ALPHA, Draws, new_step_state
from mofql.kernels.qtable import global_q_star
from mofql.kernels.selectors import select_actions
from mofql.kernels.step import advance
from mofql.pareto import workspace as ws

PAPER_EPOCHS = 2000
WARM_EPOCHS = 100


def median(values: list[float]) -> float:
    return float(statistics.median(values))


def steps_per_second(agent: MOFQL, epochs: int, repeats: int) -> tuple[float, float]:
    """Median env steps per second of ``agent.learn`` and the mean steps per epoch."""
    rates, steps = [], []
    for _ in range(repeats):
        history = agent.learn(epochs)
        rates.append(sum(history.steps) / sum(history.seconds))
        steps.append(float(np.mean(history.steps)))
    return median(rates), float(np.mean(steps))


def game_agent(cls: type[MOFQL] = MOFQL, seed: int = 0, **cfg: Any) -> MOFQL:
    config = MOFQLConfig(epochs=PAPER_EPOCHS, **cfg)
    return cls(ReachAvoidEnv(), config, seed=seed)


class ThreeObjectiveLine(gym.Env[np.ndarray, np.ndarray]):
    """A small synthetic environment with three objectives (two inputs, one action)."""

    def __init__(self, max_steps: int = 200) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float64)
        self.action_space = spaces.Box(-0.1, 0.1, shape=(1,), dtype=np.float64)
        self.reward_space = spaces.Box(-0.2, 0.2, shape=(3,), dtype=np.float64)
        self.reward_dim = 3
        self.max_steps = max_steps

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.s = self.np_random.uniform(0.2, 0.8, size=2)
        self.t = 0
        return self.s.copy(), {}

    def step(self, action: Any) -> Any:
        a = float(np.clip(np.asarray(action).reshape(-1)[0], -0.1, 0.1))
        new = np.clip(self.s + np.array([a, -a * 0.5]), 0.0, 1.0)
        d = new - self.s
        reward = np.array([d[0], -d[0] + d[1], -d[1]])
        self.s = new
        self.t += 1
        return self.s.copy(), reward, False, self.t >= self.max_steps, {}


class ObjectiveGrid(gym.Env[int, int]):
    """A small deterministic tabular world with ``n_objectives`` conflicting rewards.

    20 states, 4 actions; action a moves state s to (3 s + a + 1) mod 20 and pays a fixed
    reward vector drawn once from [-1, 1]^n (seed 0); an episode lasts 20 steps. Every state's
    set fills with many non-dominated vectors: a stress test of the n-objective set operations.
    """

    def __init__(self, n_objectives: int) -> None:
        self.observation_space = spaces.Discrete(20)
        self.action_space = spaces.Discrete(4)
        self.reward_space = spaces.Box(-1.0, 1.0, shape=(n_objectives,), dtype=np.float64)
        self.rewards = np.random.default_rng(0).uniform(-1.0, 1.0, size=(20, 4, n_objectives))
        self.fixed_start = True
        self.deterministic = True

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.s, self.t = 0, 0
        return 0, {}

    def step(self, action: Any) -> Any:
        a = int(action)
        reward = self.rewards[self.s, a].copy()
        self.s = (3 * self.s + a + 1) % 20
        self.t += 1
        return self.s, reward, False, self.t >= 20, {}


def filled_rate(agent: MOFQL, steps: int, repeats: int) -> float:
    """Median env steps/s of ``agent`` over ``repeats`` runs of steps / 5 steps (at least
    200), after a first run of ``steps`` that compiles and fills its sets."""
    agent.learn()
    rates = []
    for _ in range(repeats):
        history = agent.learn(steps=max(200, steps // 5))
        rates.append(sum(history.steps) / sum(history.seconds))
    return float(median(rates))


def objective_scaling(steps: int, repeats: int, max_objectives: int = 6) -> None:
    """Env steps/s of both presets on :class:`ObjectiveGrid` with 2 to ``max_objectives``
    objectives, after ``steps`` steps of filling the sets, and the size of their direction
    lattices (the H lines of (21) and the policies extracted)."""
    from mofql.agents.presets import preset_config

    print("objectives  preset  H lines  policies  mean |q|  env steps/s")
    for n in range(2, max_objectives + 1):
        for preset in ("paper", "front"):
            config = preset_config(preset, gamma=0.9, steps=steps, n_objectives=n)
            agent = MOFQL(ObjectiveGrid(n), config)
            rate = filled_rate(agent, steps, repeats)
            print(f"{n:10d}  {preset:6s}  {len(agent.weights):7d}  "
                  f"{len(agent.extraction_directions()[1]):8d}  {agent.counts.mean():8.1f}  "
                  f"{rate:11,.0f}")  # fmt: skip


class FuzzyWalk(gym.Env[np.ndarray, int]):
    """A 2-D point pushed by 3 actions through [0, 1]^2, rewards a smooth function of the
    point and action in ``n_objectives`` objectives, 50 steps an episode: a fuzzy table of
    25 rules, 4 fired per step, whose sets fill with n-objective fronts."""

    def __init__(self, n_objectives: int) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float64)
        self.action_space = spaces.Discrete(3)
        self.reward_space = spaces.Box(-1.0, 1.0, shape=(n_objectives,), dtype=np.float64)
        self.phase = np.linspace(0.0, np.pi, n_objectives)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.x, self.t = self.np_random.uniform(0.0, 1.0, size=2), 0
        return self.x.copy(), {}

    def step(self, action: Any) -> Any:
        a = int(action)
        self.x = np.clip(self.x + 0.05 * np.array([a - 1.0, 1.0 - abs(a - 1.0) - 0.5]), 0, 1)
        self.t += 1
        reward = np.cos(self.phase + 3.0 * self.x[0] + a) * np.sin(2.0 + self.x[1])
        return self.x.copy(), reward, False, self.t >= 50, {}


def fuzzy_sets(steps: int, repeats: int) -> None:
    """What a fuzzy table's sets cost by the number of objectives and K_max: the cut of one
    fired rule's share of the front targets (a K_max set plus a front of 3 K_max vectors, its
    non-dominated sums cut back to K_max by crowding), and a front-preset agent's env steps/s
    on :class:`FuzzyWalk` (4 rules fired per step)."""
    from mofql.agents.presets import preset_config
    from mofql.pareto.crowding import prune_mask
    from mofql.pareto.nd import nondominated_mask, set_add

    rng = np.random.default_rng(0)

    def front(n: int, k: int) -> np.ndarray:
        points = np.sqrt(rng.dirichlet(np.ones(n), size=20 * k)) * rng.uniform(
            0.95, 1.0, size=(20 * k, 1)
        )
        return points[nondominated_mask(points)][:k]

    print("objectives  K_max  sums  non-dominated  cut (us)  agent env steps/s")
    for n in (2, 3, 4, 5):
        for k in (10, 15, 30):
            sums = set_add(front(n, k), 0.25 * front(n, 3 * k))
            kept = sums[nondominated_mask(sums)]
            prune_mask(kept, k)  # compile
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                prune_mask(sums[nondominated_mask(sums)], k)
                times.append(time.perf_counter() - t0)
            config = preset_config("front", gamma=0.95, steps=steps, n_objectives=n, K_max=k)
            rate = filled_rate(MOFQL(FuzzyWalk(n), config, seed=0), steps, repeats)
            print(f"{n:10d}  {k:5d}  {len(sums):4d}  {len(kept):13d}  "
                  f"{1e6 * median(times):8.0f}  {rate:17,.0f}")  # fmt: skip


def phase_split(
    agent: MOFQL, n_steps: int, repeats: int
) -> tuple[dict[str, float], dict[str, float]]:
    """Microseconds per step of each phase, by replaying a recorded trajectory, and the share
    of updates that took each path of the update.

    The learning step's own stages are run on the same recorded states, switched on one by
    one (firing; + selection; + G*/Q*; + the update's front; + its pruning), so each phase's
    cost is the difference of two medians. Selection runs from the second stage on, so that the
    updates see changing actions as in learning. The environment's own step is timed
    separately.
    """
    env = ReachAvoidEnv()
    obs, _ = env.reset(seed=1)
    xs, rs = [], []
    t_env = []
    rng = np.random.default_rng(0)
    for _ in range(n_steps):
        action = np.array([rng.uniform(-0.5, 0.5)])
        t0 = time.perf_counter()
        obs, r, term, trunc, _ = env.step(action)
        t_env.append(time.perf_counter() - t0)
        xs.append(obs)
        rs.append(r)
        if term or trunc:
            obs, _ = env.reset()
    x_arr, r_arr = np.array(xs), np.array(rs)
    q0, c0 = agent.q_sets.copy(), agent.counts.copy()
    # The replay draws without refills: give it a buffer long enough for every step.
    draws = Draws(agent.rng.random(len(x_arr) * 2 * agent.rule_base.max_fired + 16),
                  np.zeros(1, dtype=np.int64))  # fmt: skip
    state = new_step_state(agent.rule_base.grid, agent.q_table, agent.params(), agent.firing,
                           draws, agent.scratch, np.zeros(1), agent.step_variants())  # fmt: skip
    results: dict[int, float] = {}
    paths = np.zeros(3, dtype=np.int64)  # updates by path: cluster edges, grouped, merged
    for stage in range(5):
        times = []
        for _ in range(repeats):
            agent.q_sets[...] = q0
            agent.counts[...] = c0
            agent.firing.count[0] = 0
            draws.position[0] = 0
            t0 = time.perf_counter()
            _drive(stage, x_arr, r_arr, state, paths)
            times.append((time.perf_counter() - t0) / len(x_arr) * 1e6)
        results[stage] = median(times)
    agent.q_sets[...] = q0
    agent.counts[...] = c0
    names = ["firing", "selection", "G*/Q*", "update's front", "prune"]
    split = {"env (Python)": median([t * 1e6 for t in t_env])}
    previous = 0.0
    for stage, name in enumerate(names):
        split[name] = max(results[stage] - previous, 0.0)
        previous = results[stage]
    shares = {
        name: float(count) / max(int(paths.sum()), 1)
        for name, count in zip(
            ("cluster edges", "grouped pruning", "full merge"), paths, strict=True
        )
    }
    return split, shares


@njit(error_model="numpy")  # as every kernel of the step: the stages cost what they do there
def _drive(stage, xs, rs, state, paths):
    # mofql_step's stages (two objectives, row pairing), switched on one by one.
    grid, q, firing, params, scratch, rules = (
        state.grid,
        state.q,
        state.firing,
        state.params,
        state.scratch,
        state.variants,
    )
    work = scratch.work
    front = ws.front(work)
    for t in range(xs.shape[0]):
        n_next = fire(xs[t], grid.centres, grid.offsets, grid.kinds, grid.strides,
                      firing.next_index, firing.next_strength)  # fmt: skip
        if stage >= 2:
            global_q_star(rules, q, firing.next_index, firing.next_strength, n_next, params,
                          scratch)  # fmt: skip
        if stage >= 3:
            for e in range(firing.count[0]):
                rule = firing.index[e]
                action = firing.choice[e]
                s = q.sets[rule, action]
                step = params.rates[ALPHA] * firing.strength[e]
                c = q.counts[rule, action]
                k, path = update2d.row_front_2d(s, c, rs[t], params.gamma, step, scratch.q_star,
                                              params.k_max, work, front)  # fmt: skip
                if stage >= 4:
                    paths[path] += 1
                    kept = update2d.prune_row_front_2d(k, path, params.k_max, work, front)
                    update2d.store_kept_2d(s, kept, front, ws.prune_next(work))
                    q.counts[rule, action] = kept
        advance(firing, n_next)
        if stage >= 1:
            select_actions(rules, q, firing, n_next, params, state.draws, scratch)


def episode_side_by_side(H: int, warm: int, epochs: int, repeats: int) -> tuple[float, float]:
    """Env steps/s of the game's compiled episode and of the Python loop, after ``warm``
    epochs: two agents of the same seed (so the same trajectories, bit for bit), measured in
    turns so that both see the machine alike. Returns (compiled, python) medians."""
    agents = {}
    for compiled in (True, False):
        agent = game_agent(H=H)
        agent.compiled_episodes = compiled
        agent.learn(1 + warm)
        agents[compiled] = agent
    rates: dict[bool, list[float]] = {True: [], False: []}
    for _ in range(repeats):
        for compiled, agent in agents.items():
            rates[compiled].append(steps_per_second(agent, epochs, 1)[0])
    return median(rates[True]), median(rates[False])


def print_episode_table(warm: int, epochs: int, repeats: int) -> None:
    print(f"## The game's compiled episode against the Python loop (env steps/s after {warm} "
          "epochs, median, same run)")  # fmt: skip
    print(f"{'setting':10s} {'compiled':>10s} {'Python':>10s} {'ratio':>7s}")
    for H in (3, 9):
        compiled, python = episode_side_by_side(H, warm, epochs, repeats)
        print(f"{'H = ' + str(H):10s} {compiled:10,.0f} {python:10,.0f} {compiled / python:6.2f}x")
    print()


def full_runs() -> None:
    """Time a whole default run twice: the compiled episode, then the Python loop (the same
    run, bit for bit). The sets fill up over training, so early epochs are cheaper than the
    run's average."""
    for loop in ("compiled episode", "Python loop"):
        full = game_agent()
        full.compiled_episodes = loop == "compiled episode"
        history = full.learn()
        seconds, steps = sum(history.seconds), sum(history.steps)
        print(f"measured full run, {loop + ':':17s} {seconds:6.1f} s, {steps:,} steps, "
              f"{steps / seconds:,.0f} env steps/s")  # fmt: skip


def compile_seconds() -> tuple[float, float]:
    """Seconds to import mofql and run one short epoch: with an empty numba cache, then warm."""
    code = (
        "import time; t = time.perf_counter(); import mofql; "
        "a = mofql.MOFQL(mofql.ReachAvoidEnv(max_steps=5), mofql.MOFQLConfig(epochs=1)); "
        "a.learn(); a.evaluate(); print(time.perf_counter() - t)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                    text=True, check=True).stdout)  # fmt: skip
        warm = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                    text=True, check=True).stdout)  # fmt: skip
    return cold, warm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, smaller table")
    parser.add_argument(
        "--objectives",
        action="store_true",
        help="only the table of 2 to 6 objectives (both presets)",
    )
    parser.add_argument(
        "--fuzzy-sets",
        action="store_true",
        help="only what a fuzzy table's sets cost by objectives and K_max",
    )
    parser.add_argument(
        "--episode",
        action="store_true",
        help="only the compiled episode against the Python loop, at H = 3 and 9 (with "
        "--full-run: and a whole default run of each)",
    )
    parser.add_argument(
        "--full-run",
        action="store_true",
        help="also time a whole default training run (2000 epochs, a few minutes)",
    )
    args = parser.parse_args()
    repeats = 3 if args.quick else 5
    epochs = 4 if args.quick else 10
    if args.objectives:
        objective_scaling(2000 if args.quick else 10_000, repeats)
        return
    if args.fuzzy_sets:
        fuzzy_sets(1000 if args.quick else 3000, repeats)
        return
    if args.episode:
        print_episode_table(30 if args.quick else WARM_EPOCHS, epochs, repeats)
        if args.full_run:
            full_runs()
        return

    print(f"mofql {mofql.__version__}, numpy {np.__version__}, Python {platform.python_version()}")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; one core used\n")

    cold, warm = compile_seconds()
    print("## Start-up (import, compile or load the kernels, one short epoch)")
    print(f"empty numba cache: {cold:6.1f} s   (the first run only)")
    print(f"warm numba cache:  {warm:6.1f} s\n")

    print("## The default game (reach-avoid, H = 9, K_max = 30, hypervolume softmax)")
    agent = game_agent()
    agent.learn(1)  # compile, and leave the all-zero start
    early, _ = steps_per_second(agent, epochs, repeats)
    # The sets fill up over the first hundred epochs (to ~29 of K_max = 30 vectors on
    # average); the rest of a run costs about what this measures.
    agent.learn(WARM_EPOCHS)
    fast, steps_per_epoch = steps_per_second(agent, epochs, repeats)
    plain = game_agent(PlainMOFQL)
    plain.learn(1)
    slow_early, _ = steps_per_second(plain, 1, max(1, repeats // 2))
    print(f"compiled step, early epochs:       {early:10,.0f} env steps/s")
    print(f"compiled step, after {WARM_EPOCHS} epochs:    {fast:10,.0f} env steps/s")
    print(f"plain-numpy step, early epochs:    {slow_early:10,.0f} env steps/s")
    print(f"speed-up, early epochs:            {early / slow_early:10.1f} x")
    print(f"2000-epoch run at the later rate:  {PAPER_EPOCHS * 436 / fast:10.0f} s "
          f"(872k steps; {steps_per_epoch:.0f} steps per epoch measured)")  # fmt: skip
    if args.full_run:
        full_runs()
    print()

    print_episode_table(30 if args.quick else WARM_EPOCHS, epochs, repeats)

    print("## Cost per step by phase (microseconds, median)")
    split, shares = phase_split(agent, 400 if args.quick else 1500, repeats)
    total = sum(split.values())
    for name, us in split.items():
        print(f"{name:16s} {us:8.1f}  {100 * us / total:5.1f} %")
    print(f"{'total':16s} {total:8.1f}")
    print("updates by path: " + ", ".join(f"{k} {100 * v:.1f} %" for k, v in shares.items()))
    print()

    print(f"## Scaling (env steps/s after {30 if args.quick else WARM_EPOCHS} epochs, median; "
          "reach-avoid unless noted)")  # fmt: skip
    rows: list[tuple[str, dict[str, Any]]] = []
    for H in [1, 5, 9] if args.quick else [1, 3, 5, 7, 9]:
        rows.append((f"H = {H}", {"H": H}))
    for k in [5, 60] if args.quick else [5, 15, 30, 60]:
        rows.append((f"K_max = {k}", {"K_max": k}))
    for mfs in [3, 7] if args.quick else [3, 5, 7]:
        rows.append((f"{mfs} MFs/input ({mfs**3} rules)", {"n_memberships": mfs}))
    warm = 30 if args.quick else WARM_EPOCHS
    for label, cfg in rows:
        a = game_agent(**cfg)
        a.learn(1 + warm)
        rate, _ = steps_per_second(a, max(2, epochs // 2), repeats)
        print(f"{label:26s} {rate:10,.0f}")
    for n_obj in (2, 3):
        if n_obj == 2:
            env: Any = ReachAvoidEnv(max_steps=200)
            parts = None
        else:
            env = ThreeObjectiveLine()
            parts = [TriangularPartition.from_range(0.0, 1.0, 5)] * 2
        a = MOFQL(env, MOFQLConfig(epochs=PAPER_EPOCHS, H=5 if n_obj == 2 else 3), partitions=parts)
        a.learn(1 + warm)
        rate, _ = steps_per_second(a, max(2, epochs // 2), repeats)
        label = "2 objectives (game, H=5)" if n_obj == 2 else "3 objectives (synthetic, 6 lines)"
        print(f"{label:26s} {rate:10,.0f}")
    print()

    print("## Objectives (a 20-state tabular world, each preset's defaults for n objectives)")
    objective_scaling(2000 if args.quick else 10_000, repeats)


if __name__ == "__main__":
    main()
