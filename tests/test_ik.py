"""Arm IK (damped least squares within the real limits), gaze and the choice of arm."""
import numpy as np
import pytest

from robot.ik import REACH_TOL_M, choose_arm, gaze_error_deg, look_at, solve_arm
from robot.model import ARM_JOINTS, SITTING_POSE, DarwinModel
from robot.scene import default_scene


@pytest.fixture(scope="module")
def model():
    return DarwinModel()


@pytest.mark.parametrize("arm", ["right", "left"])
def test_round_trip_over_random_reachable_targets(model, arm):
    rng = np.random.default_rng(11 if arm == "right" else 12)
    chain = model.arms[arm]
    for _ in range(300):
        target = model.fk(arm, rng.uniform(chain.lower, chain.upper))
        r = solve_arm(target, arm, model=model)
        assert r.reached, (target, r.error_m)
        assert np.linalg.norm(model.fk(arm, r.q) - target) <= REACH_TOL_M
        assert np.all(r.q >= chain.lower) and np.all(r.q <= chain.upper)


def test_warm_start_follows_a_line_continuously(model):
    q = np.array([0.3, -0.3, 0.3])
    p0, p1 = model.fk("right", q), model.fk("right", [0.6, -0.1, 0.0])
    for s in np.linspace(0, 1, 40):
        r = solve_arm(p0 + s * (p1 - p0), "right", q, model, local=True)
        assert r.error_m < 1e-4
        assert np.max(np.abs(r.q - q)) < 0.1  # no jump to another arm configuration
        q = r.q


def test_local_solve_needs_a_start(model):
    with pytest.raises(ValueError, match="q0"):
        solve_arm([0.15, -0.12, -0.05], "right", model=model, local=True)


def test_out_of_reach_reports_the_gap(model):
    target = np.array([0.45, -0.1, 0.0])  # the arm is 0.19 long from a shoulder at y = -0.082
    r = solve_arm(target, "right", model=model)
    assert not r.reached
    shoulder = np.array([0.0, -0.082, -0.016])
    lower_bound = np.linalg.norm(target - shoulder) - 0.215
    assert lower_bound <= r.error_m <= lower_bound + 0.02
    assert r.error_m == pytest.approx(np.linalg.norm(r.position - target))


def test_mirror_targets_give_mirrored_solutions(model):
    rng = np.random.default_rng(5)
    for _ in range(30):
        q = rng.uniform([0.0, -0.6, -1.0], [1.4, 0.7, 1.1])
        p = model.fk("right", q)
        right = solve_arm(p, "right", model=model)
        left = solve_arm(p * (1, -1, 1), "left", model=model)
        assert left.reached and right.reached
        assert np.allclose(left.q, -right.q, atol=1e-3)


def test_choose_arm_by_side(model):
    assert choose_arm([0.15, -0.12, -0.05], model=model) == "right"
    assert choose_arm([0.15, 0.12, -0.05], model=model) == "left"


def test_look_at_points_the_camera_within_two_degrees(model):
    rng = np.random.default_rng(2)
    checked = 0
    for _ in range(200):
        target = rng.uniform([0.05, -0.4, -0.3], [0.8, 0.4, 0.3])
        pan, tilt = look_at(target, model)
        inside = model.lower["head_tilt"] < tilt < model.upper["head_tilt"]
        if inside:
            assert gaze_error_deg(pan, tilt, target, model) < 2.0
            checked += 1
    assert checked > 100


def test_the_sitting_pose_head_looks_at_the_tablet_screen(model):
    """The sitting pose's camera axis (forward kinematics of its head angles) meets the screen inside it,
    and `look_at` that point gives the sitting pose's head angles back (the exact gaze inverse)."""
    scene = default_scene()
    R, p = model.frame_pose("camera", SITTING_POSE)
    axis, centre, normal = R[:, 0], scene.uv_to_torso(0.5, 0.5), scene.normal_in_torso()
    hit = p + axis * ((centre - p) @ normal) / (axis @ normal)
    u, v, height = scene.tablet.world_to_uv(scene.torso_to_world(hit))
    assert 0 < u < 1 and 0 < v < 1 and abs(height) < 1e-9
    pan, tilt = look_at(hit, model)
    assert (pan, tilt) == pytest.approx((SITTING_POSE["head_pan"], SITTING_POSE["head_tilt"]), abs=1e-6)


def test_ik_finds_the_sitting_pose_hands_again(model):
    for arm in ARM_JOINTS:
        q = np.array([SITTING_POSE[n] for n in ARM_JOINTS[arm]])
        r = solve_arm(model.fk(arm, q), arm, model=model)
        assert r.reached and np.linalg.norm(model.fk(arm, r.q) - model.fk(arm, q)) <= REACH_TOL_M
        assert np.allclose(r.q, q, atol=1e-3), arm


def test_look_at_clips_to_the_head_limits(model):
    pan, tilt = look_at([-0.5, -0.01, 1.0], model)  # behind and far above
    assert pan == model.lower["head_pan"] and tilt == model.upper["head_tilt"]


def test_joints_dict_names_the_arm(model):
    r = solve_arm([0.15, -0.12, -0.05], "right", model=model)
    assert list(r.joints()) == list(ARM_JOINTS["right"])


def test_non_finite_targets_are_refused(model):
    with pytest.raises(ValueError, match="finite"):
        solve_arm([0.1, float("nan"), 0.0], "right", model=model)
    with pytest.raises(ValueError, match="finite"):
        look_at([float("inf"), 0.0, 0.0], model)
