"""env.discretize: a continuous action space made discrete, by bins per dimension or a list of actions."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from dqnlab.config import ConfigError, EnvConfig, load_config
from dqnlab.envs import check_env, make_env, make_vec_env
from dqnlab.envs.wrappers import DiscreteActions, action_table


def test_bins_give_every_combination_within_bounds():
    space = gym.spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    table = action_table(space, 3)
    assert table.shape == (81, 4) and table.dtype == np.float32
    assert {tuple(r) for r in table} == {(a, b, c, d) for a in (-1, 0, 1) for b in (-1, 0, 1)
                                         for c in (-1, 0, 1) for d in (-1, 0, 1)}


def test_a_list_of_actions_and_the_wrapper_passes_them_on():
    env = DiscreteActions(gym.make("MountainCarContinuous-v0"), [[-1.0], [0.0], [1.0]])
    assert env.action_space == gym.spaces.Discrete(3)
    assert np.array_equal(env.action(2), np.array([1.0], dtype=np.float32))
    env.reset(seed=0)
    _, _, _, _, _ = env.step(0)  # the wrapped env takes the table's action


def test_config_makes_single_and_vector_envs_discrete():
    cfg = EnvConfig(id="MountainCarContinuous-v0", discretize=5, num_envs=3)
    obs_space, n = check_env(cfg)
    assert n == 5 and obs_space.shape == (2,)
    assert make_env(cfg).action_space == gym.spaces.Discrete(5)
    envs = make_vec_env(cfg)
    envs.reset(seed=0)
    envs.step(np.array([0, 2, 4]))
    assert envs.single_action_space == gym.spaces.Discrete(5)


@pytest.mark.parametrize("discretize, message", [
    (1, r"env.discretize = 1: at least 2 bins per dimension"),
    ([[0.0, 1.0]], r"env.discretize: a list of at least 2 actions, each of 1 numbers"),
    ([[2.0], [0.0]], r"env.discretize: every action must lie within the action space's bounds"),
])
def test_bad_discretize_is_a_config_error(discretize, message):
    with pytest.raises(ConfigError, match=message):
        check_env(EnvConfig(id="MountainCarContinuous-v0", discretize=discretize))


def test_continuous_env_without_discretize_says_how():
    with pytest.raises(ConfigError, match=r"Box.*env.discretize"):
        check_env(EnvConfig(id="MountainCarContinuous-v0"))
    with pytest.raises(ConfigError, match=r"env.discretize is for a continuous \(Box\) action space"):
        check_env(EnvConfig(id="CartPole-v1", discretize=3))


def test_bipedal_preset_trains_end_to_end(tmp_path):
    pytest.importorskip("Box2D")
    from dqnlab.training.run import run

    cfg = load_config("bipedal", ["train.total_steps=600", "train.learning_starts=200", "train.eval_every=0",
                                  "train.eval_episodes=1", "train.stop_threshold=null", "train.stop_after_evals=null",
                                  "replay.capacity=5000"])
    assert check_env(cfg.env)[1] == 81
    s = run(cfg, tmp_path / "run", progress=False).summary
    assert s["status"] == "finished" and s["gradient_steps"] > 0
