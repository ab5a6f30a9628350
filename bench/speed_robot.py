"""The robot part of `teachpad bench speed`: Darwin's arm IK per target, planning a whole touch, and the
fingertip's gap on the tablet, over the slingshot pull areas of the bundled levels (every launch
direction, up to a full-power pull); plus what the 30 Hz view costs per frame (a trajectory sample and
the gaze) and the retreat after an interruption."""
from __future__ import annotations

import statistics
import time

import numpy as np

from bench.speed import Measurement, median_seconds
from robot.gesture import HOVER_HEIGHT_M, plan_touch
from robot.ik import look_at, solve_arm
from robot.model import DarwinModel
from robot.scene import default_scene
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.screen import Screen, px_to_uv

SECTION = "robot"
ANGLES = (-60.0, -30.0, 0.0, 20.0, 40.0, 60.0, 85.0)
POWERS = (0.3, 0.65, 1.0)


def pull_drags() -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """(start, end) in screen coordinates (u, v) for a grid of launches on every bundled level."""
    drags = []
    for path in bundled_level_paths():
        screen = Screen.from_level(load_level(path))
        for a in ANGLES:
            for p in POWERS:
                start, end = screen.drag_for_launch(a, p)
                drags.append((px_to_uv(start), px_to_uv(end)))
    return drags


def _ik_numbers(model, scene, drags) -> list[Measurement]:
    targets = [scene.uv_to_torso(*uv, h) for d in drags for uv in d for h in (0.0, HOVER_HEIGHT_M)]
    times, errors = [], []
    for target in targets:
        t0 = time.perf_counter()
        r = solve_arm(target, "right", None, model)
        times.append(time.perf_counter() - t0)
        errors.append(r.error_m)
    # anywhere the arm can reach, not only the tablet: random joint angles through FK
    chain = model.arms["right"]
    rng = np.random.default_rng(0)
    anywhere = [model.fk("right", rng.uniform(chain.lower, chain.upper)) for _ in range(300)]
    wide = []
    for target in anywhere:
        t0 = time.perf_counter()
        solve_arm(target, "right", None, model)
        wide.append(time.perf_counter() - t0)
    return [
        Measurement(SECTION, f"arm IK per target (median of {len(targets)} pull-area points)",
                    statistics.median(times) * 1e3, "ms", "<= 1 ms"),
        Measurement(SECTION, "arm IK per target (worst pull-area point)", max(times) * 1e3, "ms", "<= 1 ms"),
        Measurement(SECTION, "arm IK per target anywhere in the workspace (median of 300)",
                    statistics.median(wide) * 1e3, "ms", "<= 1 ms"),
        Measurement(SECTION, "arm IK per target anywhere in the workspace (95th percentile)",
                    float(np.percentile(wide, 95)) * 1e3, "ms"),
        Measurement(SECTION, "IK fingertip gap over the pull areas (worst)", max(errors) * 1e3, "mm", "<= 1 mm"),
    ]


def _touch_numbers(model, scene, drags) -> list[Measurement]:
    times, worst, durations = [], 0.0, []
    trajs = []
    for start, end in drags:
        t0 = time.perf_counter()
        traj = plan_touch(start, end, scene, model=model)
        times.append(time.perf_counter() - t0)
        worst = max(worst, traj.worst_error_m)
        durations.append(traj.duration)
        trajs.append(traj)
    traj = trajs[len(trajs) // 2]
    t_mid = 0.5 * (traj.t_touch_down + traj.t_lift)
    return [
        Measurement(SECTION, f"plan a whole touch trajectory (median of {len(drags)} drags)",
                    statistics.median(times) * 1e3, "ms", "<= 30 ms"),
        Measurement(SECTION, "plan a whole touch trajectory (worst)", max(times) * 1e3, "ms", "<= 30 ms"),
        Measurement(SECTION, "fingertip gap on the screen while touching (worst)", worst * 1e3, "mm", "<= 1 mm",
                    note="all bundled levels, every planned drag"),
        Measurement(SECTION, "touch gesture duration (median)", statistics.median(durations), "s"),
        Measurement(SECTION, "cancel mid-drag: plan the retreat", median_seconds(lambda: traj.cancel(t_mid)) * 1e3,
                    "ms"),
        Measurement(SECTION, "sample the trajectory (one 30 Hz frame)",
                    median_seconds(lambda: traj.sample(t_mid), repeats=200) * 1e6, "us"),
    ]


def reachable_screen_cm2(model, scene, n_u: int = 32, n_v: int = 24) -> float:
    """Screen area the right hand reaches (touch and hover both within the IK tolerance)."""
    hits = 0
    for u in (np.arange(n_u) + 0.5) / n_u:
        for v in (np.arange(n_v) + 0.5) / n_v:
            r = solve_arm(scene.uv_to_torso(u, v), "right", None, model)
            hits += r.reached and solve_arm(scene.uv_to_torso(u, v, HOVER_HEIGHT_M), "right", r.q, model).reached
    w, h = scene.tablet.screen_size
    return hits / (n_u * n_v) * w * h * 1e4


def section() -> list[Measurement]:
    model = DarwinModel()
    scene = default_scene()
    drags = pull_drags()
    plan_touch(*drags[0], scene, model=model)  # warm the seed grids and caches
    out = _ik_numbers(model, scene, drags)
    out += _touch_numbers(model, scene, drags)
    target = scene.uv_to_torso(0.2, 0.8)
    out.append(Measurement(SECTION, "gaze IK (look_at) per target", median_seconds(lambda: look_at(target, model),
                                                                                 repeats=200) * 1e6, "us"))
    out.append(Measurement(SECTION, "screen area the right hand reaches", reachable_screen_cm2(model, scene), "cm2",
                           note=f"of {scene.tablet.screen_size[0] * scene.tablet.screen_size[1] * 1e4:.0f} cm2; "
                                "the pull areas lie inside it"))
    out.append(Measurement(SECTION, "arm FK (pinocchio) per call",
                           median_seconds(lambda: model.fk("right", [0.3, -0.3, 0.2]), repeats=200) * 1e6, "us"))
    return out
