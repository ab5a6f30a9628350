"""Inverse kinematics: the fingertip of a 3-joint arm onto a point (position only, damped least squares
within the real joint limits), the head's pan/tilt so the camera looks at a point, and the choice of arm.

All points are in the torso frame (metres).
"""
from __future__ import annotations

import functools
import threading
from dataclasses import dataclass

import numpy as np

from robot.model import ARM_JOINTS, SITTING_POSE, DarwinModel, check_arm

REACH_TOL_M = 1e-3      # a target counts as reached when the fingertip is within this distance
_CONVERGED_M = 2e-6     # DLS stops refining below this error
_GOOD_ENOUGH_M = 1e-4   # stop trying further seeds below this
_DAMPING = 0.01         # DLS damping (m); J's singular values are ~0.1 m/rad away from singularities
_MAX_STEP = 0.35        # rad per iteration, keeps the linearisation honest far from the target
_SEEDS_PER_JOINT = 8
_SEEDS_TRIED = 8
_EYE3 = np.eye(3)


@dataclass(frozen=True)
class IKResult:
    arm: str
    q: np.ndarray          # (shoulder pitch, shoulder roll, elbow) in radians
    error_m: float         # distance from the reached fingertip position to the target
    reached: bool          # error_m <= REACH_TOL_M
    position: np.ndarray   # the fingertip position the solution gives

    def joints(self) -> dict[str, float]:
        return dict(zip(ARM_JOINTS[self.arm], map(float, self.q)))


_local = threading.local()


def default_model() -> DarwinModel:
    """One DarwinModel per thread (pinocchio Data is not shareable between threads)."""
    model = getattr(_local, "model", None)
    if model is None:
        model = _local.model = DarwinModel()
    return model


@functools.lru_cache(maxsize=None)
def _seeds(arm: str) -> tuple[np.ndarray, np.ndarray]:
    """A joint-space grid and its fingertip positions; the left grid is the mirror of the right one, so
    mirrored targets start from mirrored seeds."""
    model = default_model()
    right = model.arms["right"]
    axes = [np.linspace(lo, hi, _SEEDS_PER_JOINT) for lo, hi in zip(right.lower, right.upper)]
    grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T
    if arm == "left":
        chain = model.arms["left"]
        grid = np.clip(-grid, chain.lower, chain.upper)
    positions = np.array([model.fk(arm, q) for q in grid])
    return grid, positions


