"""The MOFQL learning step in plain numpy and Python, without numba: the speed baseline.

:class:`PlainMOFQL` is :class:`mofql.MOFQL` with its compiled step replaced by a direct
transcription of Algorithm 1 (two objectives). It computes the same floating-point operations in
the same order, so that for a fixed seed it produces the same Q-sets bit for bit; it recomputes
crowding distances from scratch after every removal, sorts with numpy, and allocates freely. The
benchmarks measure the compiled step against it, and a test holds the two to the same results.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mofql import MOFQL
from mofql._validation import FloatArray
from mofql.pareto.directions import ANGLE_TIE

QUARTER_PI = math.pi / 4.0


def plain_fire(x: FloatArray, centres: list[np.ndarray]) -> tuple[list[int], list[float]]:
    """Sparse firing (3) for triangular partitions: fired rules in ascending order."""
    sizes = [len(c) for c in centres]
    index = [0]
    strength = [1.0]
    for i, c in enumerate(centres):
        stride = int(np.prod(sizes[i + 1 :])) if i + 1 < len(sizes) else 1
        size = sizes[i]
        v = float(x[i])
        if size == 1 or v <= c[0]:
            pairs = [(0, 1.0)]
        elif v >= c[-1]:
            pairs = [(size - 1, 1.0)]
        else:
            j = int(np.searchsorted(c, v, side="right")) - 1
            t = (v - c[j]) / (c[j + 1] - c[j])
            low = 1.0 - t
            pairs = (
                [(j + 1, 1.0)]
                if low == 0.0
                else ([(j, 1.0)] if t == 0.0 else [(j, low), (j + 1, t)])
            )
        index = [b + j * stride for b in index for j, _ in pairs]
        strength = [s * mu for s in strength for _, mu in pairs]
    kept = [(i, s) for i, s in zip(index, strength, strict=True) if s > 0.0]
    total = 0.0
    for _, s in kept:
        total += s
    return [i for i, _ in kept], [s / total for _, s in kept]


def plain_nondominated_sorted(points: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """Row indices of ND(points) by ascending objective 1; duplicates: lowest owner, then row."""
    order = np.lexsort((np.arange(len(points)), owner, -points[:, 1], points[:, 0]))
    kept: list[int] = []
    best = -math.inf
    # Walk from the largest objective 1 down; within equal objective 1 the first of the
    # lexsorted group has the best objective 2, then the lowest owner, then the lowest row.
    t = len(order) - 1
    while t >= 0:
        x = points[order[t], 0]
        start = t
        while start - 1 >= 0 and points[order[start - 1], 0] == x:
            start -= 1
        pick = order[start]
        if points[pick, 1] > best:
            kept.append(int(pick))
            best = points[pick, 1]
        t = start - 1
    return np.array(kept[::-1], dtype=np.int64)


def plain_prune_sorted(front: np.ndarray, k_max: int) -> np.ndarray:
    """Crowding-distance pruning by full recomputation after every removal: every inner row's
    distance computed afresh in numpy, the smallest removed (ties: the later row goes)."""
    if len(front) <= k_max:
        return front
    if k_max == 1:
        return front[:1]
    sx = front[-1, 0] - front[0, 0]
    sy = front[0, 1] - front[-1, 1]
    kept = front
    while len(kept) > k_max:
        d = (kept[2:, 0] - kept[:-2, 0]) / sx + (kept[:-2, 1] - kept[2:, 1]) / sy
        last_smallest = len(d) - 1 - int(np.argmin(d[::-1]))
        kept = np.delete(kept, last_smallest + 1, axis=0)
    return kept


def plain_choose(front: np.ndarray, angles: np.ndarray) -> list[int]:
    lo = front.min(axis=0)
    hi = front.max(axis=0)
    spread = hi - lo
    unit = np.zeros_like(front)
    for d in range(2):
        if spread[d] > 0.0:
            unit[:, d] = (front[:, d] - lo[d]) / spread[d]
    phi = [QUARTER_PI if (x == 0.0 and y == 0.0) else math.atan2(y, x) for x, y in unit]
    norm = [math.hypot(x, y) for x, y in unit]
    chosen = []
    for theta in angles:
        gaps = [abs(p - theta) for p in phi]
        smallest = min(gaps)
        best = -1
        for i, g in enumerate(gaps):
            if g <= smallest + ANGLE_TIE and (best < 0 or norm[i] > norm[best]):
                best = i
        chosen.append(best)
    return chosen


class PlainMOFQL(MOFQL):
    """:class:`mofql.MOFQL` stepping in plain numpy (two objectives, triangular inputs,
    hypervolume softmax, row pairing): slow on purpose, the same results."""

    kind = "MOFQL"
    compiled_episodes = False  # its step is its own: always the Python loop

    def __init__(self, env: Any, config: Any = None, **kwargs: Any) -> None:
        super().__init__(env, config, **kwargs)
        cfg = self.config
        if self.n_objectives != 2 or cfg.selector != "hypervolume-softmax" or cfg.pairing != "row":
            raise ValueError(
                "the plain step covers two objectives, hypervolume softmax, row pairing"
            )
        rb = self.rule_base
        if np.any(rb.kinds != 0):
            raise ValueError("the plain step covers triangular partitions only")
        self._centres = [rb.centres[rb.offsets[i] : rb.offsets[i + 1]] for i in range(rb.n_inputs)]
        self._plain_state: tuple[list[int], list[float], list[int]] = ([], [], [])

    def _set(self, rule: int, action: int) -> np.ndarray:
        return self.q_sets[rule, action, : self.counts[rule, action]]

    def _select(self, index: list[int]) -> list[int]:
        n_act = self.counts.shape[1]
        tau = float(self.config.tau)
        choice = []
        for rule in index:
            sets = [self._set(rule, a) for a in range(n_act)]
            union = np.vstack(sets)
            lo = union.min(axis=0)
            hi = union.max(axis=0)
            ref = lo - 0.1 * (hi - lo)
            hvs = []
            for q in sets:
                area = 0.0
                top = ref[1]
                for x, y in q[::-1]:
                    if x > ref[0] and y > top:
                        area += (x - ref[0]) * (y - top)
                        top = y
                hvs.append(area)
            shift = 2.0 * abs(min(hvs)) + 0.01
            c = [h + shift for h in hvs]
            total = 0.0
            for v in c:
                total += v
            c = [v / total for v in c]
            top = max(tau * v for v in c)
            p = [math.exp(tau * v - top) for v in c]
            total = 0.0
            for v in p:
                total += v
            p = [v / total for v in p]
            u = self.rng.random()
            acc = 0.0
            pick = n_act - 1
            for a, v in enumerate(p):
                acc += v
                if u < acc:
                    pick = a
                    break
            choice.append(pick)
        return choice

    def _output(
        self, index: list[int], strength: list[float], choice: list[int], out: FloatArray
    ) -> None:
        u = 0.0
        for s, a in zip(strength, choice, strict=True):
            u += s * self.action_values[a, 0]
        out[0] = u

    def kernels_pending(self) -> bool:
        return False  # this step is not compiled

    def _begin(self, x: FloatArray) -> None:
        index, strength = plain_fire(x, self._centres)
        choice = self._select(index)
        self._plain_state = (index, strength, choice)
        self._output(index, strength, choice, self._out)

    def _step(self, x: FloatArray, reward: FloatArray, terminated: bool, done: bool) -> None:
        cfg = self.config
        n_act = self.counts.shape[1]
        index, strength, choice = self._plain_state
        next_index, next_strength = plain_fire(x, self._centres)
        q_star = np.zeros((len(self.angles), 2))
        if not terminated:
            for rule, s in zip(next_index, next_strength, strict=True):
                union = np.vstack([self._set(rule, a) for a in range(n_act)])
                owner = np.concatenate(
                    [np.full(self.counts[rule, a], a, dtype=np.int64) for a in range(n_act)]
                )
                front = union[plain_nondominated_sorted(union, owner)]
                for j, i in enumerate(plain_choose(front, self.angles)):
                    q_star[j, 0] += s * front[i, 0]
                    q_star[j, 1] += s * front[i, 1]
        alpha = self.alpha
        for rule, phi, a in zip(index, strength, choice, strict=True):
            q = self._set(rule, a).copy()
            step = alpha * phi
            targets = reward + cfg.gamma * q_star  # (H, 2), one TD target per line
            candidates = np.vstack([q + step * (t - q) for t in targets])
            front = candidates[
                plain_nondominated_sorted(candidates, np.zeros(len(candidates), np.int64))
            ]
            kept = plain_prune_sorted(front, cfg.K_max)
            self.counts[rule, a] = len(kept)
            self.q_sets[rule, a, : len(kept)] = kept
        choice = self._select(next_index) if not done else []
        self._plain_state = (next_index, next_strength, choice)
        if not done:
            self._output(next_index, next_strength, choice, self._out)
