"""The figures of the reproduction report (the paper's Figures 9 to 14), drawn from a sweep.

Every figure is written even when runs are missing: a panel without data says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mofql.experiments.results import RunResult, close, run_hypervolume
from mofql.pareto import direction_angles, nondominated_mask

GAMMAS = (0.0, 0.2, 0.4, 0.6, 0.8)


def _plt() -> Any:
    from mofql.plots import _pyplot

    return _pyplot()


def _find(runs: list[RunResult], **want: float) -> list[RunResult]:
    out = []
    for r in runs:
        if all(close(float(r.config[k]), float(v)) for k, v in want.items()):
            out.append(r)
    return sorted(out, key=lambda r: r.seed_index)


def _empty(ax: Any, text: str = "no finished run") -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="gray")


def _prefer(runs: list[RunResult], **want: float) -> RunResult:
    """The first run matching ``want`` (lowest seed), else the run nearest to it."""
    exact = _find(runs, **want)
    if exact:
        return exact[0]
    return min(runs, key=lambda r: sum(abs(float(r.config[k]) - v) for k, v in want.items()))


NO_MODEL = "model not kept\n(an archived sweep keeps\nonly the figures' models)"


def _load(run: RunResult) -> Any:
    """The run's saved agent, or None when its folder holds no model (see ``mofql archive``)."""
    from mofql.agents import MOFQL

    if not (run.folder / "model.json").is_file():
        return None
    return MOFQL.load(run.folder / "model")


def _figure_9_run(runs: list[RunResult]) -> RunResult:
    return _prefer(runs, gamma=0.6, tau=2.0, H=9, K_max=30)


def _figure_11_pair(
    runs: list[RunResult],
) -> tuple[tuple[float, float, int], RunResult, RunResult] | None:
    """The (gamma, tau, H) cell compared and its runs of the largest and smallest K_max."""
    by_cell: dict[tuple[float, float, int], list[RunResult]] = {}
    for r in runs:
        by_cell.setdefault(
            (float(r.config["gamma"]), float(r.config["tau"]), int(r.config["H"])), []
        ).append(r)
    pairs = {c: rs for c, rs in by_cell.items() if len({int(r.config["K_max"]) for r in rs}) >= 2}
    if not pairs:
        return None
    cell = (0.6, 2.0, 9) if (0.6, 2.0, 9) in pairs else sorted(pairs)[0]
    rs = pairs[cell]
    big = max(rs, key=lambda r: (int(r.config["K_max"]), -r.seed_index))
    small = min(rs, key=lambda r: (int(r.config["K_max"]), r.seed_index))
    return cell, big, small


def _figure_14_run(runs: list[RunResult], gamma: float) -> RunResult | None:
    cell = _find(runs, gamma=gamma, tau=2.0, H=9, K_max=30) or _find(runs, gamma=gamma, H=9)
    return cell[0] if cell else None


def model_runs(runs: list[RunResult]) -> list[RunResult]:
    """The runs whose saved models the figures draw (Figures 9, 11 and 14), in plan order."""
    if not runs:
        return []
    chosen = {_figure_9_run(runs).name}
    pair = _figure_11_pair(runs)
    if pair is not None:
        chosen.update((pair[1].name, pair[2].name))
    for gamma in GAMMAS:
        run = _figure_14_run(runs, gamma)
        if run is not None:
            chosen.add(run.name)
    return [r for r in runs if r.name in chosen]


def _busiest_rule(agent: Any) -> int:
    # The rule whose Q-sets hold the most vectors.
    return int(np.argmax(agent.table.counts.sum(axis=1)[agent.table.rows()]))


def _save(fig: Any, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)


