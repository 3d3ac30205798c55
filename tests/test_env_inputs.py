"""dqnlab's own environments (CrowdNav, QWOP) refuse bad input in words: every constructor argument by type and
range (the message names the argument, the value and what is allowed), every action outside the action space in
the single and the vector env; and they follow Gymnasium's vector conventions (``make_vec`` with
``max_episode_steps``, ``np_random_seed`` per copy as ``SyncVectorEnv`` reports it)."""

from __future__ import annotations

import math
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dqnlab.envs  # noqa: F401 - registers the ids
from dqnlab.envs.crowdnav.world import max_circle_pedestrians

CROWD, QWOP = "dqnlab/CrowdNav-v0", "dqnlab/QWOP-v0"
NAN, INF = math.nan, math.inf


def _refused(env_id: str, name: str, value, *, vector: bool = False, **other):
    make = (lambda **kw: gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kw)) \
        if vector else (lambda **kw: gym.make(env_id, **kw))
    with pytest.raises(ValueError) as err:
        make(**{name: value}, **other)
    text = str(err.value)
    assert text.startswith(f"{name} = {value!r}: "), text  # the argument and the value ...
    assert "must be" in text or "allowed" in text or "at most" in text, text  # ... and what is allowed
    return text


CROWD_BAD = [
    ("progress_reward", NAN), ("progress_reward", INF), ("progress_reward", "0.1"), ("time_limit_s", INF),
    ("time_limit_s", NAN), ("time_limit_s", 0.1), ("time_limit_s", 1e12), ("time_step_s", NAN), ("time_step_s", 0.0),
    ("num_beams", 2.5), ("num_beams", "100"), ("num_beams", True), ("num_beams", 100.0), ("num_beams", 0),
    ("num_pedestrians", NAN), ("num_pedestrians", 5.0), ("num_pedestrians", -1), ("num_pedestrians", "5"),
    ("num_angular", 9.0), ("num_angular", False), ("lidar_range_m", INF), ("lidar_range_m", 0.0),
    ("lidar_range_m", 12.0), ("lidar_noise_m", NAN), ("lidar_noise_m", -0.1), ("angular_velocity_max_rad_s", -INF),
    ("angular_velocity_max_rad_s", NAN), ("robot_speed_m_s", "1"), ("robot_speed_m_s", NAN), ("substeps", 2.5),
    ("substeps", True), ("room_size_m", INF), ("room_size_m", 5.0), ("num_obstacles", 2.0), ("num_obstacles", 11),
    ("lidar_history", 1.5), ("lidar_history", 17), ("robot_visible", 1), ("robot_visible", "yes"),
    ("slow_down", None), ("scenario", "corridor"), ("reward_type", 1), ("render_size", 2.5),
    ("render_size", True), ("render_size", "400"), ("render_size", (400, 8)), ("render_mode", "rgb"),
    ("goal_reward", NAN), ("collision_reward", INF), ("collision_reward", "-1"), ("discomfort_distance_m", -0.1),
    ("discomfort_scale", NAN), ("step_cost", INF), ("step_cost", None),
]


@pytest.mark.parametrize(("name", "value"), CROWD_BAD, ids=[f"{n}={v!r}" for n, v in CROWD_BAD])
def test_crowdnav_refuses_each_bad_argument(name, value):
    _refused(CROWD, name, value)


@pytest.mark.parametrize(("name", "value"), [("num_beams", 2.5), ("num_envs", 2.5), ("num_envs", 0),
                                             ("num_envs", "2"), ("max_episode_steps", 7.5),
                                             ("max_episode_steps", 0), ("progress_reward", NAN)])
def test_crowdnav_vector_env_refuses_each_bad_argument(name, value):
    if name == "num_envs":  # make_vec takes num_envs itself: the vector env's constructor is asked directly
        from dqnlab.envs.crowdnav.vector import CrowdNavVectorEnv

        with pytest.raises(ValueError, match=re.escape(f"num_envs = {value!r}: must be an integer at least 1")):
            CrowdNavVectorEnv(num_envs=value)
        return
    _refused(CROWD, name, value, vector=True)


