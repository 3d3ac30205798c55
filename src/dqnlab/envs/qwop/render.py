"""A NumPy rasteriser for the QWOP runner: rotated boxes filled straight into an array, no window, no display.

Every frame is drawn at the size asked for (no resizing step): a view is a rectangle of the world (in game
units, y down) mapped onto ``(height, width)`` pixels. The hurdle's boxes are drawn first (behind the runner).
Each of the 12 boxes is tested against the pixel centres
of its own bounding box in a few broadcast NumPy operations, in the game's depth order, so where boxes overlap
the one drawn last wins. The
frame is first an image of palette indices, then looked up into RGB or grey, so grey frames cost no colour
conversion.

Views: ``full`` follows the torso horizontally with the track fixed near the bottom; ``crop`` is 001's small
window on the lower torso and the thighs, centred on the hips and following them in x and y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dqnlab.envs.qwop.body import FINISH_X, PARTS, TRACK_Y, UNITS_PER_METRE

# Palette: 0 sky, 1 faint metre line, 2 ten-metre line, 3 finish line, 4 track, 5 track mark,
# 6 far-side limbs (left), 7 torso, 8 head, 9 near-side limbs (right), 10 the hurdle.
PALETTE_RGB = np.array(
    [
        (196, 222, 240),
        (176, 200, 220),
        (120, 140, 170),
        (220, 40, 40),
        (150, 80, 50),
        (235, 235, 235),
        (140, 95, 70),
        (40, 90, 170),
        (230, 180, 140),
        (200, 140, 105),
        (245, 245, 245),
    ],
    dtype=np.uint8,
)
PALETTE_GREY = np.round(PALETTE_RGB.astype(np.float64) @ np.array([0.299, 0.587, 0.114])).astype(np.uint8)

# The game's drawing order (its sprite depths): far leg, far arm, torso, head, near arm, near leg, near forearm.
DRAW_ORDER = ("left_calf", "left_foot", "left_thigh", "left_arm", "left_forearm", "torso", "head", "right_arm",
              "right_calf", "right_thigh", "right_foot", "right_forearm")
_INDEX = {p.name: i for i, p in enumerate(PARTS)}
_ORDER = np.array([_INDEX[n] for n in DRAW_ORDER])
_HALF = np.array([PARTS[i].half for i in _ORDER], dtype=np.float64)  # (12, 2) in draw order
_COLOUR = np.array([7 if n == "torso" else 8 if n == "head" else 6 if n.startswith("left") else 9
                    for n in DRAW_ORDER], dtype=np.uint8)
HURDLE_COLOUR = 10

FULL_VIEW_WIDTH = 32.0  # units (3.2 m) across the full view; its height follows the aspect ratio
FULL_VIEW_TRACK_AT = 0.8  # the track's top at this fraction of the full view's height
CROP_VIEW_WIDTH = 12.0  # units across 001's crop (lower torso and thighs)


@dataclass
class View:
    """A rectangle of the world, ``left``/``top`` its corner (y down), ``width`` x ``height`` in units."""

    left: float
    top: float
    width: float
    height: float


def full_view(torso_x: float, size: tuple[int, int], width: float = FULL_VIEW_WIDTH) -> View:
    """Follows the torso in x (the runner a little left of the centre); the track near the bottom."""
    h, w = size
    height = width * h / w
    return View(torso_x - 0.45 * width, TRACK_Y - FULL_VIEW_TRACK_AT * height, width, height)


def crop_view(hip: tuple[float, float], size: tuple[int, int], width: float = CROP_VIEW_WIDTH) -> View:
    """001's crop: a small window centred a little above the hips (lower torso and upper thighs)."""
    h, w = size
    height = width * h / w
    cx, cy = hip
    return View(cx - 0.5 * width, cy - 0.5 * height, width, height)


