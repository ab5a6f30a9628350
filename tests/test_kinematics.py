"""Forward kinematics of the model against the DARwIn-OP check values."""
import numpy as np
import pytest
import yourdfpy

from robot.model import ARM_JOINTS, SITTING_POSE, URDF_PATH, DarwinModel, mirror_joint
from robot.scene import sitting_torso_height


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


def test_sitting_pose_ready_hand_and_feet_on_the_floor(model):
    arm = [SITTING_POSE[n] for n in ARM_JOINTS["right"]]
    assert np.allclose(model.fk("right", [0.36, -0.40, -0.55]), (0.161, -0.142, -0.093), atol=2e-3)
    assert model.limit_violations(SITTING_POSE) == []
    assert sitting_torso_height() == pytest.approx(0.2487, abs=5e-4)
    assert len(arm) == 3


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
