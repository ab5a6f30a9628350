"""The 3D scene: a table, the tablet on it, Darwin sitting at it (his URDF through ViserUrdf), lights,
a default camera from the teacher's side, and the running game drawn on the tablet's screen as 3D
geometry: one batched mesh per shape (coloured by material and health), the slingshot and its band, the
aim line and power while a pull holds the bird, the flight dotted (the last one faded while aiming), a
status strip (score, birds, level; the hint or why a drag was refused), Darwin's fingertip marker and
his speech (or thought) bubble. Nothing is drawn off the screen.

`Scene.draw(view)` is called by the 30 Hz loop inside `server.atomic()`; it only sends what changed, so
a world at rest sends nothing. Game objects live in the tablet frame (see app.tablet_space), drawn a
little above the screen surface.
"""
from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass

import numpy as np
import viser
import yourdfpy
from PIL import Image, ImageDraw, ImageFont
from viser.extras import ViserUrdf

from app import tablet_space
from app.layout import DARWIN_REGION
from app.frame import (GROUND, KIND_COLOURS, SKY, SLINGSHOT_PARTS, FrameView, GameView, aim_line_px,
                       band_anchors_px, colour_of, drawable_fits, hud_label, still, trajectory_px)
from robot.scene import Scene as Room
from robot.tablet import TabletPose
from web_tablet import catalog
from web_tablet.screen import SCREEN_H, SCREEN_W, Screen

ROBOT_ROOT = "/darwin"
TABLET_ROOT = "/tablet"
SCREEN_NODE = "/tablet/screen"
GAME_ROOT = "/tablet/game"
SPEECH_NODE = "/darwin_speech"
FINGER_NODE = "/fingertip"
SPEECH_AT_TORSO = (0.07, 0.0, 0.14)     # torso frame: the bubble's corner, over his face
SPEECH_WRAP = 30        # characters per line of his speech bubble
FADED_PATH = (205, 230, 248)   # the last shot's path: a little lighter than the sky
LAYER_M = 0.0006        # height of the game's drawing above the glass (avoids z-fighting)
OBJECT_THICKNESS_M = 0.0006
ENVIRONMENT_INTENSITY = 0.3
# the default view: Darwin and the tablet seen from the teacher's seat at his right, a little behind and
# above him (his face, his reaching arm and the screen all in view), framed into layout.DARWIN_REGION
TEACHER_SIDE = (-0.1, -1.0, 0.45)    # torso frame: from Darwin toward the camera
HEAD_CENTRE_TORSO = (0.0, 0.0, 0.085)
HEAD_RADIUS_M = 0.06

def srgb_to_linear(colours: np.ndarray) -> np.ndarray:
    """viser hands per-instance colours to three.js as linear values (unlike a node's `color`, which
    it treats as sRGB); converting keeps a wood block the same brown as a wooden box."""
    return (255.0 * (np.asarray(colours, dtype=float) / 255.0) ** 2.2).round().astype(np.uint8)


