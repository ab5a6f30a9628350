"""Darwin in the session: plays his motions at the loop's rate (a touch on the tablet planned by
robot.gesture, the retreat after an interruption, emotion gestures of robot.behaviour), turns his head
toward what he watches, and reports the moments the session acts on: `first-frame` (the first motion
frame of a new touch), `touch-down` (his finger reaches the screen), `lift` (it leaves: the drag is
delivered to the tablet) and `done`."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app import tablet_space
from robot import gesture, ik
from robot.behaviour import Behaviours, event_for_shot
from robot.model import ARM_JOINTS, SITTING_POSE, DarwinModel
from robot.scene import Scene as Room

REACTION_SECONDS = 1.5   # Darwin's reaction plays this long before his next turn starts


@dataclass
class Reaction:
    event: str
    emotion: str
    speech: str
    gesture: str


class MotionPlayer:
    def __init__(self, room: Room, model: DarwinModel | None = None, seed: int = 0):
        self.room = room
        self.model = model or DarwinModel()
        self._planning_model = DarwinModel(self.model.urdf_path)  # pinocchio data is per thread
        self.behaviours = Behaviours(seed=seed, scene=room, model=self.model)
        self._joints = dict(SITTING_POSE)
        self._traj = None            # the touch or retreat trajectory being played
        self._kind = ""
        self._t = 0.0
        self._fired: set[str] = set()
        self._gesture = None
        self._gesture_t = 0.0
        self._motion_id = 0

    # ---- state ----------------------------------------------------------------------------------
    @property
    def moving(self) -> bool:
        return self._traj is not None or self._gesture is not None

    def joints(self) -> dict[str, float]:
        return dict(self._joints)

    def finger_world(self) -> np.ndarray:
        arm = self._traj.arm if self._traj is not None else "right"
        tip = self.model.fk(arm, [self._joints[n] for n in ARM_JOINTS[arm]])
        return self.room.torso_to_world(tip)

    def finger_px(self) -> tuple[float, float]:
        return tablet_space.world_to_px(self.room.tablet, self.finger_world())

    def finger_on_screen(self) -> bool:
        t = self._traj
        return t is not None and self._kind == "touch" and t.touching(self._t)

    def drag_seconds(self) -> float:
        t = self._traj
        return float(t.t_lift - t.t_touch_down) if t is not None else 0.0

    # ---- commands -------------------------------------------------------------------------------
    def plan(self, start_px, end_px, current: dict[str, float] | None = None):
        """Plan the drag from `start_px` to `end_px` (a robot.gesture.TouchTrajectory). Seconds of IK at
        worst, so the session calls it on the learner thread, with a model of that thread's own."""
        return gesture.plan_touch(tablet_space.px_to_uv(start_px), tablet_space.px_to_uv(end_px),
                                  scene=self.room, current=current or dict(SITTING_POSE),
                                  model=self._planning_model)

    def play_touch(self, traj, start_px, end_px) -> dict:
        """Start a planned drag; returns the motion (for observers)."""
        self._start(traj, "touch")
        return self._describe(traj, "touch", start_px, end_px, cancelled=False)

    def drop_touch(self) -> bool:
        """Forget a touch that waits for a gesture and has not begun (nothing to retreat from)."""
        if self._traj is not None and self._kind == "touch" and "first-frame" not in self._fired:
            self._traj = None
            return True
        return False

    def retreat(self) -> dict:
        """Stop the touch at once and take the arm back to rest."""
        if self._traj is None or self._kind != "touch":
            return self._describe(None, "retreat", None, None, cancelled=True)
        traj = self._traj.cancel(self._t)
        self._start(traj, "retreat")
        return self._describe(traj, "retreat", None, None, cancelled=True)

    def watch(self, px) -> None:
        """Look at a point of the screen (the teacher's finger) while not playing a motion."""
        if self._traj is None:
            pan, tilt = ik.look_at(self.room.world_to_torso(tablet_space.px_to_world(self.room.tablet, px)),
                                   self.model)
            self._joints.update(head_pan=pan, head_tilt=tilt)

    def behave(self, event: str) -> Reaction:
        """Darwin's behaviour for a session event (robot.behaviour.EVENTS): the gesture starts now
        unless his arm is busy with a touch; the speech and emotion are returned."""
        b = self.behaviours.react(event, self._joints)
        if self._traj is None:
            self._gesture, self._gesture_t = b.motion, 0.0
        return Reaction(event, b.emotion, b.speech, b.gesture)

    def react(self, who: str, result) -> Reaction:
        """Darwin's reaction to a resolved shot (`who`: teacher or robot)."""
        return self.behave(event_for_shot(who, won=result.won, lost=result.lost,
                                          pigs_killed=result.pigs_killed, score_gained=result.score_gained))

    def rest_pose(self) -> dict[str, float]:
        """The pose Darwin rests in once his gesture (if any) has played out: a touch planned now
        starts and ends there, so it never freezes a nod or a raised arm of the gesture."""
        g = self._gesture
        return dict(g.poses[-1]) if g is not None else self.joints()

    def reaction_seconds(self) -> float:
        """How long before his next turn: his reaction, and at least the rest of his gesture."""
        g = self._gesture
        left = g.duration - self._gesture_t if g is not None else 0.0
        return max(REACTION_SECONDS, left)

    # ---- playing --------------------------------------------------------------------------------
    def advance(self, dt: float) -> list[str]:
        """Move on by `dt` seconds; the moments passed (first-frame, touch-down, lift, done)."""
        out: list[str] = []
        if self._gesture is not None:   # a touch started during a gesture waits for it to end
            self._gesture_t += dt
            self._joints.update(self._gesture.sample(min(self._gesture_t, self._gesture.duration)))
            if self._gesture_t >= self._gesture.duration:
                self._gesture = None
            if self._traj is None or self._gesture is not None:
                return out
        if self._traj is not None:
            if "first-frame" not in self._fired:
                self._fired.add("first-frame")
                out.append("first-frame")
            else:
                self._t += dt
            traj = self._traj
            self._joints.update(traj.sample(min(self._t, traj.duration)))
            if self._kind == "touch":
                for name, at in (("touch-down", traj.t_touch_down), ("lift", traj.t_lift)):
                    if self._t >= at and name not in self._fired:
                        self._fired.add(name)
                        out.append(name)
            if self._t >= traj.duration:
                self._traj = None
                out.append("done")
        return out

    def _start(self, traj, kind: str) -> None:
        self._traj, self._kind, self._t = traj, kind, 0.0
        self._fired = set()
        if kind != "touch":   # a retreat is at once; a touch lets a gesture finish (see advance)
            self._gesture = None
        self._motion_id += 1

    def _describe(self, traj, kind, start_px, end_px, cancelled: bool) -> dict:
        if traj is None:
            names, times, positions = [], [], []
        else:
            names = list(traj.joint_names())
            times = [float(t) for t in traj.times]
            positions = np.hstack([traj.arm_q, traj.head_q]).tolist()
        return {"motion_id": self._motion_id, "kind": kind, "arm": "right",
                "start_px": list(start_px or []), "end_px": list(end_px or []), "joint_names": names,
                "times": times, "positions": positions,
                "touch_down_t": float(traj.t_touch_down) if kind == "touch" else None,
                "lift_t": float(traj.t_lift) if kind == "touch" else None,
                "reach_error_m": float(traj.worst_error_m) if traj is not None else None, "cancelled": cancelled}
