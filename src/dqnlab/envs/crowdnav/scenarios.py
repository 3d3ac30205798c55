"""Scenarios beside ``CrowdWorld``'s own: CrowdNav's square crossing (Chen, Liu, Kreiss and Alahi 2019)."""

from __future__ import annotations

from typing import Any

import numpy as np

SQUARE_WIDTH_M = 10.0  # CrowdNav's square_width
ROBOT_START_M = 4.0  # the robot from (0, -4) to (0, 4), as in circle crossing
GAP_M = 0.8  # two radii and the discomfort distance
CANDIDATES = 16


def max_square_pedestrians() -> int:
    """How many pedestrians square crossing places: each puts one point (its start or its goal) in each half square,
    and each half holds points 0.8 m apart up to 40% of its 50 m^2 covered by their 0.4 m discs (random placement
    jams near 55%), less the robot's start and goal on the middle line."""
    half_area = SQUARE_WIDTH_M * SQUARE_WIDTH_M / 2
    return int(0.4 * half_area / (np.pi * (GAP_M / 2) ** 2)) - 1


def _draw_side(rng: np.random.Generator, sign: float, taken: list[complex]) -> complex:
    """A point of the half square on the side ``sign`` (x in [0, 5] sign, y in [-5, 5]) at least GAP_M from every
    point of ``taken``: candidates 16 at a time, the first that fits (the last candidate after 100 tries)."""
    half = SQUARE_WIDTH_M / 2
    pts = np.asarray(taken)
    for _ in range(100):
        u = rng.random((2, CANDIDATES))
        cand = u[0] * half * sign + 1j * (u[1] - 0.5) * SQUARE_WIDTH_M
        ok = np.flatnonzero(np.abs(cand[:, None] - pts[None, :]).min(axis=1) >= GAP_M)
        if ok.size:
            return complex(cand[ok[0]])
    return complex(cand[-1])


def reset_square(world: Any, i: int, rng: np.random.Generator) -> None:
    """CrowdNav's square crossing in world ``i`` of a ``CrowdWorld`` (not imported: the world imports this
    module): the robot from (0, -4) to (0, 4) facing its goal; each pedestrian picks a
    side at random (left or right, even odds), starts at a uniform point of that half of a 10 m square and has its
    goal at a uniform point of the other half. Every start and every goal is kept 0.8 m from all the starts and
    goals drawn before it (the robot's first), so no one starts on another's start or goal."""
    world.robot[i] = (0.0, -ROBOT_START_M)
    world.goal[i] = (0.0, ROBOT_START_M)
    world.heading[i] = np.pi / 2
    taken = [-1j * ROBOT_START_M, 1j * ROBOT_START_M]
    for k in range(world.s.num_pedestrians):
        sign = -1.0 if rng.random() > 0.5 else 1.0
        start = _draw_side(rng, sign, taken)
        taken.append(start)
        goal = _draw_side(rng, -sign, taken)
        taken.append(goal)
        world.ped[i, k] = (start.real, start.imag)
        world.ped_goal[i, k] = (goal.real, goal.imag)
