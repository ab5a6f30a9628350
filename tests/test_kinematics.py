"""Forward kinematics of the model against the DARwIn-OP check values, the seated geometry of the
kinematics notes and a second URDF reader (yourdfpy)."""
import numpy as np
import pytest
import yourdfpy

from robot.model import ARM_JOINTS, SITTING_POSE, URDF_PATH, DarwinModel, mirror_joint
from robot.scene import default_scene, sitting_torso_height


@pytest.fixture(scope="module")
def model():
    return DarwinModel()


def test_zero_pose_hand_tips_match_the_check_value(model):
    assert np.allclose(model.fk("right", [0, 0, 0]), (0.1450, -0.1414, -0.0641), atol=1e-4)
    assert np.allclose(model.fk("left", [0, 0, 0]), (0.1450, 0.1414, -0.0641), atol=1e-4)


def test_zero_pose_soles_and_camera(model):
    zero = {n: 0.0 for n in model.joint_names}
    for sole in ("r_sole", "l_sole"):
        assert model.frame_pose(sole, zero)[1][2] == pytest.approx(-0.3417, abs=1e-4)
    R, p = model.frame_pose("camera", zero)
    # at head_tilt = 0 the optical axis points 40 deg below the horizontal
    assert np.degrees(np.arcsin(-R[2, 0])) == pytest.approx(40.0, abs=1e-6)
    d = np.radians(40.0)
    assert np.allclose(p, (0.0332 * np.cos(d) + 0.0344 * np.sin(d), 0, 0.0505 - 0.0332 * np.sin(d) + 0.0344 * np.cos(d)))


def test_sitting_pose_sits_as_the_kinematics_notes_derive(model):
    """SITTING_POSE is the seated pose of the DARwIn-OP kinematics notes (section 7): hip pitch axes at
    (-0.005, +-0.037, -0.1222), knees level with them at x 0.088 (thighs horizontal), ankles straight
    below the knees at z -0.2152 (shins vertical), soles flat on the floor at z -0.2487."""
    for side, y in (("r", -0.037), ("l", 0.037)):
        assert np.allclose(model.frame_pose(f"{side}_hip_pitch", SITTING_POSE)[1], (-0.005, y, -0.1222), atol=5e-4)
        assert np.allclose(model.frame_pose(f"{side}_knee", SITTING_POSE)[1], (0.088, y, -0.1222), atol=5e-4)
        assert np.allclose(model.frame_pose(f"{side}_ank_pitch", SITTING_POSE)[1], (0.088, y, -0.2152), atol=5e-4)
        R, sole = model.frame_pose(f"{side}_sole", SITTING_POSE)
        assert np.allclose(sole, (0.088, y, -0.2487), atol=5e-4) and np.allclose(R[:, 2], (0, 0, 1), atol=1e-6)
    assert sitting_torso_height() == pytest.approx(0.2487, abs=5e-4)
    assert model.limit_violations(SITTING_POSE) == []


def test_sitting_pose_frames_agree_with_a_second_urdf_reader(model):
    """The hand tips, camera and soles of the sitting pose, from pinocchio (the model, and the arm chains
    `fk` uses) and from yourdfpy reading the same URDF."""
    urdf = yourdfpy.URDF.load(str(URDF_PATH), build_scene_graph=True, load_meshes=False)
    urdf.update_cfg(SITTING_POSE)
    for frame in ("r_hand_tip", "l_hand_tip", "camera", "r_sole", "l_sole"):
        T = urdf.get_transform(frame, "torso")
        R, p = model.frame_pose(frame, SITTING_POSE)
        assert np.allclose(p, T[:3, 3], atol=1e-9) and np.allclose(R, T[:3, :3], atol=1e-9), frame
    for arm in ARM_JOINTS:
        tip = urdf.get_transform(f"{arm[0]}_hand_tip", "torso")[:3, 3]
        assert np.allclose(model.fk(arm, [SITTING_POSE[n] for n in ARM_JOINTS[arm]]), tip, atol=1e-9)


def test_sitting_pose_rests_the_hands_beside_the_thighs_clear_of_the_tablet(model):
    """As SITTING_POSE's comment says: hands forward, beside and above the thighs (axes at y +-0.037,
    thigh top at z -0.095, the notes), and the right fingertip neither on nor over the tablet's screen."""
    scene = default_scene()
    tips = {arm: model.fk(arm, [SITTING_POSE[n] for n in ARM_JOINTS[arm]]) for arm in ARM_JOINTS}
    for arm, sign in (("right", -1), ("left", 1)):
        x, y, z = tips[arm]
        assert x > 0 and sign * y > 0.037 + 0.03 and z > -0.095, arm
    u, v, height = scene.tablet.world_to_uv(scene.torso_to_world(tips["right"]))
    assert height > 0.01 and not (0 <= u <= 1 and 0 <= v <= 1)


def test_left_right_mirror_symmetry(model):
    rng = np.random.default_rng(7)
    r, lch = model.arms["right"], model.arms["left"]
    lo, hi = np.maximum(r.lower, -lch.upper), np.minimum(r.upper, -lch.lower)
    for _ in range(50):
        q = rng.uniform(lo, hi)
        right, left = model.fk("right", q), model.fk("left", -q)
        assert np.allclose(left, right * (1, -1, 1), atol=1e-9)


def test_whole_body_mirror_symmetry(model):
    pose = dict(SITTING_POSE, head_pan=0.0)
    mirrored = {mirror_joint(n): (-v if n.startswith(("r_", "l_")) else v) for n, v in pose.items()}
    for frame in ("r_hand_tip", "r_sole"):
        a = model.frame_pose(frame, pose)[1]
        b = model.frame_pose(mirror_joint(frame), mirrored)[1]
        assert np.allclose(b, a * (1, -1, 1), atol=1e-9), frame


def test_joint_names_follow_the_urdf_order_viser_uses(model):
    urdf = yourdfpy.URDF.load(str(URDF_PATH), build_scene_graph=False, load_meshes=False)
    assert model.joint_names == tuple(urdf.actuated_joint_names)
    assert all(v == pytest.approx(5.236, abs=1e-3) for v in model.velocity.values())


def test_unknown_joint_and_arm_are_refused(model):
    with pytest.raises(KeyError, match="elbow"):
        model.q_vector({"elbow": 0.1})
    with pytest.raises(ValueError, match="arm must be"):
        model.fk("middle", [0, 0, 0])


def test_model_is_loaded_once():
    a, b = DarwinModel(), DarwinModel()
    assert a.model is b.model and a.data is not b.data
