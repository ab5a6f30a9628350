"""Darwin's social behaviours: an event of the session (the teacher demonstrated, his shot succeeded, only
hit something or failed, the teacher is idle, he was interrupted, he is unsure, he thinks about his
shot, the level was won or lost) selects an emotion group (happy, sad, encouraging, attentive, waiting,
thinking); the group gives a short gesture (joint keyframes, minimum-jerk
interpolated, slowed down to the servos' speed) and a line of speech. Lines and gestures vary, seeded,
and never repeat back to back. The data lives in `robot_assets/behaviours.json`.
"""
from __future__ import annotations

import functools
import random
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import robot_assets
from robot.datafile import load_json
from robot.gesture import SPEED_FRACTION, min_jerk
from robot.ik import default_model, look_at
from robot.model import ARM_JOINTS, HEAD_JOINTS, SITTING_POSE, DarwinModel, mirror_joint
from robot.scene import Scene, default_scene

BEHAVIOURS_PATH = robot_assets.path("behaviours.json")
EMOTIONS = ("happy", "sad", "encouraging", "attentive", "waiting", "thinking")
EVENTS = ("teacher_demonstrated", "robot_succeeded", "robot_hit", "robot_failed", "teacher_idle", "interrupted",
          "ask_help", "thinking", "level_won", "level_lost")
MAX_BEHAVIOURS_BYTES = 200_000
_PEAK = 1.875                 # peak of d/dtau of the minimum-jerk profile
RETURN_S = 0.8                # from a gesture's last keyframe back to the sitting pose


