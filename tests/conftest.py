"""Shared test helpers: a tiny counting environment whose observations say exactly where they come from."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

import dqnlab_test_envs  # noqa: F401  (registers dqnlab-test/Flaky-v0 here; grid workers import it by FLAKY)

# One torch thread in the test process, as every training run sets by its train.torch_threads: torch's default
# (one per core) stalls when the machine's other core is busy, and tests that build nets outside a run paid for it.
torch.set_num_threads(1)


def pytest_collection_modifyitems(config, items):
    """The tests marked slow (learning tests, and whole processes killed and resumed: 10 s or more each) first, in
    their order, then the rest in theirs: with two workers, no long test starts last while the other worker sits
    idle. The tests of a module with a module-scoped fixture (a trained run they share) stay in one worker
    (pytest-xdist's loadgroup), which builds it once."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
    for item in items:
        defs = getattr(item, "_fixtureinfo", None)
        defs = defs.name2fixturedefs.values() if defs is not None else ()
        if any(d.scope == "module" for chain in defs for d in chain):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


class CountEnv(gym.Env):
    """obs = [episode number, step in episode]; terminates at step ``end`` (if the episode number is even),
    otherwise a TimeLimit of ``limit`` steps truncates it. Reward = the step number, so sums are checkable."""

    metadata = {"render_modes": []}

    def __init__(self, end: int = 5):
        self.observation_space = spaces.Box(0, 1e6, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self.end = end
        self.episode = -1
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.episode += 1
        self.t = 0
        return np.array([self.episode, self.t], dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        terminated = self.episode % 2 == 0 and self.t >= self.end
        return np.array([self.episode, self.t], dtype=np.float32), float(self.t), terminated, False, {}


if "dqnlab-test/Count-v0" not in gym.registry:
    gym.register("dqnlab-test/Count-v0", entry_point=CountEnv, max_episode_steps=7)


@pytest.fixture
def tiny_overrides() -> list[str]:
    """A CartPole run small enough for a unit test (a couple of seconds)."""
    return [
        "train.total_steps=1500",
        "train.learning_starts=200",
        "train.eval_every=500",
        "train.eval_episodes=2",
        "train.stop_threshold=null",
        "train.stop_after_evals=null",
        "train.checkpoint_every_episodes=20",
        "replay.capacity=2000",
        "explore.steps=1000",
    ]


_INTERRUPT = {"fired": False, "steps": 0}


class InterruptingCartPole(gym.Wrapper):
    """CartPole that sends this process SIGINT (a Ctrl-C) once, after ``after`` steps over all copies."""

    def __init__(self, after: int = 600):
        super().__init__(gym.make("CartPole-v1"))
        self.after = after

    def step(self, action):
        import os
        import signal

        _INTERRUPT["steps"] += 1
        if not _INTERRUPT["fired"] and _INTERRUPT["steps"] >= self.after:
            _INTERRUPT["fired"] = True
            os.kill(os.getpid(), signal.SIGINT)
        return self.env.step(action)


if "dqnlab-test/InterruptingCartPole-v0" not in gym.registry:
    gym.register("dqnlab-test/InterruptingCartPole-v0", entry_point=InterruptingCartPole)


@pytest.fixture
def interrupt_once():
    _INTERRUPT.update(fired=False, steps=0)
    yield _INTERRUPT
    _INTERRUPT.update(fired=True)


FAULT = {"armed": False, "at": 10**9, "kind": "raise", "steps": 0}


class FaultyCartPole(gym.Wrapper):
    """CartPole that, while ``FAULT['armed']``, misbehaves at the ``FAULT['at']``-th step over all copies:
    kind 'raise' raises inside step(); kind 'nan' returns a NaN reward from then on."""

    def __init__(self):
        super().__init__(gym.make("CartPole-v1"))

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        FAULT["steps"] += 1
        if FAULT["armed"] and FAULT["steps"] >= FAULT["at"]:
            if FAULT["kind"] == "raise":
                raise RuntimeError("the simulator crashed (injected)")
            reward = float("nan")
        return obs, reward, terminated, truncated, info


if "dqnlab-test/FaultyCartPole-v0" not in gym.registry:
    gym.register("dqnlab-test/FaultyCartPole-v0", entry_point=FaultyCartPole)


@pytest.fixture
def fault():
    FAULT.update(armed=False, at=10**9, kind="raise", steps=0)
    yield FAULT
    FAULT.update(armed=False)
