"""Collecting experience: epsilon-greedy actions for every copy of a vector environment, one step of them all,
and what is learned from it stored in the replay.

Gymnasium 1.x vector environments reset a copy on the step after its episode ended (autoreset NEXT_STEP): that
step's "transition" runs from the last observation of one episode to the first of the next, so it is masked out
(``Step.valid``) and never stored. With n-step or Monte-Carlo targets the transitions go through an
``NStepFolder`` first, which stores what each window closes.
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

    @property
    def done(self) -> np.ndarray:
        return self.terminated | self.truncated


class Collector:
    """The vector environment's current observations, acting in it, and storing what it gives."""

    def __init__(self, envs: Any, agent: Any, replay: UniformReplay, folder: NStepFolder | None,
                 rng: np.random.Generator, obs_shape: tuple[int, ...], with_values: bool = False):
        self.envs, self.agent, self.replay, self.folder, self.rng = envs, agent, replay, folder, rng
        self.obs_shape = obs_shape
        self.num_envs = envs.num_envs
        self.with_values = with_values
        self.obs: np.ndarray | None = None
        self.prev_done: np.ndarray | None = None

    def reset(self, seed: int) -> None:
        self.obs, _ = self.envs.reset(seed=seed)
        self.prev_done = np.zeros(self.num_envs, dtype=bool)

    def act(self, epsilon: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Epsilon-greedy actions, and with ``with_values`` the predicted Q of each action taken."""
        if not self.with_values:
            return self.agent.act(self.obs, epsilon, self.rng), None
        return self.agent.act_with_values(self.obs, epsilon, self.rng)

    def step(self, actions: np.ndarray, q_taken: np.ndarray | None = None) -> Step:
        """One step of every copy (an environment's error propagates; nothing is stored yet)."""
        next_obs, reward, terminated, truncated, infos = self.envs.step(actions)
        return Step(self.obs, actions, next_obs, reward, terminated, truncated, infos, ~self.prev_done, q_taken)

    def store(self, step: Step, reward: np.ndarray, terminated: np.ndarray) -> int:
        """Store the valid transitions with the reward and terminal learned; returns how many env steps count."""
        valid, replay = step.valid, self.replay
        if self.folder is not None:  # n-step / Monte Carlo: store what the windows close
            closed = self.folder.push(step.obs, step.actions, reward, step.next_obs, terminated, step.truncated,
                                      valid)
            if closed is not None:
                replay.add(**closed)
            return int(valid.sum())
        if valid.all():
            replay.add(step.obs, step.actions, reward, step.next_obs, terminated, step.truncated)
            return self.num_envs
        replay.add(step.obs[valid], step.actions[valid], reward[valid], step.next_obs[valid], terminated[valid],
                   step.truncated[valid])
        return int(valid.sum())

    def advance(self, step: Step) -> None:
        self.obs, self.prev_done = step.next_obs, step.done

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The observations and the autoreset mask, and the n-step windows in flight, for a checkpoint."""
        arrays = {"obs": self.obs, "prev_done": self.prev_done}
        if self.folder is not None:
            arrays.update({f"nstep.{k}": v for k, v in
                           self.folder.state_arrays(self.obs_shape, self.replay.obs_dtype).items()})
        return arrays

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.obs, self.prev_done = arrays["obs"].copy(), arrays["prev_done"].copy()
        if self.folder is not None:
            self.folder.load_state_arrays({k[len("nstep."):]: v for k, v in arrays.items()
                                           if k.startswith("nstep.")})