def _prism(outline: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A flat prism of unit thickness (z from -1 to 0, i.e. up from the glass) over a convex outline."""
    n = len(outline)
    top = np.column_stack([outline, np.full(n, -1.0)])
    bottom = np.column_stack([outline, np.zeros(n)])
    vertices = np.vstack([top, bottom])
    faces = [(0, i + 1, i) for i in range(1, n - 1)] + [(n, n + i, n + i + 1) for i in range(1, n - 1)]
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, n + j), (i, n + j, n + i)]
    return vertices.astype(np.float32), np.array(faces, dtype=np.uint32)


CIRCLE_OUTLINE = np.array([(0.5 * math.cos(a), 0.5 * math.sin(a))
                           for a in np.linspace(0, 2 * math.pi, 20, endpoint=False)])


@dataclass
class Instance:
    """One drawable as a batched-mesh instance in tablet-frame coordinates."""
    key: str
    outline: np.ndarray | None      # unit outline of the shape (None for circles)
    position: np.ndarray
    angle: float                    # rotation about the tablet's z (radians)
    scale: np.ndarray
    colour: tuple[int, int, int]


def _flip(outline: np.ndarray) -> np.ndarray:
    """Game y is up, tablet-frame y is down the screen."""
    return outline * np.array([1.0, -1.0])


def instance_of(d, screen: Screen, pose: TabletPose) -> Instance:
    """A game drawable (world units) -> a tablet-frame instance of its shape's batched mesh."""
    m_per_unit = tablet_space.metres_per_px(pose) * screen.scale
    depth = OBJECT_THICKNESS_M * (2.0 if d.kind in ("bird", "egg", "pig") else 1.0)
    colour = colour_of(d.kind, d.material, d.type, d.health)
    layer = LAYER_M * (2 if d.kind in ("bird", "egg") else 1)
    if d.circle is not None:
        cx, cy, r = d.circle
        centre = tablet_space.px_to_local(pose, screen.world_to_px((cx, cy)), layer)
        return Instance("circle", None, centre, 0.0, np.array([2 * r * m_per_unit] * 2 + [depth]), colour)
    pts = np.asarray(d.polygon, dtype=float)
    centre_w = pts.mean(axis=0)
    a = math.radians(d.angle)
    rot = np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])  # world -> body
    local = (pts - centre_w) @ rot.T
    size = np.maximum(local.max(axis=0) - local.min(axis=0), 1e-6)
    unit = local / size
    key = "poly:" + ",".join(f"{v:.2f}" for v in unit.ravel())
    centre = tablet_space.px_to_local(pose, screen.world_to_px(centre_w), layer)
    return Instance(key, _flip(unit), centre, -a, np.array([size[0] * m_per_unit, size[1] * m_per_unit, depth]),
                    colour)


