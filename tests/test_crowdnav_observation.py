"""dqnlab/CrowdNav-v0's ``observation`` option: "ranges" gives study 003's input, the LIDAR ranges alone, in the
single env and the vector env alike, and the same episodes as "full" (the option draws nothing)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dqnlab.envs  # noqa: F401 - registers dqnlab/CrowdNav-v0
from dqnlab.config import ConfigError, load_config
from dqnlab.envs.crowdnav import planners
from dqnlab.training.run import check_config

ENV_ID = "dqnlab/CrowdNav-v0"


def _play(env: gym.Env, actions: np.ndarray, seed: int):
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(int(a))
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize(("scenario", "history"), [("room", 1), ("circle_crossing", 2)])
def test_ranges_are_the_full_observation_without_its_last_five(scenario, history):
    kwargs = {"scenario": scenario, "lidar_history": history, "lidar_noise_m": 0.02}
    full = gym.make(ENV_ID, **kwargs)
    ranges = gym.make(ENV_ID, observation="ranges", **kwargs)
    size = 100 * history
    assert full.observation_space.shape == (size + 5,)
    assert ranges.observation_space == gym.spaces.Box(0.0, 1.0, (size,), np.float32)
    actions = np.random.default_rng(3).integers(21, size=80)
    obs_full, rew_full = _play(full, actions, seed=5)
    obs_ranges, rew_ranges = _play(ranges, actions, seed=5)
    assert obs_ranges.shape == (len(obs_full), size) and obs_ranges.dtype == np.float32
    np.testing.assert_array_equal(obs_ranges, obs_full[:, :size])  # the same episode, noise draws included
    np.testing.assert_array_equal(rew_ranges, rew_full)
    assert (obs_full[:, size:] != 0).any()  # what was left out carried something: the goal's bearing at least


def test_ranges_pass_gymnasiums_checker():
    env = gym.make(ENV_ID, scenario="room", observation="ranges").unwrapped
    check_env(env)


def test_vector_env_ranges_equal_single_envs_and_full_vector_env():
    n, seed, steps = 3, 4, 120
    kwargs = {"scenario": "room", "num_pedestrians": 6, "robot_speed_m_s": 1.0}
    venv = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", observation="ranges", **kwargs)
    vfull = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    assert type(venv).__name__ == "CrowdNavVectorEnv"
    assert venv.single_observation_space.shape == (100,) and venv.observation_space.shape == (n, 100)
    singles = [gym.make(ENV_ID, observation="ranges", **kwargs) for _ in range(n)]
    actions = np.random.default_rng(0).integers(21, size=(steps, n))
    vobs, _ = venv.reset(seed=seed)
    fobs, _ = vfull.reset(seed=seed)
    np.testing.assert_array_equal(vobs, fobs[:, :100])
    np.testing.assert_array_equal(vobs, np.array([e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]))
    done = np.zeros(n, dtype=bool)
    ends = 0
    for t in range(steps):
        vobs, vrew, vterm, vtrunc, _ = venv.step(actions[t])
        fobs, frew, *_ = vfull.step(actions[t])
        assert vobs.shape == (n, 100) and vobs.flags.c_contiguous
        np.testing.assert_array_equal(vobs, fobs[:, :100])
        np.testing.assert_array_equal(vrew, frew)
        for i, e in enumerate(singles):
            if done[i]:  # NEXT_STEP autoreset
                obs, rew, term, trunc = e.reset()[0], 0.0, False, False
            else:
                obs, rew, term, trunc, _ = e.step(actions[t, i])
            np.testing.assert_allclose(vobs[i], obs, atol=1e-6, err_msg=f"step {t} env {i}")
            assert vrew[i] == pytest.approx(rew, abs=1e-5) and vterm[i] == term and vtrunc[i] == trunc
            done[i] = term or trunc
            ends += done[i]
    assert ends >= 2  # across autoresets


@pytest.mark.parametrize("bad", ["scan", "", 1, None, True])
def test_a_bad_observation_is_refused_in_words(bad):
    for make in (lambda: gym.make(ENV_ID, observation=bad),
                 lambda: gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", observation=bad)):
        with pytest.raises(ValueError, match=r"observation = .*allowed are 'full' .* and 'ranges'"):
            make()


def test_a_run_config_with_a_bad_observation_is_refused_before_it_runs():
    cfg = load_config("study3-crowdnav", ["env.kwargs.observation=lidar"])
    with pytest.raises(ConfigError, match="observation = 'lidar': allowed are 'full'"):
        check_config(cfg)


def test_planners_take_the_option_and_ignore_it():
    """Planners read the true state: the observation option changes nothing they do."""
    kwargs = {"scenario": "room", "robot_speed_m_s": 1.0}
    a = planners.run_episodes("straight", episodes=4, batch=4, **kwargs)
    b = planners.run_episodes("straight", episodes=4, batch=4, observation="ranges", **kwargs)
    assert a == b
    with pytest.raises(ValueError, match="observation = 'x'"):
        planners.run_episodes("straight", episodes=1, observation="x", **kwargs)
