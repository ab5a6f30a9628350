"""Darwin's kinematic model: the DARwIn-OP URDF of robot_assets/ loaded into pinocchio once.

The URDF is the one source of truth for joint origins, axes, position limits, MX-28 velocity limits,
the head tilt offset and the camera and hand-tip frames; everything here is read from it. Positions are
in the torso frame (x forward, y to Darwin's left, z up, metres); angles are servo angles (radians).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

import robot_assets

URDF_PATH = robot_assets.path("darwin.urdf")

ARMS = ("right", "left")
ARM_JOINTS = {
    "right": ("r_sho_pitch", "r_sho_roll", "r_el"),
    "left": ("l_sho_pitch", "l_sho_roll", "l_el"),
}
HAND_TIP_FRAME = {"right": "r_hand_tip", "left": "l_hand_tip"}
HEAD_JOINTS = ("head_pan", "head_tilt")
CAMERA_FRAME = "camera"

# Seated at the table: thighs horizontal, shins vertical, feet flat (soles 0.2487 below the torso origin);
# arms relaxed, upper arms hanging close to the body, hands forward beside the thighs (right hand tip
# near (0.115, -0.097, -0.093), clear of the tablet); the head looking at the tablet's screen.
SITTING_POSE: dict[str, float] = {
    "head_pan": -0.78, "head_tilt": 0.15,
    "r_sho_pitch": -0.40, "r_sho_roll": -0.50, "r_el": 0.37,
    "l_sho_pitch": 0.40, "l_sho_roll": 0.50, "l_el": -0.37,
    "r_hip_yaw": 0.0, "r_hip_roll": 0.0, "r_hip_pitch": -1.571, "r_knee": 1.571,
    "r_ank_pitch": 0.0, "r_ank_roll": 0.0,
    "l_hip_yaw": 0.0, "l_hip_roll": 0.0, "l_hip_pitch": 1.571, "l_knee": -1.571,
    "l_ank_pitch": 0.0, "l_ank_roll": 0.0,
}


def check_arm(arm: str) -> str:
    if arm not in ARMS:
        raise ValueError(f"arm must be one of {', '.join(ARMS)}, got {arm!r}")
    return arm


def mirror_joint(name: str) -> str:
    """The paired joint on the other side (head joints pair with themselves)."""
    if name.startswith("r_"):
        return "l_" + name[2:]
    if name.startswith("l_"):
        return "r_" + name[2:]
    return name


@functools.lru_cache(maxsize=None)
def _urdf_joint_order(path: Path) -> tuple[str, ...]:
    """Actuated joints in the order they appear in the URDF file (the order yourdfpy and viser use)."""
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    data = Path(path).read_bytes()
    if len(data) > 2_000_000:
        raise ValueError(f"{path}: URDF larger than 2 MB")
    root = etree.fromstring(data, parser)
    return tuple(j.get("name") for j in root.iter("joint") if j.get("type") not in ("fixed", None))


@functools.lru_cache(maxsize=None)
def _load(path: Path) -> pin.Model:
    return pin.buildModelFromUrdf(str(path))


@dataclass(frozen=True)
class ArmChain:
    """One arm as its own 3-joint pinocchio model (the rest of the body locked), for fast IK and FK."""
    arm: str
    model: pin.Model
    tip_frame: int
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray


class DarwinModel:
    """The whole robot. Cheap to construct: the URDF is parsed once per process; each instance owns
    its pinocchio Data, so use one instance per thread."""

    def __init__(self, urdf_path: Path = URDF_PATH):
        self.urdf_path = Path(urdf_path)
        self.model = _load(self.urdf_path)
        self.data = self.model.createData()
        self.joint_names: tuple[str, ...] = _urdf_joint_order(self.urdf_path)
        m = self.model
        self._qidx = {n: m.idx_qs[m.getJointId(n)] for n in self.joint_names}
        self.lower = {n: float(m.lowerPositionLimit[i]) for n, i in self._qidx.items()}
        self.upper = {n: float(m.upperPositionLimit[i]) for n, i in self._qidx.items()}
        self.velocity = {n: float(m.velocityLimit[m.idx_vs[m.getJointId(n)]]) for n in self.joint_names}
        self.arms = {arm: _arm_chain(self.urdf_path, arm) for arm in ARMS}
        self._arm_data = {arm: chain.model.createData() for arm, chain in self.arms.items()}

    # ---- configurations
    def q_vector(self, joints: dict[str, float] | None = None) -> np.ndarray:
        """A pinocchio configuration; joints not given are taken from the sitting pose."""
        q = pin.neutral(self.model)
        for name, value in {**SITTING_POSE, **(joints or {})}.items():
            if name not in self._qidx:
                raise KeyError(f"unknown joint {name!r}")
            q[self._qidx[name]] = value
        return q

    def limit_violations(self, joints: dict[str, float], tol: float = 1e-9) -> list[str]:
        """Names (with values) of joints outside their real-robot limits."""
        return [f"{n}={v:.4f} not in [{self.lower[n]:.3f}, {self.upper[n]:.3f}]"
                for n, v in joints.items() if not self.lower[n] - tol <= v <= self.upper[n] + tol]

    # ---- kinematics
    def fk(self, arm: str, q3) -> np.ndarray:
        """Hand-tip position (torso frame) for the arm's three joint angles (shoulder pitch, roll, elbow)."""
        chain = self.arms[check_arm(arm)]
        data = self._arm_data[arm]
        q = np.asarray(q3, dtype=float).reshape(3)
        pin.forwardKinematics(chain.model, data, q)
        return pin.updateFramePlacement(chain.model, data, chain.tip_frame).translation.copy()

    def arm_jacobian(self, arm: str, q3) -> tuple[np.ndarray, np.ndarray]:
        """(hand-tip position, 3x3 positional Jacobian in the torso frame)."""
        chain = self.arms[arm]
        data = self._arm_data[arm]
        q = np.asarray(q3, dtype=float)
        J = pin.computeFrameJacobian(chain.model, data, q, chain.tip_frame, pin.LOCAL_WORLD_ALIGNED)
        return data.oMf[chain.tip_frame].translation.copy(), J[:3, :]

    def frame_pose(self, frame: str, joints: dict[str, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(rotation 3x3, position) of any URDF frame in the torso frame for a (partial) joint dict."""
        fid = self.model.getFrameId(frame)
        if fid >= self.model.nframes:
            raise KeyError(f"unknown frame {frame!r}")
        pin.forwardKinematics(self.model, self.data, self.q_vector(joints))
        M = pin.updateFramePlacement(self.model, self.data, fid)
        return M.rotation.copy(), M.translation.copy()

    # ---- head geometry, read from the URDF once
    @functools.cached_property
    def head_geometry(self) -> "HeadGeometry":
        m = self.model
        tilt_id = m.getJointId("head_tilt")
        tilt_place = m.jointPlacements[tilt_id]
        pan_place = m.jointPlacements[m.getJointId("head_pan")]
        camera = m.frames[m.getFrameId(CAMERA_FRAME)].placement
        # the tilt joint's fixed pitch: how far the camera axis points down at head_tilt = 0
        delta = float(np.arctan2(-tilt_place.rotation[2, 0], tilt_place.rotation[0, 0]))
        return HeadGeometry(tilt_axis_height=float(pan_place.translation[2] + tilt_place.translation[2]),
                            camera_forward=float(camera.translation[0]),
                            camera_up=float(camera.translation[2]), tilt_offset=delta)


@dataclass(frozen=True)
class HeadGeometry:
    """The numbers gaze needs: tilt-axis height above the shoulder axis, camera offset in the head
    frame (forward along the optical axis, up across it) and the tilt offset delta."""
    tilt_axis_height: float
    camera_forward: float
    camera_up: float
    tilt_offset: float


@functools.lru_cache(maxsize=None)
def _arm_chain(path: Path, arm: str) -> ArmChain:
    full = _load(path)
    keep = {full.getJointId(n) for n in ARM_JOINTS[arm]}
    lock = [j for j in range(1, full.njoints) if j not in keep]
    q_ref = pin.neutral(full)
    reduced = pin.buildReducedModel(full, lock, q_ref)
    names = [reduced.names[j] for j in range(1, reduced.njoints)]
    if tuple(names) != ARM_JOINTS[arm]:
        raise ValueError(f"{path}: {arm} arm joints are {names}, expected {ARM_JOINTS[arm]}")
    return ArmChain(arm=arm, model=reduced, tip_frame=reduced.getFrameId(HAND_TIP_FRAME[arm]),
                    lower=reduced.lowerPositionLimit.copy(), upper=reduced.upperPositionLimit.copy(),
                    velocity=reduced.velocityLimit.copy())
