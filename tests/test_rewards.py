"""The reward and terminal transforms, chosen once from the config, on hand-made steps."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from dqnlab.config import load_config
from dqnlab.training.rewards import LifeLossTerminal, make_transform, transforms_for


def step(reward, terminated, next_obs=None, valid=None, infos=None, truncated=None):
    reward, terminated = np.asarray(reward, dtype=np.float32), np.asarray(terminated)
    return SimpleNamespace(reward=reward, terminated=terminated, next_obs=next_obs, infos=infos or {},
                           valid=np.ones(len(reward), bool) if valid is None else np.asarray(valid),
                           truncated=np.zeros(len(reward), bool) if truncated is None else np.asarray(truncated))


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
    # |v| per step; the flag's step: its 10 is then replaced by the terminal reward
    np.testing.assert_allclose(r, [0.01, 3.0], rtol=1e-6)
    r, _ = make_transform(load_config("study2-mountaincar").env)(step([-1.0, -1.0], [False, True], next_obs))
    np.testing.assert_allclose(r, [0.01, 10.0], rtol=1e-6)  # the flag step is worth 10, not |v| + 10


def test_the_time_limit_learned_as_a_termination():
    """Three copies: a step going on, the time limit's truncation, a termination (CartPole, 002's code's -100)."""
    s = step([1.0, 1.0, 1.0], [False, False, True], truncated=[False, True, False])
    r, t = make_transform(load_config("cartpole", ["env.terminal_reward=-100"]).env)(s)
    # by default the truncation bootstraps and keeps its reward: the penalty is for ending before the limit
    assert r.tolist() == [1.0, 1.0, -100.0] and t.tolist() == [False, False, True]
    env = load_config("cartpole", ["env.terminal_reward=-100", "env.time_limit_terminal=true"]).env
    r, t = make_transform(env)(s)
    # old Gym's done: the time limit is a terminal too, and its step gets the penalty, as in 002's code
    assert r.tolist() == [1.0, -100.0, -100.0] and t.tolist() == [False, True, True]
    r, t = make_transform(load_config("cartpole", ["env.time_limit_terminal=true"]).env)(s)
    assert r.tolist() == [1.0, 1.0, 1.0] and t.tolist() == [False, True, True]
    assert s.terminated.tolist() == [False, False, True], "the environment's own flags are left alone"


def test_life_loss_ignores_steps_without_lives():
    f = LifeLossTerminal()
    r, t = f(np.zeros(1), np.array([False]), step([0.0], [False]))
    assert not t.any() and f.lives is None