def _wxyz_z(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


@dataclass
class _Batch:
    handle: object
    capacity: int
    last: tuple | None = None   # the arrays last sent


class Scene:
    def __init__(self, server: viser.ViserServer, room: Room, urdf_path):
        """`room`: robot.scene's table, chair, tablet pose and Darwin's seat."""
        self.server = server
        self.room = room
        self.pose: TabletPose = room.tablet
        self._batches: dict[str, _Batch] = {}
        self._last_hud = None
        self._last: dict[str, object] = {}     # what each per-frame node was last sent
        self._sent = False                      # whether the frame being drawn sent anything
        s = server.scene
        s.set_up_direction("+z")
        # viser's default lights, and a dimmed environment map: at full strength its reflections wash out
        # every surface that faces up (the table, the tablet's game)
        s.configure_environment_map("warehouse", environment_intensity=ENVIRONMENT_INTENSITY)
        s.configure_default_lights(cast_shadow=False)  # software WebGL draws shadow acne on every box
        s.add_grid("/floor", width=4.0, height=4.0, cell_size=0.25, plane="xy")
        for box in room.boxes():
            s.add_box(f"/room/{box.name}", dimensions=box.size, color=tuple(int(255 * c) for c in box.color),
                      position=box.center, wxyz=box.wxyz)
        self._add_screen()
        s.add_frame(ROBOT_ROOT, show_axes=False, position=room.robot_position, wxyz=room.robot_wxyz)
        urdf = yourdfpy.URDF.load(str(urdf_path), build_scene_graph=True, load_meshes=True)
        self.urdf = ViserUrdf(server, urdf, root_node_name=ROBOT_ROOT)
        self.joint_names = tuple(self.urdf.get_actuated_joint_names())
        self._last_q = None
        self.speech = s.add_label(SPEECH_NODE, "", position=room.torso_to_world(SPEECH_AT_TORSO),
                                  anchor="top-left", font_screen_scale=1.6, visible=False)
        self.finger = s.add_icosphere(FINGER_NODE, radius=0.006, color=(255, 120, 0), visible=False)
        self.trajectory = s.add_point_cloud(f"{GAME_ROOT}/trajectory", np.zeros((1, 3), np.float32),
                                            (255, 255, 255), point_size=0.0009, point_shape="circle",
                                            visible=False)
        self.previous = s.add_point_cloud(f"{GAME_ROOT}/previous_path", np.zeros((1, 3), np.float32),
                                          tuple(int(c) for c in srgb_to_linear(np.array(FADED_PATH))), point_size=0.0006,
                                          point_shape="circle", visible=False)
        self.band = s.add_line_segments(f"{GAME_ROOT}/band", np.zeros((2, 2, 3), np.float32), (90, 50, 30),
                                        thickness=0.0012, visible=False)
        self.aim = s.add_line_segments(f"{GAME_ROOT}/aim", np.zeros((1, 2, 3), np.float32), (230, 60, 30),
                                       thickness=0.0008, visible=False)
        self.power = s.add_label(f"{GAME_ROOT}/power", "", anchor="bottom-left", font_screen_scale=1.2,
                                 visible=False)

    # ---- static parts -------------------------------------------------------------------------
    def _add_screen(self) -> None:
        s, p = self.server.scene, self.pose
        w, h = p.screen_size
        s.add_frame(TABLET_ROOT, show_axes=False, position=p.center, wxyz=p.wxyz)
        # The glass: sky-coloured, and the node that takes the teacher's drags.
        self.screen = s.add_box(SCREEN_NODE, dimensions=(w, h, 0.0008), color=SKY, position=(0.0, 0.0, 0.0),
                                cast_shadow=False, receive_shadow=False)
        s.add_frame(GAME_ROOT, show_axes=False)

    def set_level(self, screen: Screen) -> None:
        """A new level: draw its ground strip and forget the old level's batches."""
        for batch in self._batches.values():
            batch.handle.remove()
        self._batches.clear()
        self._last_hud = None
        self._last.pop("trajectory", None)
        self._last.pop("previous", None)
        ground_px = screen.world_to_px((0.0, catalog.GROUND_Y))[1]
        top = tablet_space.px_to_local(self.pose, (0.0, ground_px), LAYER_M * 0.5)
        bottom = tablet_space.px_to_local(self.pose, (SCREEN_W, SCREEN_H), LAYER_M * 0.5)
        centre = (top + bottom) / 2
        self.server.scene.add_box(f"{GAME_ROOT}/ground", dimensions=(abs(bottom[0] - top[0]),
                                  abs(bottom[1] - top[1]), LAYER_M), color=GROUND, position=centre)

    # ---- per frame ----------------------------------------------------------------------------
    def draw(self, view: FrameView) -> bool:
        """Draw one frame; whether anything was sent (a world at rest sends nothing)."""
        game = view.game
        self._sent = False
        self._draw_objects(game)
        self._draw_band(game)
        self._draw_aim(game)
        self._draw_path(self.trajectory, "trajectory", game.screen, game.trajectory, LAYER_M * 1.5)
        self._draw_path(self.previous, "previous", game.screen, game.previous_path, LAYER_M * 1.2)
        self._draw_hud(game)
        self._draw_robot(view)
        return self._sent

    def _changed(self, key: str, value) -> bool:
        """Whether `value` differs from what node `key` last showed (and remember it)."""
        old = self._last.get(key)
        same = old is not None and type(old) is type(value) and (
            np.array_equal(old, value) if isinstance(value, np.ndarray) else old == value)
        self._last[key] = value
        self._sent |= not same
        return not same

    def _show(self, handle, visible: bool) -> None:
        if handle.visible != visible:
            handle.visible = visible
            self._sent = True

    def _draw_objects(self, game: GameView) -> None:
        groups: dict[str, list[Instance]] = {}
        for d in game.drawables:
            if d.kind == "slingshot":
                groups.setdefault("slingshot", []).extend(self._slingshot(d, game.screen))
                continue
            if not drawable_fits(d, game.screen):
                continue
            inst = instance_of(still(d), game.screen, self.pose)   # no idle hops: a world at rest is still
            groups.setdefault(inst.key, []).append(inst)
        for key in set(self._batches) - set(groups):
            self._hide(self._batches[key])
        for key, items in groups.items():
            self._update_batch(key, items)

    def _slingshot(self, d, screen: Screen) -> list[Instance]:
        """Two prongs and a post, from the slingshot's base up to the band anchor."""
        m = tablet_space.metres_per_px(self.pose) * screen.scale
        colour = KIND_COLOURS["slingshot"]
        out = []
        anchor = screen.anchor
        for dx, dy, w, h in SLINGSHOT_PARTS:
            c = tablet_space.px_to_local(self.pose, screen.world_to_px((anchor[0] + dx, anchor[1] + dy)), LAYER_M)
            out.append(Instance("slingshot", np.array([(-.5, -.5), (.5, -.5), (.5, .5), (-.5, .5)]), c, 0.0,
                                np.array([w * m, h * m, OBJECT_THICKNESS_M]), colour))
        return out

    def _update_batch(self, key: str, items: list[Instance]) -> None:
        batch = self._batches.get(key)
        if batch is None or batch.capacity < len(items):
            if batch is not None:
                batch.handle.remove()
            batch = self._batches[key] = self._new_batch(key, items[0], max(len(items), 4))
        n, cap = len(items), batch.capacity
        pos = np.zeros((cap, 3), np.float32)
        wxyz = np.tile(np.array([1.0, 0, 0, 0], np.float32), (cap, 1))
        scale = np.full((cap, 3), 1e-6, np.float32)
        colours = np.zeros((cap, 3), np.uint8)
        for i, it in enumerate(items):
            pos[i], wxyz[i], scale[i], colours[i] = it.position, _wxyz_z(it.angle), it.scale, it.colour
        colours = srgb_to_linear(colours)
        h = batch.handle
        if batch.last is None or not all(np.array_equal(a, b) for a, b in zip(batch.last, (pos, wxyz, scale, colours))):
            # a world at rest sends nothing, so the browsers need not redraw
            h.batched_positions = pos
            h.batched_wxyzs = wxyz
            h.batched_scales = scale
            h.batched_colors = colours
            batch.last = (pos, wxyz, scale, colours)
            self._sent = True
        if n:
            self._show(h, True)

    def _new_batch(self, key: str, sample: Instance, capacity: int) -> _Batch:
        outline = CIRCLE_OUTLINE if sample.outline is None else sample.outline
        vertices, faces = _prism(outline)
        handle = self.server.scene.add_batched_meshes_simple(
            f"{GAME_ROOT}/batch{len(self._batches)}_{abs(hash(key)) % 10**8}", vertices, faces,
            batched_wxyzs=np.tile(np.array([1.0, 0, 0, 0]), (capacity, 1)),
            batched_positions=np.zeros((capacity, 3)), batched_scales=np.full((capacity, 3), 1e-6),
            batched_colors=np.zeros((capacity, 3), np.uint8), lod="off", cast_shadow=False,
            receive_shadow=False, flat_shading=True)
        return _Batch(handle, capacity)

    def _hide(self, batch: _Batch) -> None:
        if batch.handle.visible:
            self._show(batch.handle, False)
            batch.last = None

    def _draw_band(self, game: GameView) -> None:
        self._show(self.band, game.band_to_px is not None)
        if game.band_to_px is None:
            return
        bird = tablet_space.px_to_local(self.pose, game.band_to_px, LAYER_M * 3)
        pts = np.array([[tablet_space.px_to_local(self.pose, p, LAYER_M * 3), bird]
                        for p in band_anchors_px(game.screen)], np.float32)
        if self._changed("band", pts):
            self.band.points = pts

    def _draw_aim(self, game: GameView) -> None:
        """Where the pull held now sends the bird, and with how much power."""
        self._show(self.aim, game.aim is not None)
        self._show(self.power, game.aim is not None)
        if game.aim is None:
            return
        start, end = aim_line_px(game.screen, game.aim)
        pts = np.array([[tablet_space.px_to_local(self.pose, p, LAYER_M * 2.5) for p in (start, end)]], np.float32)
        if self._changed("aim", pts):
            self.aim.points = pts
        text = f"power {100 * game.aim.power:.0f}%"
        if self._changed("power", text):
            self.power.text = text
            self.power.position = tuple(tablet_space.px_to_local(self.pose, end, LAYER_M * 3))

    def _draw_path(self, handle, key: str, screen: Screen, path, height: float) -> None:
        """A flight path as dots, only its part on the screen (sent when it grew)."""
        points = path[::3]
        if not self._changed(key, (len(points), points[-1] if points else None)):
            return
        px = trajectory_px(screen, points) if len(points) >= 2 else np.zeros((0, 2))
        self._show(handle, len(px) >= 2)
        if len(px) >= 2:
            handle.points = np.array([tablet_space.px_to_local(self.pose, p, height) for p in px], np.float32)

    def _draw_hud(self, game: GameView) -> None:
        """Score, birds left and level name as a strip across the top of the screen, with the hint or
        why a drag was refused under it (sent on change)."""
        key = (game.score, game.birds_left, hud_label(game.phase, game.level_name), game.notice or game.hint)
        if key == self._last_hud:
            return
        self._last_hud = key
        self._sent = True
        w, _ = self.pose.screen_size
        strip = hud_image(*key)
        height_m = w * strip.shape[0] / strip.shape[1]
        top = tablet_space.px_to_local(self.pose, (SCREEN_W / 2, 0.0), LAYER_M * 2)
        self.server.scene.add_image(f"{GAME_ROOT}/hud", strip, render_width=w, render_height=height_m,
                                    format="png", position=top + np.array([0.0, height_m / 2, 0.0]),
                                    cast_shadow=False, receive_shadow=False)

    def _draw_robot(self, view: FrameView) -> None:
        q = np.array([view.joints.get(n, 0.0) for n in self.joint_names])
        if self._last_q is None or not np.allclose(q, self._last_q, atol=1e-4):
            self.urdf.update_cfg(q)
            self._sent = True
            self._last_q = q
        self._show(self.finger, view.finger_px is not None)
        if view.finger_px is not None:
            lift = 0.0 if view.finger_on_screen else 0.012
            position = tuple(tablet_space.px_to_world(self.pose, view.finger_px, lift + 0.004))
            if self._changed("finger", position):
                self.finger.position = position
            if self._changed("finger_down", view.finger_on_screen):
                self.finger.color = (255, 60, 0) if view.finger_on_screen else (255, 170, 60)
        text = speech_bubble(view.speech, view.thought)
        if self._changed("speech", text):
            self.speech.text = text
            self._show(self.speech, bool(text))

    # ---- cameras ------------------------------------------------------------------------------
    def teacher_camera(self, fov: float, aspect: float) -> tuple[np.ndarray, np.ndarray]:
        """The default view: Darwin seen from the teacher's side, at his right (his face, his reaching
        arm, the tablet at his hand), framed into `DARWIN_REGION` of the view: the rest of the page
        holds the large game window and the control panel. `fov` is the vertical field of view,
        `aspect` width / height. Returns position, look-at."""
        head = self.room.torso_to_world(HEAD_CENTRE_TORSO)
        corners = [tablet_space.px_to_world(self.pose, c) for c in ((0, 0), (SCREEN_W, 0), (0, SCREEN_H),
                                                                    (SCREEN_W, SCREEN_H))]
        points = np.array([head + d for d in np.vstack([np.eye(3), -np.eye(3)]) * HEAD_RADIUS_M] + corners)
        return frame_points(points, self.room.robot_rotation @ np.asarray(TEACHER_SIDE, dtype=float),
                            DARWIN_REGION, fov, aspect)

def speech_bubble(speech: str, thought: str) -> str:
    """The text over Darwin's head: what he thinks while he thinks (in parentheses), else what he says
    (wrapped into a few short lines under his name)."""
    if thought:
        return "\n".join(textwrap.wrap(f"( {thought} )", SPEECH_WRAP))
    if speech:
        return "Darwin:\n" + "\n".join(textwrap.wrap(f"“{speech}”", SPEECH_WRAP))
    return ""


def hud_image(score: int, birds_left: int, label: str, message: str = "") -> np.ndarray:
    """The tablet's status strip as an RGB image; a message (the hint, or why a drag was refused)
    gets a second line."""
    img = Image.new("RGB", (1024, 112 if message else 56), SKY)
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.truetype("DejaVuSans-Bold.ttf", 34)
    except OSError:
        font = ImageFont.load_default()
    draw.text((16, 9), f"Score {score}", fill=(30, 30, 60), font=font)
    draw.text((380, 9), f"Birds {birds_left}", fill=(150, 20, 20), font=font)
    draw.text((600, 9), label[:22], fill=(30, 30, 60), font=font)
    if message:
        draw.rounded_rectangle((12, 60, 1012, 106), radius=10, fill=(255, 248, 220))
        draw.text((512, 83), message[:50], fill=(120, 60, 0), font=font, anchor="mm")
    return np.asarray(img)


def frame_points(points: np.ndarray, toward_camera, region, fov: float, aspect: float,
                 rounds: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """An upright camera (z up) that sees `points` from the direction `toward_camera` and fits them
    into `region` of its view ((x0, y0, x1, y1) as fractions of the view, y down), off the view's
    centre if need be: it is turned so the ray through the region's centre runs along -toward_camera,
    then moved until the points just fill the region. Returns position, look-at."""
    tan_v = math.tan(fov / 2)
    tan_h = aspect * tan_v
    x0, y0, x1, y1 = region
    goal_u, goal_v = x0 + x1 - 1.0, 1.0 - (y0 + y1)          # the region's centre, -1..1, v up
    half_u, half_v = x1 - x0, y1 - y0
    sight = -np.asarray(toward_camera, dtype=float)
    sight /= np.linalg.norm(sight)
    forward = sight
    for _ in range(30):                                      # turn until the region's ray is the sight line
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        ray = forward + goal_u * tan_h * right + goal_v * tan_v * up
        forward = forward + sight - ray / np.linalg.norm(ray)
        forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    centre = points.mean(axis=0)
    rel = points - centre
    distance = max(np.abs(rel @ right).max() / (half_u * tan_h), np.abs(rel @ up).max() / (half_v * tan_v))
    position = centre - 1.5 * distance * forward
    for _ in range(rounds):
        d = points - position
        depth = d @ forward
        u, v = (d @ right) / (depth * tan_h), (d @ up) / (depth * tan_v)
        scale = max((u.max() - u.min()) / (2 * half_u), (v.max() - v.min()) / (2 * half_v))
        to_centre = (centre - position) @ forward
        position = position + forward * to_centre * (1.0 - scale)    # nearer or farther until it fits
        d = points - position
        depth = d @ forward
        u, v = (d @ right) / (depth * tan_h), (d @ up) / (depth * tan_v)
        to_centre = (centre - position) @ forward
        position = (position + right * ((u.max() + u.min()) / 2 - goal_u) * to_centre * tan_h
                    + up * ((v.max() + v.min()) / 2 - goal_v) * to_centre * tan_v)
    return position, position + forward * ((centre - position) @ forward)