def figure_9(runs: list[RunResult], ref: np.ndarray, path: Path) -> str:
    plt = _plt()
    run = _figure_9_run(runs)
    agent = _load(run)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.2))
    if agent is None:
        _empty(a, NO_MODEL)
        _empty(b, NO_MODEL)
        _save(fig, path)
        return f"Figure 9: one rule's Q-vectors (the model of {run.name} was not kept)"
    rule = _busiest_rule(agent)
    for act in range(agent.counts.shape[1]):
        q = agent.q_set(rule, act)
        a.scatter(
            q[:, 0], q[:, 1], s=14, label=f"action {act} ({agent.action_values[act, 0]:+.2f})"
        )
    a.set_title(f"(a) union of q(l, a), rule {rule}")
    a.set_xlabel("Q objective 1")
    a.set_ylabel("Q objective 2")
    a.legend(fontsize="x-small")
    front, owner = agent.global_set(rule)
    lo, hi = front.min(axis=0), front.max(axis=0)
    unit = np.where(hi > lo, (front - lo) / np.where(hi > lo, hi - lo, 1.0), 0.0)
    for act in np.unique(owner):
        sel = owner == act
        b.scatter(unit[sel, 0], unit[sel, 1], s=18, label=f"action {act}")
    from mofql.pareto import choose_by_angle

    angles = direction_angles(agent.config.H)
    chosen = choose_by_angle(front, angles)
    for theta in angles:
        b.plot([0, 1.4 * math.cos(theta)], [0, 1.4 * math.sin(theta)], "k--", lw=0.6)
    b.scatter(unit[chosen, 0], unit[chosen, 1], s=90, facecolors="none", edgecolors="green")
    b.set_xlim(-0.05, 1.1)
    b.set_ylim(-0.05, 1.1)
    b.set_title(f"(b) G*_l normalised, H = {agent.config.H} lines, chosen circled")
    b.legend(fontsize="x-small")
    fig.suptitle(f"{run.name}")
    _save(fig, path)
    return (
        f"Figure 9: one rule's Q-vectors and its non-dominated union with the H lines ({run.name})"
    )


def figure_10(runs: list[RunResult], ref: np.ndarray, path: Path) -> str:
    plt = _plt()
    fig, axes = plt.subplots(1, len(GAMMAS), figsize=(4 * len(GAMMAS), 3.8))
    for ax, gamma in zip(axes, GAMMAS, strict=True):
        cell = [r for r in _find(runs, gamma=gamma, H=9, K_max=30) if r.seed_index == 0]
        if not cell:
            cell = _find(runs, gamma=gamma, H=9, K_max=30)[:1]
        if not cell:
            _empty(ax)
        for r in sorted(cell, key=lambda r: float(r.config["tau"])):
            f = r.returns[nondominated_mask(r.returns)]
            f = f[np.argsort(f[:, 0])]
            ax.plot(f[:, 0], f[:, 1], "o-", ms=3, label=f"tau = {float(r.config['tau']):g}")
        ax.set_title(f"gamma = {gamma:g}")
        ax.set_xlabel("return 1")
        if cell:
            ax.legend(fontsize="x-small")
    axes[0].set_ylabel("return 2")
    fig.suptitle("Fronts of the global policies, H = 9 (first seed)")
    _save(fig, path)
    return "Figure 10: the fronts of the global policies per temperature and discount, H = 9"


def figure_11(runs: list[RunResult], ref: np.ndarray, path: Path) -> str:
    plt = _plt()
    pair = _figure_11_pair(runs)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    if pair is None:
        for ax in axes:
            _empty(ax, "needs two K_max values in one cell")
        _save(fig, path)
        return "Figure 11: K_max compared (no cell with two K_max values yet)"
    cell, big, small = pair
    agents = [_load(big), _load(small)]
    if agents[0] is None or agents[1] is None:
        for ax in axes:
            _empty(ax, NO_MODEL)
        _save(fig, path)
        return f"Figure 11: K_max compared (the model of {big.name} or {small.name} was not kept)"
    rule = _busiest_rule(agents[0])
    for ax, agent, run in zip(axes, agents, (big, small), strict=True):
        front, owner = agent.global_set(rule)
        for act in np.unique(owner):
            sel = owner == act
            ax.scatter(front[sel, 0], front[sel, 1], s=18, label=f"action {act}")
        ax.set_title(f"K_max = {run.config['K_max']}, rule {rule}")
        ax.legend(fontsize="x-small")
    fig.suptitle(f"gamma = {cell[0]:g}, tau = {cell[1]:g}, H = {cell[2]}")
    _save(fig, path)
    sizes = f"{big.config['K_max']} and {small.config['K_max']}"
    return f"Figure 11: one rule's non-dominated Q-vectors with K_max {sizes}"


def figure_12(runs: list[RunResult], ref: np.ndarray, path: Path) -> str:
    plt = _plt()
    fig, axes = plt.subplots(1, len(GAMMAS), figsize=(4 * len(GAMMAS), 3.6), sharey=False)
    for ax, gamma in zip(axes, GAMMAS, strict=True):
        cell = [r for r in _find(runs, gamma=gamma) if int(r.config["K_max"]) == 30]
        if not cell:
            _empty(ax)
        for H in sorted({int(r.config["H"]) for r in cell}):
            taus = sorted({float(r.config["tau"]) for r in cell if int(r.config["H"]) == H})
            means = [np.mean([run_hypervolume(r, ref) for r in cell
                              if int(r.config["H"]) == H and close(float(r.config["tau"]), t)])
                     for t in taus]  # fmt: skip
            # Hollow markers shrinking with H stay visible where curves coincide (gamma = 0).
            ax.plot(taus, means, "-", marker="o", ms=3 + (9 - H), mfc="none", lw=1,
                    label=f"H = {H}")  # fmt: skip
        ax.set_title(f"gamma = {gamma:g}")
        ax.set_xlabel("tau")
        if cell:
            ax.legend(fontsize="x-small")
    axes[0].set_ylabel("HV of the global policy")
    fig.suptitle("Hypervolume against the softmax temperature (mean over seeds)")
    _save(fig, path)
    return "Figure 12: hypervolume against tau, a curve per H, a panel per gamma"


