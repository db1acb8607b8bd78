"""The suite benchmark: every MO-Gymnasium environment that installs here without MuJoCo or
images, and the reach-avoid game, each run as ``mofql train --env ID --gamma G`` runs it,
against weighted-sum FQL and MORL-Baselines' Pareto Q-learning.

    python benchmarks/bench_suite.py [--envs ID,...] [--seeds N] [--scale 1.0] [--peer PYTHON]
                                     [--peer-timeout 900] [--out results.json]

MOFQL: the defaults alone (the preset the env declares or ``front``, the discount G the env is
usually run at, nothing else given: the rule base, actions, K_max, readout and reference come
from the spaces and from probing, as for a user's own env). Weighted-sum FQL: one
epsilon-greedy FQL per MOFQL extraction direction (10 weights for two objectives, the simplex
lattice beyond), each on the same default rule base, sharing MOFQL's env steps. PQL: the
peer's Pareto Q-learning (``benchmarks/peers/setup_pql.sh``; ``--peer`` names its python;
the env's keywords passed on) for MOFQL's env steps, each run stopped after
``--peer-timeout`` seconds, its policies those its own read-out tracks; where it cannot run,
its first error line. Every method's policies are scored alike: by one episode where the env is
deterministic with a fixed start, else by the mean of the same 20 seeded episodes each
(``EPISODES``; a lucky episode or five can pass for a policy on resource-gathering). Seeds:
5, or 10 where the start or the transitions are random (probed), unless ``--seeds`` says.

All methods of an env are scored on one reference point, the one ``mofql train`` would take:
the lowest possible return (reward_space.low / (1 - G)) less the preset's ``ref_margin`` of
each reward's range (1 % for the front preset, 0 for the game's paper preset) for each
objective whose reward is bounded below, and for any other a tenth of the observed range below
every return any method read out. EUM is MORL-Baselines' expected utility over its 100
equally spaced weights (needs ``--peer``). Per env and method it prints the seeds run and
failed, the HV (mean, min to max), the HV ratio and the known points reached (within 1e-3 or
beaten, where MO-Gymnasium lists a front), the cardinality, the EUM, training steps/s and
wall seconds. Nothing here asserts: it prints Markdown.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from bench_baselines import FOUND_TOLERANCE, front_points, peer_call

from mofql import FQL, MOFQL, FQLConfig, MOFQLConfig, hypervolume
from mofql.agents.environment import probe
from mofql.agents.flatten import flat_observations
from mofql.agents.policy import (
    bound_reference,
    evaluate_policies,
    evaluation_seeds,
    observed_reference,
)
from mofql.agents.presets import default_preset, preset_config
from mofql.agents.spaces import reward_dimension
from mofql.envs import REACH_AVOID_ID, make_env
from mofql.experiments.train import train_run

#: The suite: a row name -> (env id, constructor keywords, the discount it is usually run at).
SUITE: dict[str, tuple[str, dict[str, Any], float]] = {
    "deep-sea-treasure-v0": ("deep-sea-treasure-v0", {}, 0.99),
    "deep-sea-treasure-concave-v0": ("deep-sea-treasure-concave-v0", {}, 0.99),
    "deep-sea-treasure-mirrored-v0": ("deep-sea-treasure-mirrored-v0", {}, 0.99),
    "fruit-tree-v0 (depth 5)": ("fruit-tree-v0", {"depth": 5}, 0.99),
    "fruit-tree-v0 (depth 6)": ("fruit-tree-v0", {}, 0.99),
    "fruit-tree-v0 (depth 7)": ("fruit-tree-v0", {"depth": 7}, 0.99),
    "resource-gathering-v0": ("resource-gathering-v0", {}, 0.99),
    "four-room-v0": ("four-room-v0", {}, 0.99),
    "breakable-bottles-v0": ("breakable-bottles-v0", {}, 0.99),
    "fishwood-v0": ("fishwood-v0", {}, 0.99),
    "minecart-v0": ("minecart-v0", {}, 0.98),
    "minecart-deterministic-v0": ("minecart-deterministic-v0", {}, 0.98),
    "mo-mountaincar-v0": ("mo-mountaincar-v0", {}, 0.99),
    "mo-mountaincar-3d-v0": ("mo-mountaincar-3d-v0", {}, 0.99),
    "mo-mountaincar-timemove-v0": ("mo-mountaincar-timemove-v0", {}, 0.99),
    "mo-mountaincar-timespeed-v0": ("mo-mountaincar-timespeed-v0", {}, 0.99),
    "mo-mountaincarcontinuous-v0": ("mo-mountaincarcontinuous-v0", {}, 0.99),
    "water-reservoir-v0": ("water-reservoir-v0", {}, 0.9),
    "mo-lunar-lander-v3": ("mo-lunar-lander-v3", {}, 0.99),
    "mo-lunar-lander-continuous-v3": ("mo-lunar-lander-continuous-v3", {}, 0.99),
    "reach-avoid (the game)": (REACH_AVOID_ID, {}, 0.8),
}
METHODS = ("MOFQL defaults", "weighted-sum FQL", "PQL (MORL-Baselines)")
#: Episodes per policy where the start or the transitions are random, for every method (as
#: mofql's Monte-Carlo read-out measures its own): fewer let a lucky run pass for a policy.
EPISODES = 20


def first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"[:160]


def run_mofql(env_id: str, kwargs: dict[str, Any], gamma: float, seed: int, scale: float,
              episodes: int, changes: dict[str, Any]) -> dict[str, Any]:  # fmt: skip
    env = make_env(env_id, **kwargs)
    preset = default_preset(env)
    given = {"n_objectives": reward_dimension(env), "gamma": gamma, **changes}
    config = preset_config(preset, **given)
    # The budget scaled, a budget given by --set (steps=N) included.
    if config.steps is not None:
        config = preset_config(preset, **{**given, "steps": max(1, int(config.steps * scale))})
    else:
        config = preset_config(preset, **{**given, "epochs": max(1, int(config.epochs * scale))})
    with tempfile.TemporaryDirectory() as out:
        summary = train_run(Path(out) / "run", config, seed=seed, env=env, plots=False)
        agent = MOFQL.load(Path(out) / "run" / "model", env=make_env(env_id, **kwargs))
    # The returns only: each env's one reference scores every method (suite_row).
    ref = np.zeros(reward_dimension(agent.env))
    returns = np.asarray(agent.evaluate(ref=ref, episodes=episodes).returns, dtype=float)
    return {"returns": returns, "steps": summary["env_steps"], "rate": summary["steps_per_second"],
            "wall": summary["wall_seconds"], "agent": agent,
            "value_check": summary["value_check"]}  # fmt: skip


def ws_config(gamma: float, steps: int, n_weights: int) -> FQLConfig:
    """Weighted-sum FQL's schedule: epsilon-greedy at 0.1, alpha 0.1 falling to 0.01, each
    weight an equal share of the steps."""
    return FQLConfig(gamma=gamma, selector="epsilon-greedy", epsilon=0.1, alpha_0=0.1,
                     alpha_end=0.01, steps=max(1, steps // n_weights))  # fmt: skip


def run_fql(env_id: str, kwargs: dict[str, Any], gamma: float, seed: int, steps: int,
            weights: np.ndarray, episodes: int) -> dict[str, Any]:  # fmt: skip
    started = time.perf_counter()
    config = ws_config(gamma, steps, len(weights))
    try:
        FQL(make_env(env_id, **kwargs), config, seed=0, weights=weights[0])
    except ValueError as exc:  # FQL's dense table does not fit: the same states, in a dict
        if "would take" not in str(exc):
            raise
        return run_tabular(env_id, kwargs, config, seed, weights, episodes, started)
    policies, used, train = [], 0, 0.0
    seeds = np.random.SeedSequence(seed).generate_state(len(weights))
    for w, s in zip(weights, seeds, strict=True):
        agent = FQL(make_env(env_id, **kwargs), config, seed=int(s), weights=w)
        t0 = time.perf_counter()
        agent.learn()
        train += time.perf_counter() - t0
        used += agent.steps_trained
        policies.append(agent.greedy_policy())
    # The policies read the observations as the agents did (composite ones flattened).
    evaluation = evaluate_policies(flat_observations(make_env(env_id, **kwargs)), policies,
                                   gamma, ref=np.zeros(len(weights[0])),
                                   episodes=episodes)  # fmt: skip
    return {"returns": np.asarray(evaluation.returns, dtype=float), "steps": used,
            "rate": used / train if train > 0 else None,
            "wall": time.perf_counter() - started}  # fmt: skip


def run_tabular(env_id: str, kwargs: dict[str, Any], config: FQLConfig, seed: int,
                weights: np.ndarray, episodes: int, started: float) -> dict[str, Any]:  # fmt: skip
    """Weighted-sum Q-learning on the crisp states FQL's rule base has (one rule per flat
    observation), the table a dict filled on visit, with FQL's schedule: what weighted-sum FQL
    is on a crisp table, for tables too large to allocate densely."""
    seeds = np.random.SeedSequence(seed).generate_state(len(weights))
    returns, used, train = [], 0, 0.0
    for w, s in zip(weights, seeds, strict=True):
        env = flat_observations(make_env(env_id, **kwargs))
        n_act = int(env.action_space.n)
        rng = np.random.default_rng(int(s))
        q: dict[tuple[int, ...], np.ndarray] = {}

        def row(obs: Any, q: dict[tuple[int, ...], np.ndarray] = q, n: int = n_act) -> np.ndarray:
            key = tuple(np.asarray(obs).reshape(-1).tolist())
            return q.setdefault(key, np.zeros(n))

        t0, steps, epoch = time.perf_counter(), 0, 0
        while steps < config.steps:
            obs, _ = env.reset(seed=int(rng.integers(1 << 31)))
            alpha = config.alpha_at(epoch, steps)
            done = False
            while not done and steps < config.steps:
                values = row(obs)
                if rng.random() < config.epsilon:
                    action = int(rng.integers(n_act))
                else:
                    action = int(rng.choice(np.flatnonzero(values == values.max())))
                obs, reward, terminated, truncated, _ = env.step(action)
                target = float(w @ np.asarray(reward, dtype=float))
                if not terminated:
                    target += config.gamma * row(obs).max()
                values[action] += alpha * (target - values[action])
                steps += 1
                done = terminated or truncated
            epoch += 1
        train += time.perf_counter() - t0
        used += steps
        mean = np.zeros(len(w))
        for k in evaluation_seeds(episodes):
            obs, _ = env.reset(seed=k)
            done, discount, total = False, 1.0, np.zeros(len(w))
            for _ in range(100_000):
                values = row(obs)
                obs, reward, terminated, truncated, _ = env.step(int(np.argmax(values)))
                total += discount * np.asarray(reward, dtype=float)
                discount *= config.gamma
                if terminated or truncated:
                    break
            mean += total / episodes
        returns.append(mean)
    return {"returns": np.array(returns), "steps": used, "rate": used / train if train else None,
            "wall": time.perf_counter() - started,
            "note": "tabular: FQL's dense table does not fit"}  # fmt: skip


def run_pql(env_id: str, kwargs: dict[str, Any], gamma: float, seed: int, steps: int,
            ref: np.ndarray, peer: str | None, timeout: float,
            episodes: int) -> dict[str, Any]:  # fmt: skip
    if peer is None:
        raise RuntimeError("not run: no --peer")
    started = time.perf_counter()
    request = {"env": env_id, "gamma": gamma, "seed": seed, "ref": list(map(float, ref)),
               "checkpoints": [steps], "epsilon_decay_steps": 100_000,
               "final_epsilon": 0.1, "kwargs": kwargs, "episodes": episodes}  # fmt: skip
    last = peer_call(peer, "train", request, timeout=timeout)["checkpoints"][-1]
    return {"returns": np.array(last["front"], dtype=float).reshape(-1, len(ref)),
            "steps": last["steps"], "rate": last["steps"] / max(last["seconds"], 1e-9),
            "wall": time.perf_counter() - started}  # fmt: skip


def scoring(env: Any, gamma: float) -> tuple[float, np.ndarray, np.ndarray | None]:
    """What a row is scored by: the reference margin of the env's default preset, the bound
    reference (NaN where a reward has no lower bound) and the known front (None if none)."""
    n = reward_dimension(env)
    margin = preset_config(default_preset(env), n_objectives=n, gamma=gamma).ref_margin
    return margin, bound_reference(env, gamma, margin), known_front(env, gamma)


def known_front(env: Any, gamma: float) -> np.ndarray | None:
    try:
        return np.asarray(env.unwrapped.pareto_front(gamma=gamma), dtype=float)
    except Exception:  # no listed front (an AttributeError, or the env's own refusal)
        return None


def reached(points: np.ndarray, truth: np.ndarray) -> int:
    """Known points matched within the tolerance or beaten by a found point."""
    if len(points) == 0:
        return 0
    return int(sum(np.any(np.all(points >= t - FOUND_TOLERANCE, axis=1)) for t in truth))


def cells(row: dict[str, Any], hv: np.ndarray, true_hv: float | None,
          truth: np.ndarray | None) -> list[str]:  # fmt: skip
    """A method's row of the table."""
    out = [row["method"], f"{row['seeds']} ({row['failed']})"]
    if len(hv) == 0:
        return [*out, "", "", "", "", "", "", "", "", row["note"]]
    rates = [r for r in row["rate"] if r]
    eum = [e for e in row["eum"] if e is not None]
    reached_text = ""
    if truth is not None and row["reached"] is not None:
        reached_text = ", ".join(f"{k}/{len(truth)}" for k in row["reached"])
    return [
        *out,
        f"{hv.mean():.4g}",
        f"{hv.min():.4g} to {hv.max():.4g}",
        f"{100 * hv.mean() / true_hv:.2f} %" if true_hv else "",
        reached_text,
        f"{np.mean(row['cardinality']):.1f}",
        f"{np.mean(eum):.4g}" if eum else "",
        f"{np.mean(rates):,.0f}" if rates else "",
        f"{np.mean(row['wall']):.1f}",
        row["note"],
    ]