def test_crowdnav_refuses_more_pedestrians_than_fit_naming_the_most_that_do():
    most = max_circle_pedestrians()
    assert 20 <= most < 100  # the 4 m circle, 0.5 m of noise: each start and goal 0.8 m from every other
    text = _refused(CROWD, "num_pedestrians", 100)
    assert f"at most {most} fit in circle crossing" in text
    _refused(CROWD, "num_pedestrians", most + 1)
    gym.make(CROWD, num_pedestrians=most).reset(seed=0)  # the most that fit are placed
    text = _refused(CROWD, "num_pedestrians", 100, scenario="room")
    assert re.search(r"at most \d+ fit in a 10 m room with 3 obstacles", text)


def test_integer_and_real_arguments_take_numpy_scalars():
    env = gym.make(CROWD, num_beams=np.int64(36), lidar_range_m=np.float32(3.0), num_pedestrians=np.int32(3),
                   robot_visible=np.bool_(True), progress_reward=1)
    s = env.unwrapped.settings
    assert (s.num_beams, s.lidar_range_m, s.num_pedestrians, s.robot_visible, s.progress_reward) == \
        (36, 3.0, 3, True, 1.0)
    assert type(s.num_beams) is int and type(s.progress_reward) is float and type(s.robot_visible) is bool
    q = gym.make(QWOP, frame_skip=np.int64(3), step_cost=0, reset_noise=np.float64(0.1)).unwrapped
    assert (q.frame_skip, q.step_cost, q.reset_noise) == (3, 0.0, 0.1)


QWOP_BAD = [
    ("frame_skip", 2.5), ("frame_skip", 2.0), ("frame_skip", "2"), ("frame_skip", True), ("frame_skip", 0),
    ("num_actions", 9.0), ("num_actions", 4), ("num_actions", "16"), ("num_actions", True),
    ("step_cost", NAN), ("step_cost", INF), ("step_cost", "0.01"), ("finish_bonus", NAN), ("fall_penalty", -INF),
    ("reset_noise", NAN), ("reset_noise", -0.1), ("reset_noise", INF), ("settle_steps", -1), ("settle_steps", 1.5),
    ("time_limit", 2.5), ("time_limit", 0), ("time_limit", True), ("time_limit", INF), ("fall_rule", "no"),
    ("fall_rule", True), ("start", "exact"), ("hurdle", False), ("hurdle", "wall"), ("keys", "tap"), ("track", "ps4"),
    ("tap_steps", 0), ("tap_steps", 3), ("tap_steps", 1.0), ("settle_steps", "10"), ("obs_type", "ram"),
    ("obs_type", 1), ("reward_type", "speed"),
    ("pixel_size", 4), ("pixel_size", (84.0, 84)), ("pixel_size", 84.5), ("render_size", True),
    ("render_size", (400, 640, 3)), ("render_mode", "rgb"),
]


@pytest.mark.parametrize(("name", "value"), QWOP_BAD, ids=[f"{n}={v!r}" for n, v in QWOP_BAD])
def test_qwop_refuses_each_bad_argument(name, value):
    _refused(QWOP, name, value)


# ---------------------------------------------------------------- actions

BAD_ACTIONS = [NAN, 3.7, 3.0, "3", 21, -1, None, [3], np.float64(3.0), np.array([3]), 2**70]


@pytest.mark.parametrize("env_id", [CROWD, QWOP])
@pytest.mark.parametrize("action", BAD_ACTIONS, ids=repr)
def test_single_env_step_refuses_an_action_outside_the_space(env_id, action):
    env = gym.make(env_id)
    env.reset(seed=0)
    n = env.action_space.n
    if isinstance(action, int) and 0 <= action < n:
        pytest.skip("inside this env's action space")
    with pytest.raises(ValueError) as err:
        env.step(action)
    text = str(err.value)
    assert text.startswith(f"action = {action!r}: ") and f"0 to {n - 1}" in text, text
    assert "-9223372036854775808" not in text


