"""Tiny multi-objective environments with known answers, for the agent tests (deterministic
but for NoisyFork, whose one random step is the point)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

#: Exploration that draws every action uniformly (direction-greedy at epsilon 1, as tau 0 is
#: for the hypervolume softmax) on the selector the front preset compiles: tests that check
#: nothing of the selector take it, so that the suite compiles fewer variants of the step
#: (each costs seconds on an empty numba cache; docs/performance.md).
UNIFORM_FRONT: dict[str, Any] = {"selector": "direction-greedy", "epsilon": 1.0}


class ChoiceEnv(gym.Env[int, int]):
    """One state, one decision: action a ends the episode with reward ``rewards[a]``."""

    def __init__(self, rewards: Any = ((1.0, 0.0), (0.0, 1.0), (0.4, 0.4))) -> None:
        self.rewards = np.asarray(rewards, dtype=np.float64)
        self.observation_space = spaces.Discrete(1)
        self.action_space = spaces.Discrete(len(self.rewards))
        self.reward_space = spaces.Box(
            self.rewards.min(), self.rewards.max(), shape=(self.rewards.shape[1],)
        )
        self.reward_dim = self.rewards.shape[1]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        return 0, {}

    def step(self, action: int) -> Any:
        return 0, self.rewards[int(action)].copy(), True, False, {}


class ChainEnv(gym.Env[int, int]):
    """s0 --left--> end with (1, 0); s0 --right--> s1 with (0, 0);
    s1 --left--> end with (0, 1); s1 --right--> end with (0.5, 0.5).

    With discount gamma the Q-sets of s0 are {(1, 0)} (left) and {gamma (0, 1), gamma (0.5, 0.5)}
    (right), and those of s1 are {(0, 1)} and {(0.5, 0.5)}.
    """

    def __init__(self) -> None:
        self.observation_space = spaces.Discrete(2)
        self.action_space = spaces.Discrete(2)
        self.reward_space = spaces.Box(0.0, 1.0, shape=(2,))
        self.reward_dim = 2
        self.state = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.state = 0
        return 0, {}

    def step(self, action: int) -> Any:
        if self.state == 0:
            if action == 0:
                return 0, np.array([1.0, 0.0]), True, False, {}
            self.state = 1
            return 1, np.array([0.0, 0.0]), False, False, {}
        reward = np.array([0.0, 1.0]) if action == 0 else np.array([0.5, 0.5])
        return 1, reward, True, False, {}


class LineEnv(gym.Env[np.ndarray, np.ndarray]):
    """A continuous one-input, one-action toy with a two-objective reward, for quick runs."""

    def __init__(self, max_steps: int = 20) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float64)
        self.action_space = spaces.Box(-0.1, 0.1, shape=(1,), dtype=np.float64)
        self.reward_space = spaces.Box(-0.1, 0.1, shape=(2,), dtype=np.float64)
        self.reward_dim = 2
        self.max_steps = max_steps
        self.x = 0.5
        self.t = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.x = float(self.np_random.uniform(0.2, 0.8))
        self.t = 0
        return np.array([self.x]), {}

    def step(self, action: Any) -> Any:
        move = float(np.clip(np.asarray(action).reshape(-1)[0], -0.1, 0.1))
        new = min(max(self.x + move, 0.0), 1.0)
        reward = np.array([new - self.x, self.x - new])  # right pays objective 1, left 2
        self.x = new
        self.t += 1
        return np.array([self.x]), reward, False, self.t >= self.max_steps, {}


class TreasureChain(gym.Env[int, int]):
    """A corridor of cells, each with a treasure: at cell k action 0 takes treasure k (reward
    (t_k, -1), the episode ends) and action 1 walks on (reward (0, -1)); at the last cell both
    take its treasure. Deterministic, tabular, with a known front of one point per cell.

    The default treasures with gamma = 0.9 make every cell's return non-dominated and the
    second one, (1.8, -1.9), lie below the convex hull of the others (a concave front): no
    weighted sum reaches it.
    """

    def __init__(self, treasures: Any = (1.0, 2.0, 4.0, 7.0, 8.0)) -> None:
        self.treasures = np.asarray(treasures, dtype=np.float64)
        n = len(self.treasures)
        self.observation_space = spaces.Discrete(n)
        self.action_space = spaces.Discrete(2)
        self.reward_space = spaces.Box(-1.0, float(self.treasures.max()), shape=(2,))
        self.fixed_start = True
        self.deterministic = True
        self.cell = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.cell = 0
        return 0, {}

    def step(self, action: int) -> Any:
        last = self.cell == len(self.treasures) - 1
        if int(action) == 0 or last:
            return self.cell, np.array([self.treasures[self.cell], -1.0]), True, False, {}
        self.cell += 1
        return self.cell, np.array([0.0, -1.0]), False, False, {}

    def true_q_sets(self, gamma: float) -> dict[tuple[int, int], np.ndarray]:
        """The exact Pareto Q-sets by set-valued value iteration from the last cell back."""
        n = len(self.treasures)
        q: dict[tuple[int, int], np.ndarray] = {}
        v_next = np.zeros((0, 2))
        for k in range(n - 1, -1, -1):
            take = np.array([[self.treasures[k], -1.0]])
            walk = take if k == n - 1 else np.array([0.0, -1.0]) + gamma * v_next
            q[(k, 0)], q[(k, 1)] = take, walk
            union = np.vstack([take, walk])
            keep = [i for i, u in enumerate(union)
                    if not any(np.all(w >= u) and np.any(w > u) for w in union)]  # fmt: skip
            v_next = np.unique(union[keep], axis=0)
        return q


class RewardSequence(gym.Env[int, int]):
    """One state and one action; episode k ends at once with reward ``rewards[k % len]``: a
    noisy reward whose running mean is known."""

    def __init__(self, rewards: Any) -> None:
        self.rewards = np.asarray(rewards, dtype=np.float64)
        self.observation_space = spaces.Discrete(1)
        self.action_space = spaces.Discrete(1)
        self.reward_space = spaces.Box(float(self.rewards.min()), float(self.rewards.max()),
                                       shape=(self.rewards.shape[1],))  # fmt: skip
        self.episode = -1

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.episode += 1
        return 0, {}

    def step(self, action: int) -> Any:
        return 0, self.rewards[self.episode % len(self.rewards)].copy(), True, False, {}


class FixedPoint(gym.Env[np.ndarray, int]):
    """One continuous input that always reads ``x``; one action ends the episode with
    ``reward``. With two triangles over [0, 1] the state fires both rules, 1 - x and x."""

    def __init__(self, x: float = 0.3, reward: Any = (1.0, 2.0)) -> None:
        self.x = float(x)
        self.reward = np.asarray(reward, dtype=np.float64)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float64)
        self.action_space = spaces.Discrete(1)
        self.reward_space = spaces.Box(0.0, float(self.reward.max()), shape=(len(self.reward),))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        return np.array([self.x]), {}

    def step(self, action: int) -> Any:
        return np.array([self.x]), self.reward.copy(), True, False, {}


class NoisyFork(gym.Env[int, int]):
    """Cell 0 leads (reward 0) to cell 1 or 2 at random, each with probability 1/2; there,
    action a ends the episode with reward ``front[a]`` (cell 1) or ``front[a] + (3, -3)``
    (cell 2, the same front moved along itself). So the start's TD targets jump between two
    fronts, and the second lies wholly to one side of the first. With ``n_objectives`` 3 the
    front and the shift take a third objective, (0, 1, 2) and 3: the same picture in three."""

    def __init__(self, n_objectives: int = 2) -> None:
        self.front = np.array([[0.0, 2.0, 0.0], [1.0, 1.0, 1.0], [2.0, 0.0, 2.0]])
        self.shift = np.array([3.0, -3.0, 3.0])
        self.front, self.shift = self.front[:, :n_objectives], self.shift[:n_objectives]
        self.observation_space = spaces.Discrete(3)
        self.action_space = spaces.Discrete(3)
        self.reward_space = spaces.Box(-3.0, 5.0, shape=(n_objectives,))
        self.cell = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.cell = 0
        return 0, {}

    def step(self, action: int) -> Any:
        if self.cell == 0:
            self.cell = 1 + int(self.np_random.integers(2))
            return self.cell, np.zeros(len(self.shift)), False, False, {}
        reward = self.front[int(action)] + (self.shift if self.cell == 2 else 0.0)
        return self.cell, reward, True, False, {}


class RandomTree(gym.Env[int, int]):
    """A deterministic tree, ``depth`` levels of ``branching`` actions, with a random integer
    reward vector (0 to 9 in each of ``n_objectives``) on every edge but the last, whose reward
    is a random trade-off (a point of the simplex of sum 20, to one decimal), so that most
    leaves are on the front, as in fruit-tree; an episode runs from the root to a leaf. It
    declares nothing about itself (start, determinism, preset): mofql must find out by trying.
    Its true front is known by enumerating the leaves (:meth:`front`).

    Nodes are numbered breadth-first: the children of node s are s * branching + 1 + a.
    """

    def __init__(self, depth: int = 4, branching: int = 2, n_objectives: int = 3,
                 seed: int = 0) -> None:  # fmt: skip
        if depth < 1 or branching < 2 or n_objectives < 2:
            raise ValueError("a tree needs depth >= 1, branching >= 2 and 2 objectives or more")
        self.depth, self.branching = depth, branching
        inner = (branching**depth - 1) // (branching - 1)
        rng = np.random.default_rng(seed)
        self.rewards = rng.integers(0, 10, size=(inner, branching, n_objectives)).astype(float)
        last = (branching ** (depth - 1) - 1) // (branching - 1)  # the first node of the last level
        trade_offs = rng.dirichlet(np.ones(n_objectives), size=(inner - last, branching))
        self.rewards[last:] = np.round(20.0 * trade_offs, 1)
        self.observation_space = spaces.Discrete(inner + branching**depth)
        self.action_space = spaces.Discrete(branching)
        self.reward_space = spaces.Box(0.0, 20.0, shape=(n_objectives,))
        self.node = 0
        self.level = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.node, self.level = 0, 0
        return 0, {}

    def step(self, action: int) -> Any:
        reward = self.rewards[self.node, int(action)].copy()
        self.node = self.node * self.branching + 1 + int(action)
        self.level += 1
        return self.node, reward, self.level == self.depth, False, {}

    def returns(self, gamma: float) -> np.ndarray:
        """The discounted return of every root-to-leaf path, shape (leaves, n_objectives)."""
        paths = np.zeros((1, self.rewards.shape[2]))
        nodes = np.zeros(1, dtype=np.int64)
        for level in range(self.depth):
            steps = self.rewards[nodes]  # (paths, branching, n)
            paths = (paths[:, None, :] + gamma**level * steps).reshape(-1, paths.shape[1])
            nodes = (nodes[:, None] * self.branching + 1 + np.arange(self.branching)).reshape(-1)
        return paths

    def front(self, gamma: float) -> np.ndarray:
        """The true front: the distinct non-dominated path returns."""
        from mofql.pareto import nondominated

        return np.unique(nondominated(self.returns(gamma)), axis=0)


class FanTree(RandomTree):
    """A deterministic binary tree of two objectives whose every leaf is on the front: the edge
    of action a at level t pays 2^(depth - 1 - t) times (a, 1 - a), so every path's return lies
    on one line of slope -1, each at a point of its own (with gamma < 1 too: an edge outweighs
    all the edges below it). Its sets hold up to 2^(depth - 1) vectors per action."""

    def __init__(self, depth: int = 6) -> None:
        super().__init__(depth, 2, 2, seed=0)
        for node in range(self.rewards.shape[0]):
            level = (node + 1).bit_length() - 1
            self.rewards[node] = 2.0 ** (depth - 1 - level) * np.array([[0.0, 1.0], [1.0, 0.0]])
        self.reward_space = spaces.Box(0.0, 2.0 ** (depth - 1), shape=(2,))


class LossyFork(NoisyFork):
    """:class:`NoisyFork` with a fourth action that ends the episode with a loss, (-1, -1) plus
    the cell's shift: whatever the draws, a policy that takes it is dominated by one that takes
    action 0 instead."""

    def __init__(self) -> None:
        super().__init__()
        self.front = np.vstack([self.front, [-1.0, -1.0]])
        self.action_space = spaces.Discrete(4)
        self.reward_space = spaces.Box(-4.0, 5.0, shape=(2,))


class Tank(gym.Env[np.ndarray, np.ndarray]):
    """A tank whose level (an unbounded Box) starts at a seeded value in [2, 8] and gains
    ``inflow`` each step; the action (a Box of [0, inf), or of (-inf, inf) when ``signed``)
    releases that much, never more than the level (``clip=False``: the release is the action,
    unclipped, the level going below 0, so the step answers every value). Rewards: minus the
    level above 10, minus the shortfall of the release against 5. Ten steps an episode."""

    def __init__(self, clip: bool = True, signed: bool = False, inflow: float = 3.0) -> None:
        self.clip, self.signed, self.inflow = clip, signed, inflow
        # Unclipped, the level can go below 0.
        self.observation_space = spaces.Box(0.0 if clip else -np.inf, np.inf, shape=(1,),
                                            dtype=np.float64)  # fmt: skip
        self.action_space = spaces.Box(-np.inf if signed else 0.0, np.inf, shape=(1,),
                                       dtype=np.float64)  # fmt: skip
        self.reward_space = spaces.Box(-np.inf, 0.0, shape=(2,))
        self.level, self.t = 0.0, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.level, self.t = float(self.np_random.uniform(2.0, 8.0)), 0
        return np.array([self.level]), {}

    def step(self, action: Any) -> Any:
        a = float(np.asarray(action).reshape(-1)[0])
        if self.clip:
            a = min(max(a, -self.level if self.signed else 0.0), self.level)
        self.level = self.level + self.inflow - a
        self.t += 1
        reward = np.array([-max(self.level - 10.0, 0.0), -max(5.0 - a, 0.0)])
        return np.array([self.level]), reward, False, self.t >= 10, {}


class TwoGoals(gym.Env[np.ndarray, int]):
    """A point on a lattice of step 0.1 in [0, 1]^dims, observed as a continuous Box, starting
    at the middle; action 2i moves it 0.1 down axis i, 2i + 1 up. Axis 0 reaching 1 ends the
    episode with reward (1, 0); axis 0 reaching 0 (in one dimension) or axis 1 reaching 1 (in
    two) ends it with (0, 1); every other step pays (0, 0). The nearest goal is five steps
    away, so with discount gamma the front is {(gamma^4, 0), (0, gamma^4)}."""

    def __init__(self, dims: int = 1, max_steps: int = 30) -> None:
        self.dims = dims
        self.observation_space = spaces.Box(0.0, 1.0, shape=(dims,), dtype=np.float64)
        self.action_space = spaces.Discrete(2 * dims)
        self.reward_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float64)
        self.reward_dim = 2
        self.fixed_start = True
        self.deterministic = True
        self.max_steps = max_steps
        self.cell = np.full(dims, 5)
        self.t = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        super().reset(seed=seed)
        self.cell = np.full(self.dims, 5)
        self.t = 0
        return self.cell / 10.0, {}

    def step(self, action: int) -> Any:
        axis, up = divmod(int(action), 2)
        self.cell[axis] = min(max(self.cell[axis] + (1 if up else -1), 0), 10)
        self.t += 1
        reward = np.zeros(2)
        if self.cell[0] == 10:
            reward[0] = 1.0
        elif (self.dims == 1 and self.cell[0] == 0) or (self.dims > 1 and self.cell[1] == 10):
            reward[1] = 1.0
        done = bool(reward.any())
        return self.cell / 10.0, reward, done, self.t >= self.max_steps and not done, {}
