"""The three CrowdNav faults, fixed: starts kept 0.8 m from every other start and goal; bodies that do not pass
through each other (the contact force of Helbing, Farkas and Vicsek 2000); a progress reward that nets to zero on
an episode that does not reach the goal."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

import dqnlab.envs  # noqa: F401 - registers dqnlab/CrowdNav-v0
from dqnlab.envs.crowdnav import social_force
from dqnlab.envs.crowdnav.world import (
    RADIUS_M,
    START_GAP_M,
    CrowdWorld,
    circle_starts,
    max_circle_pedestrians,
    settings,
)

ENV_ID = "dqnlab/CrowdNav-v0"
STRAIGHT = 10


def _least_gaps(points: np.ndarray, others: np.ndarray) -> np.ndarray:
    """For each of ``points (K, 2)`` the least distance to ``others (M, 2)``."""
    return np.hypot(*(points[:, None] - others[None]).transpose(2, 0, 1)).min(axis=1)


def _world(seed: int, **options) -> CrowdWorld:
    w = CrowdWorld(settings(**options), 1)
    w.reset_world(0, seeding.np_random(seed)[0])
    return w


# ---------------------------------------------------------------- starts


@pytest.mark.parametrize(("num", "seeds"), [(5, 300), (12, 40), (20, 10)])
def test_circle_starts_keep_0_8_m_from_every_other_start_and_goal(num, seeds):
    for seed in range(seeds):
        w = _world(seed, num_pedestrians=num)
        starts = np.concatenate([w.robot[:1], w.ped[0]])
        goals = np.concatenate([w.goal[:1], w.ped_goal[0]])
        for k in range(1, num + 1):
            others = np.delete(np.concatenate([starts, goals]), [k, k + num + 1], axis=0)  # not itself, its goal
            assert _least_gaps(starts[k:k + 1], others)[0] >= START_GAP_M - 1e-9, (num, seed, k)
            assert _least_gaps(goals[k:k + 1], others)[0] >= START_GAP_M - 1e-9, (num, seed, k)
        np.testing.assert_allclose(w.ped_goal[0], -w.ped[0])  # each bound for the opposite point


def test_the_most_pedestrians_that_fit_are_placed_and_one_more_is_refused():
    most = max_circle_pedestrians()
    for seed in range(1):
        starts = circle_starts(most, seeding.np_random(seed)[0])
        pts = np.concatenate([[-4j], starts, [4j], -starts])
        d = np.abs(pts[:, None] - pts[None])
        np.fill_diagonal(d, np.inf)
        assert d.min() >= START_GAP_M - 1e-9
    with pytest.raises(ValueError, match=f"num_pedestrians = {most + 1}: at most {most} fit"):
        settings(num_pedestrians=most + 1)


def test_square_crossing_places_its_most_pedestrians_apart_and_refuses_one_more():
    from dqnlab.envs.crowdnav.scenarios import max_square_pedestrians

    most = max_square_pedestrians()
    for seed in range(3):
        w = _world(seed, scenario="square_crossing", num_pedestrians=most)
        pts = np.concatenate([w.robot[:1], w.goal[:1], w.ped[0], w.ped_goal[0]])
        d = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        assert d.min() >= START_GAP_M - 1e-9, seed
    with pytest.raises(ValueError, match=f"num_pedestrians = {most + 1}: at most {most} fit in square crossing"):
        settings(scenario="square_crossing", num_pedestrians=most + 1)


def test_room_starts_keep_0_8_m_apart_and_from_the_robot():
    for seed in range(20):
        w = _world(seed, scenario="room", num_pedestrians=20)
        starts = np.concatenate([w.robot[:1], w.ped[0]])
        d = np.hypot(*(starts[:, None] - starts[None]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        assert d.min() >= START_GAP_M - 1e-9


# ---------------------------------------------------------------- body contact


def _push(starts, goals, seconds=8.0, walls=None):
    pos = np.array(starts, dtype=np.float64)[None]
    goal = np.array(goals, dtype=np.float64)[None]
    vel = np.zeros_like(pos)
    v0 = np.full((1, len(starts)), 1.34)
    walking = np.ones((1, len(starts)), dtype=bool)
    path = []
    for _ in range(int(seconds / 0.25)):
        social_force.integrate(pos, vel, goal, v0, walking, 0.25, 2, walls)
        path.append(pos[0].copy())
    return np.array(path)


def test_two_pedestrians_pushed_at_each_other_do_not_overlap():
    # head on along one line, each bound for a point behind the other: the social force alone lets them through
    path = _push([(-1.0, 0.0), (1.0, 0.0)], [(5.0, 0.0), (-5.0, 0.0)])
    gaps = np.hypot(*(path[:, 0] - path[:, 1]).T)
    assert gaps.min() >= 2 * RADIUS_M - 0.02
    assert abs(gaps[-1] - 2 * RADIUS_M) < 0.02  # they stand pressed together, not bounced apart
    # three in a row, the outer two pushing the middle one
    path = _push([(-1.5, 0.0), (0.0, 0.0), (1.5, 0.0)], [(5.0, 0.0), (0.0, 0.0), (-5.0, 0.0)])
    for a, b in ((0, 1), (1, 2), (0, 2)):
        assert np.hypot(*(path[:, a] - path[:, b]).T).min() >= 2 * RADIUS_M - 0.03


def test_the_contact_force_follows_helbing_farkas_vicsek():
    assert social_force.BODY_K == pytest.approx(1.2e5 / 80.0)
    assert social_force.FRICTION_KAPPA == pytest.approx(2.4e5 / 80.0)
    # two bodies overlapping by 5 mm, b sliding past a at 1 m/s: k g along n, kappa g dv_t along t, equal and
    # opposite (x + iy)
    vel = np.array([[0.0 + 0.0j, 0.0 + 1.0j]])
    f = social_force.body_contact(np.array([[0.0 + 0.0j, 0.595 + 0.0j]]), vel, 1.0 - np.eye(2))
    g = 0.005
    assert f[0, 0] == pytest.approx(-social_force.BODY_K * g + 1j * social_force.FRICTION_KAPPA * g * 1.0)
    assert f[0, 1] == pytest.approx(-f[0, 0])
    # 2 cm: the push grows with the overlap, the friction's overlap is capped (the micro-step's stability)
    f = social_force.body_contact(np.array([[0.0 + 0.0j, 0.58 + 0.0j]]), vel, 1.0 - np.eye(2))
    cap = social_force.FRICTION_OVERLAP_MAX_M
    assert f[0, 0] == pytest.approx(-social_force.BODY_K * 0.02 + 1j * social_force.FRICTION_KAPPA * cap)
    apart = social_force.body_contact(np.array([[0.0 + 0.0j, 0.61 + 0.0j]]), vel, 1.0 - np.eye(2))
    assert np.all(apart == 0)


def test_a_pedestrian_pushed_into_a_wall_stays_out_of_it():
    seg = np.array([[[1.0, -5.0]]]), np.array([[[0.0, 10.0]]]), np.array([[100.0]])  # the wall x = 1
    path = _push([(0.0, 0.0)], [(5.0, 0.5)], walls=seg)
    assert (1.0 - path[:, 0, 0]).min() >= RADIUS_M - 0.02


def test_pedestrians_keep_apart_over_episodes():
    """Before the contact force the median least centre distance between two pedestrians over an episode was 0.24 m
    (0.6 m is contact); now it is within a few centimetres of contact."""
    least = []
    for seed in range(20):
        w = _world(seed)
        s = w.s
        m = np.inf
        for _ in range(60):  # 15 s: the crowd meets in the middle at 3-5 s
            social_force.integrate(w.ped, w.ped_vel, w.ped_goal, w.ped_v0, w.ped_walking, s.time_step_s, s.substeps)
            d = np.hypot(*(w.ped[0][:, None] - w.ped[0][None]).transpose(2, 0, 1))
            np.fill_diagonal(d, np.inf)
            m = min(m, d.min())
        least.append(m)
    assert np.median(least) >= 2 * RADIUS_M - 0.03
    assert np.min(least) >= 2 * RADIUS_M - 0.1


# ---------------------------------------------------------------- the progress reward


def _run(env: gym.Env, actions, seed=0, before_first_step=None):
    env.reset(seed=seed)
    if before_first_step is not None:
        before_first_step(env.unwrapped.world)
    total, info = 0.0, {}
    for a in actions:
        _, r, term, trunc, info = env.step(a)
        total += r
        if term or trunc:
            break
    return total, info


def test_a_collision_near_the_goal_returns_less_than_a_safe_timeout():
    def pedestrian_before_the_goal(w):  # one pedestrian standing 0.4 m short of the goal: hit about 1 m from it
        w.ped[0, 0], w.ped_goal[0, 0], w.ped_walking[0] = (0.0, 3.6), (0.0, 3.6), False

    env = gym.make(ENV_ID, num_pedestrians=1)
    crash, info = _run(env, [STRAIGHT] * 100, before_first_step=pedestrian_before_the_goal)
    assert info["collision"]
    distance = np.hypot(*(env.unwrapped.world.goal[0] - env.unwrapped.world.robot[0]))
    assert 0.7 <= distance <= 1.05
    assert crash <= -0.25 + 1e-6  # the penalty (and any discomfort); none of the 7 m of progress is kept
    alone = gym.make(ENV_ID, num_pedestrians=0)
    safe, info = _run(alone, [0] * 200)  # circling on the spot until the clock ends
    assert info["timeout"] and abs(safe) < 0.05  # what circling gains and loses of the goal distance
    assert crash < safe
    # a timeout keeps the progress it made: straight for 4 m, then circling
    env = gym.make(ENV_ID, num_pedestrians=0, time_limit_s=10.0)
    total, info = _run(env, [STRAIGHT] * 16 + [0] * 100)
    final = np.hypot(*(env.unwrapped.world.goal[0] - env.unwrapped.world.robot[0]))
    assert info["timeout"] and total == pytest.approx(0.1 * (8.0 - final), abs=1e-5) and total > 0.3


def test_a_success_keeps_its_progress():
    env = gym.make(ENV_ID, num_pedestrians=0)
    total, info = _run(env, [STRAIGHT] * 100)
    assert info["success"]
    final = np.hypot(*(env.unwrapped.world.goal[0] - env.unwrapped.world.robot[0]))
    assert total == pytest.approx(1.0 + 0.1 * (8.0 - final), abs=1e-5)


def test_vector_env_truncates_at_its_max_episode_steps_keeping_the_progress():
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", num_pedestrians=0,
                        max_episode_steps=8)
    venv.reset(seed=0)
    total = np.zeros(2)
    for _ in range(8):
        _, r, term, trunc, info = venv.step(np.array([STRAIGHT, STRAIGHT]))
        total += r
    assert trunc.all() and info["timeout"].all() and not term.any()
    np.testing.assert_allclose(total, 0.1 * 8 * 0.25, atol=1e-4)  # 8 steps of 0.25 m straight at the goal
