"""The holonomic robot of CrowdNav (Chen, Liu, Kreiss and Alahi 2019): 5 speeds exponentially spaced up to the
preferred speed, ``(e^(i/5) - 1) / (e - 1) v_pref`` for i = 1 .. 5, in 16 directions evenly round the circle,
and a stop: 81 actions. Action 0 stops; action ``1 + 5 d + i`` moves at speed i (slowest first) in direction
``2 pi d / 16`` counter-clockwise from the robot's heading, which never turns (a disc has no front: the
directions stay fixed in the frame the robot started in, facing its goal, as CrowdNav's are fixed in the world)."""

from __future__ import annotations

import numpy as np

KINEMATICS = ("unicycle", "holonomic")
NUM_SPEEDS = 5
NUM_DIRECTIONS = 16
NUM_ACTIONS = 1 + NUM_SPEEDS * NUM_DIRECTIONS


def holonomic_actions(v_pref: float) -> tuple[np.ndarray, np.ndarray]:
    """(direction from the heading in rad, speed in m/s), each (81,), of the holonomic actions."""
    speeds = (np.exp(np.arange(1, NUM_SPEEDS + 1) / NUM_SPEEDS) - 1.0) / (np.e - 1.0) * v_pref
    directions = np.arange(NUM_DIRECTIONS) * (2.0 * np.pi / NUM_DIRECTIONS)
    direction = np.concatenate([[0.0], np.repeat(directions, NUM_SPEEDS)])
    speed = np.concatenate([[0.0], np.tile(speeds, NUM_DIRECTIONS)])
    return np.remainder(direction + np.pi, 2 * np.pi) - np.pi, speed