def eums(fronts: list[np.ndarray], peer: str | None, n: int) -> list[float | None]:
    """MORL-Baselines' expected utility of each front (None without the peer)."""
    if peer is None or not fronts:
        return [None] * len(fronts)
    answer = peer_call(peer, "metrics", {"fronts": [f.tolist() for f in fronts], "dim": n})
    return list(answer["eum"])


def suite_row(name: str, seeds: int | None, scale: float, peer: str | None,
              peer_timeout: float, methods: tuple[str, ...] = METHODS,
              changes: dict[str, Any] | None = None) -> list[dict[str, Any]]:  # fmt: skip
    env_id, kwargs, gamma = SUITE[name]
    try:
        env = make_env(env_id, **kwargs)
    except Exception as exc:  # not installed here: one line, as mofql train says it
        print(f"\n### {name}\n\nnot run: {first_line(exc)}\n", flush=True)
        return []
    found = probe(env)
    varies = not (found["fixed_start"] and found["deterministic"])
    n_seeds = seeds if seeds is not None else (10 if varies else 5)
    # Every method's policies are scored alike: by one episode on a deterministic env with a
    # fixed start, else by the mean of the same EPISODES seeded episodes.
    episodes = EPISODES if varies else 1
    n = reward_dimension(env)
    margin, bound, truth = scoring(env, gamma)
    runs: dict[str, list[dict[str, Any]]] = {m: [] for m in methods}
    for seed in range(n_seeds):
        try:
            mofql = run_mofql(env_id, kwargs, gamma, seed, scale, episodes, changes or {})
            runs[METHODS[0]].append(mofql)
        except Exception as exc:
            runs[METHODS[0]].append({"error": first_line(exc)})
            continue
        weights = mofql.pop("agent").extraction_directions()[1]
        weights = weights / weights.sum(axis=1, keepdims=True)
        for method in methods[1:]:
            try:
                if method == METHODS[1]:
                    run = run_fql(env_id, kwargs, gamma, seed, mofql["steps"], weights,
                                  episodes)  # fmt: skip
                else:
                    run = run_pql(env_id, kwargs, gamma, seed, mofql["steps"],
                                  np.nan_to_num(bound), peer, peer_timeout,
                                  episodes)  # fmt: skip
                runs[method].append(run)
            except Exception as exc:
                runs[method].append({"error": first_line(exc)})
    every = [
        r["returns"] for rs in runs.values() for r in rs if "returns" in r and len(r["returns"])
    ]
    # As mofql train scores: the bound where the rewards have one, else below every return.
    if np.all(np.isfinite(bound)):
        ref, rule = bound, f"the lowest possible return less {margin:g} of the reward range"
    elif every:
        ref = np.where(np.isfinite(bound), bound, observed_reference(np.vstack(every)))
        rule = "below every return read out where a reward is unbounded below, else the bound"
    else:
        ref, rule = np.zeros(n), "none (nothing read out)"
    true_hv = hypervolume(truth, ref) if truth is not None else None
    kind = "random start or noisy transitions" if varies else "fixed start, deterministic"
    known = f", {len(truth)} known points" if truth is not None else ""
    where = ", ".join(f"{v:.6g}" for v in ref)
    print(f"\n### {name} (gamma {gamma:g}, reference ({where}): {rule}; {kind}{known})\n")
    print("| method | seeds (failed) | HV mean | HV min to max | HV ratio | known points reached "
          "| cardinality | EUM | steps/s | wall s | note |")  # fmt: skip
    print("| --- | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | --- |")
    rows = []
    for method, rs in runs.items():
        done = [r for r in rs if "returns" in r]
        failed = [r["error"] for r in rs if "error" in r]
        notes = failed + [r["note"] for r in done if "note" in r]
        # MOFQL's learned values that ran past every possible return (mofql train warns).
        diverged = sum(bool((r.get("value_check") or {}).get("diverged")) for r in done)
        if diverged:
            notes.append(f"values diverged in {diverged} of {len(done)} seeds")
        points = [front_points(r["returns"]) for r in done]
        hv = np.array([hypervolume(p, ref) if len(p) else 0.0 for p in points])
        if changes and method == METHODS[0]:
            method = "MOFQL, " + ", ".join(f"{k}={v}" for k, v in changes.items())
        row = {"env": name, "method": method, "seeds": len(rs), "failed": len(failed),
               "hv": hv.tolist(), "cardinality": [len(p) for p in points],
               "front": [p.tolist() for p in points],
               "eum": eums(points, peer, n),
               "reached": [reached(p, truth) for p in points] if truth is not None else None,
               "rate": [r["rate"] for r in done], "wall": [r["wall"] for r in done],
               "value_check": [r.get("value_check") for r in done],
               "note": notes[0] if notes else ""}  # fmt: skip
        rows.append(row)
        print("| " + " | ".join(cells(row, hv, true_hv, truth)) + " |", flush=True)
    return rows


