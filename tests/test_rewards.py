"""The reward and terminal transforms, chosen once from the config, on hand-made steps."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from dqnlab.config import load_config
from dqnlab.training.rewards import LifeLossTerminal, make_transform, transforms_for


def step(reward, terminated, next_obs=None, valid=None, infos=None):
    reward, terminated = np.asarray(reward, dtype=np.float32), np.asarray(terminated)
    return SimpleNamespace(reward=reward, terminated=terminated, next_obs=next_obs, infos=infos or {},
                           valid=np.ones(len(reward), bool) if valid is None else np.asarray(valid))


def test_the_plain_config_learns_the_environments_reward():
    cfg = load_config("cartpole")
    assert transforms_for(cfg.env) == []
    s = step([1.0, 1.0], [False, True])
    r, t = make_transform(cfg.env)(s)
    assert r is s.reward and t is s.terminated


def test_terminal_reward_replaces_the_reward_of_terminating_steps_only():
    env = load_config("cartpole", ["env.terminal_reward=-5"]).env
    r, t = make_transform(env)(step([1.0, 1.0, 1.0], [False, True, False]))
    assert r.tolist() == [1.0, -5.0, 1.0] and t.tolist() == [False, True, False]


def test_study2_speed_reward_then_the_terminal_reward():
    env = load_config("study2-mountaincar", ["env.terminal_reward=3"]).env
    next_obs = np.array([[-0.5, 0.01], [0.5, -0.02]], dtype=np.float32)
    r, _ = make_transform(env)(step([-1.0, -1.0], [False, True], next_obs=next_obs))
    # 200 |v| per step; the flag's step: its 200 |v| + 10 is then replaced by the terminal reward
    np.testing.assert_allclose(r, [2.0, 3.0], rtol=1e-6)


def test_life_loss_ignores_steps_without_lives():
    f = LifeLossTerminal()
    r, t = f(np.zeros(1), np.array([False]), step([0.0], [False]))
    assert not t.any() and f.lives is None
