"""``dqnlab/CrowdNav-v0``: a robot with a LIDAR goes to its goal among pedestrians who walk to goals of their own
(Helbing and Molnar's social force model).

## Description

A unicycle robot of radius 0.3 m moves at a constant linear speed and chooses its angular velocity every
``time_step_s`` (0.25 s). Pedestrians (radius 0.3 m) move by Helbing and Molnar's social force model
(``dqnlab.envs.crowdnav.social_force``: desired speed v0 ~ N(1.34, 0.26) m/s, at least 0.3, speed capped at
1.3 v0, tau 0.5 s, V0 2.1 m^2/s^2, sigma 0.3 m, a 200 degree field of view with weight 0.5 outside it, walls
U0 10 m^2/s^2, R 0.2 m; the ellipse's stride time is the paper's 2 s), integrated in ``substeps`` (2)
semi-implicit Euler sub-steps of 0.125 s per time step. By default they do not see the robot (the literature's
benchmark); with ``robot_visible=True`` it pushes them as a pedestrian would. Everything is NumPy over all
beams, pedestrians and walls at once (``dqnlab.envs.crowdnav.world``); the vector env
(``CrowdNavVectorEnv``) steps N worlds in the same arrays, and this env is that core with N = 1.

Scenarios:

* ``"circle_crossing"`` (default; the crowd-navigation literature's benchmark): the robot from (0, -4) to
  (0, 4), facing its goal; ``num_pedestrians`` (5) pedestrians start at random angles on the 4 m circle with
  uniform +-0.5 m of noise in x and y, each bound for the opposite point, kept 0.8 m (two radii plus the 0.2 m
  discomfort distance) from every other start and goal. A pedestrian that reaches its goal stops there.
  No walls.
* ``"room"`` (study 003's setting): walls around a ``room_size_m`` (10 m) square, ``num_obstacles`` (3)
  axis-aligned boxes, 0.5 to 1.2 m a side, within 2.5 m of the centre (their edges are segments for the LIDAR,
  the pedestrians and the robot); ``num_pedestrians`` (10; 5 to 20 are the intended range) pedestrians start at
  random free points and walk to random free goals, a new goal when one is reached (or after 20 s without
  reaching it, so no one stays stuck behind a box). The robot starts 1 m from a random wall, its goal 1 m from
  the opposite wall, each at a random place along it (within 3 m of the middle), the robot facing its goal.

## Action Space

``Discrete(num_angular)`` (21): action ``i`` turns at angular velocity ``linspace(-max, max, 21)[i]`` rad/s,
``max`` = ``angular_velocity_max_rad_s`` (1.0; study 003 used 0.3), so action 10 goes straight. With
``slow_down=True`` the actions are ``Discrete(63)``: action ``j * 21 + i`` turns as ``i`` at speed level ``j``
of (full, half, stop) of ``robot_speed_m_s``. Over a step the robot turns by ``w dt`` and moves ``v dt`` along
the step's mean heading (the chord of the arc, to second order).

## Observation Space

``Box(num_beams * lidar_history + 5,)`` float32 (105 by default), all bounded:

* ``[0, num_beams)``: LIDAR ranges / ``lidar_range_m``, in [0, 1]: ``num_beams`` (100) beams evenly over 360
  degrees, the first straight ahead, counter-clockwise; range ``lidar_range_m`` (3.5 m, up to 10 m), against
  pedestrians (circles), walls and obstacles (segments); 1 where nothing is in range. With
  ``lidar_noise_m`` > 0 each range gets N(0, lidar_noise_m) metres of noise (clipped to [0, range]).
* ``[j * num_beams, (j + 1) * num_beams)`` for j = 1 .. ``lidar_history`` - 1 (only with ``lidar_history`` > 1;
  default 1): the scan of j steps ago, the same way, so the policy can see which way the pedestrians move (one
  scan shows where they are, not where they go). After a reset every slot holds the first scan; each step moves
  the scans back by one and puts the new one first (the oldest drops out). With ``lidar_history_frame="robot_then"``
  (default) each scan is in the robot's frame of its own time; with ``"current"`` the earlier scans are
  re-expressed in the robot's current frame, so the robot's own motion is taken out and what still moves is the
  pedestrians: each past hit point goes to the world with the pose of its time, then into the current frame, and
  each current beam keeps the nearest point whose angle is nearest to it (max range where none:
  ``dqnlab.envs.crowdnav.history``).
* ``-5``: the goal's distance / 10 m, in [0, 4] (clipped at 40 m, which no episode reaches);
* ``-4, -3``: cos and sin of the goal's bearing in the robot's frame (0 = straight ahead, counter-clockwise
  positive): continuous all the way round, unlike a normalised angle;
* ``-2``: the robot's linear velocity / ``robot_speed_m_s`` (1; less with ``slow_down``), in [0, 1];
* ``-1``: its angular velocity / ``angular_velocity_max_rad_s``, in [-1, 1]. Both are those of the last
  action, 0 after a reset.

## Rewards

``reward_type="crowdnav"`` (default, the literature's): +1 on reaching the goal, -0.25 on a collision, else
``(d - 0.2) * 0.5 * dt`` when the least gap ``d`` between the robot's and a pedestrian's bodies during the step
is under 0.2 m; plus on every step ``progress_reward`` (0.1) per metre the goal distance shrank (-0.1 per
metre it grew), so a straight run from 8 m away collects 0.8 beside the goal's 1. The progress term is a
potential difference: it changes what is learned early, not which paths are best (for gamma near 1).
``reward_type="study3"`` (study 003): ``(0.3 - w) * 15`` per step for angular velocity ``w``, -200 on a
collision, +500 at the goal; kept to show its flaw: turning one way (negative w) pays more every step.

## Starting State

As the scenarios above say, drawn from the env's ``np_random``: the same seed gives the same episode. The
pedestrians start at rest.

## Episode End

Terminated with ``success`` when the robot's centre comes within its radius (0.3 m) of the goal during the
step; terminated with ``collision`` when the robot's body touches a pedestrian's during the step, a continuous
check: robot and pedestrian each move in a straight line from their start to their end positions, and the
closest approach of the two over the step is taken (so a robot cannot pass through a pedestrian between two
steps), or when it touches a wall or obstacle edge along its path. A collision wins over reaching the goal in
the same step. Truncated with ``timeout`` at ``time_limit_s`` (25 s in circle crossing, 100 s in the room:
100 and 400 steps). Exactly one of ``success``, ``collision``, ``timeout`` is true at an episode's end.

## Arguments

``gymnasium.make("dqnlab/CrowdNav-v0", scenario="circle_crossing", reward_type="crowdnav",
num_pedestrians=None, robot_visible=False, num_beams=100, lidar_range_m=3.5, lidar_noise_m=0.0,
angular_velocity_max_rad_s=1.0, num_angular=21, slow_down=False, time_step_s=0.25, time_limit_s=None,
robot_speed_m_s=None, progress_reward=0.1, substeps=2, room_size_m=10.0, num_obstacles=3, lidar_history=1,
render_mode=None, render_size=400)``; ``lidar_history`` (1 to 16) is how many of the last scans the observation
carries (above); ``None`` takes the scenario's default (circle crossing: 5 pedestrians, 25 s, 1 m/s; room:
10 pedestrians, 100 s, 0.2 m/s). ``gymnasium.make_vec("dqnlab/CrowdNav-v0", num_envs=N, ...)`` gives
``CrowdNavVectorEnv``, the N worlds in one NumPy pass (world i seeded ``seed + i``; NEXT_STEP autoreset).
``render_mode="rgb_array"``: a ``render_size`` square (H, W, 3) uint8 top-down frame (``render.py``).

``info`` at every step (and after reset): ``time`` (s), ``path_length`` (m), ``min_distance`` (the least gap
between the robot's and a pedestrian's bodies so far, m; inf without pedestrians), ``discomfort_steps`` (steps
so far with a gap under 0.2 m and no collision: discomfort frequency = discomfort_steps / steps), ``success``,
``collision``, ``timeout`` (False until the episode's end).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dqnlab.envs.crowdnav.world import CrowdWorld, Settings, settings


def observation_space(s: Settings) -> spaces.Box:
    """The bounds of one observation (see the module's docstring)."""
    low = np.zeros(s.obs_dim, dtype=np.float32)
    high = np.ones(s.obs_dim, dtype=np.float32)
    high[-5] = 4.0
    low[-4] = low[-3] = low[-1] = -1.0
    return spaces.Box(low, high, dtype=np.float32)


def _render_size(value: int | tuple[int, int]) -> tuple[int, int]:
    size = (int(value), int(value)) if isinstance(value, int | np.integer) else tuple(int(v) for v in value)
    if len(size) != 2 or min(size) < 16:
        raise ValueError(f"render_size = {value!r}: give an int or (height, width), each at least 16")
    return size  # type: ignore[return-value]


class CrowdNavEnv(gym.Env):
    """One CrowdNav world as a Gymnasium environment (see the module's docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, render_size: int | tuple[int, int] = 400, **options: Any):
        self.settings = settings(**options)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode = {render_mode!r}: allowed are None, 'rgb_array'")
        self.render_mode = render_mode
        self.render_size = _render_size(render_size)
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.settings.time_step_s}
        self.action_space = spaces.Discrete(self.settings.num_actions)
        self.observation_space = observation_space(self.settings)
        self.world = CrowdWorld(self.settings, 1)
        self._active = np.ones(1, dtype=bool)
        self._started = self._ended = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.world.reset_world(0, self.np_random)
        self._started, self._ended = True, False
        return self.world.observe((self.np_random,))[0], self._info()

    def step(self, action: Any):
        if not self._started:
            raise RuntimeError("CrowdNavEnv.step before reset")
        if self._ended:
            raise RuntimeError("CrowdNavEnv.step after the episode ended: call reset")
        a = int(action)
        if not 0 <= a < self.settings.num_actions:
            raise ValueError(f"action = {action!r}: must be in [0, {self.settings.num_actions})")
        reward, terminated, truncated = self.world.step(np.array([a]), self._active, (self.np_random,))
        obs = self.world.observe((self.np_random,))[0]
        self._ended = bool(terminated[0] or truncated[0])
        return obs, float(reward[0]), bool(terminated[0]), bool(truncated[0]), self._info()

    def _info(self) -> dict[str, Any]:
        return {k: v[0].item() for k, v in self.world.info_arrays().items()}

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("CrowdNavEnv.render() without a render_mode: pass render_mode='rgb_array'")
            return None
        if not self._started:
            raise RuntimeError("CrowdNavEnv.render before reset")
        from dqnlab.envs.crowdnav.render import draw

        return draw(self.world, 0, self.render_size)
