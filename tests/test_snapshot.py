"""Environment snapshots cover only the classes known to be captured whole; any other environment, even one with
a ``state`` array, resumes with fresh episodes, and the resume says so."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleEnv

from dqnlab.config import EnvConfig, load_config
from dqnlab.envs import make_vec_env, snapshot
from dqnlab.training.run import resume, run


class GustyCartPole(CartPoleEnv):
    """A third-party-like CartPole: a ``state`` array like CartPole's, plus a gust counter a snapshot of ``state``
    would miss (every 7th step pushes the cart)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gusts = 0

    def step(self, action):
        self.gusts += 1
        if self.gusts % 7 == 0:
            self.state = np.asarray(self.state) + np.array([0.0, 0.2, 0.0, 0.0])
        return super().step(action)


if "dqnlab-test/GustyCartPole-v0" not in gym.registry:
    gym.register("dqnlab-test/GustyCartPole-v0", entry_point=GustyCartPole, max_episode_steps=500)


def _stepped(cfg: EnvConfig) -> gym.vector.VectorEnv:
    envs = make_vec_env(cfg)
    envs.reset(seed=0)
    for _ in range(3):
        envs.step(np.zeros(envs.action_space.shape, dtype=envs.action_space.dtype))
    return envs


def test_only_known_classes_are_captured():
    for cfg in (EnvConfig(id="CartPole-v1", num_envs=2), EnvConfig(id="CartPole-v1", num_envs=2, vectorization="sync"),
                EnvConfig(id="Acrobot-v1", num_envs=2), EnvConfig(id="Pendulum-v1", num_envs=2)):
        assert snapshot.capture(_stepped(cfg)) is not None, cfg.id
    gusty = _stepped(EnvConfig(id="dqnlab-test/GustyCartPole-v0", num_envs=2))
    assert isinstance(gusty.unwrapped.envs[0].unwrapped.state, np.ndarray)  # it looks like CartPole...
    assert snapshot.capture(gusty) is None  # ...but is not known to be captured whole


def test_a_state_restored_alone_would_have_resumed_wrongly():
    """Why the allow-list: putting back `state` and the RNG of GustyCartPole does not give its next steps."""
    cfg = EnvConfig(id="dqnlab-test/GustyCartPole-v0", num_envs=1, vectorization="sync")
    a = _stepped(cfg)
    inner = a.unwrapped.envs[0].unwrapped
    arrays, meta = {"state": np.asarray(inner.state).copy()}, {"rng": inner.np_random.bit_generator.state}
    b = make_vec_env(cfg)
    b.reset(seed=0)
    other = b.unwrapped.envs[0].unwrapped
    other.state, other.np_random.bit_generator.state = arrays["state"].copy(), meta["rng"]
    obs_a = [a.step(np.zeros(1, dtype=np.int64))[0] for _ in range(6)]
    obs_b = [b.step(np.zeros(1, dtype=np.int64))[0] for _ in range(6)]
    assert not all(np.array_equal(x, y) for x, y in zip(obs_a, obs_b, strict=True))


def test_an_unknown_env_resumes_with_fresh_episodes_and_says_so(tmp_path):
    cfg = load_config("cartpole", ["env.id=dqnlab-test/GustyCartPole-v0", "env.num_envs=2", "train.total_steps=800",
                                   "train.eval_every=0", "train.stop_threshold=null", "train.stop_after_evals=null"])
    first = run(cfg, tmp_path / "r", pause_at=400, progress=False)
    latest = json.loads((tmp_path / "r" / "checkpoints" / "latest.json").read_text())
    state = json.loads((tmp_path / "r" / "checkpoints" / latest["checkpoint"] / "state.json").read_text())
    assert state["env_snapshot"] is None
    second = resume(tmp_path / "r", progress=False)
    assert second.summary["status"] == "finished" and second.summary["env_steps"] >= 800 > first.summary["env_steps"]
    assert second.note is not None and "dqnlab-test/GustyCartPole-v0" in second.note
    assert "starts fresh episodes" in second.note