def _solve3(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A^-1 b for a 3x3 A by cofactors in plain floats (numpy's per-call overhead dominates at this size)."""
    (a11, a12, a13), (a21, a22, a23), (a31, a32, a33) = A.tolist()
    b1, b2, b3 = b.tolist()
    c11, c12, c13 = a22 * a33 - a23 * a32, a23 * a31 - a21 * a33, a21 * a32 - a22 * a31
    det = a11 * c11 + a12 * c12 + a13 * c13
    x1 = b1 * c11 + b2 * (a13 * a32 - a12 * a33) + b3 * (a12 * a23 - a13 * a22)
    x2 = b1 * c12 + b2 * (a11 * a33 - a13 * a31) + b3 * (a13 * a21 - a11 * a23)
    x3 = b1 * c13 + b2 * (a12 * a31 - a11 * a32) + b3 * (a11 * a22 - a12 * a21)
    return np.array((x1 / det, x2 / det, x3 / det))


def _dls(model: DarwinModel, arm: str, target: np.ndarray, q: np.ndarray, max_iter: int) -> tuple[np.ndarray, float]:
    chain = model.arms[arm]
    lo, hi = chain.lower, chain.upper
    q = np.minimum(np.maximum(np.asarray(q, dtype=float), lo), hi)
    p, J = model.arm_jacobian(arm, q)
    e = target - p
    err = float(np.sqrt(e @ e))
    for _ in range(max_iter):
        if err < _CONVERGED_M:
            break
        # damping shrinks near the target (Levenberg-Marquardt style) for fast final convergence
        lam2_eye = (_DAMPING * min(1.0, err / 0.02)) ** 2 * _EYE3
        dq = J.T @ _solve3(J @ J.T + lam2_eye, e)
        blocked = ((q <= lo) & (dq < 0)) | ((q >= hi) & (dq > 0))
        if blocked.any():  # let the free joints do the work instead of pushing into a limit
            Jf = J * ~blocked
            dq = Jf.T @ _solve3(Jf @ Jf.T + lam2_eye, e)
        step = float(np.max(np.abs(dq)))
        if step > _MAX_STEP:
            dq *= _MAX_STEP / step
        for _halving in range(6):  # backtrack until the error drops
            q_new = np.minimum(np.maximum(q + dq, lo), hi)
            p_new, J_new = model.arm_jacobian(arm, q_new)
            e_new = target - p_new
            err_new = float(np.sqrt(e_new @ e_new))
            if err_new < err:
                break
            dq *= 0.5
        else:
            break  # no descent direction left: a local minimum (out of reach) or blocked by the limits
        if err - err_new < 1e-6 and err > REACH_TOL_M:
            q, err = q_new, err_new
            break  # creeping along a limit far from the target
        q, J, e, err = q_new, J_new, e_new, err_new
    return q, err


def solve_arm(target_xyz, arm: str, q0=None, model: DarwinModel | None = None, max_iter: int = 40,
              local: bool = False) -> IKResult:
    """Joint angles putting `arm`'s hand tip on `target_xyz` (torso frame), within the joint limits.
    Starts from `q0` (the current arm angles; default the sitting pose's), then, if that does not reach,
    from the nearest grid seeds; `local=True` refines from `q0` only (no jump to another arm configuration, for tracking a
    path). When the target is out of reach the result is the closest point found and `error_m` says how
    far it is."""
    check_arm(arm)
    model = model or default_model()
    target = np.asarray(target_xyz, dtype=float).reshape(3)
    if not np.all(np.isfinite(target)):
        raise ValueError(f"IK target must be a finite point, got {target_xyz!r}")
    if local and q0 is None:
        raise ValueError("solve_arm(local=True) needs q0")
    # without a start, begin at the sitting pose's arm: the solution then keeps a natural posture
    rest = [SITTING_POSE[n] for n in ARM_JOINTS[arm]]
    starts = [np.asarray(rest if q0 is None else q0, dtype=float)]
    if not local:
        grid, positions = _seeds(arm)
        d = positions - target
        starts += list(grid[np.argsort(np.einsum("ij,ij->i", d, d))[:_SEEDS_TRIED]])
    best_q, best_err = None, np.inf
    same = 0
    for start in starts:
        q, err = _dls(model, arm, target, start, max_iter)
        # out of reach: further seeds keep finding the same closest point
        same = same + 1 if abs(err - best_err) < 1e-4 else 0
        if err < best_err:
            best_q, best_err = q, err
        if best_err < _GOOD_ENOUGH_M or (same >= 3 and best_err > 0.02):
            break
    position = model.fk(arm, best_q)
    err = float(np.linalg.norm(position - target))
    return IKResult(arm=arm, q=best_q, error_m=err, reached=err <= REACH_TOL_M, position=position)


def choose_arm(target_xyz, q0: dict[str, np.ndarray] | None = None, model: DarwinModel | None = None) -> str:
    """The arm that reaches `target_xyz` best; the right arm when both reach it (Darwin is right-handed)."""
    right = solve_arm(target_xyz, "right", (q0 or {}).get("right"), model)
    if right.reached:
        return "right"
    left = solve_arm(target_xyz, "left", (q0 or {}).get("left"), model)
    return "left" if left.error_m < right.error_m else "right"


def look_at(target_xyz, model: DarwinModel | None = None) -> tuple[float, float]:
    """(head_pan, head_tilt) pointing the camera's optical axis at `target_xyz` (torso frame), clipped to
    the head's limits."""
    pan, tilt = look_at_many(np.asarray(target_xyz, dtype=float).reshape(1, 3), model)[0]
    return float(pan), float(tilt)


def look_at_many(targets: np.ndarray, model: DarwinModel | None = None) -> np.ndarray:
    """`look_at` for an (N, 3) array of targets; returns (N, 2) pan, tilt. Exact: the camera sits in the
    head's pan plane, offset `camera_up` across its optical axis, so the axis is tangent to a circle of
    that radius around the tilt axis."""
    model = model or default_model()
    g = model.head_geometry
    t = np.asarray(targets, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(t)):
        raise ValueError("gaze target must be a finite point")
    pan = np.arctan2(t[:, 1], t[:, 0])
    r, h = np.hypot(t[:, 0], t[:, 1]), t[:, 2] - g.tilt_axis_height
    dist = np.maximum(np.hypot(r, h), g.camera_up * 1.0001)
    tilt = g.tilt_offset + np.arctan2(h, r) - np.arcsin(g.camera_up / dist)
    return np.column_stack([np.clip(pan, model.lower["head_pan"], model.upper["head_pan"]),
                            np.clip(tilt, model.lower["head_tilt"], model.upper["head_tilt"])])


def gaze_error_deg(pan: float, tilt: float, target_xyz, model: DarwinModel | None = None) -> float:
    """Angle between the camera's optical axis and the direction from the camera to `target_xyz`."""
    model = model or default_model()
    R, p = model.frame_pose("camera", {"head_pan": pan, "head_tilt": tilt})
    to_target = np.asarray(target_xyz, dtype=float) - p
    cos = float(R[:, 0] @ to_target / np.linalg.norm(to_target))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
