"""The joins between tablet pixels and the 3D scene, each tested both ways, and how game drawables
become batched-mesh instances."""
from __future__ import annotations

import math

import numpy as np
import pytest

from app import tablet_space
from app.frame import colour_of
from app.scene import instance_of, srgb_to_linear
from robot.scene import default_scene
from robot.tablet import TabletPose
from web_tablet.game import Drawable
from web_tablet.screen import SCREEN_H, SCREEN_W, Screen

POSE = default_scene().tablet
TILTED = TabletPose(center=np.array([0.3, -0.1, 0.2]), tilt_deg=35.0, yaw_deg=20.0, screen_size=(0.2, 0.15))
PIXELS = [(0.0, 0.0), (SCREEN_W, SCREEN_H), (100.5, 700.25), (512.0, 384.0)]


@pytest.mark.parametrize("pose", [POSE, TILTED])
@pytest.mark.parametrize("px", PIXELS)
def test_pixel_world_round_trip(pose, px):
    for height in (0.0, 0.01):
        world = tablet_space.px_to_world(pose, px, height)
        assert np.allclose(tablet_space.world_to_px(pose, world), px, atol=1e-9)
        assert math.isclose(pose.world_to_uv(world)[2], height, abs_tol=1e-12)
    local = tablet_space.px_to_local(pose, px, 0.002)
    assert np.allclose(tablet_space.local_to_px(pose, local), px, atol=1e-9)
    assert np.allclose(pose.center + pose.rotation @ local, tablet_space.px_to_world(pose, px, 0.002))


def test_pixel_corners_are_the_screen_corners():
    w, h = POSE.screen_size
    top_left = tablet_space.px_to_local(POSE, (0, 0))
    bottom_right = tablet_space.px_to_local(POSE, (SCREEN_W, SCREEN_H))
    assert np.allclose(top_left[:2], (-w / 2, -h / 2)) and np.allclose(bottom_right[:2], (w / 2, h / 2))
    assert math.isclose(tablet_space.metres_per_px(POSE) * SCREEN_W, w)


@pytest.mark.parametrize("pose", [POSE, TILTED])
def test_drag_point_is_put_back_on_the_screen(pose):
    """A browser reports the pointer on a camera-parallel plane through the grab point; re-projecting
    along the camera ray lands on the pixel under the pointer."""
    camera = pose.center + 0.5 * pose.normal + np.array([0.1, 0.25, 0.12])
    grab = tablet_space.px_to_world(pose, (300.0, 500.0))
    forward = grab - camera
    forward /= np.linalg.norm(forward)
    for px in [(250.0, 560.0), (20.0, 700.0), (900.0, 100.0)]:
        on_screen = tablet_space.px_to_world(pose, px)
        ray = on_screen - camera
        t = np.dot(grab - camera, forward) / np.dot(ray, forward)
        reported = camera + t * ray
        assert not np.allclose(reported, on_screen)
        assert np.allclose(tablet_space.ray_to_px(pose, camera, reported), px, atol=1e-6)


def test_ray_away_from_the_screen_gives_nothing():
    camera = POSE.center + 0.5 * POSE.normal
    assert tablet_space.ray_to_px(POSE, camera, camera + POSE.normal) is None
    parallel = camera + POSE.rotation[:, 0]
    assert tablet_space.ray_to_px(POSE, camera, parallel) is None


def _screen():
    return Screen(left=-10.0, top=8.0, scale=50.0, anchor=(-8.0, -1.7))


