"""Environments for the tests: some fail on purpose, for the tests of fault handling across processes; one has
actions that are illegal in some states, for the tests of action masking. Grid trials run in worker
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
import numpy as np
from gymnasium import spaces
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


class MaskedChain(gym.Env):
    """A corridor of ``length`` cells: start in cell 0, the goal is the last cell (reward +1, terminated). The
    observation is the cell, one-hot (float32). Three actions, whose meaning changes with the cell s: action
    s % 3 moves forward (s + 1), action (s + 2) % 3 moves back (to max(s - 1, 0)), and action (s + 1) % 3 is
    illegal. ``illegal="raise"`` refuses it (ValueError, which stops a run); ``"catastrophe"`` takes it, with
    reward -1 and the episode terminated. The legal actions come as ``info["action_mask"]`` after every reset
    and step, or, with ``via="method"``, from ``action_masks()`` alone (sb3-contrib's convention).

    Without masks a random policy dies (or raises) a third of its steps and almost never reaches the goal; with
    them it is a random walk that reaches it in about length^2 steps, so masking decides whether DQN ever sees
    the goal's reward early on."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, length: int = 6, illegal: str = "raise", via: str = "info", render_mode=None):
        if illegal not in ("raise", "catastrophe"):
            raise ValueError(f"illegal = {illegal!r}: allowed are 'raise', 'catastrophe'")
        if via not in ("info", "method"):
            raise ValueError(f"via = {via!r}: allowed are 'info', 'method'")
        self.length, self.illegal, self.via = int(length), illegal, via
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0.0, 1.0, shape=(self.length,), dtype=np.float32)
        self.action_space = spaces.Discrete(3)
        self.cell = 0
        self.illegal_taken = 0
        if via == "method":  # only then: with via="info" the env gives its masks in the info alone
            self.action_masks = self._current_mask

    @staticmethod
    def mask_of(cell: int) -> np.ndarray:
        mask = np.ones(3, dtype=bool)
        mask[(cell + 1) % 3] = False
        return mask

    def _current_mask(self) -> np.ndarray:
        return self.mask_of(self.cell)

    def render(self) -> np.ndarray:
        """The corridor, 8 pixels a cell, the robot's cell white."""
        frame = np.zeros((8, 8 * self.length, 3), dtype=np.uint8)
        frame[:, 8 * self.cell:8 * self.cell + 8] = 255
        return frame

    def _obs(self) -> np.ndarray:
        obs = np.zeros(self.length, dtype=np.float32)
        obs[self.cell] = 1.0
        return obs

    def _info(self) -> dict:
        return {"action_mask": self.mask_of(self.cell)} if self.via == "info" else {}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cell = 0
        return self._obs(), self._info()

    def step(self, action):
        a = int(action)
        if not self.mask_of(self.cell)[a]:
            self.illegal_taken += 1
            if self.illegal == "raise":
                raise ValueError(f"MaskedChain: action {a} is illegal in cell {self.cell}")
            return self._obs(), -1.0, True, False, self._info()
        self.cell = self.cell + 1 if a == self.cell % 3 else max(self.cell - 1, 0)
        done = self.cell == self.length - 1
        return self._obs(), 1.0 if done else 0.0, done, False, self._info()


MASKED = "dqnlab_test_envs:dqnlab-test/MaskedChain-v0"

if "dqnlab-test/MaskedChain-v0" not in gym.registry:
    gym.register("dqnlab-test/MaskedChain-v0", entry_point=MaskedChain, max_episode_steps=30)
