"""A 2D LIDAR for many worlds at once: every beam against every pedestrian (ray-circle) and every wall or obstacle
edge (ray-segment) in a few broadcast NumPy operations, ``(N, B)`` ranges out.

Beams start at the robot's centre, at angles ``heading + offsets`` (offsets precomputed, counter-clockwise from
straight ahead). A beam that starts inside a pedestrian reads 0; nothing within ``max_range`` reads ``max_range``.
"""

from __future__ import annotations

import numpy as np


def beam_offsets(n_beams: int) -> np.ndarray:
    """Angles of ``n_beams`` beams evenly over 360 degrees, the first straight ahead."""
    return np.arange(n_beams) * (2.0 * np.pi / n_beams)


def scan(origin: np.ndarray, heading: np.ndarray, cos_off: np.ndarray, sin_off: np.ndarray, max_range: float,
         centres: np.ndarray | None = None, radius: float = 0.0,
         seg_a: np.ndarray | None = None, seg_d: np.ndarray | None = None) -> np.ndarray:
    """Ranges ``(N, B)``: ``origin (N, 2)``, ``heading (N,)``, ``cos_off``/``sin_off (B,)`` of the beam offsets,
    ``centres (N, P, 2)`` circles of ``radius``, segments from ``seg_a (N, S, 2)`` along ``seg_d (N, S, 2)``."""
    ch, sh = np.cos(heading)[:, None], np.sin(heading)[:, None]
    dx = (ch * cos_off - sh * sin_off).astype(np.float32)  # (N, B): beam directions; float32 halves the work
    dy = (sh * cos_off + ch * sin_off).astype(np.float32)
    ranges = np.full(dx.shape, max_range, dtype=np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        if centres is not None and centres.shape[1]:
            rel = (centres - origin[:, None, :]).astype(np.float32)  # (N, P, 2)
            c = rel[..., 0] ** 2 + rel[..., 1] ** 2 - np.float32(radius * radius)  # < 0: the robot is inside
            # (N, P, B), pedestrians before beams, so that the least over pedestrians is an elementwise minimum
            along = rel[:, :, None, 0] * dx[:, None, :]  # distance to the foot of the perpendicular
            along += rel[:, :, None, 1] * dy[:, None, :]
            t = along - np.sqrt(along * along - c[:, :, None])  # NaN where the beam misses
            np.minimum(ranges, np.where(t >= 0.0, t, np.inf).min(axis=1), out=ranges)  # behind: a miss
            if (c < 0).any():  # the robot inside a pedestrian (a collision): every beam reads 0
                ranges[(c < 0).any(axis=1)] = 0.0
        if seg_a is not None and seg_a.shape[1]:
            # (N, S, B), segments before beams, as for the pedestrians
            qx = (seg_a[:, :, 0] - origin[:, 0:1]).astype(np.float32)[:, :, None]  # (N, S, 1)
            qy = (seg_a[:, :, 1] - origin[:, 1:2]).astype(np.float32)[:, :, None]
            ex, ey = seg_d[:, :, 0, None].astype(np.float32), seg_d[:, :, 1, None].astype(np.float32)
            bx, by = dx[:, None, :], dy[:, None, :]
            inv = 1.0 / (bx * ey - by * ex)  # 1 / cross(beam, edge): inf when parallel
            t = (qx * ey - qy * ex) * inv
            u = (qx * by - qy * bx) * inv
            t = np.where((t >= 0.0) & (u >= 0.0) & (u <= 1.0), t, np.inf)
            np.minimum(ranges, t.min(axis=1), out=ranges)
    return ranges
