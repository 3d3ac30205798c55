"""``CrowdNavVectorEnv``: N CrowdNav worlds stepped in one NumPy pass (``gymnasium.make_vec("dqnlab/CrowdNav-v0",
num_envs=N)``), with Gymnasium 1.x NEXT_STEP autoreset: the step after an episode's end resets that world and
returns its first observation with reward 0, terminated and truncated False (its action is ignored). World i
seeded ``seed + i`` plays the episodes of ``CrowdNavEnv`` seeded ``seed + i``. Infos follow Gymnasium's vector
convention: a dict of arrays, each key with its ``_key`` mask (all True: every world reports every key).

As Gymnasium's vector envs do: ``max_episode_steps`` (``gymnasium.make_vec(..., max_episode_steps=k)``) truncates
every world after k steps (or at ``time_limit_s``, whichever comes first; the info's ``timeout`` is then set as
for the time limit); ``np_random_seed`` and ``np_random`` are the worlds' seeds and generators as tuples, as
``SyncVectorEnv`` reports them (``(7, 8, 9)`` for 3 worlds after ``reset(seed=7)``). With
``mask_wall_turns=True`` the infos carry ``action_mask`` (N, A) and ``action_masks()`` gives it too
(``dqnlab.envs.crowdnav.masks``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from dqnlab.envs import checks
from dqnlab.envs.crowdnav.env import _render_size, observation_options, observation_space, observe
from dqnlab.envs.crowdnav.masks import horizon_steps, mask_options, wall_turn_mask
from dqnlab.envs.crowdnav.world import CrowdWorld, settings


class CrowdNavVectorEnv(VectorEnv):
    """N CrowdNav worlds (see ``dqnlab.envs.crowdnav.env`` for the environment itself)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, render_size: int | tuple[int, int] = 400,
                 max_episode_steps: int | None = None, **options: Any):
        checks.integer("num_envs", num_envs, 1)
        if max_episode_steps is not None:
            checks.integer("max_episode_steps", max_episode_steps, 1)
        options, masked, horizon = mask_options(options)
        options, self.ranges_only = observation_options(options)
        self.settings = s = settings(**options)
        self._mask_horizon = horizon_steps(s, horizon) if masked else None  # mask_wall_turns
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {render_mode!r}: allowed are None, 'rgb_array'")
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.render_size = _render_size(render_size)
        self.metadata = {**self.metadata, "render_fps": 1.0 / s.time_step_s}
        self.single_action_space = spaces.Discrete(s.num_actions)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_observation_space = observation_space(s, self.ranges_only)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.world = CrowdWorld(s, self.num_envs)
        self.max_episode_steps = max_episode_steps
        if max_episode_steps is not None:
            self.world.max_steps = min(s.max_steps, int(max_episode_steps))
        self._rngs: list[np.random.Generator] | None = None
        self._seeds: list[int] = []
        self._prev_done = np.zeros(self.num_envs, dtype=bool)
        self._masks = np.ones(self.num_envs, dtype=bool)
        if self._mask_horizon is not None:  # only then: without the option the env gives no masks
            self.action_masks = self._action_masks

    def _action_masks(self) -> np.ndarray:
        """(N, A) bool: each world's legal actions now (``mask_wall_turns``)."""
        return wall_turn_mask(self.world, self._mask_horizon)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        if isinstance(seed, int | np.integer):
            seeds: list[int | None] = [int(seed) + i for i in range(self.num_envs)]
        elif seed is None:
            seeds = [None] * self.num_envs
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: {len(seeds)} seeds for {self.num_envs} envs")
        if self._rngs is None:
            self._seed_worlds([None] * self.num_envs)
        # like a single env: a None seed keeps drawing from the world's generator
        self._seed_worlds(seeds)
        assert self._rngs is not None
        for i, g in enumerate(self._rngs):
            self.world.reset_world(i, g)
        self._prev_done[:] = False
        return observe(self.world, self._rngs, self.ranges_only), self._infos()

    def step(self, actions: Any):
        if self._rngs is None:
            raise RuntimeError("CrowdNavVectorEnv.step before reset")
        actions = checks.vector_actions(self.action_space, actions, self.num_envs)
        resetting = self._prev_done
        reward, terminated, truncated = self.world.step(actions, ~resetting, self._rngs)
        if resetting.any():
            for i in np.flatnonzero(resetting):
                self.world.reset_world(int(i), self._rngs[i])
            reward[resetting] = 0.0
            terminated[resetting] = False
            truncated[resetting] = False
        self._prev_done = terminated | truncated
        return observe(self.world, self._rngs, self.ranges_only), reward, terminated, truncated, self._infos()

    def _seed_worlds(self, seeds: list[int | None]) -> None:
        """New generators for the worlds whose seed is not None (all of them before the first reset)."""
        fresh = self._rngs is None
        rngs = list(self._rngs) if self._rngs is not None else [None] * self.num_envs
        kept = list(self._seeds) if self._seeds else [-1] * self.num_envs
        for i, sd in enumerate(seeds):
            if fresh or sd is not None:
                rngs[i], kept[i] = seeding.np_random(sd)
        self._rngs, self._seeds = rngs, kept  # type: ignore[assignment]
        self._np_random, self._np_random_seed = self._rngs[0], self._seeds[0]

    @property
    def np_random_seed(self) -> tuple[int, ...]:  # type: ignore[override]
        """The worlds' seeds, as ``SyncVectorEnv`` reports its copies' (drawn at random before a seeded reset)."""
        if self._rngs is None:
            self._seed_worlds([None] * self.num_envs)
        return tuple(self._seeds)

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:  # type: ignore[override]
        """The worlds' generators, as ``SyncVectorEnv`` reports its copies'."""
        if self._rngs is None:
            self._seed_worlds([None] * self.num_envs)
        assert self._rngs is not None
        return tuple(self._rngs)

    def _infos(self) -> dict[str, Any]:
        infos: dict[str, Any] = self.world.info_arrays()
        if self._mask_horizon is not None:
            infos["action_mask"] = self._action_masks()
        for key in list(infos):
            infos[f"_{key}"] = self._masks
        return infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode is None or self._rngs is None:
            return None
        from dqnlab.envs.crowdnav.render import draw

        return tuple(draw(self.world, i, self.render_size) for i in range(self.num_envs))
