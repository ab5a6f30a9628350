"""What one frame of the workstation shows, built by the session and drawn twice: on the 3D tablet in
the scene (app.scene) and on the tablet device page (app.tablet_page). The geometry both draw the same
way lives here too: colours, the slingshot's parts, the band's anchors, the aim line, the HUD's words,
and what lies on the screen (nothing is drawn outside it). `session_frame()` builds the frame from the
session's game, drag, turn and words; it reads the session and must not change the game, the turn or the
learner (a frame is a view, built as often as the scene and the pages ask)."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from web_tablet.screen import DRAG_RADIUS_PX, SCREEN_H, SCREEN_W, Screen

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
# the slingshot: a post and two prongs, (dx, dy, width, height) in world units from the launch anchor
SLINGSHOT_PARTS = ((0.0, -0.45, 0.14, 0.9), (-0.15, 0.15, 0.09, 0.45), (0.15, 0.15, 0.09, 0.45))
BAND_ANCHORS = ((-0.15, 0.3), (0.15, 0.3))      # where the band is tied, from the launch anchor
AIM_MIN_PX, AIM_PER_POWER_PX = 30.0, 1.2 * DRAG_RADIUS_PX   # the aim line grows with the power


@dataclass(frozen=True)
class Aim:
    """The launch the pull held now would give."""
    angle: float                                # degrees, 0 = level, up positive
    power: float                                # 0..1


@dataclass
class GameView:
    """What is drawn from the game each frame (built by the session)."""
    screen: Screen
    drawables: list
    band_to_px: tuple[float, float] | None      # pulled bird position while a drag holds it
    trajectory: list[tuple[float, float]]       # world units: the flight in progress
    score: int
    birds_left: int
    level_name: str
    phase: str
    previous_path: list = field(default_factory=list)   # the last shot's path, drawn faded while aiming
    aim: Aim | None = None                      # while a pull holds the bird
    hint: str = ""                              # the instruction before the first shot
    notice: str = ""                            # why the last drag was refused


@dataclass
class FrameView:
    game: GameView
    joints: dict[str, float]
    finger_px: tuple[float, float] | None       # Darwin's fingertip over the screen, when shown
    finger_on_screen: bool
    speech: str
    thought: str = ""                           # his thought bubble while he thinks
    status: str = ""                            # whose turn it is
    darwins_turn: bool = False                  # he thinks or moves: a touch interrupts him


def colour_of(kind: str, material: str, type_: str, health: float) -> tuple[int, int, int]:
    """Material (or kind) colour, darkened as the object loses health."""
    if kind == "bird":
        base = BIRD_COLOURS.get(type_, BIRD_COLOURS["BirdRed"])
    else:
        base = KIND_COLOURS.get(kind) or MATERIAL_COLOURS.get(material or kind, (180, 180, 180))
    shade = 0.45 + 0.55 * max(0.0, min(1.0, health))
    return tuple(int(c * shade) for c in base)


def hud_label(phase: str, level_name: str) -> str:
    return {"won": "Level cleared!", "lost": "Out of birds"}.get(phase, level_name)


def band_anchors_px(screen: Screen) -> list[tuple[float, float]]:
    ax, ay = screen.anchor
    return [screen.world_to_px((ax + dx, ay + dy)) for dx, dy in BAND_ANCHORS]


def aim_line_px(screen: Screen, aim: Aim) -> tuple[tuple[float, float], tuple[float, float]]:
    """The aim line: from the launch anchor in the direction the bird will fly, longer for more power,
    clipped to the screen."""
    bx, by = screen.bird_px()
    length = AIM_MIN_PX + AIM_PER_POWER_PX * aim.power
    a = math.radians(aim.angle)
    end = (bx + length * math.cos(a), by - length * math.sin(a))
    clipped = clip_segment((bx, by), end)
    return clipped if clipped is not None else ((bx, by), (bx, by))


def on_screen(px, margin: float = 0.0) -> np.ndarray:
    """Which pixels (N, 2) lie on the screen, at least `margin` inside its edges."""
    px = np.asarray(px, dtype=float).reshape(-1, 2)
    return ((px[:, 0] >= margin) & (px[:, 0] <= SCREEN_W - margin)
            & (px[:, 1] >= margin) & (px[:, 1] <= SCREEN_H - margin))


def trajectory_px(screen: Screen, points) -> np.ndarray:
    """The pixels of a flight path's points (game world units) that lie on the screen: the path of a
    bird that left the level is not drawn on the bezel or in the air beside the tablet."""
    if len(points) == 0:
        return np.zeros((0, 2))
    px = screen.world_to_px(np.asarray(points, dtype=float).reshape(-1, 2))
    return px[on_screen(px)]


def drawable_fits(d, screen: Screen) -> bool:
    """A drawable lies wholly on the screen (a bird that flew off, a block that fell over the edge is
    not drawn on the bezel or the table)."""
    if d.circle is not None:
        cx, cy, r = d.circle
        return bool(on_screen(screen.world_to_px((cx, cy)), margin=r * screen.scale)[0])
    return bool(on_screen(screen.world_to_px(np.asarray(d.polygon, dtype=float))).all())


def still(d):
    """A drawable without its idle hop (a waiting bird drawn at rest): a view that draws it so sends
    nothing while the world is at rest."""
    if not d.hop:
        return d
    cx, cy, r = d.circle
    return dataclasses.replace(d, y=d.y - d.hop, circle=(cx, cy - d.hop, r), hop=0.0)


def clip_segment(p0, p1) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The part of the segment p0-p1 (pixels) on the screen (Liang-Barsky), None if none is."""
    x0, y0 = map(float, p0)
    dx, dy = float(p1[0]) - x0, float(p1[1]) - y0
    t0, t1 = 0.0, 1.0
    for p, q in ((-dx, x0), (dx, SCREEN_W - x0), (-dy, y0), (dy, SCREEN_H - y0)):
        if p == 0:
            if q < 0:
                return None
            continue
        t = q / p
        if p < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return None
    return (x0 + t0 * dx, y0 + t0 * dy), (x0 + t1 * dx, y0 + t1 * dy)


