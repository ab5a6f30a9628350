"""Darwin's URDF against the DARwIn-OP joint table: names, origins, axes, real limits, frames, looks."""
import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from robot.model import URDF_PATH

# joint: (parent, child, lower, upper) from the real-robot table (ticks converted to radians)
JOINTS = {
    "head_pan": ("torso", "neck", -1.930, 1.690), "head_tilt": ("neck", "head", -0.357, 0.939),
    "r_sho_pitch": ("torso", "r_shoulder", -2.849, 3.140), "r_sho_roll": ("r_shoulder", "r_upper_arm", -0.680, 2.301),
    "r_el": ("r_upper_arm", "r_lower_arm", -1.654, 1.160),
    "l_sho_pitch": ("torso", "l_shoulder", -3.142, 1.606), "l_sho_roll": ("l_shoulder", "l_upper_arm", -2.247, 0.769),
    "l_el": ("l_upper_arm", "l_lower_arm", -1.181, 1.628),
    "r_hip_yaw": ("torso", "r_hip_yaw_link", -2.421, 0.663), "r_hip_roll": ("r_hip_yaw_link", "r_hip_roll_link", -1.009, 1.012),
    "r_hip_pitch": ("r_hip_roll_link", "r_thigh", -1.778, 0.448), "r_knee": ("r_thigh", "r_shin", -0.015, 2.247),
    "r_ank_pitch": ("r_shin", "r_ankle", -1.241, 1.379), "r_ank_roll": ("r_ankle", "r_foot", -0.683, 1.043),
    "l_hip_yaw": ("torso", "l_hip_yaw_link", -0.687, 2.503), "l_hip_roll": ("l_hip_yaw_link", "l_hip_roll_link", -0.994, 0.923),
    "l_hip_pitch": ("l_hip_roll_link", "l_thigh", -0.497, 1.683), "l_knee": ("l_thigh", "l_shin", -2.266, 0.029),
    "l_ank_pitch": ("l_shin", "l_ankle", -1.390, 1.223), "l_ank_roll": ("l_ankle", "l_foot", -1.017, 0.594),
}

# zero pose: a point on each joint axis and the axis direction, torso frame
AXES = {
    "head_pan": ((0, 0, 0.0205), (0, 0, 1)), "head_tilt": ((0, 0, 0.0505), (0, -1, 0)),
    "r_sho_pitch": ((0, -0.0575, 0), (0, -1, 0)), "r_sho_roll": ((0, -0.0820, -0.0160), (-1, 0, 0)),
    "r_el": ((0.0160, -0.1244, -0.0584), (0, -0.7071, 0.7071)),
    "l_sho_pitch": ((0, 0.0575, 0), (0, 1, 0)), "l_sho_roll": ((0, 0.0820, -0.0160), (-1, 0, 0)),
    "l_el": ((0.0160, 0.1244, -0.0584), (0, 0.7071, 0.7071)),
    "r_hip_yaw": ((-0.005, -0.037, -0.0907), (0, 0, -1)), "r_hip_roll": ((-0.005, -0.037, -0.1222), (-1, 0, 0)),
    "r_hip_pitch": ((-0.005, -0.037, -0.1222), (0, 1, 0)), "r_knee": ((-0.005, -0.037, -0.2152), (0, 1, 0)),
    "r_ank_pitch": ((-0.005, -0.037, -0.3082), (0, -1, 0)), "r_ank_roll": ((-0.005, -0.037, -0.3082), (1, 0, 0)),
    "l_hip_yaw": ((-0.005, 0.037, -0.0907), (0, 0, -1)), "l_hip_roll": ((-0.005, 0.037, -0.1222), (-1, 0, 0)),
    "l_hip_pitch": ((-0.005, 0.037, -0.1222), (0, -1, 0)), "l_knee": ((-0.005, 0.037, -0.2152), (0, -1, 0)),
    "l_ank_pitch": ((-0.005, 0.037, -0.3082), (0, 1, 0)), "l_ank_roll": ((-0.005, 0.037, -0.3082), (1, 0, 0)),
}


@pytest.fixture(scope="module")
def urdf():
    return yourdfpy.URDF.load(str(URDF_PATH), build_scene_graph=True, load_meshes=True)


def test_yourdfpy_loads_all_twenty_joints_with_real_limits(urdf):
    assert sorted(urdf.actuated_joint_names) == sorted(JOINTS)
    for name, (parent, child, lower, upper) in JOINTS.items():
        j = urdf.joint_map[name]
        assert (j.parent, j.child, j.type) == (parent, child, "revolute"), name
        assert j.limit.lower == pytest.approx(lower) and j.limit.upper == pytest.approx(upper), name
        assert j.limit.velocity == pytest.approx(5.236, abs=1e-3), name  # MX-28, 50 rpm at 11.1 V


def test_fixed_frames_for_hands_camera_and_soles(urdf):
    for link in ("r_hand_tip", "l_hand_tip", "camera", "r_sole", "l_sole"):
        assert link in urdf.link_map
    assert np.allclose(urdf.joint_map["r_hand_tip_fixed"].origin[:3, 3], (-0.016, -0.008, -0.129))
    assert np.allclose(urdf.joint_map["camera_fixed"].origin[:3, 3], (0.0332, 0, 0.0344))


def test_every_body_link_is_drawn_in_colour(urdf):
    frames = {"r_hand_tip", "l_hand_tip", "camera", "r_sole", "l_sole"}
    rgba = {m.name: tuple(m.color.rgba) for m in urdf.robot.materials}
    colours = set()
    for name, link in urdf.link_map.items():
        if name in frames:
            continue
        assert link.visuals, name
        for v in link.visuals:
            colours.add(rgba[v.material.name])
    assert len(colours) >= 5  # covers, frames, dark visor, eye LEDs, forehead LED...
    eye = [v for v in urdf.link_map["head"].visuals if v.material.name == "eye"]
    assert len(eye) == 2


def test_zero_pose_axes_match_the_joint_table():
    model = pin.buildModelFromUrdf(str(URDF_PATH))
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    for name, (point, direction) in AXES.items():
        jid = model.getJointId(name)
        M = data.oMi[jid]
        J = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        axis = J[3:, model.joints[jid].idx_v]
        assert np.allclose(axis, direction, atol=1e-4), (name, axis)
        # the table point lies on the axis line through the joint origin
        off = np.asarray(point) - M.translation
        assert np.linalg.norm(off - (off @ axis) * axis) < 1e-4, name


def test_pinocchio_and_yourdfpy_agree_on_a_random_pose(urdf):
    model = pin.buildModelFromUrdf(str(URDF_PATH))
    data = model.createData()
    rng = np.random.default_rng(3)
    cfg = {n: rng.uniform(lo, hi) for n, (_, _, lo, hi) in JOINTS.items()}
    urdf.update_cfg(cfg)
    q = pin.neutral(model)
    for n, v in cfg.items():
        q[model.idx_qs[model.getJointId(n)]] = v
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    for frame in ("r_hand_tip", "l_hand_tip", "camera", "r_sole", "l_sole"):
        T = urdf.get_transform(frame, "torso")
        assert np.allclose(T[:3, 3], data.oMf[model.getFrameId(frame)].translation, atol=1e-9), frame