class BehaviourError(ValueError):
    """A behaviours file that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class Keyframe:
    t: float                      # seconds from the start of the gesture (as authored; may be stretched)
    joints: dict[str, float]      # the joints this keyframe sets (others keep their previous value)


@dataclass
class GestureMotion:
    """A played gesture primitive: keyframe times (after slowing to the velocity limits) and full joint
    dictionaries; `sample(t)` interpolates with minimum jerk between keyframes."""
    name: str
    times: np.ndarray
    poses: list[dict[str, float]]

    def __post_init__(self):
        self._names = list(self.poses[0])
        self._values = np.array([[p[n] for n in self._names] for p in self.poses])

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def sample(self, t: float) -> dict[str, float]:
        t = min(max(float(t), 0.0), self.duration)
        i = min(max(int(np.searchsorted(self.times, t, side="right")) - 1, 0), len(self.times) - 2)
        t0, t1 = self.times[i], self.times[i + 1]
        s = float(min_jerk((t - t0) / (t1 - t0)))
        a, b = self._values[i], self._values[i + 1]
        return dict(zip(self._names, (a + (b - a) * s).tolist()))


@dataclass(frozen=True)
class Behaviour:
    event: str
    emotion: str
    speech: str
    gesture: str
    motion: GestureMotion


class Behaviours:
    """The behaviour repertoire with its own seeded random choices."""

    def __init__(self, seed: int | None = 0, path: Path | str | None = None, scene: Scene | None = None,
                 model: DarwinModel | None = None):
        self.data = load_behaviours(Path(path) if path else BEHAVIOURS_PATH)
        self.scene = scene or default_scene()
        self.model = model or default_model()
        self.rng = random.Random(seed)
        self._last: dict[str, str] = {}
        for emotion, group in self.data.emotions.items():  # refuse a bad keyframe now, not mid-session
            for name in group.gestures:
                self.motion(emotion, name)

    def _rule(self, event: str) -> EventRule:
        rule = self.data.events.get(event)
        if rule is None:
            raise ValueError(f"unknown behaviour event {event!r}; known: {', '.join(self.data.events)}")
        return rule

    def emotion_for(self, event: str) -> str:
        weights = self._rule(event).emotions
        names = list(weights)
        return self.rng.choices(names, weights=[weights[n] for n in names])[0]

    def _pick(self, key: str, options: list[str]) -> str:
        """A random option, not the one picked last time for this key (when there is a choice)."""
        pool = [o for o in options if o != self._last.get(key)] or options
        choice = self.rng.choice(pool)
        self._last[key] = choice
        return choice

    def react(self, event: str, current: dict[str, float] | None = None) -> Behaviour:
        """Emotion, speech line and gesture for `event`, the gesture starting from `current`."""
        emotion = self.emotion_for(event)
        group = self.data.emotions[emotion]
        own = self._rule(event).speech
        speech = self._pick(f"{event}/speech", own) if own else self._pick(f"{emotion}/speech", group.speech)
        name = self._pick(f"{emotion}/gesture", sorted(group.gestures))
        motion = self.motion(emotion, name, current)
        return Behaviour(event=event, emotion=emotion, speech=speech, gesture=name, motion=motion)

    def motion(self, emotion: str, name: str, current: dict[str, float] | None = None) -> GestureMotion:
        """The keyframes of one gesture resolved to joint angles and timed within the velocity limits;
        it starts at `current` (default: sitting) and ends in `rest_pose` of its last gaze target."""
        keys = self.data.emotions[emotion].gestures[name]
        frames = [self.resolve(k, f"emotions.{emotion}.gestures.{name}[{i}]") for i, k in enumerate(keys)]
        start = {**SITTING_POSE, **(current or {})}
        poses, times = [start], [0.0]
        authored = [0.0]
        for key in frames:
            poses.append({**poses[-1], **key.joints})
            authored.append(key.t)
        poses.append(self.rest_pose(next((k.look for k in reversed(keys) if k.look), "tablet")))
        authored.append(authored[-1] + RETURN_S)
        for i in range(1, len(poses)):
            dt = authored[i] - authored[i - 1]
            times.append(times[-1] + max(dt, self._min_duration(poses[i - 1], poses[i])))
        return GestureMotion(name=name, times=np.array(times), poses=poses)

    def rest_pose(self, look: str = "tablet") -> dict[str, float]:
        """Sitting, the head looking straight at `look` (teacher / tablet), no nod or shake left over."""
        pan, tilt = look_at(self.scene.world_to_torso(self._look_target(look)), self.model)
        return {**SITTING_POSE, "head_pan": pan, "head_tilt": tilt}

    def _min_duration(self, a: dict[str, float], b: dict[str, float]) -> float:
        v = self.model.velocity
        return max(abs(b[n] - a[n]) * _PEAK / (v[n] * SPEED_FRACTION) for n in a)

    def resolve(self, key: "RawKeyframe", where: str = "keyframe") -> Keyframe:
        """Turn a keyframe's arm shorthand and gaze target into joint angles. A gaze (with its offsets)
        is clipped to the head's range, since it depends on the room; an angle written out of range is
        an error naming the keyframe."""
        joints: dict[str, float] = {}
        for arm, q in key.arms.items():
            joints.update(zip(ARM_JOINTS[arm], q))
        if key.both is not None:  # the right arm's angles, mirrored onto the left (q_left = -q_right)
            joints.update(zip(ARM_JOINTS["right"], key.both))
            joints.update((mirror_joint(n), -v) for n, v in zip(ARM_JOINTS["right"], key.both))
        if key.head is not None:
            joints.update(zip(HEAD_JOINTS, key.head))
        bad = self.model.limit_violations(joints)
        if bad:
            raise BehaviourError(f"{self.data.source}: {where}: outside the joint limits: {'; '.join(bad)}")
        if key.look is not None:
            pan, tilt = look_at(self.scene.world_to_torso(self._look_target(key.look)), self.model)
            m = self.model
            joints.update(head_pan=float(np.clip(pan + key.pan_offset, m.lower["head_pan"], m.upper["head_pan"])),
                          head_tilt=float(np.clip(tilt + key.tilt_offset, m.lower["head_tilt"], m.upper["head_tilt"])))
        return Keyframe(t=key.t, joints=joints)

    def _look_target(self, look: str) -> np.ndarray:
        if look == "teacher":
            return self.scene.teacher_face
        return self.scene.tablet.uv_to_world(0.5, 0.5)  # "tablet"


# ---- the data file --------------------------------------------------------------------------------


@dataclass(frozen=True)
class RawKeyframe:
    t: float
    arms: dict[str, tuple[float, float, float]]
    both: tuple[float, float, float] | None
    look: str | None
    head: tuple[float, float] | None
    pan_offset: float
    tilt_offset: float


@dataclass(frozen=True)
class EmotionGroup:
    speech: list[str]
    gestures: dict[str, list[RawKeyframe]]


@dataclass(frozen=True)
class EventRule:
    emotions: dict[str, float]    # emotion -> choice weight
    speech: list[str]             # lines for this event; empty: the emotion's own lines


@dataclass(frozen=True)
class BehaviourData:
    events: dict[str, EventRule]
    emotions: dict[str, EmotionGroup]
    source: str = "<behaviours>"


def _numbers(value, n: int, where: str) -> tuple[float, ...]:
    try:
        out = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        out = ()
    if len(out) != n or not all(np.isfinite(out)):
        raise BehaviourError(f"{where} must be a list of {n} numbers, got {value!r}")
    return out


def _keyframe(doc, where: str) -> RawKeyframe:
    if not isinstance(doc, dict):
        raise BehaviourError(f"{where} must be an object")
    unknown = set(doc) - {"t", "right", "left", "both", "look", "head", "pan_offset", "tilt_offset"}
    if unknown:
        raise BehaviourError(f"{where}: unknown field(s) {', '.join(sorted(unknown))}")
    t = _numbers([doc.get("t")], 1, f"{where}.t")[0]
    arms = {a: _numbers(doc[a], 3, f"{where}.{a}") for a in ("right", "left") if a in doc}
    both = _numbers(doc["both"], 3, f"{where}.both") if "both" in doc else None
    look = doc.get("look")
    if look not in (None, "teacher", "tablet"):
        raise BehaviourError(f"{where}.look must be 'teacher' or 'tablet', got {look!r}")
    head = _numbers(doc["head"], 2, f"{where}.head") if "head" in doc else None
    if head is not None and look is not None:
        raise BehaviourError(f"{where}: give either look or head, not both")
    offsets = [_numbers([doc.get(k, 0.0)], 1, f"{where}.{k}")[0] for k in ("pan_offset", "tilt_offset")]
    return RawKeyframe(t, arms, both, look, head, *offsets)


@functools.lru_cache(maxsize=None)
def load_behaviours(path: Path) -> BehaviourData:
    source = str(path)
    doc = load_json(path, MAX_BEHAVIOURS_BYTES, BehaviourError)
    if not isinstance(doc, dict) or not isinstance(doc.get("emotions"), dict) or not isinstance(doc.get("events"), dict):
        raise BehaviourError(f"{source}: needs objects 'events' and 'emotions'")
    emotions = {}
    for name in EMOTIONS:
        g = doc["emotions"].get(name)
        where = f"{source}: emotions.{name}"
        if not isinstance(g, dict):
            raise BehaviourError(f"{where} is missing")
        speech = g.get("speech")
        if not isinstance(speech, list) or not speech or not all(isinstance(s, str) and s.strip() for s in speech):
            raise BehaviourError(f"{where}.speech must be a non-empty list of lines")
        gestures = g.get("gestures")
        if not isinstance(gestures, dict) or not gestures:
            raise BehaviourError(f"{where}.gestures must be a non-empty object")
        parsed = {}
        for gname, frames in gestures.items():
            if not isinstance(frames, list) or not frames:
                raise BehaviourError(f"{where}.gestures.{gname} must be a non-empty list of keyframes")
            parsed[gname] = [_keyframe(k, f"{where}.gestures.{gname}[{i}]") for i, k in enumerate(frames)]
            ts = [k.t for k in parsed[gname]]
            if any(b <= a for a, b in zip([0.0] + ts, ts)):
                raise BehaviourError(f"{where}.gestures.{gname}: keyframe times must increase from > 0, got {ts}")
        emotions[name] = EmotionGroup(speech=list(speech), gestures=parsed)
    events = {}
    for event in EVENTS:
        rule = doc["events"].get(event)
        where = f"{source}: events.{event}"
        w = rule.get("emotions") if isinstance(rule, dict) else None
        if not isinstance(w, dict) or not w:
            raise BehaviourError(f"{where}.emotions must map emotions to weights")
        for emo, weight in w.items():
            if emo not in EMOTIONS:
                raise BehaviourError(f"{where}.emotions: unknown emotion {emo!r}")
            if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight > 0:
                raise BehaviourError(f"{where}.emotions.{emo}: weight must be a positive number, got {weight!r}")
        speech = rule.get("speech", [])
        if not isinstance(speech, list) or not all(isinstance(x, str) and x.strip() for x in speech):
            raise BehaviourError(f"{where}.speech must be a list of lines")
        events[event] = EventRule(emotions={k: float(v) for k, v in w.items()}, speech=list(speech))
    return BehaviourData(events=events, emotions=emotions, source=source)


# ---- module-level repertoire for the session ------------------------------------------------------


@functools.lru_cache(maxsize=None)
def _default() -> Behaviours:
    return Behaviours(seed=0)


def event_for_shot(who: str, won: bool, lost: bool, pigs_killed: int, score_gained: float) -> str:
    """The behaviour event a resolved shot raises: the teacher's shot is a demonstration; Darwin's own
    succeeded if it won the level or killed a pig, hit something if it only scored, else it failed."""
    if who == "teacher":
        return "teacher_demonstrated"
    if who != "robot":
        raise ValueError(f"who must be 'teacher' or 'robot', got {who!r}")
    if won or pigs_killed > 0:
        return "robot_succeeded"
    return "robot_hit" if score_gained > 0 else "robot_failed"


class _Pairing:
    """The session asks for a reaction's speech and its gesture in two calls; the second call for an
    event returns the other half of the reaction the first one drew, so line and gesture match."""

    def __init__(self):
        self._open: dict[str, tuple[Behaviour, str]] = {}   # event -> (reaction, the half still owed)

    def take(self, event: str, half: str, current) -> Behaviour:
        owed = self._open.pop(event, None)
        if owed is not None and owed[1] == half:
            b = owed[0]
            if half == "gesture":  # start the gesture from where Darwin is now
                b = Behaviour(b.event, b.emotion, b.speech, b.gesture, _default().motion(b.emotion, b.gesture, current))
            return b
        b = _default().react(event, current)
        self._open[event] = (b, "speech" if half == "gesture" else "gesture")
        return b


_pairing = _Pairing()


def react(event: str, current: dict[str, float] | None = None) -> Behaviour:
    """A whole reaction (emotion, speech, gesture); a following `gesture_for(event)` plays its gesture."""
    return _pairing.take(event, "speech", current)


def gesture_for(event: str, current: dict[str, float] | None = None) -> GestureMotion:
    return _pairing.take(event, "gesture", current).motion


def speech_for(event: str) -> str:
    return _pairing.take(event, "speech", None).speech
