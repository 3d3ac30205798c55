"""The holonomic robot option (``kinematics="holonomic"``): CrowdNav's 81 actions, the motion they make, the
observation's last entries, the options it refuses, and the reference planners with it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dqnlab.envs  # noqa: F401 - registers dqnlab/CrowdNav-v0
from dqnlab.envs.crowdnav import kinematics, planners

ENV_ID = "dqnlab/CrowdNav-v0"


def test_eighty_one_actions_five_speeds_sixteen_directions_and_a_stop():
    direction, speed = kinematics.holonomic_actions(1.0)
    assert len(direction) == len(speed) == 81
    assert speed[0] == 0.0
    np.testing.assert_allclose(speed[1:6], [(np.exp(i / 5) - 1) / (np.e - 1) for i in range(1, 6)])
    assert speed[5] == pytest.approx(1.0)
    np.testing.assert_allclose(direction[1 + 5 * 4], np.pi / 2)  # direction 4 of 16: a quarter turn left


def test_holonomic_moves_along_the_direction_and_never_turns():
    env = gym.make(ENV_ID, kinematics="holonomic", num_pedestrians=0)
    assert env.action_space == gym.spaces.Discrete(81)
    check_env(env.unwrapped)
    env.reset(seed=0)
    w = env.unwrapped.world
    start, heading = w.robot[0].copy(), w.heading[0]
    obs, *_ = env.step(0)  # stop
    np.testing.assert_array_equal(w.robot[0], start)
    assert obs[-2] == 0.0 and w.path_length[0] == 0.0
    obs, *_ = env.step(1 + 5 * 4 + 4)  # top speed, a quarter turn left of the heading (facing +y: toward -x)
    np.testing.assert_allclose(w.robot[0] - start, [-0.25, 0.0], atol=1e-12)
    assert w.heading[0] == heading
    assert obs[-2] == pytest.approx(1.0) and obs[-1] == pytest.approx(0.5)  # speed / v, direction / pi
    obs, *_ = env.step(1 + 5 * 8)  # the slowest speed, straight back
    np.testing.assert_allclose(w.robot[0] - start, [-0.25, -0.25 * (np.exp(0.2) - 1) / (np.e - 1)], atol=1e-12)
    assert abs(obs[-1]) == pytest.approx(1.0)


def test_holonomic_refuses_what_it_cannot_mean():
    with pytest.raises(ValueError, match="kinematics = 'diff'.*'unicycle', 'holonomic'"):
        gym.make(ENV_ID, kinematics="diff")
    with pytest.raises(ValueError, match="slow_down = True"):
        gym.make(ENV_ID, kinematics="holonomic", slow_down=True)
    with pytest.raises(ValueError, match="reward_type = 'study3'"):
        gym.make(ENV_ID, kinematics="holonomic", reward_type="study3")


def test_planners_with_the_holonomic_robot():
    r = planners.evaluate("straight", episodes=2, kinematics="holonomic", num_pedestrians=0)
    assert r["success_rate"] == 1.0 and r["mean_time_to_goal_s"] == pytest.approx(7.75)
    r = planners.evaluate("stand", episodes=2, kinematics="holonomic")
    assert r["mean_path_length_m"] == 0.0
    clair = planners.evaluate("clairvoyant", episodes=6, kinematics="holonomic", planner_options={"horizon_s": 2.0})
    assert clair["success_rate"] == 1.0  # with a stop and every direction, a clear path exists in these


def test_pedestrians_that_see_a_holonomic_robot_take_its_velocity_along_its_motion():
    env = gym.make(ENV_ID, kinematics="holonomic", robot_visible=True, pedestrian_model="orca")
    env.reset(seed=0)
    env.step(1 + 5 * 4 + 4)  # top speed, a quarter turn left of the heading (+y): toward -x
    np.testing.assert_allclose(env.unwrapped.world._robot_velocity()[0], [-1.0, 0.0], atol=1e-12)
