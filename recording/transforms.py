"""Darwin's pose for Foxglove: joint states as `foxglove.JointStates`, link transforms as
`foxglove.FrameTransforms` computed with the robot's own kinematics (`robot.model.DarwinModel`), and
the URDF as `foxglove.RobotDescription`.

The transform tree is the URDF's: `world -> torso` (where Darwin sits in the scene), then one
`parent link -> child link` transform per URDF joint, fixed joints included, so Foxglove's URDF layer
(control mode "transforms") and the `/tf`-only 3D view agree. `RobotStream` decides when to publish:
every change at up to 30 Hz while Darwin moves, once a second when he is still.
"""
from __future__ import annotations

import base64

import numpy as np
import pinocchio as pin

from robot.model import DarwinModel

WORLD_FRAME = "world"
MOVING_RATE_HZ = 30.0
IDLE_RATE_HZ = 1.0
_DECIMALS = 6  # micrometres and micro-radians: finer than the servos, and zstd compresses it better


def stamp(t_ns: int) -> dict:
    """Foxglove's time from nanoseconds since the epoch."""
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


def robot_model(urdf: bytes, t_ns: int) -> dict:
    """`/robot/model`: the URDF's primitive geometry as a `foxglove.SceneUpdate`, one entity per link,
    locked to the link's frame, so Foxglove's 3D panel shows Darwin from the recording alone."""
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    if len(urdf) > MAX_URDF_BYTES:
        raise ValueError(f"URDF of {len(urdf)} bytes is over the {MAX_URDF_BYTES}-byte limit")
    root = etree.fromstring(urdf, parser)
    colours = {m.get("name"): m.find("color").get("rgba") for m in root.findall("material")
               if m.find("color") is not None}
    entities = []
    for link in root.findall("link"):
        shapes = {"cubes": [], "spheres": [], "cylinders": []}
        for visual in link.findall("visual"):
            _add_visual(visual, colours, shapes)
        if any(shapes.values()):
            entities.append({"timestamp": stamp(t_ns), "frame_id": link.get("name"), "id": link.get("name"),
                             "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": True, "metadata": [],
                             "arrows": [], "lines": [], "triangles": [], "texts": [], "models": [], **shapes})
    return {"deletions": [], "entities": entities}


MAX_URDF_BYTES = 2_000_000
SCREEN_COLOUR = {"r": 0.55, "g": 0.78, "b": 0.95, "a": 1.0}
SCREEN_THICKNESS_M = 0.001


def room_model(room, t_ns: int) -> dict:
    """`/scene/room`: the room's boxes (table, chair, tablet) and the tablet's screen, in `world`."""
    def cube(center, wxyz, size, color):
        w, x, y, z = (float(v) for v in wxyz)
        return {"pose": {"position": dict(zip("xyz", map(float, center))),
                         "orientation": {"x": x, "y": y, "z": z, "w": w}},
                "size": dict(zip("xyz", map(float, size))), "color": color}

    cubes = [cube(b.center, b.wxyz, b.size, {**dict(zip("rgb", b.color)), "a": 1.0}) for b in room.boxes()]
    t = room.tablet
    screen_centre = t.center + t.normal * SCREEN_THICKNESS_M  # just above the tablet body
    cubes.append(cube(screen_centre, t.wxyz, (*t.screen_size, SCREEN_THICKNESS_M), SCREEN_COLOUR))
    return {"deletions": [], "entities": [{
        "timestamp": stamp(t_ns), "frame_id": WORLD_FRAME, "id": "room", "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": True, "metadata": [], "arrows": [], "lines": [], "triangles": [], "texts": [],
        "models": [], "cubes": cubes, "spheres": [], "cylinders": []}]}


def _numbers(text: str | None, n: int, default: float = 0.0) -> list[float]:
    values = [float(v) for v in (text or "").split()]
    return values if len(values) == n else [default] * n