@pytest.mark.parametrize("env_id", [CROWD, QWOP])
def test_single_env_takes_numpy_integers(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    for a in (np.int64(3), np.int32(3), np.array(3), 3):
        env.step(a)


BAD_VECTOR_ACTIONS = [[NAN, 1], [3.7, 1], ["3", 1], [21, 0], [-1, 0], [1, 2, 3], 5, [[1, 2]],
                      np.array([1.0, 2.0]), np.array([np.nan, 0.0]), [None, 1]]


@pytest.mark.parametrize("actions", BAD_VECTOR_ACTIONS, ids=repr)
def test_vector_env_step_refuses_actions_outside_the_space(actions):
    venv = gym.make_vec(CROWD, num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    with pytest.raises(ValueError) as err:
        venv.step(actions)
    text = str(err.value)
    assert text.startswith("actions = ") and "shape (2,)" in text and "0 to 20" in text, text
    assert "-9223372036854775808" not in text
    venv.step(np.array([1, 20], dtype=np.int32))  # the env still steps
    venv.step([0, 10])


# ---------------------------------------------------------------- vector conventions


@pytest.mark.parametrize("mode", [None, "vector_entry_point", "sync"])
def test_make_vec_takes_max_episode_steps(mode):
    cart = gym.make_vec("CartPole-v1", num_envs=2, max_episode_steps=7, vectorization_mode=mode)  # Gymnasium's own
    venv = gym.make_vec(CROWD, num_envs=2, max_episode_steps=7, vectorization_mode=mode)
    assert (type(venv).__name__ == "CrowdNavVectorEnv") == (mode != "sync")
    for env in (cart, venv):
        env.reset(seed=0)
        truncs = []
        for _ in range(7):
            _, _, term, trunc, info = env.step(np.zeros(2, dtype=np.int64) + (10 if env is venv else 0))
            assert not term.any()
            truncs.append(trunc.copy())
        assert not np.any(truncs[:6]) and truncs[6].all()
    if mode != "sync":  # the env's own limit: the info says timeout, as at time_limit_s
        assert info["timeout"].all()


def test_qwop_make_vec_takes_max_episode_steps():
    venv = gym.make_vec(QWOP, num_envs=2, max_episode_steps=3)
    venv.reset(seed=0)
    truncs = [venv.step(np.zeros(2, dtype=np.int64))[3].copy() for _ in range(3)]
    assert not np.any(truncs[:2]) and truncs[2].all()
    venv.reset(seed=4)
    assert venv.np_random_seed == (4, 5)


def test_np_random_seed_as_sync_vector_env_reports_it():
    fast = gym.make_vec(CROWD, num_envs=3, vectorization_mode="vector_entry_point")
    sync = gym.make_vec(CROWD, num_envs=3, vectorization_mode="sync")
    for env in (fast, sync):
        env.reset(seed=7)
        assert env.np_random_seed == (7, 8, 9)
        env.reset()  # no seed: the worlds keep their generators and seeds
        assert env.np_random_seed == (7, 8, 9)
        env.reset(seed=[1, None, 3])
        assert env.np_random_seed == (1, 8, 3)
    assert len(fast.np_random) == 3 and all(isinstance(g, np.random.Generator) for g in fast.np_random)
    fresh = gym.make_vec(CROWD, num_envs=2, vectorization_mode="vector_entry_point").np_random_seed
    assert len(fresh) == 2 and all(isinstance(s, int) and s >= 0 for s in fresh)  # drawn, as a fresh env's is


def test_vector_env_matches_gymnasiums_sync_vector_env():
    """Gymnasium has no checker for a custom vector env; its SyncVectorEnv of the single env is the reference."""
    fast = gym.make_vec(CROWD, num_envs=3, vectorization_mode="vector_entry_point", num_pedestrians=6)
    sync = gym.make_vec(CROWD, num_envs=3, vectorization_mode="sync", num_pedestrians=6)
    assert fast.observation_space == sync.observation_space and fast.action_space == sync.action_space
    assert fast.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"]
    a, _ = fast.reset(seed=5)
    b, _ = sync.reset(seed=5)
    np.testing.assert_allclose(a, b, atol=1e-6)
    actions = np.random.default_rng(1).integers(21, size=(120, 3))
    ends = 0
    for t in range(120):
        ra, rb = fast.step(actions[t]), sync.step(actions[t])
        np.testing.assert_allclose(ra[0], rb[0], atol=1e-5, err_msg=f"step {t}")
        np.testing.assert_allclose(ra[1], rb[1], atol=1e-5)
        np.testing.assert_array_equal(ra[2], rb[2])
        np.testing.assert_array_equal(ra[3], rb[3])
        assert fast.observation_space.contains(ra[0])
        ends += int((ra[2] | ra[3]).sum())
    assert ends >= 2


@pytest.mark.parametrize(("env_id", "kwargs"), [(CROWD, {}), (CROWD, {"scenario": "room", "num_pedestrians": 30}),
                                                (QWOP, {}), (QWOP, {"num_actions": 9, "reset_noise": 0.2})])
def test_gymnasium_env_checker_passes(env_id, kwargs):
    check_env(gym.make(env_id, **kwargs).unwrapped)
