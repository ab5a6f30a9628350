"""Darwin's URDF in the viser scene, posed cheaply while he moves.

viser's `ViserUrdf.update_cfg` recomputes every joint's transform through yourdfpy's trimesh scene graph
and sets the pose of every joint frame, moved or not (viser then compares each with the value it holds):
25 frames, about 11 ms of CPU a frame while Darwin reaches for the tablet. Here a joint frame's pose is
its joint's fixed origin followed by the joint's motion (a turn about its axis, or a slide along it),
from the joint alone, and only what moved is set: a turning joint's orientation, a sliding joint's
position (about 1 ms). The first pose sets every frame. Relies on ViserUrdf's list of joint frames, in
the order of the URDF's joint map (viser 1.1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser.transforms as tf
from viser.extras import ViserUrdf

MOVED = 1e-9   # rad (or m): a joint this close to the value its frame was last posed at has not moved


@dataclass
class _Frame:
    joint: object           # yourdfpy.Joint
    handle: object          # its child link's frame in the scene
    origin_wxyz: np.ndarray
    origin_xyz: np.ndarray
    axis: np.ndarray
    sent: float | None = None

    def pose(self, value: float) -> tuple[np.ndarray, np.ndarray]:
        """(wxyz, xyz) of the child link in the parent's frame with the joint at `value`."""
        if self.joint.type == "prismatic":
            return self.origin_wxyz, self.origin_xyz + tf.SO3(self.origin_wxyz).apply(self.axis * value)
        if self.joint.type == "fixed":
            return self.origin_wxyz, self.origin_xyz
        half = 0.5 * value
        turn = np.concatenate([[math.cos(half)], self.axis * math.sin(half)])
        return (tf.SO3(self.origin_wxyz) @ tf.SO3(turn)).wxyz, self.origin_xyz


class DarwinUrdf(ViserUrdf):
    def __init__(self, target, urdf, **kwargs):
        super().__init__(target, urdf, **kwargs)
        joints = list(self._urdf.joint_map.values())
        joints = joints * (len(self._joint_frames) // max(len(joints), 1))   # visual, then collision frames
        self._frames = [_frame(joint, handle) for joint, handle in zip(joints, self._joint_frames)]

    def update_cfg(self, configuration) -> None:
        """Pose the frames whose joint moved (`configuration`: the actuated joints, in order)."""
        q = dict(zip(self._urdf.actuated_joint_names, map(float, configuration)))
        for f in self._frames:
            value = joint_value(f.joint, q)
            first = f.sent is None
            if not first and abs(value - f.sent) < MOVED:
                continue
            f.sent = value
            wxyz, xyz = f.pose(value)
            if first or f.joint.type != "prismatic":
                f.handle.wxyz = wxyz
            if first or f.joint.type == "prismatic":
                f.handle.position = xyz * self._scale


def _frame(joint, handle) -> _Frame:
    origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, float)
    axis = np.asarray((1.0, 0.0, 0.0) if joint.axis is None else joint.axis, float)
    return _Frame(joint, handle, tf.SO3.from_matrix(origin[:3, :3]).wxyz, origin[:3, 3].copy(),
                  axis / np.linalg.norm(axis))


def joint_value(joint, q: dict) -> float:
    """A joint's position: its own, a mimic joint's from the joint it follows, 0 for a fixed joint."""
    if joint.mimic is not None:
        return joint.mimic.multiplier * q.get(joint.mimic.joint, 0.0) + joint.mimic.offset
    return q.get(joint.name, 0.0)