def figure_13(runs: list[RunResult], ref: np.ndarray, path: Path) -> str:
    plt = _plt()
    fig, axes = plt.subplots(1, len(GAMMAS), figsize=(4 * len(GAMMAS), 3.6))
    for ax, gamma in zip(axes, GAMMAS, strict=True):
        cell = [r for r in _find(runs, gamma=gamma, H=9, K_max=30) if r.curve]
        if not cell:
            _empty(ax)
            ax.set_title(f"gamma = {gamma:g}")
            continue
        taus = sorted({float(r.config["tau"]) for r in cell})
        best = max(taus, key=lambda t: np.mean([run_hypervolume(r, ref) for r in cell
                                                if close(float(r.config["tau"]), t)]))  # fmt: skip
        for r in [r for r in cell if close(float(r.config["tau"]), best)]:
            epochs = sorted(r.curve)
            ax.plot(
                np.array(epochs) + 1,
                [r.curve[e] for e in epochs],
                lw=1,
                label=f"seed {r.seed_index}",
            )
        ax.set_title(f"gamma = {gamma:g}, best tau = {best:g}")
        ax.set_xlabel("epoch")
        ax.legend(fontsize="x-small")
    axes[0].set_ylabel("HV (run's fixed reference)")
    fig.suptitle("Convergence of the global policies' hypervolume, H = 9")
    _save(fig, path)
    return ("Figure 13: hypervolume during training, every eval_every epochs, per seed (each "
            "run's fixed reference reward_space.low / (1 - gamma))")  # fmt: skip


def figure_14(runs: list[RunResult], ref: np.ndarray, path: Path) -> str:
    plt = _plt()
    from mofql.agents.policy import run_policy
    from mofql.envs.reach_avoid import ReachAvoidEnv

    fig, axes = plt.subplots(1, len(GAMMAS), figsize=(4 * len(GAMMAS), 4))
    angles = np.deg2rad([0.0, 11.25, 22.5, 33.75, 45.0])
    for ax, gamma in zip(axes, GAMMAS, strict=True):
        run = _figure_14_run(runs, gamma)
        ax.set_title(f"gamma = {gamma:g}")
        ax.set_aspect("equal")
        if run is None:
            _empty(ax)
            continue
        agent = _load(run)
        if agent is None:
            _empty(ax, NO_MODEL)
            continue
        env = agent.env.unwrapped
        if not isinstance(env, ReachAvoidEnv):
            _empty(ax, "not the reach-avoid game")
            continue
        ax.add_patch(plt.Circle(env.target, env.capture_radius, color="seagreen", alpha=0.5))
        ax.add_patch(plt.Circle(env.pit, 1.5, color="firebrick", alpha=0.5))
        for policy in agent.global_policies(angles=angles):
            run_policy(env, policy, agent.config.gamma)
            p = env.path
            ax.plot(p[:, 0], p[:, 1], lw=1.2, label=policy.label)
        ax.set_xlim(-1, env.field_size + 1)
        ax.set_ylim(-1, env.field_size + 1)
        ax.legend(fontsize="xx-small", loc="lower right")
    fig.suptitle("Trajectories of five global policies (H = 9, tau = 2, first seed)")
    _save(fig, path)
    return "Figure 14: trajectories of five policies from the front (0 to 45 degrees)"


FIGURES: list[tuple[str, Callable[[list[RunResult], np.ndarray, Path], str]]] = [
    ("figure_09.png", figure_9),
    ("figure_10.png", figure_10),
    ("figure_11.png", figure_11),
    ("figure_12.png", figure_12),
    ("figure_13.png", figure_13),
    ("figure_14.png", figure_14),
]


def draw_all(runs: list[RunResult], ref: np.ndarray, folder: Path) -> list[tuple[str, str]]:
    """Draw every figure into ``folder``; return (file name, caption) pairs."""
    return [(name, draw(runs, ref, folder / name)) for name, draw in FIGURES]