def method_cell(row: dict[str, Any], true_hv: float | None, n_truth: int | None) -> str:
    """One method's summary: the mean HV (as a ratio of the known front's where there is one)
    and in how many seeds every known point was reached."""
    hv = np.asarray(row["hv"], dtype=float)
    if len(hv) == 0:
        return "failed: " + row["note"][:60] if row["note"] else ""
    text = f"{100 * hv.mean() / true_hv:.1f} %" if true_hv else f"{hv.mean():.4g}"
    if n_truth and row["reached"] is not None:
        every = sum(k == n_truth for k in row["reached"])
        text += f", all {n_truth} in {every}/{len(hv)}"
    if row["failed"]:
        text += f" ({row['failed']} failed)"
    return text


def read_rows(files: list[Path]) -> dict[str, dict[str, dict[str, Any]]]:
    """The rows of ``--out`` files by env row name and method, a later file's replacing an
    earlier one's."""
    rows: dict[str, dict[str, dict[str, Any]]] = {}
    for path in files:
        for row in json.loads(path.read_text()):
            rows.setdefault(row["env"], {})[row["method"]] = row
    return rows


def scored_truth(name: str) -> tuple[np.ndarray | None, float | None]:
    """Suite row ``name``'s known front (None where none is listed) and its HV at the reference
    the row is scored on (None where there is no front, or rewards unbounded below leave the
    reference to the returns read out)."""
    env_id, kwargs, gamma = SUITE[name]
    _, ref, truth = scoring(make_env(env_id, **kwargs), gamma)
    true_hv = hypervolume(truth, ref) if truth is not None and np.all(np.isfinite(ref)) else None
    return truth, true_hv


