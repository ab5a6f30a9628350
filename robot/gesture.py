"""A touch gesture on the tablet as a timed joint trajectory, with the head following the fingertip.

From the current pose: move to hover above the start point, touch down, rest on the bird a moment,
drag to the end point at a human-like speed, hold to aim, lift, return. Every phase is time-scaled so
that no joint (arm or head) exceeds `SPEED_FRACTION` of its MX-28 velocity limit; the straight phases
near the screen are Cartesian (IK at every sample), the free moves are joint-space minimum-jerk. The
trajectory knows when the finger is on the screen (`t_touch_down`, `t_lift`) and how far any part of
the touch is from the screen point it aims at; `cancel(t)` turns it into a smooth retreat.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robot.ik import REACH_TOL_M, choose_arm, default_model, look_at, look_at_many, solve_arm
from robot.model import ARM_JOINTS, ARMS, HEAD_JOINTS, SITTING_POSE, DarwinModel, check_arm
from robot.scene import Scene, default_scene

HOVER_HEIGHT_M = 0.025       # fingertip height above the screen before touching down and after lifting
DRAG_SPEED_M_S = 0.06        # mean fingertip speed of a deliberate slingshot pull
PRESS_SPEED_M_S = 0.08       # mean speed of touching down and lifting off
DWELL_START_S = 0.3          # the finger rests on the bird before pulling
DWELL_END_S = 0.4            # and holds the pull to aim before letting go
SPEED_FRACTION = 0.6         # plan at this fraction of each servo's velocity limit
MIN_MOVE_S = 0.8             # shortest free move (hover -> rest, a retreat)
APPROACH_S = 1.3             # shortest reach from rest to hover: a pace a watching teacher can follow
SAMPLE_DT = 0.01             # trajectory sample period (s)
_PEAK = 1.875                # peak of d/dtau of the minimum-jerk profile
_GEOMETRY_SAMPLES = 24


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress s(tau) on [0, 1]: zero velocity and acceleration at both ends."""
    tau = np.minimum(np.maximum(tau, 0.0), 1.0)
    return tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)


def hermite5(p0, v0, p1, T: float, t: np.ndarray) -> np.ndarray:
    """Quintic from p0 with velocity v0 (zero acceleration) to p1 at rest, over duration T; rows per t."""
    p0, v0, p1 = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (p0, v0, p1))
    tau = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)[:, None]
    # unit slope at 0, zero acceleration at 0, and zero value, slope and acceleration at 1
    velocity_basis = tau - 6 * tau ** 3 + 8 * tau ** 4 - 3 * tau ** 5
    return p0 + v0 * T * velocity_basis + (p1 - p0) * min_jerk(tau)


@dataclass(frozen=True)
class Miss:
    """A key point of the touch the fingertip cannot reach, and by how much."""
    point: str                    # hover_start, start, end, hover_end
    uv: tuple[float, float]
    error_m: float


