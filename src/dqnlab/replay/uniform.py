"""Uniform experience replay in preallocated NumPy ring arrays.

``terminated`` and ``truncated`` are stored apart: only termination stops bootstrapping, so an episode cut by a
time limit still learns from the value of where it stopped. The run loop never hands this buffer the transition
across a vector environment's autoreset (the NEXT_STEP autoreset step is never stored).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dqnlab.replay.frames import FrameStore


@dataclass
class Batch:
    """What every replay returns, whatever its kind: the learner's one contract with replay. ``discount`` is
    gamma^k for a k-step transition; ``weights`` are importance weights (1 for uniform replay); ``indices`` are
    the slots sampled; ``next_mask`` the next states' legal actions (B, A) bool, only where the environment gives
    action masks (None otherwise); ``demo`` (B,) bool, which transitions are demonstrations, only in a replay made
    with ``demo_flags`` (None otherwise)."""

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    discount: np.ndarray
    terminated: np.ndarray
    next_obs: np.ndarray
    weights: np.ndarray
    indices: np.ndarray
    next_mask: np.ndarray | None = None
    demo: np.ndarray | None = None


_FIELDS = ("obs", "next_obs", "action", "reward", "terminated", "truncated")


class UniformReplay:
    """A ring of ``capacity`` transitions; ``add`` takes a batch of them (one per env copy) at once."""

    def __init__(self, capacity: int, obs_shape: tuple[int, ...], obs_dtype: np.dtype, gamma: float,
                 variable_discount: bool = False, frames: bool = False, frame_window: int = 64,
                 mask_actions: int = 0, demo_flags: bool = False):
        """``variable_discount``: store a discount per transition (n-step and Monte-Carlo folding give gamma^m);
        otherwise every transition's is gamma. ``frames``: observations are stacks (k, H, W) kept as single
        frames (``dqnlab.replay.frames.FrameStore``; ``frame_window`` recent frames are compared with each new
        one). ``mask_actions``: the number of actions A of an environment that gives action masks, whose next
        state's mask (A bools) each transition keeps for the target; 0: no masks, nothing stored.
        ``demo_flags``: keep a flag per transition saying whether it is a demonstration (``add(..., demo=True)``;
        the large-margin loss, ``agent.demo_margin``, reads it)."""
        self.capacity = int(capacity)
        self.gamma = float(gamma)
        self.obs_dtype = np.dtype(obs_dtype)
        self.frames: FrameStore | None = None
        obs_fields: tuple[str, ...] = ("obs", "next_obs")
        if frames:
            self.frames = FrameStore(self.capacity, tuple(obs_shape), obs_dtype, window=frame_window)
            obs_fields = ()
        else:
            self.obs = np.zeros((self.capacity, *obs_shape), dtype=obs_dtype)
            self.next_obs = np.zeros((self.capacity, *obs_shape), dtype=obs_dtype)
        self._fields = obs_fields + _FIELDS[2:] + (("discount",) if variable_discount else ())
        self.mask_actions = int(mask_actions)
        if self.mask_actions:
            self._fields += ("next_mask",)
            self.next_mask = np.ones((self.capacity, self.mask_actions), dtype=np.bool_)
        self.demo_flags = bool(demo_flags)
        if self.demo_flags:
            self._fields += ("demo",)
            self.demo = np.zeros(self.capacity, dtype=np.bool_)
        if variable_discount:
            self.discount = np.zeros(self.capacity, dtype=np.float32)
        self.action = np.zeros(self.capacity, dtype=np.int64)
        self.reward = np.zeros(self.capacity, dtype=np.float32)
        self.terminated = np.zeros(self.capacity, dtype=np.bool_)
        self.truncated = np.zeros(self.capacity, dtype=np.bool_)
        self.pos = 0  # the next slot to write
        self.size = 0
        self._const: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def __len__(self) -> int:
        return self.size

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays this buffer allocated (all of them, filled or not)."""
        own = sum(getattr(self, f).nbytes for f in self._fields)
        return own + (self.frames.nbytes if self.frames is not None else 0)

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        discount: np.ndarray | None = None,
        next_mask: np.ndarray | None = None,
        demo: bool = False,
    ) -> None:
        """Store n transitions (arrays with a leading dimension n), wrapping around the ring. ``next_mask``
        (n, A) bool: the next states' legal actions, for a replay made with ``mask_actions`` (all legal if
        None). ``demo``: they are demonstrations (kept as such with ``demo_flags``)."""
        n = len(action)
        if n == 0:
            return
        if n > self.capacity:  # only the newest capacity transitions can survive
            sl = slice(n - self.capacity, n)
            obs, action, reward, next_obs = obs[sl], action[sl], reward[sl], next_obs[sl]
            terminated, truncated = terminated[sl], truncated[sl]
            discount = None if discount is None else discount[sl]
            next_mask = None if next_mask is None else next_mask[sl]
            n = self.capacity
        idx = (self.pos + np.arange(n)) % self.capacity
        if self.frames is not None:
            self.frames.put(idx, obs, next_obs)
        else:
            self.obs[idx] = obs
            self.next_obs[idx] = next_obs
        self.action[idx] = action
        self.reward[idx] = reward
        self.terminated[idx] = terminated
        self.truncated[idx] = truncated
        if "discount" in self._fields:
            self.discount[idx] = self.gamma if discount is None else discount
        elif discount is not None:
            raise ValueError("this replay stores no per-transition discount (made without variable_discount)")
        if self.mask_actions:
            self.next_mask[idx] = True if next_mask is None else next_mask
        elif next_mask is not None:
            raise ValueError("this replay stores no action masks (made without mask_actions)")
        if self.demo_flags:
            self.demo[idx] = demo
        self.pos = int((self.pos + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement, in one vectorised gather."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        if self.frames is not None:  # a transition whose frames were overwritten is drawn again
            for _ in range(100):
                bad = ~self.frames.valid(idx)
                if not bad.any():
                    break
                idx[bad] = rng.integers(0, self.size, size=int(bad.sum()))
            else:
                raise RuntimeError("replay: no transition with all its frames found in 100 draws")
        return self.gather(idx)

    def gather(self, idx: np.ndarray) -> Batch:
        """The transitions in slots ``idx`` (each below ``len(self)``) as a Batch, in that order: what ``sample``
        returns once it has drawn its slots; ``train.update = 'episode_end'`` walks the buffer with it."""
        _, weights = self._constants(len(idx))
        obs, next_obs = self._obs_at(idx)
        return Batch(
            obs=obs,
            action=self.action[idx],
            reward=self.reward[idx],
            discount=self._discount_at(idx),
            terminated=self.terminated[idx],
            next_obs=next_obs,
            weights=weights,
            indices=idx,
            next_mask=self._next_mask_at(idx),
            demo=self._demo_at(idx),
        )

    def _next_mask_at(self, idx: np.ndarray) -> np.ndarray | None:
        return self.next_mask[idx] if self.mask_actions else None

    def _demo_at(self, idx: np.ndarray) -> np.ndarray | None:
        return self.demo[idx] if self.demo_flags else None

    def _obs_at(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.frames is not None:
            return self.frames.get(idx)
        return self.obs[idx], self.next_obs[idx]

    def _discount_at(self, idx: np.ndarray) -> np.ndarray:
        if "discount" in self._fields:
            return self.discount[idx]
        return self._constants(len(idx))[0]

    def _constants(self, batch_size: int) -> tuple[np.ndarray, np.ndarray]:
        """The discount (gamma) and weight (1) columns, the same for every uniform batch: made once and shared,
        and read-only, so that a write into one batch's column raises instead of changing every later batch."""
        cached = self._const.get(batch_size)
        if cached is None:
            discount = np.full(batch_size, self.gamma, dtype=np.float32)
            weights = np.ones(batch_size, dtype=np.float32)
            discount.flags.writeable = weights.flags.writeable = False
            cached = self._const[batch_size] = (discount, weights)
        return cached

    # -- checkpointing: plain arrays, saved with np.savez and read back with allow_pickle=False

    def state_arrays(self) -> dict[str, np.ndarray]:
        n = self.size
        # Only the filled part is saved; slots keep their ring positions.
        arrays = {f: getattr(self, f)[:n] for f in self._fields}
        arrays["pos_size"] = np.array([self.pos, self.size], dtype=np.int64)
        if self.frames is not None:
            arrays.update(self.frames.state_arrays(n))
        return arrays

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        pos, size = (int(v) for v in arrays["pos_size"])
        if size > self.capacity:
            raise ValueError(f"saved replay holds {size} transitions, more than replay.capacity {self.capacity}")
        for f in self._fields:
            target = getattr(self, f)
            if f == "next_mask" and f not in arrays:  # saved before the environment gave masks: all legal
                target[:size] = True
                continue
            if f == "demo" and f not in arrays:  # saved without the flags: no demonstration known
                target[:size] = False
                continue
            saved = arrays[f]
            if saved.shape[1:] != target.shape[1:] or len(saved) != size:
                raise ValueError(f"saved replay field '{f}' has shape {saved.shape}, expected ({size}, "
                                 f"{', '.join(map(str, target.shape[1:]))})")
            target[:size] = saved
        if self.frames is not None:
            self.frames.load_state_arrays(arrays, size)
        self.pos, self.size = pos, size