class Rasteriser:
    """Draws the runner and the track into (H, W) palette indices, then RGB (H, W, 3) or grey (H, W) uint8."""

    def __init__(self, size: tuple[int, int]):
        self.h, self.w = int(size[0]), int(size[1])
        if self.h < 1 or self.w < 1:
            raise ValueError(f"size = {size!r}: both sides must be at least 1 pixel")
        self._cols = np.arange(self.w, dtype=np.float64) + 0.5  # pixel centres
        self._rows = np.arange(self.h, dtype=np.float64) + 0.5

    def indices(self, poses: np.ndarray, view: View, boxes: np.ndarray | None = None) -> np.ndarray:
        """(H, W) uint8 palette indices for the parts' ``poses`` (12, 3: x, y, angle, in PARTS order), in front
        of ``boxes`` (n, 5: x, y, angle, half-width, half-height: the hurdle) where given."""
        sx, sy = self.w / view.width, self.h / view.height
        xs = view.left + self._cols / sx  # world x of each column's centre
        ys = view.top + self._rows / sy  # world y of each row's centre
        img = self._background(xs, ys)
        if boxes is not None and len(boxes):
            self._fill(img, xs, ys, view, boxes[:, :3], boxes[:, 3:5], np.full(len(boxes), HURDLE_COLOUR))
        self._fill(img, xs, ys, view, poses[_ORDER], _HALF, _COLOUR)
        return img

    def _fill(self, img: np.ndarray, xs: np.ndarray, ys: np.ndarray, view: View, p: np.ndarray,
              half: np.ndarray, colour: np.ndarray) -> None:
        """Paints the boxes ``p`` (k, 3: x, y, angle) of half-sizes ``half`` (k, 2) in order into ``img``."""
        sx, sy = self.w / view.width, self.h / view.height
        cos, sin = np.cos(p[:, 2]), np.sin(p[:, 2])
        # Each box is tested only within its own axis-aligned bounding box, in draw order: a later box paints
        # over an earlier one, so where boxes overlap the last drawn wins (the game's depth order).
        ext_x = np.abs(half[:, 0] * cos) + np.abs(half[:, 1] * sin)
        ext_y = np.abs(half[:, 0] * sin) + np.abs(half[:, 1] * cos)
        c0s = np.maximum(0, np.floor((p[:, 0] - ext_x - view.left) * sx).astype(np.int64))
        c1s = np.minimum(self.w, np.ceil((p[:, 0] + ext_x - view.left) * sx).astype(np.int64) + 1)
        r0s = np.maximum(0, np.floor((p[:, 1] - ext_y - view.top) * sy).astype(np.int64))
        r1s = np.minimum(self.h, np.ceil((p[:, 1] + ext_y - view.top) * sy).astype(np.int64) + 1)
        for k in range(len(p)):
            c0, c1, r0, r1 = c0s[k], c1s[k], r0s[k], r1s[k]
            if c0 >= c1 or r0 >= r1:
                continue
            dx = xs[None, c0:c1] - p[k, 0]  # (1, w')
            dy = ys[r0:r1, None] - p[k, 1]  # (h', 1)
            u = dx * cos[k] + dy * sin[k]  # box-local coordinates of every pixel centre
            v = dy * cos[k] - dx * sin[k]
            inside = (np.abs(u) <= half[k, 0]) & (np.abs(v) <= half[k, 1])
            img[r0:r1, c0:c1][inside] = colour[k]

    def _background(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Sky with a faint line every metre and a stronger one every 10 m, the finish line, and the track with
        its metre marks (the marks let a frame show how fast the runner moves)."""
        half_px = 0.5 * (xs[-1] - xs[0]) / max(self.w - 1, 1)
        nearest = np.round(xs / UNITS_PER_METRE)
        crossed = np.abs(xs - nearest * UNITS_PER_METRE) <= max(half_px, 0.06)
        col = np.zeros(self.w, dtype=np.uint8)
        col[crossed] = 1
        col[crossed & (nearest.astype(np.int64) % 10 == 0)] = 2
        col[np.abs(xs - FINISH_X) <= max(half_px, 0.3)] = 3
        img = np.broadcast_to(col, (self.h, self.w)).copy()
        below = ys >= TRACK_Y
        img[below, :] = 4
        track_col = np.where(col > 0, 5, 4).astype(np.uint8)
        mark_rows = below & (ys < TRACK_Y + 1.2)
        img[mark_rows, :] = track_col
        return img

    def rgb(self, poses: np.ndarray, view: View, boxes: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 3) uint8."""
        return PALETTE_RGB[self.indices(poses, view, boxes)]

    def grey(self, poses: np.ndarray, view: View, boxes: np.ndarray | None = None) -> np.ndarray:
        """(H, W) uint8."""
        return PALETTE_GREY[self.indices(poses, view, boxes)]
