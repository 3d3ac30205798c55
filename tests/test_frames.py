"""Replay that stores each frame once (dqnlab.replay.frames): rebuilt stacks equal what the environment gave."""

from __future__ import annotations

import tracemalloc

import gymnasium as gym
import numpy as np
import pytest

from dqnlab.replay import PrioritizedReplay, UniformReplay
from dqnlab.replay.frames import FrameStore


class RandomFrames(gym.Env):
    """Random 8x8 frames; episodes end (terminated or truncated) after 1 to 12 steps."""

    observation_space = gym.spaces.Box(0, 255, (8, 8), np.uint8)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.left = int(self.np_random.integers(1, 13))
        return self._frame(), {}

    def _frame(self):
        return self.np_random.integers(0, 256, (8, 8), dtype=np.uint8)

    def step(self, action):
        self.left -= 1
        end = self.left <= 0
        term = end and bool(self.np_random.integers(2))
        return self._frame(), float(action), term, end and not term, {}


def _vec(n, padding="reset", k=4):
    return gym.vector.SyncVectorEnv(
        [lambda: gym.wrappers.FrameStackObservation(RandomFrames(), k, padding_type=padding) for _ in range(n)])


def _fill(buffers, envs, steps, seed=0):
    """The run loop's pattern: NEXT_STEP autoreset, the step after an episode's end is not a transition."""
    obs, _ = envs.reset(seed=seed)
    prev_done = np.zeros(envs.num_envs, dtype=bool)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        actions = rng.integers(0, 2, envs.num_envs)
        next_obs, reward, term, trunc, _ = envs.step(actions)
        valid = ~prev_done
        for b in buffers:
            b.add(obs[valid], actions[valid], reward[valid].astype(np.float32), next_obs[valid], term[valid],
                  trunc[valid])
        prev_done, obs = term | trunc, next_obs


@pytest.mark.parametrize("padding", ["reset", "zero"])
@pytest.mark.parametrize("num_envs", [1, 3])
def test_rebuilt_stacks_equal_the_environments_over_episode_ends_and_autoresets(padding, num_envs):
    envs = _vec(num_envs, padding)
    plain = UniformReplay(300, (4, 8, 8), np.uint8, 0.99)
    framed = UniformReplay(300, (4, 8, 8), np.uint8, 0.99, frames=True, frame_window=2 * 9 * num_envs)
    _fill([plain, framed], envs, 400)  # wraps the ring: 400 x copies > 300
    assert framed.size == plain.size == 300 and framed.pos == plain.pos
    idx = np.arange(plain.size)
    valid = framed.frames.valid(idx)
    assert valid.mean() > 0.9  # only the oldest lost a frame to the ring (episodes of ~6 steps: many resets)
    obs, next_obs = framed.frames.get(idx[valid])
    np.testing.assert_array_equal(obs, plain.obs[idx[valid]])
    np.testing.assert_array_equal(next_obs, plain.next_obs[idx[valid]])
    # samples draw only transitions whose frames are all there, and equal the plain buffer's
    batch = framed.sample(2048, np.random.default_rng(1))
    assert framed.frames.valid(batch.indices).all()
    np.testing.assert_array_equal(batch.obs, plain.obs[batch.indices])
    np.testing.assert_array_equal(batch.next_obs, plain.next_obs[batch.indices])
    np.testing.assert_array_equal(batch.terminated, plain.terminated[batch.indices])
    # one new frame per transition, about: far fewer than the 2k of two stacks
    assert framed.frames.written < 1.6 * 400 * num_envs


def test_a_frame_ring_too_small_never_gives_a_wrong_stack():
    envs = _vec(2)
    plain = UniformReplay(200, (4, 8, 8), np.uint8, 0.99)
    framed = UniformReplay(200, (4, 8, 8), np.uint8, 0.99, frames=True, frame_window=40)
    framed.frames = FrameStore(200, (4, 8, 8), np.uint8, window=40, frame_capacity=120)  # < one frame each
    _fill([plain, framed], envs, 300)
    valid = framed.frames.valid(np.arange(200))
    assert 0 < valid.sum() < 200
    batch = framed.sample(512, np.random.default_rng(0))
    np.testing.assert_array_equal(batch.obs, plain.obs[batch.indices])
    np.testing.assert_array_equal(batch.next_obs, plain.next_obs[batch.indices])


def test_prioritized_replay_keeps_frames_once_too():
    envs = _vec(2)
    plain = UniformReplay(500, (4, 8, 8), np.uint8, 0.99)
    framed = PrioritizedReplay(500, (4, 8, 8), np.uint8, 0.99, frames=True, frame_window=40)
    _fill([plain, framed], envs, 200)
    batch = framed.sample(256, np.random.default_rng(0))
    np.testing.assert_array_equal(batch.obs, plain.obs[batch.indices])
    np.testing.assert_array_equal(batch.next_obs, plain.next_obs[batch.indices])


def test_checkpoint_arrays_round_trip():
    envs = _vec(2)
    framed = UniformReplay(300, (4, 8, 8), np.uint8, 0.99, frames=True, frame_window=40)
    _fill([framed], envs, 100)
    back = UniformReplay(300, (4, 8, 8), np.uint8, 0.99, frames=True, frame_window=40)
    back.load_state_arrays({k: v.copy() for k, v in framed.state_arrays().items()})
    idx = np.arange(framed.size)
    for a, b in zip(framed.frames.get(idx), back.frames.get(idx), strict=True):
        np.testing.assert_array_equal(a, b)
    _fill([framed, back], envs, 50, seed=3)  # both go on the same way
    np.testing.assert_array_equal(back.sample(64, np.random.default_rng(2)).obs,
                                  framed.sample(64, np.random.default_rng(2)).obs)


def _allocated(make, fill_steps):
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        buf = make()
        envs = gym.vector.SyncVectorEnv([lambda: gym.wrappers.FrameStackObservation(
            gym.wrappers.TimeLimit(PixelFrames(), 100), 4) for _ in range(2)])
        _fill([buf], envs, fill_steps)
        return tracemalloc.get_traced_memory()[0] - before, buf
    finally:
        tracemalloc.stop()


class PixelFrames(RandomFrames):
    observation_space = gym.spaces.Box(0, 255, (84, 84), np.uint8)

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed)
        self.left = 10**9  # the time limit ends episodes
        return obs, info

    def _frame(self):
        return self.np_random.integers(0, 256, (84, 84), dtype=np.uint8)


def test_memory_per_transition_of_84x84_stacks_is_about_one_frame():
    """Measured with tracemalloc (NumPy reports its allocations to it) over a full buffer, not from the config."""
    capacity = 2_000
    stack = 4 * 84 * 84
    framed_bytes, framed = _allocated(lambda: UniformReplay(capacity, (4, 84, 84), np.uint8, 0.99, frames=True,
                                                           frame_window=2 * 9 * 2), 1_100)
    plain_bytes, _ = _allocated(lambda: UniformReplay(capacity, (4, 84, 84), np.uint8, 0.99), 1_100)
    assert framed.size == capacity
    per_framed, per_plain = framed_bytes / capacity, plain_bytes / capacity
    assert per_plain > 2 * stack  # both stacks of every transition
    assert per_framed < 84 * 84 * 1.15  # one 7,056-byte frame, slot pointers, ~2% spare frames, the envs
    assert per_plain / per_framed > 7  # of 2k = 8 at best
