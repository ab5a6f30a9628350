"""Where the tablet's screen is in the scene, and the one mapping between normalised screen coordinates
(u, v) and 3D points on (or above) the screen.

Screen coordinates: u in [0, 1] left to right, v in [0, 1] top to bottom, as the screen is seen by the
person (or robot) in front of it; pixel (x, y) of a W x H screen is (x / W, y / H). The tablet frame has
its origin at the screen centre, x along u, y along v and z into the screen (so a camera-style image
placed in this frame reads correctly from the front); the screen normal points out of the screen.

World frame: metres, z up; Darwin sits facing +x. The pose is one transform: the screen centre and the
tilt of the screen toward Darwin (0 deg lying flat, 90 deg upright facing him), plus an optional yaw.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class TabletPose:
    center: np.ndarray       # screen centre, world frame (m)
    tilt_deg: float          # screen tilt from horizontal toward Darwin
    yaw_deg: float           # rotation about world z (0: the screen's u axis points to Darwin's right, -y)
    screen_size: tuple[float, float]  # active area (width along u, height along v), metres

    def __post_init__(self):
        object.__setattr__(self, "center", np.asarray(self.center, dtype=float).reshape(3))
        if not 0.0 <= self.tilt_deg <= 90.0:
            raise ValueError(f"tablet tilt_deg must be within [0, 90], got {self.tilt_deg}")
        if min(self.screen_size) <= 0:
            raise ValueError(f"tablet screen_size must be positive, got {self.screen_size}")

    @functools.cached_property
    def rotation(self) -> np.ndarray:
        """Columns: the tablet frame's x (u direction), y (v direction), z (into the screen), in world."""
        t = np.radians(self.tilt_deg)
        u_dir = np.array([0.0, -1.0, 0.0])
        v_dir = np.array([-np.cos(t), 0.0, -np.sin(t)])  # down the screen: toward Darwin and downhill
        R = np.column_stack([u_dir, v_dir, np.cross(u_dir, v_dir)])
        return rot_z(np.radians(self.yaw_deg)) @ R

    @property
    def wxyz(self) -> np.ndarray:
        """The tablet frame's orientation as a unit quaternion (w, x, y, z)."""
        return rotation_to_wxyz(self.rotation)

    @property
    def normal(self) -> np.ndarray:
        """Unit normal pointing out of the screen (toward Darwin and up)."""
        return -self.rotation[:, 2]

    def uv_to_world(self, u: float, v: float, height: float = 0.0) -> np.ndarray:
        """The world point at screen coordinates (u, v), lifted `height` metres along the normal."""
        R = self.rotation
        w, h = self.screen_size
        return self.center + (u - 0.5) * w * R[:, 0] + (v - 0.5) * h * R[:, 1] + height * self.normal

    def world_to_uv(self, xyz) -> tuple[float, float, float]:
        """(u, v, height above the screen) of a world point; the inverse of `uv_to_world`."""
        local = self.rotation.T @ (np.asarray(xyz, dtype=float).reshape(3) - self.center)
        w, h = self.screen_size
        return float(local[0] / w + 0.5), float(local[1] / h + 0.5), float(-local[2])


def rotation_to_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, numerically stable)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q) * (1 if q[0] >= 0 else -1)
