"""The bi-objective reach-avoid differential game of the paper (Sections 3.2 and 5.1)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mofql._validation import FloatArray, as_real
from mofql.envs.game import (
    D_PIT,
    D_TARGET,
    STEPS_TAKEN,
    THETA,
    GameSpec,
    X,
    Y,
    game_distances,
    game_observe,
    game_outcome,
    game_step,
)
from mofql.kernels.dynamics import TERMINATED, TRUNCATED, CompiledDynamics

REACH_AVOID_ID = "mofql/reach-avoid-v0"
# Names for readable controllers (mofql.controllers): the inputs, and their terms by count. An
# angle is positive to the left of the heading (counter-clockwise), so -pi and pi are behind.
_ANGLE_TERMS = {
    3: ("behind_right", "ahead", "behind_left"),
    5: ("behind_right", "right", "ahead", "left", "behind_left"),
    7: ("behind_right", "hard_right", "right", "ahead", "left", "hard_left", "behind_left"),
}
_DISTANCE_TERMS = {
    3: ("near", "medium", "far"),
    5: ("very_near", "near", "medium", "far", "very_far"),
}
# The margin of reward_space beyond v*dt that rounding of the distances can use.
REWARD_ROUNDING = 1e-12


def wrap_angle(angle: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)  # in [-pi, pi]
    return math.pi if wrapped == -math.pi else wrapped


class ReachAvoidEnv(gym.Env[FloatArray, FloatArray]):
    """A robot must reach a target while keeping away from a pit: two conflicting objectives.

    ## Description
    The bi-objective reach-avoid differential game of the MOFQL paper (its Sections 3.2 and
    5.1). A car-like robot drives at constant speed ``v`` in a square field and steers with the
    angle ``U``: x' = v cos(theta), y' = v sin(theta), theta' = U v / L (equation (11)). Each
    step integrates these exactly, holding ``U`` fixed: the robot runs along a circular arc, or a
    straight line when ``U = 0``. The first objective rewards closing in on the target T, the
    second rewards keeping away from the pit P, so the shortest path to the target (which passes
    near the pit from the default start) is one end of a Pareto front of trade-offs.

    ## Observation Space
    ``Box([-pi, -pi, 0], [pi, pi, field_size * sqrt(2)], (3,), float64)``, equation (12):

    | index | name | meaning |
    | --- | --- | --- |
    | 0 | alpha_AP | bearing of the pit minus the heading, wrapped to (-pi, pi] |
    | 1 | alpha_AT | bearing of the target minus the heading, wrapped to (-pi, pi] |
    | 2 | d_AT | distance from the robot to the target |

    ## Action Space
    ``Box(-steering_limit, steering_limit, (1,), float64)``: the steering angle ``U`` in radians,
    by default in [-pi/6, pi/6]. The fuzzy controller's output is continuous, so is the action.
    An action outside the bounds is clipped to them; a non-finite action raises ``ValueError``.

    ## Reward
    A vector of shape (2,), both entries to be maximised, in the paper's order:

    - ``R1 = d_AT(t) - d_AT(t+1)``: reach the target (positive when getting closer);
    - ``R2 = d_AP(t+1) - d_AP(t)``: avoid the pit (positive when getting away from it).

    Each entry is bounded by the distance covered in a step, v*dt, up to the rounding of two
    distances in the field (driving straight at the target, R1 comes out 0.5 + 7e-15), so
    ``reward_space = Box(-v*dt - 1e-12, v*dt + 1e-12, (2,))``: every reward lies in it. Over an
    episode the rewards telescope:
    sum R1 = d_AT(start) - d_AT(end), sum R2 = d_AP(end) - d_AP(start).

    ## Starting State
    By default the fixed pose (x, y, theta) = (0, 0, pi/4). With ``random_start=True`` the pose
    is drawn from ``self.np_random``: a position uniform in the field at least
    ``min_start_distance`` from both T and P, and a heading uniform in (-pi, pi].
    ``reset(options={"pose": (x, y, theta)})`` starts from a given pose.

    ## Episode End
    - Termination: the robot comes within ``capture_radius`` of the target; or, if ``pit_radius``
      is set, within ``pit_radius`` of the pit.
    - Truncation: after ``max_steps`` steps (500 by default: 50 s, 4.5 times the time of the
      straight run to the target).
    At the edge of the field the position is clamped into it and the episode goes on.

    ## Arguments
    ``gymnasium.make("mofql/reach-avoid-v0", **kwargs)`` with, all keyword-only:

    | argument | default | meaning |
    | --- | --- | --- |
    | speed | 5.0 | v, units per second |
    | axle_length | 0.3 | L |
    | dt | 0.1 | seconds per step |
    | field_size | 50.0 | the field is [0, field_size]^2 |
    | target | (40, 40) | T |
    | pit | (30, 10) | P |
    | start | (0, 0, pi/4) | the start pose (x, y, theta) |
    | capture_radius | 3.0 | reaching the target ends the episode |
    | max_steps | 500 | truncation |
    | pit_radius | None | if set, falling into the pit ends the episode |
    | steering_limit | pi/6 | the action bounds +-U_max |
    | random_start | False | draw the start pose at every reset |
    | min_start_distance | 5.0 | random starts keep this far from T and P |
    | render_mode | None | ``"rgb_array"`` draws the field, target, pit and path |

    The arguments of the dynamics are fixed once the game is made (setting ``speed``, ``target``
    and the like afterwards raises AttributeError): make a new game to change them.

    ## Departures from the paper
    - The signs of (13) are corrected: as printed, R1 rewards moving away from the target and R2
      moving toward the pit, contrary to the text.
    - The paper does not give dt, the start pose, the capture radius, the episode length, the
      integrator or what happens at the edge; the defaults above are the project's decisions
      (see docs/paper-notes.md). The pit ends nothing by default, as in the paper.

    ## Version History
    - v0: first version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012 (Gymnasium's API)
    observation_names = ("angle_to_pit", "angle_to_target", "distance_to_target")
    observation_terms = (_ANGLE_TERMS, _ANGLE_TERMS, _DISTANCE_TERMS)
    action_names = ("steering",)

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        speed: float = 5.0,
        axle_length: float = 0.3,
        dt: float = 0.1,
        field_size: float = 50.0,
        target: tuple[float, float] = (40.0, 40.0),
        pit: tuple[float, float] = (30.0, 10.0),
        start: tuple[float, float, float] = (0.0, 0.0, math.pi / 4),
        capture_radius: float = 3.0,
        max_steps: int = 500,
        pit_radius: float | None = None,
        steering_limit: float = math.pi / 6,
        random_start: bool = False,
        min_start_distance: float = 5.0,
    ) -> None:
        def positive(name: str, value: Any) -> float:
            v = as_real(value, name)
            if not v > 0.0:
                raise ValueError(f"{name} must be > 0, got {v}")
            return v

        self.speed = positive("speed", speed)
        self.axle_length = positive("axle_length", axle_length)
        self.dt = positive("dt", dt)
        self.field_size = positive("field_size", field_size)
        self.capture_radius = positive("capture_radius", capture_radius)
        self.steering_limit = positive("steering_limit", steering_limit)
        if not self.steering_limit < math.pi / 2:
            raise ValueError(f"steering_limit must be < pi/2, got {self.steering_limit}")
        self.target = self._point("target", target)
        self.pit = self._point("pit", pit)
        self.start = self._pose("start", start)
        self.pit_radius = None if pit_radius is None else positive("pit_radius", pit_radius)
        self.min_start_distance = as_real(min_start_distance, "min_start_distance")
        if self.min_start_distance < 0.0:
            raise ValueError(f"min_start_distance must be >= 0, got {self.min_start_distance}")
        if isinstance(max_steps, bool) or not isinstance(max_steps, int | np.integer):
            raise ValueError(f"max_steps must be an integer, got {max_steps!r}")
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.max_steps = int(max_steps)
        if not isinstance(random_start, bool):
            raise ValueError(f"random_start must be True or False, got {random_start!r}")
        self.random_start = random_start
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode

        step_bound = self.speed * self.dt
        diagonal = self.field_size * math.sqrt(2.0)
        self.observation_space = spaces.Box(
            low=np.array([-math.pi, -math.pi, 0.0]),
            high=np.array([math.pi, math.pi, diagonal]),
            dtype=np.float64,
        )
        self.action_space = spaces.Box(
            -self.steering_limit, self.steering_limit, shape=(1,), dtype=np.float64
        )
        # A difference of two distances of at most ~100 carries a few ulps of 100 (1.4e-14 each)
        # of rounding beyond v*dt: the bound takes a margin well above that.
        reward_bound = step_bound + REWARD_ROUNDING
        self.reward_space = spaces.Box(-reward_bound, reward_bound, shape=(2,), dtype=np.float64)
        self.reward_dim = 2

        self.game = GameSpec(
            speed=self.speed, axle_length=self.axle_length, dt=self.dt,
            field_size=self.field_size, target_x=self.target[0], target_y=self.target[1],
            pit_x=self.pit[0], pit_y=self.pit[1], capture_radius=self.capture_radius,
            has_pit=self.pit_radius is not None,
            pit_radius=0.0 if self.pit_radius is None else self.pit_radius,
            max_steps=self.max_steps, steering_limit=self.steering_limit,
        )  # fmt: skip
        # Everything the compiled dynamics move in place (game_step).
        self.state_array = np.zeros(6)
        self._set_pose(self.start)
        self._path: list[tuple[float, float]] = [self.start[:2]]

    # The arguments the compiled dynamics hold in ``game``: fixed once it is made.
    _FIXED = frozenset(
        {"speed", "axle_length", "dt", "field_size", "target", "pit", "capture_radius",
         "pit_radius", "max_steps", "steering_limit"}
    )  # fmt: skip

    def __setattr__(self, name: str, value: Any) -> None:
        if name in self._FIXED and "game" in self.__dict__:
            raise AttributeError(
                f"{name} is fixed when the game is made (its compiled dynamics hold it): make a "
                f"new ReachAvoidEnv({name}=...)"
            )
        super().__setattr__(name, value)

    #: The id it is registered under (for remaking it from a saved model).
    registry_id = REACH_AVOID_ID
    #: Policies are extracted at angles up to 45 degrees, the range of the paper's figures.
    extraction_angle_max = math.pi / 4
    #: The motion (11) and the rewards have no noise: a pose and an action fix the next pose.
    deterministic = True
    #: The paper's test bed is trained with the paper's hyper-parameters by default.
    preferred_preset = "paper"

    def compiled_dynamics(self) -> CompiledDynamics:
        """The game's step as compiled code (:mod:`mofql.kernels.dynamics`): an agent may run
        whole training episodes with it, bit for bit as through :meth:`step`."""
        return CompiledDynamics(self.game, self.state_array, self._record)

    def _record(self, states: FloatArray) -> None:
        self._path.extend((x, y) for x, y in states[:, X : Y + 1].tolist())

    @property
    def pose_array(self) -> FloatArray:
        """The robot's (x, y, theta), a view of :attr:`state_array`."""
        return self.state_array[X : THETA + 1]

    @property
    def steps_taken(self) -> int:
        """Steps since the last reset."""
        return int(self.state_array[STEPS_TAKEN])

    @property
    def fixed_start(self) -> bool:
        """Whether every episode starts at the same pose (unless ``random_start``)."""
        return not self.random_start

    @property
    def constructor_kwargs(self) -> dict[str, Any]:
        """The keyword arguments that make this game again (JSON-ready)."""
        return {
            "render_mode": self.render_mode,
            "speed": self.speed,
            "axle_length": self.axle_length,
            "dt": self.dt,
            "field_size": self.field_size,
            "target": list(self.target),
            "pit": list(self.pit),
            "start": list(self.start),
            "capture_radius": self.capture_radius,
            "max_steps": self.max_steps,
            "pit_radius": self.pit_radius,
            "steering_limit": self.steering_limit,
            "random_start": self.random_start,
            "min_start_distance": self.min_start_distance,
        }

    # ---- argument checks ------------------------------------------------------------------

    def _point(self, name: str, value: Any) -> tuple[float, float]:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (2,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a finite (x, y) pair, got {value!r}")
        if np.any(arr < 0.0) or np.any(arr > self.field_size):
            raise ValueError(
                f"{name} must lie in the field [0, {self.field_size}]^2, got {value!r}"
            )
        return float(arr[0]), float(arr[1])

    def _pose(self, name: str, value: Any) -> tuple[float, float, float]:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a finite (x, y, theta) triple, got {value!r}")
        x, y = self._point(name + " position", arr[:2])
        return x, y, wrap_angle(float(arr[2]))

    # ---- geometry -------------------------------------------------------------------------

    @property
    def pose(self) -> tuple[float, float, float]:
        """The robot's current (x, y, theta), theta in (-pi, pi]."""
        x, y, theta = self.pose_array.tolist()
        return x, y, theta

    @property
    def path(self) -> FloatArray:
        """The positions visited since the last reset, shape (steps + 1, 2)."""
        return np.array(self._path, dtype=np.float64)

    def distances(self) -> tuple[float, float]:
        """(d_AT, d_AP): the distances from the robot to the target and to the pit."""
        return float(self.state_array[D_TARGET]), float(self.state_array[D_PIT])

    def _set_pose(self, pose: tuple[float, float, float]) -> None:
        self.state_array[X : THETA + 1] = pose
        self.state_array[STEPS_TAKEN] = 0.0
        self.state_array[D_TARGET : D_PIT + 1] = game_distances(self.game, self.pose_array)

    def _observation(self) -> FloatArray:
        obs = np.empty(3, dtype=np.float64)
        game_observe(self.game, self.pose_array, self.state_array[D_TARGET], obs)
        return obs

    def _info(self) -> dict[str, Any]:
        d_target, d_pit = self.distances()
        # The same definition as the compiled episode's, run as Python: a compiled call from
        # Python costs several times these two comparisons.
        reached, fallen = game_outcome.py_func(self.game, d_target, d_pit)
        return {
            "pose": np.array(self.pose),
            "d_target": d_target,
            "d_pit": d_pit,
            "reached_target": bool(reached),
            "in_pit": bool(fallen),
        }

    def _random_pose(self) -> tuple[float, float, float]:
        for _ in range(10_000):
            x, y = self.np_random.uniform(0.0, self.field_size, size=2)
            far_t = math.hypot(x - self.target[0], y - self.target[1]) >= self.min_start_distance
            far_p = math.hypot(x - self.pit[0], y - self.pit[1]) >= self.min_start_distance
            if far_t and far_p:
                return (
                    float(x),
                    float(y),
                    wrap_angle(float(self.np_random.uniform(-math.pi, math.pi))),
                )
        raise RuntimeError(
            "no start position found at min_start_distance from the target and the pit; "
            "lower min_start_distance"
        )

    # ---- the Gymnasium API ----------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        super().reset(seed=seed)
        if options and "pose" in options:
            pose = self._pose("options['pose']", options["pose"])
        elif self.random_start:
            pose = self._random_pose()
        else:
            pose = self.start
        self._set_pose(pose)
        self._path = [pose[:2]]
        return self._observation(), self._info()

    def step(self, action: Any) -> tuple[FloatArray, FloatArray, bool, bool, dict[str, Any]]:
        steer_arr = np.asarray(action, dtype=np.float64)
        if steer_arr.size != 1:
            raise ValueError(f"action must hold one steering angle, got shape {steer_arr.shape}")
        steer = float(steer_arr.reshape(-1)[0])
        if not math.isfinite(steer):
            raise ValueError(f"action must be finite, got {steer}")
        obs = np.empty(3, dtype=np.float64)
        reward = np.empty(2, dtype=np.float64)
        status = game_step(self.game, self.state_array, np.array([steer]), obs, reward)
        x, y = self.state_array[X : Y + 1].tolist()
        self._path.append((x, y))
        return obs, reward, status == TERMINATED, status == TRUNCATED, self._info()

    def render(self) -> Any:
        if self.render_mode != "rgb_array":
            return None
        from mofql.envs.drawing import draw_field

        return draw_field(self, [self.path])
