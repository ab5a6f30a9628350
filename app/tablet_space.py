"""Where the tablet's pixels are in the 3D scene: the joins between web_tablet's screen pixels
(1024 x 768, origin top left), robot.tablet's normalised (u, v) and the tablet frame, and the
re-projection of a browser's drag onto the screen plane.

The tablet frame (robot.tablet.TabletPose): origin at the screen centre, x along u, y along v (down the
screen), z into the screen. Everything the game draws lives in that frame, so a point `h` metres above
the screen has local z = -h.
"""
from __future__ import annotations

import math

import numpy as np

from robot.tablet import TabletPose
from web_tablet.screen import SCREEN_H, SCREEN_W, px_to_uv, uv_to_px  # noqa: F401 (re-exported joins)


def px_to_local(pose: TabletPose, px, height: float = 0.0) -> np.ndarray:
    """Tablet-frame point of a screen pixel, `height` metres above the screen."""
    u, v = px_to_uv(px)
    w, h = pose.screen_size
    return np.array([(u - 0.5) * w, (v - 0.5) * h, -height])


def local_to_px(pose: TabletPose, local) -> tuple[float, float]:
    w, h = pose.screen_size
    return uv_to_px((float(local[0]) / w + 0.5, float(local[1]) / h + 0.5))


def metres_per_px(pose: TabletPose) -> float:
    return pose.screen_size[0] / SCREEN_W


def world_to_px(pose: TabletPose, xyz) -> tuple[float, float]:
    u, v, _ = pose.world_to_uv(xyz)
    return uv_to_px((u, v))


def px_to_world(pose: TabletPose, px, height: float = 0.0) -> np.ndarray:
    u, v = px_to_uv(px)
    return pose.uv_to_world(u, v, height)


def ray_to_px(pose: TabletPose, camera_position, through) -> tuple[float, float] | None:
    """The screen pixel where the ray from the camera through `through` meets the screen plane (None if
    the ray runs parallel to it or points away). A drag's `end_position` lies on the pointer ray but on a
    camera-parallel plane; this puts it back on the tablet."""
    c = np.asarray(camera_position, dtype=float)
    d = np.asarray(through, dtype=float) - c
    n = pose.normal
    denom = float(d @ n)
    if abs(denom) < 1e-12:
        return None
    t = float((pose.center - c) @ n) / denom
    if t <= 0:
        return None
    return world_to_px(pose, c + t * d)


def camera_square_onto(pose: TabletPose, fov: float, aspect: float = 4 / 3,
                       visible: float = 1.0, visible_top: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A camera square onto the screen, far enough that the whole screen is in view: position,
    look-at, up. `fov` is the vertical field of view, `aspect` width / height, `visible` the share
    of the view's width left of the control panel (a landscape view) and `visible_top` the share of
    its height above it (an upright phone's, where the panel is at the bottom): the camera slides
    along the screen so that the screen sits there, not under the panel."""
    w, h = pose.screen_size
    tan_v = math.tan(fov / 2)
    tan_h = aspect * tan_v
    distance = 0.5 * max(h / (tan_v * visible_top), w / (tan_h * visible)) * 1.05
    right = pose.rotation[:, 0]  # screen u: the view's right when square onto it
    down = pose.rotation[:, 1]   # screen v: the view's down
    look_at = (pose.center + (1.0 - visible) * distance * tan_h * right
               + (1.0 - visible_top) * distance * tan_v * down)
    up = -down  # screen top
    return look_at + distance * pose.normal, look_at, up
