"""`teachpad robot reach`: the slingshot pull area of every bundled level against the right hand."""
import json

import numpy as np
import pytest

from app import reach
from app.cli import main
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.screen import DRAG_RADIUS_PX, Screen


def test_every_bundled_level_is_within_reach(capsys):
    assert main(["robot", "reach", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    levels = out["levels"]
    assert [lv["level"] for lv in levels] == [p.stem for p in bundled_level_paths()]
    for lv in levels:
        assert lv["reachable"] and lv["worst_error_m"] <= 1e-3
        assert lv["points"] > 50 and lv["touches"] >= 5


def test_pull_area_spans_full_power_pulls():
    screen = Screen.from_level(load_level(bundled_level_paths()[0]))
    pts = np.array(reach.pull_area_px(screen))
    bird = np.array(screen.bird_px())
    assert np.allclose(pts[0], bird)
    assert np.max(np.linalg.norm(pts - bird, axis=1)) == pytest.approx(DRAG_RADIUS_PX)
    assert np.all(pts[:, 0] <= bird[0] + 1e-9)  # pulls go back, behind the bird


def test_text_report(capsys):
    assert main(["robot", "reach"]) == 0
    out = capsys.readouterr().out
    assert "worst gap" in out and "reachable" in out and "OUT OF REACH" not in out


def test_another_tablet_pose_from_a_scene_file(tmp_path, capsys):
    from robot.scene import SCENE_PATH

    doc = json.loads(SCENE_PATH.read_text())
    doc["tablet"]["screen_center"][0] += 0.12   # pushed 12 cm away from Darwin
    path = tmp_path / "far.json"
    path.write_text(json.dumps(doc))
    assert main(["robot", "reach", "--scene", str(path)]) == 1
    assert "OUT OF REACH" in capsys.readouterr().out
    path.write_text("{not json")
    assert main(["robot", "reach", "--scene", str(path)]) == 2
    assert "far.json:1:2" in capsys.readouterr().out
