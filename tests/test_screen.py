"""Pixel <-> world mapping from the level's Camera, and the drag gesture <-> launch, both ways."""
from __future__ import annotations

import math

import numpy as np
import pytest

from web_tablet import catalog
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.screen import (DRAG_RADIUS_PX, MIN_POWER, SCREEN_H, SCREEN_W, TOUCH_RADIUS_PX, Refusal,
                               Screen)


@pytest.fixture(params=[p.stem for p in bundled_level_paths()])
def level(request):
    return load_level(next(p for p in bundled_level_paths() if p.stem == request.param))


def test_world_px_round_trip_both_ways(level):
    s = Screen.from_level(level)
    rng = np.random.default_rng(1)
    world = rng.uniform([-20, -5], [20, 12], size=(200, 2))
    assert np.allclose(s.px_to_world(s.world_to_px(world)), world, atol=1e-9)
    px = rng.uniform([0, 0], [SCREEN_W, SCREEN_H], size=(200, 2))
    assert np.allclose(s.world_to_px(s.px_to_world(px)), px, atol=1e-9)
    x, y = s.world_to_px((1.0, 2.0))          # scalar form gives floats
    assert isinstance(x, float) and s.px_to_world((x, y)) == pytest.approx((1.0, 2.0))


def test_mapping_orientation_y_down_and_scale(level):
    s = Screen.from_level(level)
    (x0, y0), (x1, y1) = s.world_to_px((0.0, 0.0)), s.world_to_px((1.0, 1.0))
    assert x1 - x0 == pytest.approx(s.scale) and y0 - y1 == pytest.approx(s.scale)


def test_whole_level_and_a_full_pull_are_on_screen(level):
    s = Screen.from_level(level)
    assert level.camera.min_width <= s.world_width <= level.camera.max_width   # the camera's zoom range
    for o in level.objects():
        hx, hy = o.extent()
        for cx, cy in ((o.x - hx, o.y - hy), (o.x + hx, o.y + hy)):
            px, py = s.world_to_px((cx, cy))
            assert 0 <= px <= SCREEN_W and 0 <= py <= SCREEN_H, o
    gy = s.world_to_px((0.0, catalog.GROUND_Y))[1]
    assert SCREEN_H * 0.8 < gy < SCREEN_H            # ground near the bottom edge
    bx, by = s.bird_px()
    for angle in (-60, 0, 45, 89):
        _, (ex, ey) = s.drag_for_launch(angle, 1.0)
        assert 0 <= ex <= SCREEN_W and 0 <= ey <= SCREEN_H, angle


def test_camera_width_is_respected_when_the_level_fits(shared_dir):
    level = load_level(shared_dir / "levels/sciencebirds/phy-q__benchmark/1_1_1_1.xml")
    s = Screen.from_level(level)
    assert level.camera.min_width <= s.world_width <= level.camera.max_width * 1.3


@pytest.mark.parametrize("angle, power", [(0.0, 1.0), (45.0, 0.5), (89.9, 0.77), (-30.0, 0.2), (90.0, 1.0),
                                          (12.345, MIN_POWER)])
def test_launch_drag_round_trip(level, angle, power):
    s = Screen.from_level(level)
    start, end = s.drag_for_launch(angle, power)
    got = s.launch_for_drag(start, end)
    assert not isinstance(got, Refusal)
    assert got[0] == pytest.approx(angle, abs=1e-9) and got[1] == pytest.approx(power, abs=1e-12)


def test_drag_launch_round_trip_from_pixels(level):
    s = Screen.from_level(level)
    bx, by = s.bird_px()
    start, end = (bx + 10, by - 20), (bx - 60, by + 40)
    angle, power = s.launch_for_drag(start, end)
    assert angle == pytest.approx(math.degrees(math.atan2(40, 60)))
    assert power == pytest.approx(math.hypot(60, 40) / DRAG_RADIUS_PX)
    s2, e2 = s.drag_for_launch(angle, power)
    assert e2 == pytest.approx(end)       # the pull is measured from the bird, not from the touch


def test_gesture_refusals(level):
    s = Screen.from_level(level)
    bx, by = s.bird_px()
    assert s.launch_for_drag((bx + TOUCH_RADIUS_PX + 1, by), (bx - 50, by)) == "not-near-bird"
    assert s.launch_for_drag((bx, by), (bx - 2, by + 2)) == "too-short"
    assert s.launch_for_drag((bx, by), (bx + 80, by)) == "backward"
    assert s.launch_for_drag((bx, by), (float("nan"), by)) == "not-near-bird"
    # a pull longer than the radius is full power, not more
    assert s.launch_for_drag((bx, by), (bx - 5 * DRAG_RADIUS_PX, by))[1] == 1.0


def test_px_uv_round_trip_and_corners():
    from web_tablet.screen import SCREEN_H, SCREEN_W, px_to_uv, uv_to_px

    assert px_to_uv((0, 0)) == (0.0, 0.0)
    assert px_to_uv((SCREEN_W, SCREEN_H)) == (1.0, 1.0)
    for px in [(212.5, 540.25), (1023.0, 1.0), (512.0, 384.0)]:
        u, v = px_to_uv(px)
        assert 0 <= u <= 1 and 0 <= v <= 1
        assert uv_to_px((u, v)) == pytest.approx(px, abs=1e-9)