def summary(files: list[Path]) -> None:
    """One line per env of the rows in ``files`` (written by ``--out``): HV or HV ratio and the
    seeds that reached every known point, per method, and the training rates. The reference and
    the known front are recomputed as the rows were scored (bounded rewards only; an env scored
    on observed returns shows its HV)."""
    rows = read_rows(files)
    print("| env | seeds | MOFQL defaults | weighted-sum FQL | PQL | steps/s MOFQL / FQL / PQL |")
    print("| --- | ---: | --- | --- | --- | --- |")
    for name, methods in rows.items():
        gamma = SUITE[name][2]
        truth, true_hv = scored_truth(name)
        n_truth = None if truth is None else len(truth)
        cells = [method_cell(methods[m], true_hv, n_truth) if m in methods else "" for m in METHODS]
        rates = []
        for m in METHODS:
            r = [v for v in methods.get(m, {}).get("rate", []) if v]
            rates.append(f"{np.mean(r):,.0f}" if r else "-")
        seeds = methods[METHODS[0]]["seeds"] if METHODS[0] in methods else 0
        print(f"| {name} (gamma {gamma:g}) | {seeds} | " + " | ".join(cells)
              + f" | {' / '.join(rates)} |")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", default=",".join(SUITE),
                        help="comma-separated rows of: " + ", ".join(SUITE))  # fmt: skip
    parser.add_argument("--seeds", type=int, default=None,
                        help="seeds per env (5; 10 where starts or transitions vary)")  # fmt: skip
    parser.add_argument("--scale", type=float, default=1.0,
                        help="multiply every budget by this (a quick look: 0.05)")  # fmt: skip
    parser.add_argument("--peer", default=None,
                        help="python of the PQL venv (benchmarks/peers/setup_pql.sh)")  # fmt: skip
    parser.add_argument("--peer-timeout", type=float, default=900.0,
                        help="seconds each PQL run may take (default 900)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=None, help="write every row as JSON here")
    parser.add_argument("--summary", type=Path, nargs="+", default=None,
                        help="print one line per env of these --out files instead")  # fmt: skip
    parser.add_argument("--set", dest="changes", action="append", default=[],
                        metavar="FIELD=VALUE",
                        help="change a field of MOFQL's config (repeatable), e.g. "
                        "pairing=assignment; the row is then no longer the defaults'")  # fmt: skip
    parser.add_argument(
        "--mofql-only",
        action="store_true",
        help="run MOFQL alone (to compare a --set against rows already run)",
    )
    args = parser.parse_args()
    changes = {}
    for item in args.changes:
        field, sep, value = item.partition("=")
        if not sep or field not in MOFQLConfig.__dataclass_fields__:
            parser.error(f"--set takes FIELD=VALUE with a field of MOFQLConfig, not {item!r}")
        try:  # numbers, true/false, null and lists as JSON, anything else as a string
            changes[field] = json.loads(value)
        except ValueError:
            changes[field] = value
    if args.summary is not None:
        warnings.simplefilter("ignore")
        summary(args.summary)
        return
    chosen = [e.strip() for e in args.envs.split(",") if e.strip()]
    unknown = [e for e in chosen if e not in SUITE]
    if unknown:
        parser.error(f"unknown row(s) {', '.join(unknown)}; choose from {', '.join(SUITE)}")
    if (args.seeds is not None and args.seeds < 1) or not 0 < args.scale <= 1:
        parser.error("--seeds must be >= 1 and --scale in (0, 1]")
    warnings.simplefilter("ignore")
    rows: list[dict[str, Any]] = []
    for name in chosen:
        methods = METHODS[:1] if args.mofql_only else METHODS
        rows += suite_row(name, args.seeds, args.scale, args.peer, args.peer_timeout, methods,
                          changes)  # fmt: skip
    if args.out is not None:
        args.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
