"""Environments that fail on purpose, for the tests of fault handling across processes. Grid trials run in worker
processes, where conftest's registrations do not exist: a test names the env as ``dqnlab_test_envs:<id>``
(``FLAKY``), and Gymnasium (and dqnlab's env checks) import this module first, in whichever process makes the
env. Importing it registers ``dqnlab-test/Flaky-v0``; the tests folder is on ``sys.path`` under pytest, and
worker processes inherit that path.

``dqnlab-test/Flaky-v0`` is CartPole-v1 that, at its ``at_step``-th step, raises RuntimeError (``mode="raise"``)
or kills its own process (``mode="crash"``, as an out-of-memory kill would). With ``once_file`` it fails only
if that file does not exist yet, creating it first: the retry of a failed trial then succeeds.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import gymnasium as gym
from gymnasium.envs.classic_control.cartpole import CartPoleEnv


class FlakyCartPole(CartPoleEnv):
    def __init__(self, at_step: int = 100, mode: str = "raise", once_file: str | None = None, **kwargs):
        if mode not in ("raise", "crash"):
            raise ValueError(f"mode = {mode!r}: allowed are 'raise', 'crash'")
        super().__init__(**kwargs)
        self.at_step, self.mode, self.once_file = at_step, mode, once_file
        self.steps = 0

    def step(self, action):
        self.steps += 1
        if self.steps == self.at_step and self._should_fail():
            if self.mode == "crash":
                os.kill(os.getpid(), signal.SIGKILL)
            raise RuntimeError(f"FlakyCartPole fails at step {self.steps}, on purpose")
        return super().step(action)

    def _should_fail(self) -> bool:
        if self.once_file is None:
            return True
        marker = Path(self.once_file)
        if marker.exists():
            return False
        marker.touch()
        return True


FLAKY = "dqnlab_test_envs:dqnlab-test/Flaky-v0"  # an env.id any process can make

if "dqnlab-test/Flaky-v0" not in gym.registry:
    gym.register("dqnlab-test/Flaky-v0", entry_point=FlakyCartPole, max_episode_steps=500)
