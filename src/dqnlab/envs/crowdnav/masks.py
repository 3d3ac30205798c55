"""CrowdNav's action mask ``mask_wall_turns``: the turn rates that would drive the robot into a wall are illegal.

With ``gymnasium.make("dqnlab/CrowdNav-v0", scenario="room", mask_wall_turns=True)`` (and ``make_vec`` alike),
action ``a`` is illegal in a state when holding it for the next ``mask_horizon_steps`` steps would bring the
robot's body within ``MARGIN_M`` (1 cm) of touching a wall or an obstacle: the robot's path is followed step by
step as ``CrowdWorld.step`` moves it (turn at w, move along the mean heading), and each step's chord is checked
against the room's walls and boxes exactly (the least distance between a chord and an axis-aligned box is at a
chord end or a box corner). Pedestrians are not considered: they move. Where every action would hit within the
horizon, those that hit last stay legal, so a state always has at least one legal action. Without walls (circle
crossing) every action is legal.

The default horizon is a full circle at the highest turn rate (ceil(2 pi / (w_max dt)) steps: 26 by default, 1
rad/s at 0.25 s): the robot's tightest circle then stays legal once it is, so a robot that starts clear of the
walls can always keep clear of them, and one that acts among legal actions only does not hit a wall (pedestrians
can still push it into one; the margin covers the few millimetres by which a circle's chords shift from step to
step).

The env then gives the mask as ``info["action_mask"]`` (after reset and every step; (A,) bool for the single
env, (N, A) with its ``_action_mask`` flags for the vector env) and from an ``action_masks()`` method
(sb3-contrib's convention); without the option it gives neither, so a run sees no masks and pays nothing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dqnlab.envs import checks
from dqnlab.envs.crowdnav.world import RADIUS_M, CrowdWorld, Settings

MARGIN_M = 0.01
MAX_HORIZON = 200
OPTIONS = ("mask_wall_turns", "mask_horizon_steps")


def mask_options(options: dict[str, Any]) -> tuple[dict[str, Any], bool, int | None]:
    """Split the env's keyword options into the world's and the mask's: (the rest, ``mask_wall_turns``,
    ``mask_horizon_steps``: None for the default). ValueError for a bad horizon."""
    rest = {k: v for k, v in options.items() if k not in OPTIONS}
    horizon = options.get("mask_horizon_steps")
    if horizon is not None and (not isinstance(horizon, int | np.integer) or isinstance(horizon, bool)
                                or not 1 <= horizon <= MAX_HORIZON):
        raise ValueError(f"mask_horizon_steps = {horizon!r}: must be None (a full circle at the highest turn "
                         f"rate) or an integer from 1 to {MAX_HORIZON}")
    masked = checks.flag("mask_wall_turns", options.get("mask_wall_turns", False))
    return rest, masked, None if horizon is None else int(horizon)


def horizon_steps(s: Settings, horizon: int | None) -> int:
    """The steps looked ahead: ``horizon``, or by default those of a full circle at the highest turn rate."""
    if horizon is not None:
        return horizon
    return min(MAX_HORIZON, math.ceil(2 * math.pi / (s.angular_velocity_max_rad_s * s.time_step_s) - 1e-9))


def _box_distance(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance from points p (..., 1, 2) to axis-aligned boxes [lo, hi] (..., k, 2): (..., k), 0 inside."""
    gap = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.hypot(gap[..., 0], gap[..., 1])


def wall_turn_mask(world: CrowdWorld, h_steps: int) -> np.ndarray:
    """(N, A) bool: for each world and action, whether holding the action for ``h_steps`` steps keeps the robot's
    body ``MARGIN_M`` clear of every wall and obstacle (or, where no action does, whether it hits last). Worlds
    whose robot is farther from everything than the path can go are all-legal without looking further."""
    s = world.s
    n, na = world.n, s.num_actions
    mask = np.ones((n, na), dtype=bool)
    if s.scenario != "room" or na == 1:
        return mask
    actions = np.arange(na)
    if s.slow_down:
        w, v = world.angular[actions % s.num_angular], world.speeds[actions // s.num_angular]
    else:
        w, v = world.angular[actions], np.full(na, world.speeds[0])
    dt = s.time_step_s
    half = s.room_size_m / 2
    boxes = world.boxes  # (N, k, 2, 2): lower and upper corners
    reach = RADIUS_M + MARGIN_M
    step_half = 0.5 * v * dt  # (A,): how far a chord's middle can come closer to a box than its ends
    clear = (half - np.abs(world.robot)).min(axis=1)
    if boxes.shape[1]:
        clear = np.minimum(clear, _box_distance(world.robot[:, None, :], boxes[:, :, 0], boxes[:, :, 1]).min(axis=1))
    near = np.flatnonzero(clear < reach + step_half.max() + h_steps * v.max() * dt)
    if not near.size:
        return mask
    robot, heading, boxes = world.robot[near], world.heading[near], boxes[near]
    # the path held for h_steps: positions p_1 .. p_H after each step (m, A, H), moved as CrowdWorld.step does
    mid = heading[:, None, None] + (np.arange(h_steps) + 0.5)[None, None, :] * (dt * w)[None, :, None]
    vdt = (v * dt)[None, :, None]
    x = robot[:, 0, None, None] + np.cumsum(vdt * np.cos(mid), axis=2)
    y = robot[:, 1, None, None] + np.cumsum(vdt * np.sin(mid), axis=2)
    # Chord t runs from p_t to p_(t+1); p_0, where the robot is, passed this check one step earlier. Walls (the
    # room's square, from inside): the distance along a chord is linear, so its ends decide. Boxes: a chord's
    # middle can come at most half its length closer than its ends (distance to a convex set is 1-Lipschitz and
    # convex), so its far end is held to that much more.
    hit = np.maximum(np.abs(x), np.abs(y)) > half - reach  # (m, A, H)
    if boxes.shape[1]:
        limit = ((reach + step_half) ** 2)[None, :, None]
        for j in range(boxes.shape[1]):  # a few boxes: one pass each over the (m, A, H) points
            lo, hi = boxes[:, j, 0], boxes[:, j, 1]  # (m, 2)
            gx = np.maximum(np.maximum(lo[:, 0, None, None] - x, x - hi[:, 0, None, None]), 0.0)
            gy = np.maximum(np.maximum(lo[:, 1, None, None] - y, y - hi[:, 1, None, None]), 0.0)
            hit |= gx * gx + gy * gy < limit
    first_hit = np.where(hit.any(axis=-1), hit.argmax(axis=-1), h_steps)  # (m, A)
    mask[near] = first_hit == first_hit.max(axis=1, keepdims=True)
    return mask
