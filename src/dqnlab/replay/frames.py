"""Observation storage that keeps each distinct frame once (so a million Atari transitions fit in ~7 GB).

A pixel observation is a stack of k frames (``FrameStackObservation``: shape (k, H, W), uint8). Consecutive
observations of an episode share k - 1 of their frames, and a transition's ``next_obs`` is the next transition's
``obs``: storing both stacks of every transition keeps each frame 2k times. ``FrameStore`` keeps single frames in a
ring and, per transition, the k slots of its ``obs`` and the k slots of its ``next_obs``; a sample gathers the stacks
back from the ring in one fancy index.

Which frames are the same is decided by content, not by bookkeeping: every incoming frame is looked up (a hash of
its bytes, then an exact comparison) among the frames stored most recently, and written only if it is not there.
So a rebuilt stack is always exactly the stack the environment gave - across episode ends, autoresets, the
reset padding of ``FrameStackObservation`` (its repeated first frame, or zeros), several environment copies and
n-step transitions alike - and no frame of another episode can leak into it. A new transition costs one new frame
in the common case (the newest frame of ``next_obs``).

The frame ring is a little larger than the transition ring. A frame is overwritten after ``frame_capacity``
further frames were written; a transition that still refers to an overwritten frame is never sampled (each
transition keeps the write count of the oldest frame it uses, and ``valid`` checks it). With about one new frame
per transition that concerns only the oldest few transitions of a full buffer.
"""

from __future__ import annotations

from collections import deque

import numpy as np


class FrameStore:
    """Stacks of shape ``(k, *frame_shape)`` stored as single frames; ``put`` and ``get`` by transition slot."""

    def __init__(self, capacity: int, stack_shape: tuple[int, ...], dtype: np.dtype = np.uint8,
                 window: int = 64, frame_capacity: int | None = None):
        """``window``: how many of the most recently written frames an incoming frame is compared with (the run
        loop passes enough for its number of environment copies and its n-step horizon)."""
        if len(stack_shape) < 2:
            raise ValueError(f"frame storage needs stacked observations (k, H, W); got shape {stack_shape}")
        self.capacity = int(capacity)
        self.k = int(stack_shape[0])
        self.frame_shape = tuple(stack_shape[1:])
        self.window = max(1, int(window))
        if frame_capacity is None:  # ~1 new frame per transition, plus reset stacks and slack
            frame_capacity = self.capacity + self.capacity // 50 + 2 * self.window
        self.frame_capacity = int(frame_capacity)
        self.frames = np.zeros((self.frame_capacity, *self.frame_shape), dtype=dtype)
        self.obs_slots = np.zeros((self.capacity, self.k), dtype=np.int32)
        self.next_slots = np.zeros((self.capacity, self.k), dtype=np.int32)
        self.oldest = np.full(self.capacity, -1, dtype=np.int64)  # write count of the oldest frame used
        self.written = 0  # frames written so far (a frame's write count mod frame_capacity is its slot)
        self._recent: dict[int, int] = {}  # hash of bytes -> write count, for the last `window` frames
        self._order: deque[tuple[int, int]] = deque()

    @property
    def nbytes(self) -> int:
        return self.frames.nbytes + self.obs_slots.nbytes + self.next_slots.nbytes + self.oldest.nbytes

    def _frame(self, frame: np.ndarray) -> int:
        """The write count of a stored frame equal to ``frame``, storing it if none of the recent ones is."""
        key = hash(frame.tobytes())
        count = self._recent.get(key)
        if (count is not None and count >= self.written - self.frame_capacity
                and np.array_equal(self.frames[count % self.frame_capacity], frame)):
            return count
        count = self.written
        self.frames[count % self.frame_capacity] = frame
        self.written += 1
        self._recent[key] = count
        self._order.append((key, count))
        if len(self._order) > self.window:
            old_key, old_count = self._order.popleft()
            if self._recent.get(old_key) == old_count:
                del self._recent[old_key]
        return count

    def put(self, slots: np.ndarray, obs: np.ndarray, next_obs: np.ndarray) -> None:
        """Store transition ``slots[i]``'s stacks ``obs[i]`` and ``next_obs[i]`` (shape (n, k, H, W))."""
        if obs.shape[1:] != (self.k, *self.frame_shape) or next_obs.shape != obs.shape:
            raise ValueError(f"frame storage holds stacks of shape {(self.k, *self.frame_shape)}; got obs "
                             f"{obs.shape[1:]} and next_obs {next_obs.shape[1:]}")
        f = self.frame_capacity
        for i, slot in enumerate(slots):
            counts = [self._frame(frame) for frame in obs[i]] + [self._frame(frame) for frame in next_obs[i]]
            self.obs_slots[slot] = [c % f for c in counts[: self.k]]
            self.next_slots[slot] = [c % f for c in counts[self.k:]]
            self.oldest[slot] = min(counts)

    def valid(self, idx: np.ndarray) -> np.ndarray:
        """Which of the slots ``idx`` still have all their frames (none overwritten since)."""
        return self.oldest[idx] >= self.written - self.frame_capacity

    def get(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The ``obs`` and ``next_obs`` stacks of slots ``idx``: arrays (len(idx), k, H, W)."""
        return self.frames[self.obs_slots[idx]], self.frames[self.next_slots[idx]]

    # -- checkpointing: plain arrays (np.savez, read back with allow_pickle=False)

    def state_arrays(self, size: int) -> dict[str, np.ndarray]:
        used = min(self.written, self.frame_capacity)
        return {"frames": self.frames[:used], "obs_slots": self.obs_slots[:size],
                "next_slots": self.next_slots[:size], "oldest": self.oldest[:size],
                "frames_written": np.array([self.written], dtype=np.int64)}

    def load_state_arrays(self, arrays: dict[str, np.ndarray], size: int) -> None:
        frames = arrays["frames"]
        if frames.shape[1:] != self.frame_shape or len(frames) > self.frame_capacity:
            raise ValueError(f"saved replay frames have shape {frames.shape}; this buffer holds up to "
                             f"{self.frame_capacity} frames of {self.frame_shape}")
        self.frames[: len(frames)] = frames
        for name in ("obs_slots", "next_slots", "oldest"):
            saved = arrays[name]
            if len(saved) != size:
                raise ValueError(f"saved replay field '{name}' holds {len(saved)} rows, expected {size}")
            getattr(self, name)[:size] = saved
        self.written = int(arrays["frames_written"][0])
        self._recent.clear()  # the next frames are stored anew: at most one extra stack's worth
        self._order.clear()
