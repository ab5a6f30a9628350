"""Touch trajectories on the tablet: phases, contact timing, limits, velocity, gaze, cancelling."""
import re
from pathlib import Path

import numpy as np
import pytest

from robot.gesture import HOVER_HEIGHT_M, SPEED_FRACTION, TouchTrajectory, hermite5, min_jerk, plan_touch
from robot.ik import gaze_error_deg
from robot.model import ARM_JOINTS, HEAD_JOINTS, SITTING_POSE, DarwinModel
from robot.scene import default_scene

README = Path(__file__).resolve().parent.parent / "README.md"
BIRD = (150 / 1024, 625 / 768)
PULL = (60 / 1024, 660 / 768)


@pytest.fixture(scope="module")
def model():
    return DarwinModel()


@pytest.fixture(scope="module")
def scene():
    return default_scene()


@pytest.fixture(scope="module")
def touch(scene, model) -> TouchTrajectory:
    return plan_touch(BIRD, PULL, scene, model=model)


def _dense(traj, dt=0.002):
    ts = np.arange(0.0, traj.duration + dt, dt)
    return ts, [traj.sample(t) for t in ts]


def _uvh(scene, model, traj, joints):
    tip = model.fk(traj.arm, [joints[n] for n in ARM_JOINTS[traj.arm]])
    return scene.tablet.world_to_uv(scene.torso_to_world(tip))


def test_phases_and_contact_moments(touch, scene, model):
    names = [p[0] for p in touch.phases]
    assert names == ["approach", "touch_down", "hold_start", "drag", "hold_end", "lift", "return"]
    assert 0 < touch.t_touch_down < touch.t_lift < touch.duration
    assert touch.arm == "right" and touch.reached and touch.misses == []
    u, v, h = _uvh(scene, model, touch, touch.sample(touch.t_touch_down))
    assert (u, v) == pytest.approx(BIRD, abs=1e-3) and abs(h) < 1e-3
    u, v, h = _uvh(scene, model, touch, touch.sample(touch.t_lift))
    assert (u, v) == pytest.approx(PULL, abs=1e-3) and abs(h) < 1e-3
    approach_end = touch.phases[0][2]
    assert _uvh(scene, model, touch, touch.sample(approach_end))[2] == pytest.approx(HOVER_HEIGHT_M, abs=1e-3)


def test_fingertip_stays_on_the_screen_while_touching(touch, scene, model):
    w, _ = scene.tablet.screen_size
    for t in np.linspace(touch.t_touch_down, touch.t_lift, 60):
        u, v, h = _uvh(scene, model, touch, touch.sample(t))
        assert abs(h) < 1e-3, t
    # and above it the rest of the time (never through the glass)
    _, samples = _dense(touch, 0.01)
    assert min(_uvh(scene, model, touch, j)[2] for j in samples) > -1e-3
    assert touch.worst_error_m < 1e-3


def test_starts_and_ends_at_the_sitting_pose(touch):
    for t in (0.0, touch.duration):
        j = touch.sample(t)
        assert all(j[n] == pytest.approx(SITTING_POSE[n], abs=1e-9) for n in SITTING_POSE)
    assert set(touch.sample(1.0)) == set(SITTING_POSE)


def test_limits_never_exceeded(touch, model):
    _, samples = _dense(touch)
    for j in samples:
        assert model.limit_violations(j) == []


def test_the_readme_promises_the_planned_servo_speed():
    promise = re.search(r"every joint under (\d+) ?% of its servo speed", README.read_text())
    assert promise and int(promise.group(1)) == round(SPEED_FRACTION * 100)


def test_every_joint_stays_under_the_promised_share_of_its_servo_speed(touch, model):
    """README: a touch moves every joint under SPEED_FRACTION (60 %) of its MX-28 velocity limit."""
    ts, samples = _dense(touch, 0.001)
    names = ARM_JOINTS[touch.arm] + HEAD_JOINTS
    q = np.array([[j[n] for n in names] for j in samples])
    v = np.abs(np.diff(q, axis=0)) / np.diff(ts)[:, None]
    vmax = np.array([model.velocity[n] for n in names])
    assert np.all(v <= SPEED_FRACTION * vmax + 1e-9)
    assert v.max() > 0.3  # it does move


def test_head_follows_the_fingertip(touch, scene, model):
    after_approach = touch.phases[0][2]
    before_return = touch.phases[-1][1]
    for t in np.linspace(after_approach, before_return, 40):
        j = touch.sample(t)
        tip = model.fk(touch.arm, [j[n] for n in ARM_JOINTS[touch.arm]])
        assert gaze_error_deg(j["head_pan"], j["head_tilt"], tip, model) < 2.0, t


