"""CrowdNav's motion-aware LIDAR history (``lidar_history_frame="current"``): earlier scans re-expressed in the
robot's current frame match what the robot sees now in a static world, the vectorized transform is the
point-by-point rule, and the vector env's worlds do not mix."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dqnlab.envs  # noqa: F401  (registers dqnlab/CrowdNav-v0)
from dqnlab.envs.crowdnav import history
from dqnlab.envs.crowdnav.world import settings

BEAMS = 100
STEP = 2 * np.pi / BEAMS
STATIC = dict(scenario="room", num_pedestrians=0, num_obstacles=0)  # walls only: nothing moves but the robot


def _scans(obs: np.ndarray, k: int, max_range: float) -> np.ndarray:
    return obs[:BEAMS * k].reshape(k, BEAMS) * max_range  # metres, current first


def _within_binning(past: np.ndarray, now: np.ndarray, max_range: float) -> np.ndarray:
    """Where a re-expressed scan agrees with the current one up to binning: a point binned to beam b lies within
    half a beam of it, so on a continuous wall its range is within the change to the neighbouring beams."""
    spread = np.maximum(np.abs(np.roll(now, 1) - now), np.abs(np.roll(now, -1) - now))
    return (np.abs(past - now) <= spread + 1e-4) | (past >= max_range)


def test_turning_in_place_by_whole_beams_gives_back_the_current_scan():
    # 4 beams' worth of turn per step at the stop speed level: each old point lands exactly on a current beam
    rate = 4 * STEP / 0.25
    kw = dict(STATIC, slow_down=True, angular_velocity_max_rad_s=rate, lidar_history=3, lidar_range_m=5.0)
    env = gym.make("dqnlab/CrowdNav-v0", lidar_history_frame="current", **kw)
    then = gym.make("dqnlab/CrowdNav-v0", **kw)  # the default frame, for contrast
    env.reset(seed=3), then.reset(seed=3)
    turn_stopped = 2 * 21 + 20
    for _ in range(2):
        obs, *_ = env.step(turn_stopped)
        obs_then, *_ = then.step(turn_stopped)
    scans, scans_then = _scans(obs, 3, 5.0), _scans(obs_then, 3, 5.0)
    assert (scans[0] < 5.0).sum() > 20  # it sees the wall
    np.testing.assert_allclose(scans[1], scans[0], atol=1e-5)
    np.testing.assert_allclose(scans[2], scans[0], atol=1e-5)
    # in the robot's frame of their own time the same scans are the current one turned by 4 and 8 beams
    np.testing.assert_allclose(scans_then[0], scans[0], atol=1e-6)
    np.testing.assert_allclose(scans_then[1], np.roll(scans[0], 4), atol=1e-5)
    np.testing.assert_allclose(scans_then[2], np.roll(scans[0], 8), atol=1e-5)
    assert np.abs(scans_then[1] - scans[0]).max() > 0.1


@pytest.mark.parametrize("seed", [0, 5])
def test_turning_in_place_by_any_angle_matches_up_to_binning(seed):
    kw = dict(STATIC, slow_down=True, lidar_history=4, lidar_range_m=5.0, lidar_history_frame="current")
    env = gym.make("dqnlab/CrowdNav-v0", **kw)
    env.reset(seed=seed)
    for _ in range(3):  # 0.25 rad a step, about 4 beams: no old beam lands on a current one
        obs, *_ = env.step(2 * 21 + 20)
    scans = _scans(obs, 4, 5.0)
    for j in (1, 2, 3):
        assert _within_binning(scans[j], scans[0], 5.0).all(), j
        assert ((scans[j] >= 5.0) != (scans[0] >= 5.0)).sum() <= 2  # at most the edge of the range changes


@pytest.mark.parametrize("seed", [3, 4])
def test_moving_straight_toward_a_wall_the_previous_scan_matches(seed):
    kw = dict(STATIC, robot_speed_m_s=1.0, lidar_history=2, lidar_range_m=10.0, lidar_history_frame="current")
    env = gym.make("dqnlab/CrowdNav-v0", **kw)
    env.reset(seed=seed)
    for _ in range(2):
        obs, *_ = env.step(10)  # straight ahead at 1 m/s: 0.25 m a step toward the far wall
    scans = _scans(obs, 2, 10.0)
    now, before = scans[0], scans[1]
    # straight ahead and straight behind the old points stay on their beam: equal but for float rounding
    assert now[0] < 10.0 and abs(before[0] - now[0]) < 1e-4
    if now[BEAMS // 2] < 9.7:
        assert abs(before[BEAMS // 2] - now[BEAMS // 2]) < 1e-4
    assert _within_binning(before, now, 10.0).all()
    # walls drawing nearer at a grazing angle spread the old points over more beams: a few beams get none (a
    # point now under 9.75 m was under 10 m a step ago, so it is not the edge of the range)
    assert ((before >= 10.0) & (now < 9.75)).sum() <= 3
    # the old scan in its own frame is 0.25 m off straight ahead
    raw = gym.make("dqnlab/CrowdNav-v0", **{**kw, "lidar_history_frame": "robot_then"})
    raw.reset(seed=seed)
    for _ in range(2):
        raw_obs, *_ = raw.step(10)
    assert _scans(raw_obs, 2, 10.0)[1][0] == pytest.approx(now[0] + 0.25, abs=1e-4)


def _reference(robot, heading, past_xy, past_heading, past_ranges, max_range):
    """The re-binning rule point by point: to the world with the old pose, into the current frame, the nearest
    point per nearest current beam."""
    out = np.full(BEAMS, max_range)
    for b, r in enumerate(past_ranges):
        if r >= max_range:
            continue
        a = past_heading + b * STEP
        wx, wy = past_xy[0] + r * np.cos(a), past_xy[1] + r * np.sin(a)
        dx, dy = wx - robot[0], wy - robot[1]
        x = np.cos(heading) * dx + np.sin(heading) * dy
        y = -np.sin(heading) * dx + np.cos(heading) * dy
        d = np.hypot(x, y)
        beam = int(np.rint(np.arctan2(y, x) / STEP)) % BEAMS
        if d < max_range:
            out[beam] = min(out[beam], d)
    return out


def test_vectorized_transform_is_the_point_by_point_rule():
    rng = np.random.default_rng(0)
    n, m = 3, 2
    robot, heading = rng.uniform(-2, 2, (n, 2)), rng.uniform(-np.pi, np.pi, n)
    past_xy, past_heading = robot[:, None] + rng.normal(0, 0.4, (n, m, 2)), rng.uniform(-np.pi, np.pi, (n, m))
    past_ranges = rng.uniform(0.2, 3.5, (n, m, BEAMS)).astype(np.float32)
    past_ranges[rng.random((n, m, BEAMS)) < 0.3] = 3.5  # misses
    got = history.to_current_frame(robot, heading, past_xy, past_heading, past_ranges,
                                   np.arange(BEAMS) * STEP, 3.5)
    for i in range(n):
        for j in range(m):
            want = _reference(robot[i], heading[i], past_xy[i, j], past_heading[i, j], past_ranges[i, j], 3.5)
            np.testing.assert_allclose(got[i, j], want, atol=1e-9)
    # the same pose gives back the scan itself
    same = history.to_current_frame(robot, heading, robot[:, None], heading[:, None], past_ranges[:, :1],
                                    np.arange(BEAMS) * STEP, 3.5)
    np.testing.assert_allclose(same, past_ranges[:, :1], atol=1e-5)


def test_vector_worlds_are_single_envs_with_the_current_frame():
    kw = dict(num_pedestrians=5, lidar_history=3, lidar_history_frame="current")
    vec = gym.make_vec("dqnlab/CrowdNav-v0", num_envs=3, **kw)
    singles = [gym.make("dqnlab/CrowdNav-v0", **kw) for _ in range(3)]
    obs, _ = vec.reset(seed=11)
    ones = [e.reset(seed=11 + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(ones))
    rng = np.random.default_rng(1)
    done = np.zeros(3, dtype=bool)
    for _ in range(30):
        actions = rng.integers(0, 21, 3)
        obs, _, term, trunc, _ = vec.step(actions)
        for i, e in enumerate(singles):
            if done[i]:  # the vector env's NEXT_STEP autoreset
                ones[i] = e.reset()[0]
            else:
                ones[i], _, t1, t2, _ = e.step(int(actions[i]))
        np.testing.assert_array_equal(obs, np.stack(ones))
        done = term | trunc
    assert (obs[:, BEAMS:2 * BEAMS] != obs[:, :BEAMS]).any()  # the history is not just copies of the scan


def test_a_reset_fills_every_slot_with_the_first_scan():
    env = gym.make("dqnlab/CrowdNav-v0", lidar_history=4, lidar_history_frame="current")
    obs, _ = env.reset(seed=2)
    scans = obs[:4 * BEAMS].reshape(4, BEAMS)
    for j in (1, 2, 3):
        np.testing.assert_array_equal(scans[j], scans[0])


def test_the_frame_is_checked_and_defaults_to_todays():
    assert settings().lidar_history_frame == "robot_then"
    with pytest.raises(ValueError, match=r"lidar_history_frame = 'now': allowed are 'robot_then', 'current'"):
        settings(lidar_history_frame="now")