@dataclass
class TouchTrajectory:
    arm: str
    times: np.ndarray             # (N,) seconds from the start of the gesture
    arm_q: np.ndarray             # (N, 3) the arm's joints
    head_q: np.ndarray            # (N, 2) head pan, tilt
    tip_error: np.ndarray         # (N,) fingertip distance from the screen point it should touch (contact only)
    on_screen: np.ndarray         # (N,) bool: the fingertip is meant to touch the screen
    phases: list[tuple[str, float, float]]
    base: dict[str, float]        # the other joints, held still
    t_touch_down: float | None
    t_lift: float | None
    misses: list[Miss] = field(default_factory=list)
    scene: Scene | None = None
    model: DarwinModel | None = None

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def worst_error_m(self) -> float:
        """Largest fingertip distance from the screen point it should touch, over the whole contact."""
        return float(self.tip_error.max()) if len(self.tip_error) else 0.0

    @property
    def reached(self) -> bool:
        return self.worst_error_m <= REACH_TOL_M

    def joint_names(self) -> tuple[str, ...]:
        return ARM_JOINTS[self.arm] + HEAD_JOINTS

    def __post_init__(self):
        self._values = np.hstack([self.arm_q, self.head_q])

    def _segment(self, t: float) -> int:
        return min(max(int(np.searchsorted(self.times, t, side="right")) - 1, 0), len(self.times) - 2)

    def _interp(self, t: float) -> np.ndarray:
        """Arm and head joints at time t (clamped to the trajectory), linear between samples."""
        t = min(max(float(t), 0.0), self.duration)
        i = self._segment(t)
        t0, t1 = self.times[i], self.times[i + 1]
        w = 0.0 if t1 <= t0 else (t - t0) / (t1 - t0)
        return self._values[i] * (1 - w) + self._values[i + 1] * w

    def sample(self, t: float) -> dict[str, float]:
        """All 20 joints at time t."""
        out = dict(self.base)
        out.update(zip(self.joint_names(), map(float, self._interp(t))))
        return out

    def velocity(self, t: float) -> np.ndarray:
        """Arm and head joint velocities at time t (rad/s, the slope of the sample segment)."""
        i = self._segment(t)
        return (self._values[i + 1] - self._values[i]) / (self.times[i + 1] - self.times[i])

    def touching(self, t: float) -> bool:
        return self.t_touch_down is not None and self.t_touch_down <= t < (self.t_lift or np.inf)

    def cancel(self, t: float) -> "TouchTrajectory":
        """A retreat from wherever the arm is at time t: lift off along the screen normal (if near the
        screen), then back to the starting pose; it starts with the position and velocity the gesture had
        at t. Its clock starts at 0 = the moment of cancelling; `t_lift` is 0 if the finger was down."""
        return _retreat(self, float(np.clip(t, 0.0, self.duration)))


# ---------------------------------------------------------------------------------------------------


class _Builder:
    """Accumulates phases sample by sample, keeping the head on the fingertip."""

    def __init__(self, model: DarwinModel, arm: str, q_arm: np.ndarray, q_head: np.ndarray):
        self.model, self.arm = model, arm
        self.times = [0.0]
        self.arm_q = [np.asarray(q_arm, dtype=float)]
        self.head_q = [np.asarray(q_head, dtype=float)]
        self.err = [0.0]
        self.on = [False]
        self.phases: list[tuple[str, float, float]] = []

    @property
    def t(self) -> float:
        return self.times[-1]

    def add(self, name: str, arm_q: np.ndarray, head_q: np.ndarray, err: np.ndarray, on: bool, T: float):
        """Append the samples of one phase (first sample = the previous phase's last, dropped)."""
        n = len(arm_q) - 1
        ts = self.t + np.linspace(0.0, T, n + 1)[1:]
        self.phases.append((name, self.t, self.t + T))
        self.times += list(ts)
        self.arm_q += list(arm_q[1:])
        self.head_q += list(head_q[1:])
        self.err += list(err[1:])
        self.on += [on] * n

    def gaze(self, arm_q: np.ndarray) -> np.ndarray:
        """Head angles looking at the fingertip of each arm configuration."""
        return look_at_many(np.array([self.model.fk(self.arm, q) for q in arm_q]), self.model)


def _limits(model: DarwinModel, arm: str) -> np.ndarray:
    names = ARM_JOINTS[arm] + HEAD_JOINTS
    return np.array([model.velocity[n] for n in names]) * SPEED_FRACTION


def _duration(path_q: np.ndarray, vmax: np.ndarray, t_nominal: float) -> float:
    """Shortest minimum-jerk duration keeping d(q)/dt under vmax along a path sampled uniformly in s."""
    if len(path_q) < 2:
        return t_nominal
    dq_ds = np.abs(np.diff(path_q, axis=0)) * (len(path_q) - 1)
    return max(t_nominal, float(np.max(dq_ds / vmax)) * _PEAK * 1.05)


def _n_samples(T: float) -> int:
    return max(2, int(np.ceil(T / SAMPLE_DT)) + 1)


