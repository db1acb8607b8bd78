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
            "plotting needs matplotlib: pip install 'mofql[plot]' (or pip install matplotlib)"
        ) from None
    return plt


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
        ax.legend(loc="lower right", fontsize="small")
    fig.tight_layout()
    fig.savefig(target, dpi=120)
    plt.close(fig)
    return target