def session_frame(s) -> FrameView:
    """The frame the session (app.session.Session) shows now: the game with the bird held where the
    teacher's or Darwin's finger pulls it, Darwin's joints and finger, his words and whose turn it is."""
    with s.lock:
        game, screen = s.tablet.game, s.tablet.screen
        band = aim = None
        if s.drag is not None and s.drag.grabbed:
            band = pulled_bird_px(screen, s.drag.now_px)
        elif s.phase == "moving" and s.body.finger_on_screen():
            band = pulled_bird_px(screen, s.body.finger_px())
        drawables = game.drawables()
        if band is not None:
            drawables = [held_bird(d, screen, band) for d in drawables]
            reading = screen.launch_for_drag(screen.bird_px(), band)
            aim = None if isinstance(reading, str) else Aim(*reading)
        aiming = game.phase == "aiming"
        view = GameView(screen=screen, drawables=drawables, band_to_px=band,
                        trajectory=[] if aiming else game.trajectory, score=game.score,
                        birds_left=game.birds_left, level_name=s.level_name, phase=game.phase,
                        previous_path=s.previous_path if aiming else [], aim=aim,
                        hint=s.hint(), notice=s.notice())
        darwin_touching = s.phase in ("moving", "retreating")
        return FrameView(game=view, joints=s.body.joints(),
                         finger_px=s.body.finger_px() if darwin_touching else None,
                         finger_on_screen=darwin_touching and s.body.finger_on_screen(),
                         speech=s.speech(), thought=s.thought(), status=s.turn_status(),
                         darwins_turn=s.phase in ("thinking", "moving"))


def pulled_bird_px(screen, finger_px) -> tuple[float, float]:
    """Where the pulled bird is drawn: under the finger, at most a full pull from the anchor."""
    bx, by = screen.bird_px()
    dx, dy = finger_px[0] - bx, finger_px[1] - by
    length = math.hypot(dx, dy)
    if length <= DRAG_RADIUS_PX:
        return float(finger_px[0]), float(finger_px[1])
    f = DRAG_RADIUS_PX / length
    return bx + dx * f, by + dy * f


def held_bird(d, screen, at_px):
    """The ready bird drawn where the finger holds it (other drawables unchanged)."""
    if d.kind != "bird" or d.state != "ready":
        return d
    x, y = screen.px_to_world(at_px)
    return dataclasses.replace(d, x=x, y=y, circle=(x, y, d.circle[2]))
