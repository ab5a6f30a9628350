"""`teachpad robot reach`: can Darwin's right hand play every bundled level? For each level the slingshot
pull area (every drag `web_tablet.screen.drag_for_launch` gives, from the bird out to a full-power pull
in any launch direction) is checked point by point (on the screen and at hover height) with the arm
IK, and whole touches to full-power pulls are planned; the report gives the worst fingertip gap.

It lives in app/ because it joins the tablet game's levels and screen with the robot."""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np

from app import tablet_space
from robot.gesture import HOVER_HEIGHT_M, plan_touch
from robot.ik import REACH_TOL_M, solve_arm
from robot.model import ARM_JOINTS, SITTING_POSE, DarwinModel
from robot.scene import Scene, SceneError, default_scene
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.screen import MIN_POWER, Screen

ANGLES_DEG = tuple(float(a) for a in np.arange(-75.0, 90.1, 15.0))   # launch directions checked
POWERS = (MIN_POWER, 0.25, 0.5, 0.75, 1.0)
TOUCH_ANGLES_DEG = (-60.0, -30.0, 0.0, 30.0, 60.0, 85.0)             # whole touches planned (full power)


@dataclass
class LevelReach:
    level: str
    bird_px: tuple[float, float]
    points: int                  # screen points checked (each on the screen and at hover height)
    touches: int                 # whole touches planned
    worst_error_m: float
    worst_px: tuple[float, float]
    reachable: bool


def pull_area_px(screen: Screen) -> list[tuple[float, float]]:
    """The bird and the pull end points of the launch grid (screen pixels)."""
    ends = [screen.drag_for_launch(a, p)[1] for a in ANGLES_DEG for p in POWERS]
    return [screen.bird_px()] + ends


def level_reach(name: str, screen: Screen, scene: Scene, model: DarwinModel) -> LevelReach:
    rest = np.array([SITTING_POSE[n] for n in ARM_JOINTS["right"]])
    worst, worst_px = 0.0, screen.bird_px()
    q = rest
    points = pull_area_px(screen)
    for px in points:
        u, v = tablet_space.px_to_uv(px)
        for height in (HOVER_HEIGHT_M, 0.0):
            r = solve_arm(scene.uv_to_torso(u, v, height), "right", q, model)
            q = r.q
            if r.error_m > worst:
                worst, worst_px = r.error_m, px
    for angle in TOUCH_ANGLES_DEG:
        start, end = screen.drag_for_launch(angle, 1.0)
        traj = plan_touch(tablet_space.px_to_uv(start), tablet_space.px_to_uv(end), scene, "right", model=model)
        if traj.worst_error_m > worst:
            worst, worst_px = traj.worst_error_m, end
    return LevelReach(level=name, bird_px=tuple(map(float, screen.bird_px())), points=len(points),
                      touches=len(TOUCH_ANGLES_DEG), worst_error_m=float(worst),
                      worst_px=tuple(map(float, worst_px)), reachable=worst <= REACH_TOL_M)


def reach_report(scene: Scene | None = None) -> list[LevelReach]:
    scene = scene or default_scene()
    model = DarwinModel()
    out = []
    for path in bundled_level_paths():
        level = load_level(path)
        out.append(level_reach(path.stem, Screen.from_level(level), scene, model))
    return out


def run_reach(args) -> int:
    try:
        scene = Scene.load(args.scene) if args.scene else None
    except (OSError, SceneError) as e:
        print(f"teachpad robot reach: {e}")
        return 2
    report = reach_report(scene)
    if args.json:
        print(json.dumps({"tolerance_m": REACH_TOL_M, "arm": "right", "levels": [asdict(r) for r in report]}, indent=2))
    else:
        print(f"right hand over the slingshot pull area (tolerance {REACH_TOL_M * 1000:.1f} mm):")
        for r in report:
            mark = "reachable" if r.reachable else "OUT OF REACH"
            print(f"  {r.level:<16} bird at ({r.bird_px[0]:.0f}, {r.bird_px[1]:.0f}) px  {r.points} points, "
                  f"{r.touches} touches  worst gap {r.worst_error_m * 1000:.3f} mm at "
                  f"({r.worst_px[0]:.0f}, {r.worst_px[1]:.0f}) px  {mark}")
    return 0 if all(r.reachable for r in report) else 1


def register(robot_sub) -> None:
    """Add `reach` to the `teachpad robot` subcommands."""
    p = robot_sub.add_parser("reach", help="is the slingshot pull area of every bundled level within reach?")
    p.add_argument("--scene", help="a scene file with another tablet pose (default: robot_assets/scene.json)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run_reach)
