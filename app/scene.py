"""The 3D scene: a table, the tablet on it, Darwin sitting at it (his URDF through ViserUrdf), lights,
a default camera from the teacher's side, and the running game drawn on the tablet's screen as 3D
geometry: one batched mesh per shape (coloured by material and health), the slingshot and its band, the
last trajectory dotted, a score strip, Darwin's fingertip marker and his speech label.

`Scene.draw(view)` is called by the 30 Hz loop inside `server.atomic()`; it only sends what changed.
Game objects live in the tablet frame (see app.tablet_space), drawn a little above the screen surface.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser
import yourdfpy
from PIL import Image, ImageDraw, ImageFont

from app import tablet_space
from app.darwin_urdf import DarwinUrdf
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
SPEECH_ABOVE_TORSO = (0.0, 0.0, 0.15)   # torso frame: just over Darwin's head
LAYER_M = 0.0006        # height of the game's drawing above the glass (avoids z-fighting)
OBJECT_THICKNESS_M = 0.0006
ENVIRONMENT_INTENSITY = 0.3
PANEL_SHIFT_M = 0.07    # the default view's sideways offset that keeps the panel off the tablet

SKY = (178, 220, 245)
GROUND = (122, 170, 80)
MATERIAL_COLOURS = {
    "wood": (196, 140, 76), "ice": (150, 210, 240), "stone": (140, 140, 150),
    "platform": (96, 80, 66),
}
KIND_COLOURS = {"pig": (110, 200, 70), "tnt": (220, 60, 40), "egg": (245, 245, 235),
                "slingshot": (110, 70, 40)}
BIRD_COLOURS = {"BirdRed": (215, 40, 40), "BirdBlue": (80, 150, 230), "BirdYellow": (245, 210, 40),
                "BirdBlack": (40, 40, 40), "BirdWhite": (240, 240, 240)}


def colour_of(kind: str, material: str, type_: str, health: float) -> tuple[int, int, int]:
    """Material (or kind) colour, darkened as the object loses health."""
    if kind == "bird":
        base = BIRD_COLOURS.get(type_, BIRD_COLOURS["BirdRed"])
    else:
        base = KIND_COLOURS.get(kind) or MATERIAL_COLOURS.get(material or kind, (180, 180, 180))
    shade = 0.45 + 0.55 * max(0.0, min(1.0, health))
    return tuple(int(c * shade) for c in base)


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


@dataclass
class GameView:
    """What the scene draws from the game each frame (built by the session)."""
    screen: Screen
    drawables: list
    band_to_px: tuple[float, float] | None      # pulled bird position while a drag holds it
    trajectory: list[tuple[float, float]]       # world units
    score: int
    birds_left: int
    level_name: str
    phase: str


@dataclass
class FrameView:
    game: GameView
    joints: dict[str, float]
    finger_px: tuple[float, float] | None       # Darwin's fingertip over the screen, when shown
    finger_on_screen: bool
    speech: str


class Scene:
    def __init__(self, server: viser.ViserServer, room: Room, urdf_path):
        """`room`: robot.scene's table, chair, tablet pose and Darwin's seat."""
        self.server = server
        self.room = room
        self.pose: TabletPose = room.tablet
        self._batches: dict[str, _Batch] = {}
        self._last_hud = None
        self._last_traj = None
        self._last_speech = None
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
        self.urdf = DarwinUrdf(server, urdf, root_node_name=ROBOT_ROOT)
        self.joint_names = tuple(self.urdf.get_actuated_joint_names())
        self._last_q = None
        self.speech = s.add_label(SPEECH_NODE, "", position=room.torso_to_world(SPEECH_ABOVE_TORSO),
                                  anchor="bottom-center", font_screen_scale=1.4, visible=False)
        self.finger = s.add_icosphere(FINGER_NODE, radius=0.006, color=(255, 120, 0), visible=False)
        self.trajectory = s.add_point_cloud(f"{GAME_ROOT}/trajectory", np.zeros((1, 3), np.float32),
                                            (255, 255, 255), point_size=0.0009, point_shape="circle",
                                            visible=False)
        self.band = s.add_line_segments(f"{GAME_ROOT}/band", np.zeros((2, 2, 3), np.float32), (90, 50, 30),
                                        thickness=0.0012, visible=False)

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
        self._last_traj = None
        ground_px = screen.world_to_px((0.0, catalog.GROUND_Y))[1]
        top = tablet_space.px_to_local(self.pose, (0.0, ground_px), LAYER_M * 0.5)
        bottom = tablet_space.px_to_local(self.pose, (SCREEN_W, SCREEN_H), LAYER_M * 0.5)
        centre = (top + bottom) / 2
        self.server.scene.add_box(f"{GAME_ROOT}/ground", dimensions=(abs(bottom[0] - top[0]),
                                  abs(bottom[1] - top[1]), LAYER_M), color=GROUND, position=centre)

    # ---- per frame ----------------------------------------------------------------------------
    def draw(self, view: FrameView) -> None:
        game = view.game
        self._draw_objects(game)
        self._draw_band(game)
        self._draw_trajectory(game)
        self._draw_hud(game)
        self._draw_robot(view)

    def _draw_objects(self, game: GameView) -> None:
        groups: dict[str, list[Instance]] = {}
        for d in game.drawables:
            if d.kind == "slingshot":
                groups.setdefault("slingshot", []).extend(self._slingshot(d, game.screen))
                continue
            inst = instance_of(d, game.screen, self.pose)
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
        for dx, dy, w, h in ((0.0, -0.45, 0.14, 0.9), (-0.15, 0.15, 0.09, 0.45), (0.15, 0.15, 0.09, 0.45)):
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
        if n and not h.visible:
            h.visible = True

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
            batch.handle.visible = False
            batch.last = None

    def _draw_band(self, game: GameView) -> None:
        if game.band_to_px is None:
            if self.band.visible:
                self.band.visible = False
            return
        screen = game.screen
        ax, ay = screen.anchor
        prongs = [screen.world_to_px((ax - 0.15, ay + 0.3)), screen.world_to_px((ax + 0.15, ay + 0.3))]
        bird = tablet_space.px_to_local(self.pose, game.band_to_px, LAYER_M * 3)
        pts = np.array([[tablet_space.px_to_local(self.pose, p, LAYER_M * 3), bird] for p in prongs], np.float32)
        self.band.points = pts
        if not self.band.visible:
            self.band.visible = True

    def _draw_trajectory(self, game: GameView) -> None:
        traj = game.trajectory[::3]
        key = (len(traj), traj[-1] if traj else None)
        if key == self._last_traj:
            return
        self._last_traj = key
        if len(traj) < 2:
            self.trajectory.visible = False
            return
        on_screen = trajectory_px(game.screen, traj)
        if len(on_screen) < 2:
            self.trajectory.visible = False
            return
        pts = np.array([tablet_space.px_to_local(self.pose, px, LAYER_M * 1.5) for px in on_screen], np.float32)
        self.trajectory.points = pts
        self.trajectory.colors = np.tile(np.array([255, 255, 255], np.uint8), (len(pts), 1))
        self.trajectory.visible = True

    def _draw_hud(self, game: GameView) -> None:
        """Score, birds left and level name as a strip across the top of the screen (sent on change)."""
        key = (game.score, game.birds_left, game.level_name, game.phase)
        if key == self._last_hud:
            return
        self._last_hud = key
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
            self._last_q = q
        if view.finger_px is not None:
            lift = 0.0 if view.finger_on_screen else 0.012
            self.finger.position = tuple(tablet_space.px_to_world(self.pose, view.finger_px, lift + 0.004))
            self.finger.color = (255, 60, 0) if view.finger_on_screen else (255, 170, 60)
            if not self.finger.visible:
                self.finger.visible = True
        elif self.finger.visible:
            self.finger.visible = False
        if view.speech != self._last_speech:
            self._last_speech = view.speech
            self.speech.text = f"Darwin: “{view.speech}”" if view.speech else ""
            self.speech.visible = bool(view.speech)

    # ---- cameras ------------------------------------------------------------------------------
    def teacher_camera(self) -> tuple[np.ndarray, np.ndarray]:
        """The default view: from the teacher's side, in front of the screen (so the game reads the right
        way up) and off to the side, so Darwin is seen reaching for it."""
        p = self.pose
        head = self.room.torso_to_world((0.0, 0.0, 0.12))
        side = np.asarray(self.room.teacher_face, dtype=float) - np.asarray(self.room.robot_position)
        side = self.room.robot_rotation @ np.array([0.0, 1.0, 0.0]) * np.sign(
            side @ (self.room.robot_rotation @ np.array([0.0, 1.0, 0.0])) or 1.0)
        position = p.center + 0.28 * p.normal + 0.22 * side + np.array([0.0, 0.0, 0.07])
        target = 0.75 * p.center + 0.25 * head
        # slide the view sideways so the table sits left of the control panel (top right of the page)
        forward = target - position
        right = np.cross(forward, [0.0, 0.0, 1.0])
        shift = PANEL_SHIFT_M * right / np.linalg.norm(right)
        return position + shift, target + shift



def hud_image(score: int, birds_left: int, level_name: str, phase: str) -> np.ndarray:
    """The tablet's status strip as an RGB image."""
    img = Image.new("RGB", (1024, 56), SKY)
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.truetype("DejaVuSans-Bold.ttf", 34)
    except OSError:
        font = ImageFont.load_default()
    draw.text((16, 9), f"Score {score}", fill=(30, 30, 60), font=font)
    draw.text((380, 9), f"Birds {birds_left}", fill=(150, 20, 20), font=font)
    label = {"won": "Level cleared!", "lost": "Out of birds"}.get(phase, level_name)
    draw.text((600, 9), label[:22], fill=(30, 30, 60), font=font)
    return np.asarray(img)


def trajectory_px(screen: Screen, points) -> np.ndarray:
    """The pixels of a flight path's points (game world units) that lie on the screen: the path of a
    bird that left the level is not drawn on the bezel or in the air beside the tablet."""
    if len(points) == 0:
        return np.zeros((0, 2))
    px = screen.world_to_px(np.asarray(points, dtype=float).reshape(-1, 2))
    inside = (px[:, 0] >= 0) & (px[:, 0] <= SCREEN_W) & (px[:, 1] >= 0) & (px[:, 1] <= SCREEN_H)
    return px[inside]