def test_a_rotated_block_keeps_its_size_place_and_angle():
    w, h, a = 2.0, 0.5, 30.0
    c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
    corners = [(x * c - y * s + 3.0, x * s + y * c - 2.0) for x, y in
               [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]]
    d = Drawable("block", "block0", "RectBig", "wood", 3.0, -2.0, a, 1.0, polygon=corners)
    inst = instance_of(d, _screen(), POSE)
    m_per_unit = tablet_space.metres_per_px(POSE) * 50.0
    assert np.allclose(inst.scale[:2], (w * m_per_unit, h * m_per_unit))
    assert np.allclose(tablet_space.local_to_px(POSE, inst.position), _screen().world_to_px((3.0, -2.0)))
    assert math.isclose(inst.angle, -math.radians(a))   # game y is up, the tablet frame's y is down
    # the same block at another angle shares the batched mesh of its shape
    d2 = Drawable("block", "block1", "RectBig", "wood", 0.0, 0.0, 0.0, 1.0,
                  polygon=[(-1.0, -0.25), (1.0, -0.25), (1.0, 0.25), (-1.0, 0.25)])
    assert instance_of(d2, _screen(), POSE).key == inst.key


def test_circles_and_triangles_get_their_own_meshes():
    pig = Drawable("pig", "pig0", "BasicSmall", "", 1.0, 1.0, 0.0, 1.0, circle=(1.0, 1.0, 0.4))
    tri = Drawable("block", "block2", "Triangle", "stone", 0.0, 0.0, 0.0, 1.0,
                   polygon=[(-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5)])
    box = Drawable("block", "block3", "SquareSmall", "stone", 0.0, 0.0, 0.0, 1.0,
                   polygon=[(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)])
    keys = {instance_of(d, _screen(), POSE).key for d in (pig, tri, box)}
    assert len(keys) == 3 and "circle" in keys
    assert np.allclose(instance_of(pig, _screen(), POSE).scale[:2], 0.8 * tablet_space.metres_per_px(POSE) * 50)


def test_damage_darkens_and_materials_differ():
    fresh = colour_of("block", "wood", "RectBig", 1.0)
    hurt = colour_of("block", "wood", "RectBig", 0.3)
    assert all(h < f for h, f in zip(hurt, fresh))
    assert colour_of("block", "ice", "RectBig", 1.0) != fresh != colour_of("block", "stone", "RectBig", 1.0)
    assert colour_of("bird", "", "BirdBlue", 1.0) != colour_of("bird", "", "BirdRed", 1.0)


def test_srgb_to_linear_keeps_black_white_and_order():
    out = srgb_to_linear(np.array([[0, 128, 255]], np.uint8))
    assert out[0, 0] == 0 and out[0, 2] == 255 and 0 < out[0, 1] < 128


def _project(position, look_at, up, fov, aspect, point):
    """Normalised view coordinates (x, y in [-1, 1] across the view) of a world point."""
    fwd = (look_at - position) / np.linalg.norm(look_at - position)
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, fwd)
    p = np.asarray(point) - position
    z = p @ fwd
    return (p @ right) / (z * aspect * math.tan(fov / 2)), (p @ true_up) / (z * math.tan(fov / 2))


@pytest.mark.parametrize("aspect, visible", [(4 / 3, 1.0), (16 / 9, 0.62), (1.0, 0.5)])
def test_tablet_view_shows_the_whole_screen_left_of_the_panel(aspect, visible):
    pose, fov = default_scene().tablet, math.radians(50)
    position, look_at, up = tablet_space.camera_square_onto(pose, fov, aspect, visible)
    corners = [tablet_space.px_to_world(pose, px) for px in [(0, 0), (SCREEN_W, 0), (0, SCREEN_H), (SCREEN_W, SCREEN_H)]]
    xy = np.array([_project(position, look_at, up, fov, aspect, c) for c in corners])
    assert np.all(np.abs(xy[:, 1]) <= 1.0)
    assert xy[:, 0].min() >= -1.0 and xy[:, 0].max() <= -1.0 + 2 * visible + 1e-9
    top_left, bottom_left = xy[0], xy[2]
    assert top_left[1] > bottom_left[1]                  # the screen's top is up in the view
    assert np.isclose(xy[:, 0].mean(), -1.0 + visible)  # centred in the free part of the view
