"""Collecting experience: epsilon-greedy actions for every copy of a vector environment, one step of them all,
and what is learned from it stored in the replay.

Gymnasium 1.x vector environments reset a copy on the step after its episode ended (autoreset NEXT_STEP): that
step's "transition" runs from the last observation of one episode to the first of the next, so it is masked out
(``Step.valid``) and never stored. With n-step or Monte-Carlo targets the transitions go through an
``NStepFolder`` first, which stores what each window closes.

Where the environment gives action masks (``dqnlab.envs.masks``), the Collector reads them after every reset and
step: the current observations' masks restrict acting, and each stored transition keeps its next state's mask
for the target.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dqnlab.replay import UniformReplay
from dqnlab.replay.nstep import NStepFolder


@dataclass
class Step:
    """One step of every copy: what was done and what the environment answered."""

    obs: np.ndarray
    actions: np.ndarray
    next_obs: np.ndarray
    reward: np.ndarray  # the environment's own
    terminated: np.ndarray
    truncated: np.ndarray
    infos: dict[str, Any]
    valid: np.ndarray  # False where the step was an autoreset, not a transition
    q_taken: np.ndarray | None = None  # the predicted Q of each action, where asked for (values.csv)
    next_mask: np.ndarray | None = None  # (copies, A) bool: the legal actions of next_obs, with action masks

    @property
    def done(self) -> np.ndarray:
        return self.terminated | self.truncated


class Collector:
    """The vector environment's current observations, acting in it, and storing what it gives."""

    def __init__(self, envs: Any, agent: Any, replay: UniformReplay, folder: NStepFolder | None,
                 rng: np.random.Generator, obs_shape: tuple[int, ...], with_values: bool = False,
                 masks: Any = None):
        """``masks``: a ``dqnlab.envs.masks.MaskReader`` where the environment gives action masks, else None."""
        self.envs, self.agent, self.replay, self.folder, self.rng = envs, agent, replay, folder, rng
        self.obs_shape = obs_shape
        self.num_envs = envs.num_envs
        self.with_values = with_values
        self.masks = masks
        self.obs: np.ndarray | None = None
        self.mask: np.ndarray | None = None  # (copies, A) bool: the legal actions of obs, with action masks
        self.prev_done: np.ndarray | None = None

    def reset(self, seed: int) -> None:
        self.obs, infos = self.envs.reset(seed=seed)
        if self.masks is not None:
            self.mask = self.masks.read(infos)
        self.prev_done = np.zeros(self.num_envs, dtype=bool)

    def act(self, epsilon: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Epsilon-greedy actions, and with ``with_values`` the predicted Q of each action taken."""
        if self.mask is None:  # the calls of an unmasked run, unchanged
            if not self.with_values:
                return self.agent.act(self.obs, epsilon, self.rng), None
            return self.agent.act_with_values(self.obs, epsilon, self.rng)
        if not self.with_values:
            return self.agent.act(self.obs, epsilon, self.rng, self.mask), None
        return self.agent.act_with_values(self.obs, epsilon, self.rng, self.mask)

    def step(self, actions: np.ndarray, q_taken: np.ndarray | None = None) -> Step:
        """One step of every copy (an environment's error propagates; nothing is stored yet)."""
        next_obs, reward, terminated, truncated, infos = self.envs.step(actions)
        next_mask = None if self.masks is None else self.masks.read(infos, terminated)
        return Step(self.obs, actions, next_obs, reward, terminated, truncated, infos, ~self.prev_done, q_taken,
                    next_mask)

    def store(self, step: Step, reward: np.ndarray, terminated: np.ndarray) -> int:
        """Store the valid transitions with the reward and terminal learned; returns how many env steps count."""
        return store(self.replay, self.folder, step, reward, terminated)

    def advance(self, step: Step) -> None:
        self.obs, self.prev_done = step.next_obs, step.done
        if self.masks is not None:
            self.mask = step.next_mask

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The observations and the autoreset mask, the n-step windows in flight and, with action masks, the
        observations' masks, for a checkpoint."""
        arrays = {"obs": self.obs, "prev_done": self.prev_done}
        if self.mask is not None:
            arrays["mask"] = self.mask
        if self.folder is not None:
            arrays.update({f"nstep.{k}": v for k, v in
                           self.folder.state_arrays(self.obs_shape, self.replay.obs_dtype).items()})
        return arrays

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.obs, self.prev_done = arrays["obs"].copy(), arrays["prev_done"].copy()
        if self.masks is not None and "mask" in arrays:
            self.mask = arrays["mask"].astype(bool)
        if self.folder is not None:
            self.folder.load_state_arrays({k[len("nstep."):]: v for k, v in arrays.items()
                                           if k.startswith("nstep.")})


def store(replay: UniformReplay, folder: NStepFolder | None, step: Step, reward: np.ndarray,
          terminated: np.ndarray, demo: bool = False) -> int:
    """Store ``step``'s valid transitions with the reward and terminal learned, through ``folder`` (n-step /
    Monte Carlo) where there is one; returns how many there were (the env steps that count). ``demo``: they are
    demonstrations (``training.demos``)."""
    valid = step.valid
    if folder is not None:  # n-step / Monte Carlo: store what the windows close
        closed = folder.push(step.obs, step.actions, reward, step.next_obs, terminated, step.truncated, valid,
                             step.next_mask)
        if closed is not None:
            replay.add(**closed, demo=demo)
        return int(valid.sum())
    next_mask = step.next_mask
    if next_mask is not None:  # masked: the next states' legal actions go with the transitions
        replay.add(step.obs[valid], step.actions[valid], reward[valid], step.next_obs[valid], terminated[valid],
                   step.truncated[valid], next_mask=next_mask[valid], demo=demo)
        return int(valid.sum())
    if valid.all():
        replay.add(step.obs, step.actions, reward, step.next_obs, terminated, step.truncated, demo=demo)
        return len(valid)
    replay.add(step.obs[valid], step.actions[valid], reward[valid], step.next_obs[valid], terminated[valid],
               step.truncated[valid], demo=demo)
    return int(valid.sum())