def test_cancel_mid_drag_retreats_smoothly(touch, scene, model):
    t = 0.5 * (touch.phases[3][1] + touch.phases[3][2])  # half way through the drag
    assert touch.touching(t)
    back = touch.cancel(t)
    assert back.t_lift == 0.0 and back.t_touch_down is None
    names = ARM_JOINTS[touch.arm] + HEAD_JOINTS
    start = back.sample(0.0)
    assert all(start[n] == pytest.approx(touch.sample(t)[n], abs=1e-9) for n in names)
    # velocity carries over: no jerk at the moment of cancelling
    assert np.allclose(back.velocity(0.0), touch.velocity(t), atol=0.05)
    ts, samples = _dense(back, 0.005)
    q = np.array([[j[n] for n in names] for j in samples])
    # no harder than the planned gesture itself (a jump back to rest would be thousands of rad/s^2)
    assert _peak_acceleration(back, names) <= 1.2 * _peak_acceleration(touch, names)
    assert min(_uvh(scene, model, back, j)[2] for j in samples) > -1e-3
    assert _uvh(scene, model, back, back.sample(back.phases[0][2]))[2] == pytest.approx(HOVER_HEIGHT_M, abs=2e-3)
    end = back.sample(back.duration)
    assert all(end[n] == pytest.approx(SITTING_POSE[n], abs=1e-6) for n in names)
    v = np.abs(np.diff(q, axis=0)) / 0.005
    assert np.all(v <= np.array([model.velocity[n] for n in names]) + 1e-9)


def _peak_acceleration(traj, names, dt=0.01):
    q = np.array([[j[n] for n in names] for j in _dense(traj, dt)[1]])
    return float(np.max(np.abs(np.diff(q, 2, axis=0)))) / dt ** 2


def test_cancel_during_the_approach_goes_straight_back(touch):
    back = touch.cancel(0.3)
    assert [p[0] for p in back.phases] == ["return"]
    assert back.t_lift is None
    assert np.allclose(back.velocity(0.0), touch.velocity(0.3), atol=0.05)


def test_out_of_reach_is_reported_with_its_gap(scene, model):
    traj = plan_touch((0.95, 0.2), (0.9, 0.3), scene, arm="right", model=model)
    assert not traj.reached
    assert {m.point for m in traj.misses} >= {"start", "end"}
    assert all(m.error_m > 0.01 for m in traj.misses)
    assert traj.worst_error_m == pytest.approx(max(m.error_m for m in traj.misses if m.point in ("start", "end")), rel=0.2)
    _, samples = _dense(traj, 0.01)
    assert all(model.limit_violations(j) == [] for j in samples)


def test_arm_choice_by_reach(scene, model):
    assert plan_touch(BIRD, PULL, scene, model=model).arm == "right"


def test_bad_points_are_refused(scene, model):
    with pytest.raises(ValueError, match="screen point"):
        plan_touch((float("nan"), 0.5), PULL, scene, model=model)


def test_profiles():
    tau = np.linspace(0, 1, 11)
    s = min_jerk(tau)
    assert s[0] == 0 and s[-1] == 1 and np.all(np.diff(s) >= 0)
    t = np.linspace(0, 2.0, 2001)
    p = hermite5([0.0], [0.5], [1.0], 2.0, t)[:, 0]
    v = np.gradient(p, t)
    assert p[0] == 0 and p[-1] == pytest.approx(1.0) and v[0] == pytest.approx(0.5, abs=1e-3) and abs(v[-1]) < 1e-3


def test_random_pulls_in_the_slingshot_area_stay_within_limits(scene, model):
    rng = np.random.default_rng(9)
    names = ARM_JOINTS["right"] + HEAD_JOINTS
    vmax = np.array([model.velocity[n] for n in names])
    for _ in range(8):
        bird = np.array([rng.uniform(130, 250), rng.uniform(560, 635)])
        angle, pull = np.radians(rng.uniform(-80, 89)), rng.uniform(10, 110)
        end = bird + pull * np.array([-np.cos(angle), np.sin(angle)])
        traj = plan_touch(tuple(bird / (1024, 768)), tuple(end / (1024, 768)), scene, model=model)
        assert traj.arm == "right" and traj.worst_error_m < 1e-3, (bird, end)
        ts, samples = _dense(traj, 0.005)
        assert all(model.limit_violations(j) == [] for j in samples)
        q = np.array([[j[n] for n in names] for j in samples])
        assert np.all(np.abs(np.diff(q, axis=0)) / 0.005 <= SPEED_FRACTION * vmax + 1e-9)
        assert min(_uvh(scene, model, traj, j)[2] for j in samples[::4]) > -1e-3  # never through the glass