def _add_visual(visual, colours: dict, shapes: dict) -> None:
    origin = visual.find("origin")
    xyz = _numbers(origin.get("xyz") if origin is not None else None, 3)
    rpy = _numbers(origin.get("rpy") if origin is not None else None, 3)
    qx, qy, qz, qw = (float(v) for v in pin.Quaternion(pin.rpy.rpyToMatrix(*rpy)).coeffs())
    pose = {"position": dict(zip("xyz", xyz)), "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}
    material = visual.find("material")
    rgba = None
    if material is not None:
        colour = material.find("color")
        rgba = colour.get("rgba") if colour is not None else colours.get(material.get("name"))
    color = dict(zip("rgba", _numbers(rgba, 4, 0.8)))
    geometry = visual.find("geometry")
    box, sphere, cylinder = (geometry.find(tag) if geometry is not None else None
                             for tag in ("box", "sphere", "cylinder"))
    if box is not None:
        size = _numbers(box.get("size"), 3)
        shapes["cubes"].append({"pose": pose, "size": dict(zip("xyz", size)), "color": color})
    elif sphere is not None:
        d = 2 * float(sphere.get("radius", 0))
        shapes["spheres"].append({"pose": pose, "size": {"x": d, "y": d, "z": d}, "color": color})
    elif cylinder is not None:  # URDF and Foxglove cylinders both run along z
        d = 2 * float(cylinder.get("radius", 0))
        shapes["cylinders"].append({"pose": pose, "size": {"x": d, "y": d, "z": float(cylinder.get("length", 0))},
                                    "bottom_scale": 1.0, "top_scale": 1.0, "color": color})


def robot_description(urdf: bytes) -> dict:
    """The `/robot_description` payload: the URDF embedded (its geometry is primitives, no meshes)."""
    return {"url": "", "format": "urdf", "data": base64.b64encode(urdf).decode("ascii")}


class RobotTransforms:
    """Joint dict -> Foxglove messages. One instance per thread (it owns pinocchio data)."""

    def __init__(self, model: DarwinModel | None = None,
                 torso_in_world: tuple[np.ndarray, np.ndarray] = (np.eye(3), np.zeros(3))):
        self.robot = model or DarwinModel()
        m = self.robot.model
        self._data = m.createData()
        self._world = pin.SE3(np.asarray(torso_in_world[0], float), np.asarray(torso_in_world[1], float))
        frames = m.frames
        # URDF links are BODY frames; a link's parent link is the parent of the joint frame above it.
        self.edges: list[tuple[int, int]] = []
        for fid, f in enumerate(frames):
            if f.type != pin.FrameType.BODY:
                continue
            parent = frames[f.parentFrame].parentFrame
            if frames[parent].type == pin.FrameType.BODY:
                self.edges.append((parent, fid))
            else:
                self.root = fid
        self.names = [f.name for f in frames]

    def joint_states(self, joints: dict[str, float], t_ns: int) -> dict:
        return {"timestamp": stamp(t_ns),
                "joints": [{"name": n, "position": round(float(v), _DECIMALS)} for n, v in joints.items()]}

    def frame_transforms(self, joints: dict[str, float], t_ns: int) -> dict:
        m = self.robot.model
        pin.forwardKinematics(m, self._data, self.robot.q_vector(joints))
        pin.updateFramePlacements(m, self._data)
        oMf = self._data.oMf
        ts = stamp(t_ns)
        out = [_transform(ts, WORLD_FRAME, self.names[self.root], self._world * oMf[self.root])]
        for parent, child in self.edges:
            out.append(_transform(ts, self.names[parent], self.names[child], oMf[parent].actInv(oMf[child])))
        return {"transforms": out}


def _transform(ts: dict, parent: str, child: str, M: pin.SE3) -> dict:
    x, y, z = (round(float(v), _DECIMALS) for v in M.translation)
    qx, qy, qz, qw = (round(float(v), _DECIMALS) for v in pin.Quaternion(M.rotation).coeffs())
    return {"timestamp": ts, "parent_frame_id": parent, "child_frame_id": child,
            "translation": {"x": x, "y": y, "z": z}, "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}


class RobotStream:
    """Publishes `/robot/joint_states` and `/tf` to a recorder at the rates above."""

    def __init__(self, recorder, transforms: RobotTransforms | None = None):
        self.recorder = recorder
        self.transforms = transforms or RobotTransforms()
        self._last: dict[str, float] | None = None
        self._last_t = 0

    def update(self, joints: dict[str, float]) -> bool:
        """Offer the current joint positions; True when they were recorded."""
        t = self.recorder.now_ns()
        dt = (t - self._last_t) / 1e9
        if self._last is not None:
            changed = joints.keys() != self._last.keys() or any(
                abs(joints[k] - v) > 1e-6 for k, v in self._last.items())
            if not ((changed and dt >= 1.0 / MOVING_RATE_HZ) or dt >= 1.0 / IDLE_RATE_HZ):
                return False
        self._last, self._last_t = dict(joints), t
        self.recorder.record("/robot/joint_states", self.transforms.joint_states(joints, t), t)
        self.recorder.record("/tf", self.transforms.frame_transforms(joints, t), t)
        return True
