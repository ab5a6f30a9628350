"""`teachpad robot reach`: the slingshot pull area of every bundled level against the right hand."""
import json

import numpy as np
import pytest

from app import reach
from app.cli import main
from robot.scene import Scene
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


def test_a_tablet_moved_away_is_reported_out_of_reach():
    scene = Scene.load()
    moved = Scene(**{**scene.__dict__, "tablet": type(scene.tablet)(
        center=scene.tablet.center + [0.12, 0.0, 0.0], tilt_deg=scene.tablet.tilt_deg,
        yaw_deg=scene.tablet.yaw_deg, screen_size=scene.tablet.screen_size)})
    path = bundled_level_paths()[0]
    r = reach.level_reach(path.stem, Screen.from_level(load_level(path)), moved, reach.DarwinModel())
    assert not r.reachable and r.worst_error_m > 0.02


def test_text_report(capsys):
    assert main(["robot", "reach"]) == 0
    out = capsys.readouterr().out
    assert "worst gap" in out and "reachable" in out and "OUT OF REACH" not in out
