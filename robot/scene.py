"""The room Darwin sits in: floor, chair, table, the tablet on its stand and the teacher's face, read from
`robot_assets/scene.json`. World frame: metres, z up, floor at z = 0, Darwin facing +x.

Darwin's torso frame sits at `robot_position` with `robot_yaw_deg` about z; its height is not data but
follows from the sitting pose (soles flat on the floor).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import robot_assets
from robot.datafile import load_json
from robot.model import SITTING_POSE, DarwinModel
from robot.tablet import TabletPose, rot_z, rotation_to_wxyz

SCENE_PATH = robot_assets.path("scene.json")
MAX_SCENE_BYTES = 100_000


class SceneError(ValueError):
    """A scene file that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class SceneBox:
    """A box to draw: centre and orientation (w, x, y, z) in the world, full size, colour (r, g, b)."""
    name: str
    center: np.ndarray
    wxyz: np.ndarray
    size: tuple[float, float, float]
    color: tuple[float, float, float]


@dataclass(frozen=True)
class Scene:
    tablet: TabletPose
    tablet_body_size: tuple[float, float, float]   # along u, along v, thickness
    robot_position: np.ndarray                      # torso origin, world
    robot_yaw_deg: float
    table_center_xy: tuple[float, float]
    table_size: tuple[float, float, float]          # x depth, y width, top thickness
    table_top_z: float
    chair_center_xy: tuple[float, float]
    chair_seat_size: tuple[float, float, float]     # x, y, seat thickness
    chair_seat_top_z: float
    chair_back_height: float
    teacher_face: np.ndarray                        # world point Darwin looks at for eye contact
    source: str = "<scene>"

    @classmethod
    def load(cls, path: Path | str | None = None) -> "Scene":
        return _load_scene(Path(path) if path else SCENE_PATH)

    # ---- Darwin's torso frame <-> world
    @property
    def robot_rotation(self) -> np.ndarray:
        return rot_z(np.radians(self.robot_yaw_deg))

    @property
    def robot_wxyz(self) -> np.ndarray:
        return rotation_to_wxyz(self.robot_rotation)

    def torso_to_world(self, xyz) -> np.ndarray:
        return self.robot_rotation @ np.asarray(xyz, dtype=float) + self.robot_position

    def world_to_torso(self, xyz) -> np.ndarray:
        return self.robot_rotation.T @ (np.asarray(xyz, dtype=float) - self.robot_position)

    def uv_to_torso(self, u: float, v: float, height: float = 0.0) -> np.ndarray:
        """A screen point (lifted `height` along the normal) in Darwin's torso frame."""
        return self.world_to_torso(self.tablet.uv_to_world(u, v, height))

    def normal_in_torso(self) -> np.ndarray:
        return self.robot_rotation.T @ self.tablet.normal

    # ---- what to draw
    def boxes(self) -> list[SceneBox]:
        """Table, chair and tablet (body and stand) as boxes; the screen image itself is the app's."""
        ident = np.array([1.0, 0.0, 0.0, 0.0])
        wood, metal, dark = (0.72, 0.55, 0.38), (0.45, 0.46, 0.5), (0.12, 0.12, 0.14)
        out = []
        tx, ty = self.table_center_xy
        dx, dy, th = self.table_size
        out.append(SceneBox("table_top", np.array([tx, ty, self.table_top_z - th / 2]), ident, (dx, dy, th), wood))
        leg_h = self.table_top_z - th
        for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            c = np.array([tx + sx * (dx / 2 - 0.02), ty + sy * (dy / 2 - 0.02), leg_h / 2])
            out.append(SceneBox(f"table_leg{i}", c, ident, (0.025, 0.025, leg_h), wood))
        cx, cy = self.chair_center_xy
        sx_, sy_, st = self.chair_seat_size
        top = self.chair_seat_top_z
        out.append(SceneBox("chair_seat", np.array([cx, cy, top - st / 2]), ident, (sx_, sy_, st), metal))
        for i, (ux, uy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            c = np.array([cx + ux * (sx_ / 2 - 0.01), cy + uy * (sy_ / 2 - 0.01), (top - st) / 2])
            out.append(SceneBox(f"chair_leg{i}", c, ident, (0.015, 0.015, top - st), metal))
        back = np.array([cx - sx_ / 2 + 0.006, cy, top + self.chair_back_height / 2])
        out.append(SceneBox("chair_back", back, ident, (0.012, sy_, self.chair_back_height), metal))
        out += self._tablet_boxes(dark)
        return out

    def _tablet_boxes(self, dark) -> list[SceneBox]:
        tab = self.tablet
        R = tab.rotation
        bw, bh, bt = self.tablet_body_size
        # the body lies just behind the screen glass (tablet z points into the screen)
        body_c = tab.center + R[:, 2] * (bt / 2)
        out = [SceneBox("tablet_body", body_c, tab.wxyz, (bw, bh, bt), dark)]
        # stand: a ledge under the bottom edge and a strut from the table to the back of the tablet
        ledge_c = tab.uv_to_world(0.5, 0.5 + (bh / 2) / tab.screen_size[1]) + R[:, 1] * 0.006 + R[:, 2] * bt / 2
        out.append(SceneBox("stand_ledge", ledge_c, tab.wxyz, (bw * 0.6, 0.012, bt + 0.01), (0.3, 0.3, 0.32)))
        back = tab.center + R[:, 2] * (bt + 0.004)
        h = back[2] - self.table_top_z
        if h > 0:
            strut_c = np.array([back[0], back[1], self.table_top_z + h / 2])
            out.append(SceneBox("stand_strut", strut_c, np.array([1.0, 0, 0, 0]), (0.008, bw * 0.4, h), (0.3, 0.3, 0.32)))
        return out


@functools.lru_cache(maxsize=None)
def sitting_torso_height() -> float:
    """Height of the torso origin above the floor when Darwin sits with his soles flat on it."""
    model = DarwinModel()
    return -min(model.frame_pose(f, SITTING_POSE)[1][2] for f in ("r_sole", "l_sole"))


def _field(doc: dict, dotted: str, source: str, n: int | None = None):
    value = doc
    for key in dotted.split("."):
        if not isinstance(value, dict) or key not in value:
            raise SceneError(f"{source}: missing field {dotted}")
        value = value[key]
    try:
        if n is None:
            out = float(value)
            ok = np.isfinite(out)
        else:
            out = tuple(float(x) for x in value)
            ok = len(out) == n and all(np.isfinite(out))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        want = "a number" if n is None else f"a list of {n} numbers"
        raise SceneError(f"{source}: field {dotted} must be {want}, got {value!r}")
    return out


def _load_scene(path: Path) -> Scene:
    source = str(path)
    doc = load_json(path, MAX_SCENE_BYTES, SceneError)
    if not isinstance(doc, dict):
        raise SceneError(f"{source}: the top level must be an object")
    f = functools.partial(_field, doc, source=source)
    try:
        tablet = TabletPose(center=np.array(f("tablet.screen_center", n=3)), tilt_deg=f("tablet.tilt_deg"),
                            yaw_deg=f("tablet.yaw_deg"), screen_size=f("tablet.screen_size", n=2))
    except ValueError as e:
        if isinstance(e, SceneError):
            raise
        raise SceneError(f"{source}: tablet: {e}") from None
    x, y = f("robot.torso_xy", n=2)
    scene = Scene(
        tablet=tablet, tablet_body_size=f("tablet.body_size", n=3),
        robot_position=np.array([x, y, sitting_torso_height()]), robot_yaw_deg=f("robot.yaw_deg"),
        table_center_xy=f("table.center_xy", n=2), table_size=f("table.size", n=3), table_top_z=f("table.top_z"),
        chair_center_xy=f("chair.center_xy", n=2), chair_seat_size=f("chair.seat_size", n=3),
        chair_seat_top_z=f("chair.seat_top_z"), chair_back_height=f("chair.back_height"),
        teacher_face=np.array(f("teacher_face", n=3)), source=source)
    bw, bh, _ = scene.tablet_body_size
    sw, sh = tablet.screen_size
    if bw < sw or bh < sh:
        raise SceneError(f"{source}: field tablet.body_size {scene.tablet_body_size} is smaller than the screen")
    return scene


@functools.lru_cache(maxsize=None)
def default_scene() -> Scene:
    return Scene.load()
