"""The reach-avoid game: the Gymnasium and MO-Gymnasium contracts, closed forms, rewards."""

from __future__ import annotations

import math
import pickle
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mofql.envs import REACH_AVOID_ID, ReachAvoidEnv
from mofql.envs.game import arc_step, wrap
from mofql.envs.reach_avoid import wrap_angle

mo_gym = pytest.importorskip("mo_gymnasium")


def rollout(env: gym.Env, actions: np.ndarray, seed: int | None = 0) -> dict[str, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for a in actions:
        obs, r, terminated, truncated, _ = env.step(np.array([a]))
        observations.append(obs)
        rewards.append(r)
        if terminated or truncated:
            break
    return {"obs": np.array(observations), "rewards": np.array(rewards)}


def test_make_through_gymnasium_and_mo_gymnasium() -> None:
    env = gym.make(REACH_AVOID_ID)
    assert isinstance(env.unwrapped, ReachAvoidEnv)
    env = mo_gym.make(REACH_AVOID_ID, max_steps=20)
    assert env.unwrapped.max_steps == 20
    assert env.unwrapped.reward_dim == 2
    assert env.unwrapped.reward_space.shape == (2,)


def test_make_in_a_fresh_interpreter() -> None:
    # Gymnasium 1.x loads no plugins, so the module-qualified id is the way in without an import.
    code = (
        "import gymnasium, sys; env = gymnasium.make('mofql:mofql/reach-avoid-v0'); "
        "obs, _ = env.reset(seed=1); assert obs.shape == (3,); "
        "assert gymnasium.make('mofql/reach-avoid-v0') is not None"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped:UserWarning")
@pytest.mark.filterwarnings("ignore:.*not having a spec:UserWarning")
def test_check_env_with_linear_reward() -> None:
    env = mo_gym.wrappers.LinearReward(ReachAvoidEnv(), weight=np.array([0.5, 0.5]))
    check_env(env, skip_render_check=True)
    env = mo_gym.wrappers.LinearReward(
        ReachAvoidEnv(random_start=True, render_mode="rgb_array"), weight=np.array([1.0, 0.0])
    )
    check_env(env)


def test_spaces() -> None:
    env = ReachAvoidEnv()
    assert env.action_space.shape == (1,)
    np.testing.assert_allclose(env.action_space.low, [-math.pi / 6])
    np.testing.assert_allclose(env.action_space.high, [math.pi / 6])
    np.testing.assert_allclose(env.reward_space.low, [-0.5, -0.5])
    np.testing.assert_allclose(env.reward_space.high, [0.5, 0.5])
    np.testing.assert_allclose(env.observation_space.high, [math.pi, math.pi, 50 * math.sqrt(2)])


@pytest.mark.parametrize("seed", range(5))
def test_rewards_stay_in_reward_space(seed: int) -> None:
    env = ReachAvoidEnv(random_start=True)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    for _ in range(300):
        action = env.action_space.sample() * rng.choice([1.0, 3.0])  # some out of bounds
        obs, r, terminated, truncated, _ = env.step(action)
        assert env.reward_space.contains(r), r
        assert env.observation_space.contains(obs), obs
        assert r.dtype == np.float64 and r.shape == (2,)
        if terminated or truncated:
            env.reset()


def test_straight_at_the_target_or_away_from_the_pit_stays_in_reward_space() -> None:
    # Driving straight at the target gives R1 = v dt up to the rounding of two distances (from
    # the default start, 0.5 + 7e-15): the bound leaves room for it, on both sides and for R2.
    env = ReachAvoidEnv()
    env.reset()
    r = env.step(np.array([0.0]))[1]
    assert r[0] > 0.5 and env.reward_space.contains(r)  # the case that left the space
    rng = np.random.default_rng(7)
    outside = 0
    for _ in range(2000):
        x, y = rng.uniform(0.0, env.field_size, size=2)
        towards = rng.integers(4)
        point = env.target if towards < 2 else env.pit
        if math.hypot(point[0] - x, point[1] - y) < 1.0:
            continue
        bearing = math.atan2(point[1] - y, point[0] - x)
        heading = bearing if towards % 2 == 0 else bearing + math.pi  # at it, or away from it
        game = ReachAvoidEnv(start=(x, y, wrap_angle(heading)))
        game.reset()
        r = game.step(np.array([0.0]))[1]
        outside += int(np.any(np.abs(r) > 0.5))
        assert game.reward_space.contains(r), (x, y, towards, r)
    assert outside > 0  # the rounding does exceed v dt: the test checks the margin


def test_straight_step_and_constant_turn_follow_the_arc_formulas() -> None:
    env = ReachAvoidEnv(start=(10.0, 20.0, 0.3))
    env.reset()
    env.step(np.array([0.0]))
    x, y, theta = env.pose
    assert (x, y) == pytest.approx((10 + 0.5 * math.cos(0.3), 20 + 0.5 * math.sin(0.3)), abs=1e-12)
    assert theta == 0.3
    # Ten steps at U = 0.1: a circle of radius L / U = 3 about the centre left of the heading.
    env = ReachAvoidEnv(start=(25.0, 25.0, 0.0))
    env.reset()
    U, R, omega = 0.1, 0.3 / 0.1, 0.1 * 5.0 / 0.3
    for _ in range(10):
        env.step(np.array([U]))
    t = 10 * 0.1
    expected = (25 + R * math.sin(omega * t), 25 + R * (1 - math.cos(omega * t)))
    assert env.pose[:2] == pytest.approx(expected, abs=1e-10)
    assert env.pose[2] == pytest.approx(wrap_angle(omega * t), abs=1e-12)


def test_arc_step_tends_to_the_line() -> None:
    straight = arc_step(1.0, 2.0, 0.7, 0.0, 5.0, 0.3, 0.1)
    tiny = arc_step(1.0, 2.0, 0.7, 1e-12, 5.0, 0.3, 0.1)
    assert tiny == pytest.approx(straight, abs=1e-11)


def test_heading_wraps() -> None:
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    env = ReachAvoidEnv(start=(25.0, 25.0, 3.1))
    env.reset()
    for _ in range(5):
        env.step(np.array([math.pi / 6]))
    assert -math.pi < env.pose[2] <= math.pi


@pytest.mark.parametrize("pose", [(0.0, 0.0, math.pi / 4), (45.0, 5.0, -2.0), (12.0, 33.0, 3.0)])
def test_observation_matches_the_geometry(pose: tuple[float, float, float]) -> None:
    env = ReachAvoidEnv()
    obs, info = env.reset(options={"pose": pose})
    x, y, theta = pose
    d_target = math.dist((x, y), (40, 40))
    to_pit = math.atan2(10 - y, 30 - x) - theta
    to_target = math.atan2(40 - y, 40 - x) - theta
    assert obs[2] == pytest.approx(d_target)
    assert info["d_pit"] == pytest.approx(math.dist((x, y), (30, 10)))
    # Compare as directions, so the wrap cannot hide an error.
    for got, want in ((obs[0], to_pit), (obs[1], to_target)):
        assert -math.pi < got <= math.pi
        assert (math.cos(got), math.sin(got)) == pytest.approx((math.cos(want), math.sin(want)))
    if pose == (0.0, 0.0, math.pi / 4):
        assert obs[1] == pytest.approx(0.0, abs=1e-15)  # heading straight at the target


@pytest.mark.parametrize("seed", range(3))
def test_rewards_telescope(seed: int) -> None:
    env = ReachAvoidEnv(random_start=True, max_steps=200)
    env.reset(seed=seed)
    start_t, start_p = env.distances()
    rng = np.random.default_rng(seed)
    total = np.zeros(2)
    for _ in range(200):
        _, r, terminated, truncated, _ = env.step(rng.uniform(-0.6, 0.6, 1))
        total += r
        if terminated or truncated:
            break
    end_t, end_p = env.distances()
    assert total[0] == pytest.approx(start_t - end_t, abs=1e-9)
    assert total[1] == pytest.approx(end_p - start_p, abs=1e-9)


def test_driving_straight_reaches_the_target() -> None:
    # From (0,0) heading at (40,40): 40*sqrt(2) - 3 = 53.57 units at 0.5 per step -> 108 steps.
    env = ReachAvoidEnv()
    env.reset()
    steps, terminated = 0, False
    while not terminated:
        _, r, terminated, truncated, info = env.step(np.array([0.0]))
        steps += 1
        assert not truncated
        assert r[0] == pytest.approx(0.5)
    assert steps == math.ceil((40 * math.sqrt(2) - 3.0) / 0.5)
    assert info["reached_target"]


def test_edge_clamps_the_position() -> None:
    env = ReachAvoidEnv(start=(48.0, 10.0, 0.0), max_steps=30)
    env.reset()
    truncated = False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.array([0.0]))
        assert not terminated
        x, y, _ = env.pose
        assert 0.0 <= x <= 50.0 and 0.0 <= y <= 50.0
    assert env.pose[0] == 50.0 and env.pose[1] == pytest.approx(10.0)


def test_truncation_and_pit() -> None:
    env = ReachAvoidEnv(max_steps=7)
    env.reset()
    flags = [env.step(np.array([0.5]))[3] for _ in range(7)]
    assert flags == [False] * 6 + [True]
    # Heading for the pit from (20, 10) ends the episode when the pit radius is set.
    env = ReachAvoidEnv(start=(20.0, 10.0, 0.0), pit_radius=2.0)
    env.reset()
    steps, terminated = 0, False
    while not terminated and steps < 40:
        _, _, terminated, _, info = env.step(np.array([0.0]))
        steps += 1
    # After 16 steps of 0.5 the distance is exactly 2, not below the radius: 17 steps.
    assert info["in_pit"] and steps == 17


def test_same_seed_same_rollout_and_pickle() -> None:
    actions = np.random.default_rng(3).uniform(-0.5, 0.5, 150)
    a = rollout(ReachAvoidEnv(random_start=True), actions, seed=11)
    b = rollout(ReachAvoidEnv(random_start=True), actions, seed=11)
    c = rollout(ReachAvoidEnv(random_start=True), actions, seed=12)
    np.testing.assert_array_equal(a["obs"], b["obs"])
    np.testing.assert_array_equal(a["rewards"], b["rewards"])
    assert not np.array_equal(a["obs"][0], c["obs"][0])
    env = ReachAvoidEnv(random_start=True)
    env.reset(seed=5)
    env.step(np.array([0.2]))
    clone = pickle.loads(pickle.dumps(env))
    for e in (env, clone):
        e.step(np.array([0.1]))
    np.testing.assert_array_equal(env.path, clone.path)
    np.testing.assert_array_equal(env.reset()[0], clone.reset()[0])  # same generator state


def test_bad_actions() -> None:
    env = ReachAvoidEnv()
    env.reset()
    for bad in (np.array([np.nan]), np.array([np.inf]), np.array([0.1, 0.2])):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    # Out-of-bounds actions are clipped: same result as the bound itself.
    a, b = ReachAvoidEnv(), ReachAvoidEnv()
    a.reset()
    b.reset()
    a.step(np.array([5.0]))
    b.step(np.array([math.pi / 6]))
    assert a.pose == b.pose


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": 0.0}, "dt"),
        ({"speed": -1.0}, "speed"),
        ({"max_steps": 0}, "max_steps"),
        ({"max_steps": 2.5}, "max_steps"),
        ({"target": (60.0, 1.0)}, "target"),
        ({"pit": (np.nan, 1.0)}, "pit"),
        ({"start": (1.0, 2.0)}, "start"),
        ({"steering_limit": 2.0}, "steering_limit"),
        ({"pit_radius": 0.0}, "pit_radius"),
        ({"render_mode": "human"}, "render_mode"),
        ({"random_start": 1}, "random_start"),
    ],
)
def test_bad_arguments(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ReachAvoidEnv(**kwargs)  # type: ignore[arg-type]


def test_random_start_keeps_away_from_target_and_pit() -> None:
    env = ReachAvoidEnv(random_start=True, min_start_distance=8.0)
    for seed in range(50):
        env.reset(seed=seed)
        d_t, d_p = env.distances()
        assert d_t >= 8.0 and d_p >= 8.0


def test_render_draws_field_and_path(tmp_path: Path) -> None:
    env = ReachAvoidEnv(render_mode="rgb_array")
    env.reset()
    for _ in range(40):
        env.step(np.array([0.0]))
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    # The diagonal path from the bottom-left corner is drawn in the first path colour.
    from mofql.envs.drawing import PATH_COLOURS, PIT_COLOUR, TARGET_COLOUR

    scale = 399 / 50
    r, c = round(399 - 10 * scale), round(10 * scale)
    assert (frame[r : r + 2, c : c + 2] == PATH_COLOURS[0]).all(axis=-1).any()
    assert (frame[round(399 - 40 * scale), round(40 * scale)] == TARGET_COLOUR).all()
    assert (frame[round(399 - 10 * scale), round(30 * scale)] == PIT_COLOUR).all()
    assert ReachAvoidEnv().render() is None


def test_plot_trajectories(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from mofql.plots import plot_trajectories

    env = ReachAvoidEnv()
    paths = []
    for steer in (0.0, 0.05, -0.05):
        env.reset()
        for _ in range(60):
            env.step(np.array([steer]))
        paths.append(env.path)
    out = plot_trajectories(paths, tmp_path / "traj.png", labels=["0", "+", "-"], title="test")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    with pytest.raises(ValueError, match="path 0"):
        plot_trajectories([np.zeros((3, 3))], tmp_path / "x.png")
    with pytest.raises(ValueError, match="labels"):
        plot_trajectories(paths, tmp_path / "x.png", labels=["a"])


def test_the_compiled_wrap_is_math_remainder_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    edges = [math.pi, -math.pi, 2 * math.pi, -2 * math.pi, 3 * math.pi, -3 * math.pi, 0.0, -0.0,
             math.nextafter(math.pi, 0.0), math.nextafter(-math.pi, 0.0),
             math.nextafter(math.pi, 4.0), 1e-300, 1e6, -1e6]  # fmt: skip
    for angle in [*edges, *rng.uniform(-30.0, 30.0, 20_000), *rng.uniform(-1e5, 1e5, 2_000)]:
        got, want = wrap(float(angle)), wrap_angle(float(angle))
        assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want), angle


def test_the_game_steps_as_the_closed_forms_say() -> None:
    # The compiled dynamics against the formulas of (11) and (13) in plain Python.
    env = ReachAvoidEnv()
    rng = np.random.default_rng(3)
    env.reset(options={"pose": (20.0, 5.0, 1.0)})
    for steer in rng.uniform(-0.6, 0.6, 300):
        x, y, theta = env.pose
        d_t, d_p = math.dist((x, y), (40, 40)), math.dist((x, y), (30, 10))
        obs, reward, *_ = env.step(np.array([steer]))
        u = min(max(steer, -math.pi / 6), math.pi / 6)
        h = 0.5 * u * 5.0 / 0.3 * 0.1
        chord = 0.5 * math.sin(h) / h
        nx = min(max(x + chord * math.cos(theta + h), 0.0), 50.0)
        ny = min(max(y + chord * math.sin(theta + h), 0.0), 50.0)
        assert env.pose[:2] == pytest.approx((nx, ny), abs=1e-12)
        assert env.pose[2] == pytest.approx(wrap_angle(theta + 2 * h), abs=1e-12)
        new_t, new_p = math.dist((nx, ny), (40, 40)), math.dist((nx, ny), (30, 10))
        assert reward == pytest.approx([d_t - new_t, new_p - d_p], abs=1e-12)
        assert obs[2] == pytest.approx(new_t, abs=1e-12)
    assert arc_step(1.0, 2.0, 0.5, 0.0, 5.0, 0.3, 0.1) == (
        1.0 + 0.5 * math.cos(0.5),
        2.0 + 0.5 * math.sin(0.5),
        0.5,
    )


def test_the_game_refuses_a_change_its_compiled_dynamics_would_miss() -> None:
    env = ReachAvoidEnv(max_steps=30)
    with pytest.raises(AttributeError, match=r"max_steps is fixed .* ReachAvoidEnv\(max_steps="):
        env.max_steps = 100
    assert env.max_steps == 30 and env.game.max_steps == 30
    env.render_mode = None  # what the dynamics do not read may change
