"""The tablet screen: pixel <-> world mapping from a level's Camera, and the drag gesture <-> launch.

The tablet shows the whole level at once (no pan or zoom): the visible world width is the camera's
`minWidth`..`maxWidth` range fitted around the camera x so that the slingshot and every object are on
screen (Science Birds' `AdaptCameraWidthToLevel`), grown further only if the level does not fit. The
ground is pinned near the bottom edge, and there is room left of and below the bird for a full pull.

The pull is measured in screen pixels: a drag that ends `DRAG_RADIUS_PX` or more from the bird gives
full power, whatever the zoom, so a teacher's finger and the robot's have the same precision on every
level. Angle and power then mean exactly what they mean to the game (`web_tablet.launch.launch_state`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from web_tablet import catalog
from web_tablet.game import queue_position
from web_tablet.level import Level

SCREEN_W, SCREEN_H = 1024, 768
TOUCH_RADIUS_PX = 64.0       # a touch this close to the bird picks it up (generous, for small fingers)
DRAG_RADIUS_PX = 110.0       # pull length of a full-power shot
MIN_POWER = 0.05             # shorter pulls put the bird back (an accidental tap is not a shot)
GROUND_BAND = 1.2            # world units of ground visible below the ground line
MARGIN_PX = 24.0


def px_to_uv(px) -> tuple[float, float]:
    """Normalised screen coordinates (u right, v down, both in [0, 1] on the screen) of a pixel."""
    return float(px[0]) / SCREEN_W, float(px[1]) / SCREEN_H


def uv_to_px(uv) -> tuple[float, float]:
    """The pixel at normalised screen coordinates (u, v); the inverse of `px_to_uv`."""
    return float(uv[0]) * SCREEN_W, float(uv[1]) * SCREEN_H


class Refusal(str):
    """Why a drag is not a launch (`not-near-bird`, `too-short`, `backward`)."""


@dataclass(frozen=True)
class Screen:
    left: float          # world x at pixel x = 0
    top: float           # world y at pixel y = 0
    scale: float         # pixels per world unit
    anchor: tuple[float, float]

    @staticmethod
    def points_shown(level: Level) -> tuple[list[float], list[float]]:
        """The x values (the bird, the last waiting bird, every object's left and right) and the y values
        (the bird, every object's top) the view must show."""
        anchor = level.slingshot.anchor
        last_bird = queue_position((level.slingshot.x, level.slingshot.y), len(level.birds), 0.3)[0] - 0.3
        xs = [anchor[0], last_bird] + [o.x + s * o.extent()[0] for o in level.objects() for s in (-1, 1)]
        ys = [anchor[1]] + [o.y + o.extent()[1] for o in level.objects()]
        return xs, ys

    @classmethod
    def from_level(cls, level: Level) -> "Screen":
        cam = level.camera
        anchor = level.slingshot.anchor
        xs, ys = cls.points_shown(level)
        reach = max(abs(x - cam.x) for x in xs) + 1.0
        width = min(max(2 * reach, cam.min_width), cam.max_width)
        for _ in range(60):
            scale = SCREEN_W / width
            pull = (DRAG_RADIUS_PX + MARGIN_PX) / scale
            bottom = min(catalog.GROUND_Y - GROUND_BAND, anchor[1] - pull)
            top = bottom + SCREEN_H / scale
            left = cam.x - width / 2
            left = min(left, anchor[0] - pull)
            right = left + width
            if left <= min(xs) - 0.5 and right >= max(xs) + 0.5 and top >= max(ys) + 0.5:
                break
            width *= 1.05
        return cls(left=left, top=top, scale=scale, anchor=anchor)

    @property
    def world_width(self) -> float:
        return SCREEN_W / self.scale

    # --- one conversion each way ---------------------------------------------------------------

    def world_to_px(self, xy):
        """World units -> screen pixels (origin top left, y down). Accepts (x, y) or an (N, 2) array."""
        a = np.asarray(xy, dtype=float)
        px = np.stack([(a[..., 0] - self.left) * self.scale, (self.top - a[..., 1]) * self.scale], axis=-1)
        return (float(px[0]), float(px[1])) if a.ndim == 1 else px

    def px_to_world(self, px):
        """Screen pixels -> world units. Accepts (x, y) or an (N, 2) array."""
        a = np.asarray(px, dtype=float)
        w = np.stack([a[..., 0] / self.scale + self.left, self.top - a[..., 1] / self.scale], axis=-1)
        return (float(w[0]), float(w[1])) if a.ndim == 1 else w

    # --- the gesture ---------------------------------------------------------------------------

    def bird_px(self) -> tuple[float, float]:
        """Where the ready bird is on screen (the launch anchor)."""
        return self.world_to_px(self.anchor)

    def launch_for_drag(self, start_px, end_px) -> tuple[float, float] | Refusal:
        """The launch (angle degrees, power) a drag from `start_px` to `end_px` gives, or why none.
        The drag must start near the bird; the bird follows the finger, so the pull is end - anchor."""
        bx, by = self.bird_px()
        sx, sy = float(start_px[0]), float(start_px[1])
        ex, ey = float(end_px[0]), float(end_px[1])
        if not all(math.isfinite(v) for v in (sx, sy, ex, ey)):
            return Refusal("not-near-bird")
        if math.hypot(sx - bx, sy - by) > TOUCH_RADIUS_PX:
            return Refusal("not-near-bird")
        dx, dy = ex - bx, -(ey - by)            # pull in a y-up frame
        length = math.hypot(dx, dy)
        power = min(length / DRAG_RADIUS_PX, 1.0)
        if power < MIN_POWER:
            return Refusal("too-short")
        angle = math.degrees(math.atan2(-dy, -dx))   # the bird flies opposite to the pull
        if not -90.0 < angle <= 90.0:
            return Refusal("backward")
        return angle, power

    def drag_for_launch(self, angle_deg: float, power: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """The drag (start, end pixels) that `launch_for_drag` reads as this launch."""
        bx, by = self.bird_px()
        a = math.radians(angle_deg)
        pull = power * DRAG_RADIUS_PX
        return (bx, by), (bx - pull * math.cos(a), by + pull * math.sin(a))
