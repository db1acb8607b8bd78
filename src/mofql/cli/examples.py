"""``mofql examples``: the paper's worked examples as the library computes them."""

from __future__ import annotations

import numpy as np

from mofql import pareto, selection


def _fmt(points: np.ndarray) -> str:
    return "[" + ", ".join("[" + ", ".join(f"{v:g}" for v in row) + "]" for row in points) + "]"


def run_examples() -> int:
    """Print the paper's worked examples as this library computes them."""
    gamma = 0.9
    print("Worked examples of the paper, computed by mofql (objectives maximised)\n")

    print("Example 2: V*(s1) = ND(union of r + gamma V*(s')), gamma = 0.9")
    v2 = pareto.nondominated([[1, 6], [8, 1], [9, 1]])
    v3 = pareto.nondominated([[6, 7], [8, 4], [7, 1]])
    v4 = pareto.nondominated([[5, 3], [7, 1], [6, 3]])
    union = np.vstack(
        [
            pareto.set_add([[2, 10]], gamma * v2),
            pareto.set_add([[7, 1]], gamma * v3),
            pareto.set_add([[8, 11]], gamma * v4),
        ]
    )
    print(f"  V*(s2) = {_fmt(v2)}   V*(s3) = {_fmt(v3)}   V*(s4) = {_fmt(v4)}")
    print(f"  V*(s1) = {_fmt(pareto.nondominated(union))}")
    print("  (the paper prints dominated vectors here; see docs/paper-notes.md)\n")

    print("Example 3: G*_l = ND(union of q(l, a))")
    q = np.array([[10, 1], [9, 3], [5, 4], [6, 1], [8, 3], [2, 4], [9, 7], [8, 8]], float)
    print(f"  G*_l = {_fmt(pareto.nondominated(q))}\n")

    print("Equation (24): V (+) W")
    print(f"  {_fmt(pareto.set_add([[2, 3], [4, 6]], [[1, 2], [4, 3], [6, 1]]))}\n")

    print("Table 1: hypervolume softmax over four actions, tau = 2")
    hvs = np.array([0.37115, 0.47256, 0.41032, 0.29698])
    c = selection.normalize_hypervolumes(hvs)
    p = selection.softmax(c, 2.0)
    print("  action  hypervolume  normalised  probability")
    for name, h, ci, pi in zip("abcd", hvs, c, p, strict=True):
        print(f"  {name:6}  {h:11.5f}  {ci:10.5f}  {pi:11.5f}")
    print("  (the paper's caption says tau = 1.0; its numbers are those of tau = 2.0)")
    return 0
