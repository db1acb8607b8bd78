"""Figures, drawn with matplotlib (the optional ``plot`` extra), imported only when used."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mofql.envs.reach_avoid import ReachAvoidEnv


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            "plotting needs matplotlib: pip install matplotlib (or, in a clone of mofql, "
            "pip install '.[plot]')"
        ) from None
    return plt


def _pairwise_panels(
    n: int, objective_names: Sequence[str] | None
) -> tuple[Any, Any, Any, list[tuple[int, int]], list[str]]:
    """A figure with one panel per pair of the n objectives, and the axis labels."""
    names = list(objective_names) if objective_names else [f"objective {k + 1}" for k in range(n)]
    if len(names) != n:
        raise ValueError(f"objective_names needs {n} names, got {len(names)}")
    pairs = [(a, b) for a in range(n) for b in range(a + 1, n)]
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(pairs), figsize=(5.5 * len(pairs), 4.5), squeeze=False)
    return plt, fig, axes, pairs, names


def plot_trajectories(
    paths: Sequence[Any],
    out: str | Path,
    *,
    env: ReachAvoidEnv | None = None,
    labels: Sequence[str] | None = None,
    title: str | None = None,
) -> Path:
    """Plot one or several reach-avoid trajectories over the field and save them as a PNG.

    Args:
        paths: each an array of positions of shape (steps + 1, 2), e.g. ``env.unwrapped.path``.
        out: the PNG file to write (its folder must exist).
        env: the game whose field, target and pit are drawn; the default game if None.
        labels: one legend entry per path.
        title: the figure's title.

    Returns:
        The path of the written file.
    """
    game = env if env is not None else ReachAvoidEnv()
    arrays = [np.asarray(p, dtype=float) for p in paths]
    for i, p in enumerate(arrays):
        if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0:
            raise ValueError(f"path {i} must have shape (n, 2) with n >= 1, got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"path {i} must be finite")
    if labels is not None and len(labels) != len(arrays):
        raise ValueError(f"got {len(labels)} labels for {len(arrays)} paths")
    target = Path(out)
    if not target.parent.is_dir():
        raise ValueError(f"the folder of {target} does not exist")

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    size = game.field_size
    ax.add_patch(plt.Rectangle((0, 0), size, size, fill=False, lw=1.0, color="black"))
    ax.add_patch(plt.Circle(game.target, game.capture_radius, color="seagreen", alpha=0.6))
    ax.add_patch(plt.Circle(game.pit, game.pit_radius or 1.5, color="firebrick", alpha=0.6))
    ax.annotate("T", game.target, ha="center", va="center", color="white", weight="bold")
    ax.annotate("P", game.pit, ha="center", va="center", color="white", weight="bold")
    for i, p in enumerate(arrays):
        label = labels[i] if labels is not None else None
        (line,) = ax.plot(p[:, 0], p[:, 1], lw=1.5, label=label)
        ax.plot(p[0, 0], p[0, 1], "o", ms=4, color=line.get_color())
    ax.set_xlim(-1, size + 1)
    ax.set_ylim(-1, size + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    if title:
        ax.set_title(title)
    if labels is not None:
        ax.legend(loc="lower right", fontsize="x-small", framealpha=0.6)
    fig.tight_layout()
    fig.savefig(target, dpi=120)
    plt.close(fig)
    return target


def plot_front(
    evaluation: Any,
    out: str | Path,
    *,
    title: str | None = None,
    objective_names: Sequence[str] | None = None,
) -> Path:
    """Scatter the policies' discounted returns, the non-dominated ones highlighted.

    Two objectives: one panel, the front joined. More: one panel per pair of objectives
    (pairwise projections).

    Args:
        evaluation: an :class:`mofql.agents.Evaluation`.
        out: the PNG file to write.
        title: the figure's title; by default the hypervolume and its reference point.
        objective_names: the axis labels.
    """
    returns = np.asarray(evaluation.returns, dtype=float)
    if returns.ndim != 2 or returns.shape[1] < 2:
        raise ValueError(f"returns must have shape (P, n >= 2), got {returns.shape}")
    n = returns.shape[1]
    plt, fig, axes, pairs, names = _pairwise_panels(n, objective_names)
    on = np.asarray(evaluation.on_front, dtype=bool)
    for ax, (a, b) in zip(axes[0], pairs, strict=True):
        ax.scatter(
            returns[~on, a], returns[~on, b], c="lightgray", edgecolors="gray", label="dominated"
        )
        front = returns[on]
        if n == 2:
            front = front[np.argsort(front[:, 0])]
            ax.plot(front[:, a], front[:, b], "o-", color="tab:blue", label="non-dominated")
        else:
            ax.scatter(front[:, a], front[:, b], color="tab:blue", label="non-dominated")
        ax.set_xlabel(names[a])
        ax.set_ylabel(names[b])
        ax.legend(fontsize="small")
        ax.grid(alpha=0.3)
    ref = ", ".join(f"{v:.3g}" for v in evaluation.ref)
    fig.suptitle(title or f"HV = {evaluation.hypervolume:.5g} (ref = ({ref}))")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return Path(out)


def plot_fronts(
    sets: dict[str, Any],
    out: str | Path,
    *,
    title: str | None = None,
    objective_names: Sequence[str] | None = None,
) -> Path:
    """Overlay several labelled sets of return vectors, e.g. two methods and a true front.

    Each set is drawn with its non-dominated points joined (two objectives) or scattered (more:
    one panel per pair of objectives).

    Args:
        sets: label -> array of shape (P, n); every set has the same n >= 2.
        out: the PNG file to write.
        title: the figure's title.
        objective_names: the axis labels.
    """
    from mofql.pareto import nondominated

    arrays = {label: np.asarray(v, dtype=float) for label, v in sets.items()}
    if not arrays:
        raise ValueError("no sets to plot")
    dims = {a.shape[1] if a.ndim == 2 else -1 for a in arrays.values()}
    if len(dims) != 1 or min(dims) < 2:
        raise ValueError("every set must have shape (P, n) with the same n >= 2")
    n = dims.pop()
    plt, fig, axes, pairs, names = _pairwise_panels(n, objective_names)
    markers = ["o", "s", "^", "D", "v", "P"]
    for ax, (a, b) in zip(axes[0], pairs, strict=True):
        for k, (label, values) in enumerate(arrays.items()):
            front = nondominated(values) if len(values) else values
            style = markers[k % len(markers)]
            if n == 2 and len(front):
                front = front[np.argsort(front[:, 0])]
                ax.plot(front[:, a], front[:, b], style + "-", label=label, alpha=0.8)
            else:
                ax.scatter(front[:, a], front[:, b], marker=style, label=label, alpha=0.8)
        ax.set_xlabel(names[a])
        ax.set_ylabel(names[b])
        ax.legend(fontsize="small")
        ax.grid(alpha=0.3)
    if title:
        import textwrap

        fig.suptitle(textwrap.fill(title, width=int(60 * len(pairs))), fontsize="medium")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return Path(out)


def plot_convergence(curve: dict[int, float], out: str | Path, *, title: str | None = None) -> Path:
    """The global policies' hypervolume against the epoch (Figure 13 style).

    Args:
        curve: epoch (0-based) -> hypervolume.
        out: the PNG file to write.
    """
    if not curve:
        raise ValueError("the convergence curve is empty")
    epochs = np.array(sorted(curve))
    values = np.array([curve[e] for e in epochs])
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.plot(epochs + 1, values, "-", color="tab:blue")
    ax.set_xlabel("epoch")
    ax.set_ylabel("hypervolume of the global policies")
    ax.set_title(title or "Convergence")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return Path(out)


def plot_policy(
    controller: Any,
    out: str | Path,
    *,
    x_input: int = 0,
    y_input: int = 1,
    fixed: dict[int, float] | None = None,
    policy: Any = None,
    env: Any = None,
) -> Path:
    """The control surface of a controller (:class:`mofql.controllers.Controller`): a heat
    map of its output over two inputs, the others fixed (at their middle centres by default),
    with the rule centres marked. With the reach-avoid game as ``env`` and the ``policy``, a
    second panel draws the field: the heading the policy takes after one step from each point
    of a grid (the robot facing the target), and the policy's trajectory from the start."""
    from mofql.controllers import control_surface
    from mofql.envs.game import arc_step

    xs, ys, z = control_surface(controller, x_input, y_input, fixed)
    game = env is not None and isinstance(getattr(env, "unwrapped", env), ReachAvoidEnv)
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2 if game else 1, figsize=(12 if game else 6.5, 5),
                             squeeze=False)  # fmt: skip
    ax = axes[0][0]
    mesh = ax.pcolormesh(xs, ys, z, shading="auto", cmap="coolwarm")
    fig.colorbar(mesh, ax=ax, label=controller.output_names[0])
    cx = controller.rule_base.partitions[x_input].centres
    cy = controller.rule_base.partitions[y_input].centres
    gx, gy = np.meshgrid(cx, cy)
    ax.scatter(gx.ravel(), gy.ravel(), s=12, c="black", marker="+", label="rule centres")
    ax.set_xlabel(controller.input_names[x_input])
    ax.set_ylabel(controller.input_names[y_input])
    held_values = []
    for i, part in enumerate(controller.rule_base.partitions):
        if i not in (x_input, y_input):
            value = (fixed or {}).get(i, part.centres[len(part.centres) // 2])
            held_values.append(f"{controller.input_names[i]} = {value:.3g}")
    held = ", ".join(held_values)
    ax.set_title(f"policy {controller.label}" + (f" ({held})" if held else ""), fontsize=10)
    ax.legend(fontsize="small", loc="upper right")
    if game:
        field = axes[0][1]
        game_env = env.unwrapped
        size = game_env.field_size
        points = np.linspace(size * 0.04, size * 0.96, 13)
        for x in points:
            for y in points:
                bearing = np.arctan2(game_env.target[1] - y, game_env.target[0] - x)
                probe = ReachAvoidEnv(start=(x, y, float(bearing)))
                obs, _ = probe.reset()
                steer = float(policy.output(obs)[0])
                _, _, theta = arc_step(x, y, float(bearing), steer, probe.speed,
                                       probe.axle_length, probe.dt)  # fmt: skip
                field.quiver(x, y, np.cos(theta), np.sin(theta), angles="xy", scale=30,
                             color="tab:gray", width=0.003)  # fmt: skip
        from mofql.agents.policy import run_policy

        walker = ReachAvoidEnv(**game_env.constructor_kwargs)
        run_policy(walker, policy, 1.0)
        path = np.asarray(walker.path)
        field.plot(path[:, 0], path[:, 1], color="tab:blue", lw=2, label="trajectory")
        field.add_patch(plt.Circle(game_env.target, game_env.capture_radius, color="tab:green",
                                   alpha=0.5, label="target"))  # fmt: skip
        field.add_patch(plt.Circle(game_env.pit, game_env.pit_radius or 1.5, color="tab:red",
                                   alpha=0.5, label="pit"))  # fmt: skip
        field.set_xlim(0, size)
        field.set_ylim(0, size)
        field.set_aspect("equal")
        field.set_title("heading after one step, facing the target", fontsize=10)
        field.legend(fontsize="small", loc="lower right")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return Path(out)
