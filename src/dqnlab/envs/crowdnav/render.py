"""A top-down picture of one CrowdNav world drawn straight into a NumPy array (no window, no display): walls and
obstacles, the LIDAR beams, the goal, the pedestrians as circles with a line along their velocity, the robot with
a line along its heading. Circle crossing shows the square 12 m across around the circle; the room, the room."""

from __future__ import annotations

import numpy as np

from dqnlab.envs.crowdnav.world import RADIUS_M, CrowdWorld

BACKGROUND = (245, 245, 240)
WALL = (60, 60, 60)
BEAM = (255, 200, 200)
GOAL = (40, 170, 60)
PEDESTRIAN = (70, 110, 200)
HEADING = (20, 20, 20)
ROBOT = (230, 120, 20)
COLLISION = (220, 30, 30)


class Canvas:
    """An RGB frame of ``size`` pixels showing the world square ``[-half, half]^2`` (y up)."""

    def __init__(self, size: tuple[int, int], half_m: float):
        self.h, self.w = size
        self.scale = min(self.h, self.w) / (2 * half_m)
        self.half = half_m
        self.frame = np.empty((self.h, self.w, 3), dtype=np.uint8)
        self.frame[:] = BACKGROUND

    def px(self, xy: np.ndarray) -> np.ndarray:
        """World metres (..., 2) to pixel (column, row) floats."""
        xy = np.asarray(xy, dtype=np.float64)
        return np.stack([self.w / 2 + xy[..., 0] * self.scale, self.h / 2 - xy[..., 1] * self.scale], axis=-1)

    def lines(self, a: np.ndarray, b: np.ndarray, colour, width: int = 1) -> None:
        """Segments from ``a (K, 2)`` to ``b (K, 2)`` in metres, sampled a point per pixel of length."""
        pa, pb = self.px(np.reshape(a, (-1, 2))), self.px(np.reshape(b, (-1, 2)))
        if not len(pa):
            return
        n = int(np.ceil(np.abs(pb - pa).max())) + 1
        t = np.linspace(0.0, 1.0, n)[None, :, None]
        pts = (pa[:, None, :] + t * (pb - pa)[:, None, :]).reshape(-1, 2)
        for dx in range(-(width // 2), width - width // 2):
            for dy in range(-(width // 2), width - width // 2):
                self._set(pts[:, 0] + dx, pts[:, 1] + dy, colour)

    def _set(self, col: np.ndarray, row: np.ndarray, colour) -> None:
        c, r = np.floor(col).astype(np.int64), np.floor(row).astype(np.int64)
        ok = (c >= 0) & (c < self.w) & (r >= 0) & (r < self.h)
        self.frame[r[ok], c[ok]] = colour

    def disc(self, centre: np.ndarray, radius_m: float, colour, ring: bool = False) -> None:
        cx, cy = self.px(centre)
        rp = radius_m * self.scale
        r0, r1 = max(int(cy - rp), 0), min(int(cy + rp) + 2, self.h)
        c0, c1 = max(int(cx - rp), 0), min(int(cx + rp) + 2, self.w)
        if r0 >= r1 or c0 >= c1:
            return
        rows, cols = np.mgrid[r0:r1, c0:c1]
        d2 = (cols + 0.5 - cx) ** 2 + (rows + 0.5 - cy) ** 2
        mask = d2 <= rp * rp
        if ring:
            mask &= d2 >= (rp - 2) ** 2
        self.frame[r0:r1, c0:c1][mask] = colour


def draw(world: CrowdWorld, i: int, size: tuple[int, int] = (400, 400)) -> np.ndarray:
    """World ``i`` of ``world`` as an ``(H, W, 3)`` uint8 frame."""
    s = world.s
    half = s.room_size_m / 2 + 0.5 if s.scenario == "room" else 6.0
    cv = Canvas(size, half)
    robot, heading = world.robot[i], world.heading[i]
    angles = heading + world.beam_offsets
    hits = robot + world.ranges[i][:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    cv.lines(np.broadcast_to(robot, hits.shape), hits, BEAM)
    if s.num_segments:
        cv.lines(world.seg_a[i], world.seg_a[i] + world.seg_d[i], WALL, width=3)
    cv.disc(world.goal[i], RADIUS_M, GOAL)
    cv.lines(world.goal[i] - (0, 0.45), world.goal[i] + (0, 0.45), GOAL, width=2)
    for k in range(s.num_pedestrians):
        cv.disc(world.ped[i, k], RADIUS_M, PEDESTRIAN)
        v = world.ped_vel[i, k]
        speed = np.hypot(*v)
        direction = v / speed if speed > 1e-6 else (world.ped_goal[i, k] - world.ped[i, k]) / max(
            np.hypot(*(world.ped_goal[i, k] - world.ped[i, k])), 1e-6)
        cv.lines(world.ped[i, k], world.ped[i, k] + RADIUS_M * 1.4 * direction, HEADING, width=2)
    cv.disc(robot, RADIUS_M, COLLISION if world.collision[i] else ROBOT)
    cv.lines(robot, robot + RADIUS_M * 1.4 * np.array([np.cos(heading), np.sin(heading)]), HEADING, width=2)
    return cv.frame
