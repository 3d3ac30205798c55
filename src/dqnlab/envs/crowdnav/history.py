"""Earlier LIDAR scans re-expressed in the robot's current frame (``lidar_history_frame="current"``).

Each scan is kept as the pose it was taken from and its ranges, so the transform is exact: beam b of a scan taken
at (x_j, y_j, h_j) with range r < max hit the world point (x_j, y_j) + r (cos, sin)(h_j + o_b). In the current
frame (x, y, h) that point is R(-h) ((x_j, y_j) + r (cos, sin)(h_j + o_b) - (x, y)): the old scan's origin turned
into the current frame plus the beam turned by h_j - h.

Re-binning rule: each point goes to the current beam whose angle is nearest (beam b covers [o_b - d/2, o_b + d/2),
d = 2 pi / B); each beam keeps the nearest point in its bin (the closest obstacle, as a LIDAR would see it), and
reads the maximum range where no point fell or every point is at or beyond it. Beams that hit nothing (r = max)
give no point. The beams cover 360 degrees (``lidar.beam_offsets``), so no point falls outside the field. A pose
that did not change gives back the scan itself.

Everything runs over all N worlds and all kept scans at once (``np.minimum.at`` over one flat index), no Python
loop over worlds or beams.
"""

from __future__ import annotations

import numpy as np

FRAMES = ("robot_then", "current")  # lidar_history_frame: each scan in the robot's frame of its own time / now


def to_current_frame(robot: np.ndarray, heading: np.ndarray, past_xy: np.ndarray, past_heading: np.ndarray,
                     past_ranges: np.ndarray, beam_offsets: np.ndarray, max_range: float) -> np.ndarray:
    """Ranges (N, M, B) in metres that M earlier scans give seen from the current pose ``robot (N, 2)``,
    ``heading (N,)``: ``past_xy (N, M, 2)``, ``past_heading (N, M)`` the poses they were taken from,
    ``past_ranges (N, M, B)`` their ranges in metres, ``beam_offsets (B,)`` evenly over 360 degrees, the first
    straight ahead (``lidar.beam_offsets``: beam b at b * 2 pi / B)."""
    n, m, b = past_ranges.shape
    ch, sh = np.cos(heading)[:, None], np.sin(heading)[:, None]
    dx, dy = past_xy[..., 0] - robot[:, None, 0], past_xy[..., 1] - robot[:, None, 1]  # (N, M)
    ox, oy = ch * dx + sh * dy, ch * dy - sh * dx  # the old scan's origin in the current frame
    turn = past_heading - heading[:, None]  # (N, M): how far the robot has turned since, negated
    hit = past_ranges < max_range
    world, scan, beam = np.nonzero(hit)  # only the beams that hit something become points
    r = past_ranges[hit].astype(np.float64)
    t = turn[world, scan]
    ct, st = np.cos(t), np.sin(t)
    co, so = np.cos(beam_offsets)[beam], np.sin(beam_offsets)[beam]
    px = ox[world, scan] + r * (ct * co - st * so)  # the old beam's direction turned into the current frame
    py = oy[world, scan] + r * (st * co + ct * so)
    dist = np.sqrt(px * px + py * py)
    step = 2.0 * np.pi / b
    nearest = np.rint(np.arctan2(py, px) * (1.0 / step)).astype(np.int64) % b  # the nearest current beam
    keep = dist < max_range
    flat = (world * m + scan) * b + nearest
    out = np.full(n * m * b, max_range, dtype=np.float64)
    np.minimum.at(out, flat[keep], dist[keep])
    return out.reshape(n, m, b)


class PoseScans:
    """The last k scans of N worlds as (pose, ranges), current first: ``shift`` before a step's new scan,
    ``record`` the new one (a world just reset fills every slot with it), ``earlier`` the older k - 1 scans in
    the current frame, (N, k - 1, B) metres."""

    def __init__(self, num_worlds: int, k: int, beam_offsets: np.ndarray, max_range: float):
        self.xy = np.zeros((num_worlds, k, 2))
        self.heading = np.zeros((num_worlds, k))
        self.ranges = np.full((num_worlds, k, beam_offsets.shape[0]), max_range, dtype=np.float32)
        self.beam_offsets, self.max_range = beam_offsets, max_range

    def shift(self) -> None:
        self.xy[:, 1:] = self.xy[:, :-1]
        self.heading[:, 1:] = self.heading[:, :-1]
        self.ranges[:, 1:] = self.ranges[:, :-1]

    def record(self, robot: np.ndarray, heading: np.ndarray, ranges: np.ndarray, fresh: np.ndarray) -> None:
        self.xy[:, 0], self.heading[:, 0], self.ranges[:, 0] = robot, heading, ranges
        if fresh.any():
            self.xy[fresh] = self.xy[fresh, :1]
            self.heading[fresh] = self.heading[fresh, :1]
            self.ranges[fresh] = self.ranges[fresh, :1]

    def earlier(self) -> np.ndarray:
        return to_current_frame(self.xy[:, 0], self.heading[:, 0], self.xy[:, 1:], self.heading[:, 1:],
                                self.ranges[:, 1:], self.beam_offsets, self.max_range)