def _cartesian_phase(b: _Builder, name: str, p0, p1, speed: float, on: bool, vmax):
    """A straight fingertip line p0 -> p1 (torso frame) at mean `speed`, IK at every sample, head on the
    fingertip."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    length = float(np.linalg.norm(p1 - p0))

    def build(T, n):
        arm_q, err = _ik_line(b, p0, p1, min_jerk(np.linspace(0.0, 1.0, n)))
        return arm_q, b.gaze(arm_q), err

    # first guess from the end configuration, so the usual phase is sampled once
    q1 = solve_arm(p1, b.arm, b.arm_q[-1], b.model, local=True).q
    ends = np.vstack([np.hstack([b.arm_q[-1], b.head_q[-1]]), np.hstack([q1, b.gaze(q1[None])[0]])])
    arm_q, head_q, err, T = _timed(build, _duration(ends, vmax, max(length / speed, SAMPLE_DT)), vmax)
    b.add(name, arm_q, head_q, err, on, T)


def _timed(build, T: float, vmax: np.ndarray, limit: float = 1.0):
    """Sample a phase with `build(T, n) -> (arm_q, head_q, extra)` and lengthen T until no joint is faster
    than `limit * vmax`. When the last try is still too fast its samples are kept and only retimed
    (slower), so the result always respects the limits."""
    for _ in range(6):
        arm_q, head_q, extra = build(T, _n_samples(T))
        ratio = _speed_ratio(np.hstack([arm_q, head_q]), T, vmax) / limit
        if ratio <= 1.0:
            break
        T *= ratio * 1.02
    return arm_q, head_q, extra, T


def _speed_ratio(x: np.ndarray, T: float, vmax: np.ndarray) -> float:
    """Largest joint speed of uniformly timed samples x over duration T, as a fraction of vmax."""
    if len(x) < 2 or T <= 0:
        return 0.0
    return float(np.max(np.abs(np.diff(x, axis=0)) / (T / (len(x) - 1)) / vmax))


def _ik_line(b: _Builder, p0, p1, progress) -> tuple[np.ndarray, np.ndarray]:
    q = b.arm_q[-1]
    arm_q, err = [], []
    for s in progress:
        target = p0 + (p1 - p0) * s
        r = solve_arm(target, b.arm, q, b.model, local=True)
        q = r.q
        arm_q.append(q)
        err.append(r.error_m)
    return np.array(arm_q), np.array(err)


def _joint_phase(b: _Builder, name: str, q1_arm, head_end, vmax, t_min: float = MIN_MOVE_S):
    """A minimum-jerk joint move of the arm; the head blends from where it is to following the
    fingertip (head_end=None) or to a fixed pan/tilt (head_end given)."""
    q0_arm, h0 = b.arm_q[-1], b.head_q[-1]
    q1_arm = np.asarray(q1_arm, float)

    def path(s):
        arm_q = q0_arm + (q1_arm - q0_arm) * s[:, None]
        if head_end is None:
            head_q = h0 + (b.gaze(arm_q) - h0) * s[:, None]
        else:
            head_q = h0 + (np.asarray(head_end, float) - h0) * s[:, None]
        return arm_q, head_q

    geo = np.hstack(path(np.linspace(0.0, 1.0, _GEOMETRY_SAMPLES)))
    arm_q, head_q, _, T = _timed(lambda T, n: (*path(min_jerk(np.linspace(0.0, 1.0, n))), None),
                                 _duration(geo, vmax, t_min), vmax)
    b.add(name, arm_q, head_q, np.zeros(len(arm_q)), False, T)


def _key_point(scene: Scene, model: DarwinModel, arm: str, name: str, uv, height: float, q0,
               misses: list[Miss]):
    """A corner of the touch in the torso frame and its IK, seeded from the previous corner so the arm
    keeps one configuration throughout."""
    p = scene.uv_to_torso(uv[0], uv[1], height)
    r = solve_arm(p, arm, q0, model)
    if not r.reached:
        misses.append(Miss(name, (float(uv[0]), float(uv[1])), r.error_m))
    return p, r


def plan_touch(start_uv, end_uv, scene: Scene | None = None, arm: str | None = None,
               current: dict[str, float] | None = None, model: DarwinModel | None = None,
               hover_height: float = HOVER_HEIGHT_M, drag_speed: float = DRAG_SPEED_M_S) -> TouchTrajectory:
    """Plan a touch from `start_uv` to `end_uv` (normalised screen coordinates, origin top-left) from the
    pose `current` (default: the sitting pose), returning there afterwards. `arm=None` picks the arm
    that reaches both points best."""
    scene = scene or default_scene()
    model = model or default_model()
    pose = {**SITTING_POSE, **(current or {})}
    for uv in (start_uv, end_uv):
        if not all(np.isfinite(uv)) or len(uv) != 2:
            raise ValueError(f"screen point must be two finite numbers, got {uv!r}")
    p_start, p_end = scene.uv_to_torso(*start_uv), scene.uv_to_torso(*end_uv)
    if arm is None:
        arm = _choose_touch_arm(p_start, p_end, model)
    check_arm(arm)
    misses: list[Miss] = []
    rest_arm = np.array([pose[n] for n in ARM_JOINTS[arm]])
    hs, r_hs = _key_point(scene, model, arm, "hover_start", start_uv, hover_height, rest_arm, misses)
    s0, r_s0 = _key_point(scene, model, arm, "start", start_uv, 0.0, r_hs.q, misses)
    e0, r_e0 = _key_point(scene, model, arm, "end", end_uv, 0.0, r_s0.q, misses)
    he, _ = _key_point(scene, model, arm, "hover_end", end_uv, hover_height, r_e0.q, misses)
    rest_head = np.array([pose[n] for n in HEAD_JOINTS])
    vmax = _limits(model, arm)
    b = _Builder(model, arm, rest_arm, rest_head)
    _joint_phase(b, "approach", r_hs.q, None, vmax, t_min=APPROACH_S)
    _cartesian_phase(b, "touch_down", hs, s0, PRESS_SPEED_M_S, False, vmax)
    t_down = b.t
    _hold(b, "hold_start", DWELL_START_S)
    _cartesian_phase(b, "drag", s0, e0, drag_speed, True, vmax)
    _hold(b, "hold_end", DWELL_END_S)
    t_lift = b.t
    _cartesian_phase(b, "lift", e0, he, PRESS_SPEED_M_S, False, vmax)
    _joint_phase(b, "return", rest_arm, rest_head, vmax)
    on = np.array(b.on)
    err = np.where(_contact_mask(b.times, t_down, t_lift), b.err, 0.0)
    base = {k: v for k, v in pose.items() if k not in ARM_JOINTS[arm] + HEAD_JOINTS}
    return TouchTrajectory(arm=arm, times=np.array(b.times), arm_q=np.array(b.arm_q), head_q=np.array(b.head_q),
                           tip_error=err, on_screen=on, phases=b.phases, base=base, t_touch_down=t_down,
                           t_lift=t_lift, misses=misses, scene=scene, model=model)


def _contact_mask(times, t_down, t_lift) -> np.ndarray:
    times = np.asarray(times)
    return (times >= t_down - 1e-9) & (times <= t_lift + 1e-9)


def _hold(b: _Builder, name: str, T: float):
    """The finger rests where it is for T seconds."""
    n = _n_samples(T)
    b.add(name, np.repeat(b.arm_q[-1][None], n, 0), np.repeat(b.head_q[-1][None], n, 0),
          np.full(n, b.err[-1]), True, T)


def _choose_touch_arm(p_start, p_end, model: DarwinModel) -> str:
    if choose_arm(p_start, model=model) == choose_arm(p_end, model=model) == "right":
        return "right"
    worst = {a: max(solve_arm(p, a, None, model).error_m for p in (p_start, p_end)) for a in ARMS}
    return min(worst, key=worst.get)


# ---- cancelling -----------------------------------------------------------------------------------

RETREAT_S = 0.35             # time to lift off the screen when cancelled near it


def _retreat(traj: TouchTrajectory, t: float) -> TouchTrajectory:
    # a fresh instance (its own pinocchio Data): cancelling may happen on another thread than planning
    model = DarwinModel(traj.model.urdf_path) if traj.model is not None else default_model()
    scene = traj.scene or default_scene()
    arm = traj.arm
    vmax = _limits(model, arm)
    x_now = traj._interp(t)
    v_now = traj.velocity(t) if t < traj.duration else np.zeros(5)
    q_arm, q_head = x_now[:3], x_now[3:]
    rest_arm = traj.arm_q[-1]
    rest_head = traj.head_q[-1]
    tip = model.fk(arm, q_arm)
    u, v, height = scene.tablet.world_to_uv(scene.torso_to_world(tip))
    near = height < HOVER_HEIGHT_M - 1e-4 and 0.0 <= u <= 1.0 and 0.0 <= v <= 1.0
    touching = traj.touching(t)
    b = _Builder(model, arm, q_arm, q_head)
    if near:
        _lift_off(b, scene, tip, v_now, u, v, height, vmax)
        _joint_phase(b, "return", rest_arm, rest_head, vmax)
    else:
        _hermite_phase(b, "return", np.concatenate([q_arm, q_head]), v_now, np.concatenate([rest_arm, rest_head]), vmax)
    return TouchTrajectory(arm=arm, times=np.array(b.times), arm_q=np.array(b.arm_q), head_q=np.array(b.head_q),
                           tip_error=np.zeros(len(b.times)), on_screen=np.zeros(len(b.times), bool),
                           phases=b.phases, base=dict(traj.base), t_touch_down=None,
                           t_lift=0.0 if touching else None, misses=[], scene=scene, model=model)


def _lift_off(b: _Builder, scene: Scene, tip, v_joint, u, v, height, vmax):
    """Fingertip from where it is (with the velocity it has) to hover height above the same screen
    point, never into the screen; the head glides from its current motion onto the fingertip."""
    model, arm = b.model, b.arm
    _, J = model.arm_jacobian(arm, b.arm_q[-1])
    v_tip = J @ v_joint[:3]
    n_out = scene.normal_in_torso()
    goal = scene.uv_to_torso(u, v, HOVER_HEIGHT_M)
    surface = scene.uv_to_torso(u, v)
    gaze_goal = np.array(look_at(goal, model))

    def build(T, n):
        ts = np.linspace(0.0, T, n)
        path = hermite5(tip, v_tip, goal, T, ts)
        depth = (path - surface) @ n_out
        path = path + np.outer(np.maximum(-depth, 0.0), n_out)  # never below the screen surface
        arm_q, q = [], b.arm_q[-1]
        for p in path:
            q = solve_arm(p, arm, q, model, local=True).q
            arm_q.append(q)
        return np.array(arm_q), hermite5(b.head_q[-1], v_joint[3:], gaze_goal, T, ts), None

    # a retreat may use the servos' full speed
    arm_q, head_q, _, T = _timed(build, RETREAT_S, vmax, limit=1.0 / SPEED_FRACTION)
    b.add("lift_off", arm_q, head_q, np.zeros(len(arm_q)), False, T)


def _hermite_phase(b: _Builder, name: str, x0, v0, x1, vmax):
    """Joint-space quintic from the current position and velocity to rest."""
    lo = np.array([b.model.lower[j] for j in ARM_JOINTS[b.arm] + HEAD_JOINTS])
    hi = np.array([b.model.upper[j] for j in ARM_JOINTS[b.arm] + HEAD_JOINTS])

    def build(T, n):
        x = np.clip(hermite5(x0, v0, x1, T, np.linspace(0.0, T, n)), lo, hi)
        return x[:, :3], x[:, 3:], None

    T0 = _duration(np.linspace(x0, x1, _GEOMETRY_SAMPLES), vmax, MIN_MOVE_S)
    arm_q, head_q, _, T = _timed(build, T0, vmax, limit=1.0 / SPEED_FRACTION)
    b.add(name, arm_q, head_q, np.zeros(len(arm_q)), False, T)
