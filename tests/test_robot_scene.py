"""The tablet pose (pixel-free screen coordinates <-> 3D) and Darwin's room."""
import json

import numpy as np
import pytest

from robot.model import ARM_JOINTS, SITTING_POSE, DarwinModel
from robot.scene import SCENE_PATH, Scene, SceneError, default_scene, sitting_torso_height
from robot.tablet import TabletPose, rotation_to_wxyz


@pytest.fixture(scope="module")
def scene():
    return default_scene()


def _quat_to_R(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_uv_world_round_trip_both_ways():
    pose = TabletPose(center=[0.2, -0.1, 0.3], tilt_deg=35.0, yaw_deg=12.0, screen_size=(0.1971, 0.1478))
    rng = np.random.default_rng(0)
    for u, v, h in rng.uniform([0, 0, -0.01], [1, 1, 0.05], size=(50, 3)):
        p = pose.uv_to_world(u, v, h)
        assert pose.world_to_uv(p) == pytest.approx((u, v, h), abs=1e-12)
    for p in rng.uniform(-0.5, 0.5, size=(20, 3)):
        assert np.allclose(pose.uv_to_world(*pose.world_to_uv(p)), p, atol=1e-12)


def test_screen_geometry(scene):
    t = scene.tablet
    top_left, top_right, bottom_left = t.uv_to_world(0, 0), t.uv_to_world(1, 0), t.uv_to_world(0, 1)
    assert np.linalg.norm(top_right - top_left) == pytest.approx(0.1971)
    assert np.linalg.norm(bottom_left - top_left) == pytest.approx(0.1478)
    # tilted toward Darwin: the top edge is higher and farther away than the bottom edge
    assert top_left[2] > bottom_left[2] and top_left[0] > bottom_left[0]
    n = t.normal
    assert n @ (top_right - top_left) == pytest.approx(0, abs=1e-12)
    assert n[2] > 0 and n @ (scene.robot_position - t.center) > 0  # faces Darwin
    assert np.degrees(np.arccos(n[2])) == pytest.approx(t.tilt_deg)
    # u runs to Darwin's right as he looks at the screen
    assert (top_right - top_left) @ (scene.robot_rotation @ [0, -1, 0]) > 0


def test_wxyz_is_the_rotation(scene):
    for R in (scene.tablet.rotation, scene.robot_rotation):
        assert np.allclose(_quat_to_R(rotation_to_wxyz(R)), R, atol=1e-12)
    R = TabletPose([0, 0, 0], 90.0, 180.0, (0.1, 0.1)).rotation
    assert np.allclose(_quat_to_R(rotation_to_wxyz(R)), R, atol=1e-12)


def test_torso_world_round_trip():
    s = Scene.load()
    s = Scene(**{**s.__dict__, "robot_yaw_deg": 30.0})
    p = np.array([0.1, -0.2, 0.05])
    assert np.allclose(s.world_to_torso(s.torso_to_world(p)), p)
    assert np.allclose(s.uv_to_torso(0.3, 0.4), s.world_to_torso(s.tablet.uv_to_world(0.3, 0.4)))


def test_darwin_sits_on_the_chair_with_feet_on_the_floor(scene):
    model = DarwinModel()
    for sole in ("r_sole", "l_sole"):
        assert scene.torso_to_world(model.frame_pose(sole, SITTING_POSE)[1])[2] == pytest.approx(0.0, abs=1e-9)
    # the seat is just under the hip servo blocks (their box bottoms), the lowest part of the sitting body
    hip_bottom = scene.robot_position[2] - 0.1222 - 0.0105 - 0.043 / 2
    assert hip_bottom - 0.012 <= scene.chair_seat_top_z <= hip_bottom + 0.002
    assert sitting_torso_height() == pytest.approx(scene.robot_position[2])


def test_tablet_is_clear_of_darwins_knees_and_rests_on_the_table(scene):
    for u, v in ((0, 0), (1, 0), (0, 1), (1, 1)):
        c = scene.world_to_torso(scene.tablet.uv_to_world(u, v))
        assert c[0] > 0.125  # beyond the front of the knees
        assert scene.tablet.uv_to_world(u, v)[2] > scene.table_top_z
    front_edge = scene.table_center_xy[0] - scene.table_size[0] / 2
    assert scene.world_to_torso([front_edge, 0, 0])[0] >= 0.125
    lowest = min(b.center[2] for b in scene.boxes() if b.name.startswith(("tablet", "stand")))
    assert lowest >= scene.table_top_z


def test_resting_hands_are_in_front_of_the_screen(scene):
    model = DarwinModel()
    tip = model.fk("right", [SITTING_POSE[n] for n in ARM_JOINTS["right"]])
    assert scene.tablet.world_to_uv(scene.torso_to_world(tip))[2] > 0.02


def test_sitting_head_looks_at_the_screen(scene):
    model = DarwinModel()
    R, p = model.frame_pose("camera", SITTING_POSE)
    cam, axis = scene.torso_to_world(p), scene.robot_rotation @ R[:, 0]
    n = scene.tablet.normal
    t = (scene.tablet.center - cam) @ n / (axis @ n)
    u, v, h = scene.tablet.world_to_uv(cam + t * axis)
    assert 0 <= u <= 1 and 0 <= v <= 1


def _write(tmp_path, doc_or_text):
    p = tmp_path / "scene.json"
    p.write_text(doc_or_text if isinstance(doc_or_text, str) else json.dumps(doc_or_text))
    return p


def test_bad_scene_files_name_the_place(tmp_path):
    good = json.loads(SCENE_PATH.read_text())
    with pytest.raises(SceneError, match=r"scene.json:3:"):
        Scene.load(_write(tmp_path, '{\n "robot": {},\n "tablet": [1,,2]\n}'))
    bad = json.loads(json.dumps(good))
    bad["tablet"]["tilt_deg"] = "steep"
    with pytest.raises(SceneError, match=r"field tablet.tilt_deg must be a number"):
        Scene.load(_write(tmp_path, bad))
    bad = json.loads(json.dumps(good))
    del bad["chair"]["seat_top_z"]
    with pytest.raises(SceneError, match=r"missing field chair.seat_top_z"):
        Scene.load(_write(tmp_path, bad))
    bad = json.loads(json.dumps(good))
    bad["tablet"]["tilt_deg"] = 120
    with pytest.raises(SceneError, match=r"tablet: tablet tilt_deg must be within"):
        Scene.load(_write(tmp_path, bad))
    bad = json.loads(json.dumps(good))
    bad["tablet"]["screen_center"] = [0.1, 0.2]
    with pytest.raises(SceneError, match=r"tablet.screen_center must be a list of 3 numbers"):
        Scene.load(_write(tmp_path, bad))
    assert Scene.load(_write(tmp_path, good)).tablet.tilt_deg == good["tablet"]["tilt_deg"]
