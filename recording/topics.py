"""The topics of a session recording: name, JSON schema, and whether an event changes the case library.

One table, `TOPICS`, is the single source of truth: the recorder registers channels from it, the
README's "Recordings" section documents it, replay and the log summary read the same field names, and
the tests validate recorded messages against these schemas. Every message is JSON with a jsonschema
schema. Foxglove's well-known types (`foxglove.FrameTransforms`, `foxglove.JointStates`,
`foxglove.RobotDescription`) use Foxglove's exact schema names and field names, because Foxglove
recognises a type by its schema name. Our own schemas allow extra fields, so a producer may add
information without a format change; a breaking change bumps `LOG_FORMAT_VERSION`. `encode()` is how
every message is written (compact JSON), by the writer and by recovery alike.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

LOG_FORMAT_VERSION = "1"
SCHEMA_PACKAGE = "teachpad"

_STR = {"type": "string"}
_INT = {"type": "integer"}
_NUM = {"type": ["number", "null"]}  # null where a value is not finite (JSON has no NaN)
_BOOL = {"type": "boolean"}
_XML = {"type": "string", "description": "the packet's XML, verbatim as sent"}
_RECOVERED = {"type": "boolean", "description": "true: added by recovery from the library file"}
_VALUES = {"type": "object", "description": "feature name -> value (number, string, bool or list)"}
_PROVENANCE = {"type": "object", "description": "as the library stores it: source, level, session, time",
               "properties": {"source": _STR, "level": _STR, "session": _STR, "time": {"type": "number"}}}
_OUTCOME = {
    "type": "object",
    "properties": {"score": _NUM, "log_score": _NUM, "killed": _INT, "success": _BOOL},
    "required": ["score"],
    "description": "the shot's outcome as the learner stores it (score gained, targets killed)",
}
_TIME = {  # Foxglove's time: seconds and nanoseconds since the Unix epoch
    "type": "object", "title": "time",
    "properties": {"sec": {"type": "integer", "minimum": 0},
                   "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
    "required": ["sec", "nsec"],
}
_VEC3 = {"title": "foxglove.Vector3", "type": "object",
         "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
         "required": ["x", "y", "z"]}
_QUAT = {"title": "foxglove.Quaternion", "type": "object",
         "properties": {k: {"type": "number"} for k in "xyzw"}, "required": ["x", "y", "z", "w"]}


_PRIMITIVE = {"type": "object", "description": "a foxglove cube, sphere or cylinder primitive",
              "properties": {"pose": {"title": "foxglove.Pose", "type": "object",
                                      "properties": {"position": _VEC3, "orientation": _QUAT},
                                      "required": ["position", "orientation"]},
                             "size": _VEC3,
                             "color": {"title": "foxglove.Color", "type": "object",
                                       "properties": {k: {"type": "number"} for k in "rgba"},
                                       "required": list("rgba")}},
              "required": ["pose", "size", "color"]}


_SCENE_UPDATE = {
    "title": "foxglove.SceneUpdate", "description": "Geometry for Foxglove's 3D panel.", "type": "object",
    "properties": {"deletions": {"type": "array", "items": {"type": "object"}}, "entities": {"type": "array", "items": {
        "title": "foxglove.SceneEntity", "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": _STR, "id": _STR, "frame_locked": _BOOL,
                       "lifetime": {"type": "object", "title": "duration", "properties": {"sec": _INT, "nsec": _INT}},
                       **{kind: {"type": "array", "items": _PRIMITIVE} for kind in ("cubes", "spheres", "cylinders")}},
        "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "cubes", "spheres", "cylinders"]}}},
    "required": ["deletions", "entities"]}


def _own(name: str, description: str, properties: dict, required: list[str]) -> dict:
    return {"title": f"{SCHEMA_PACKAGE}.{name}", "description": description, "type": "object",
            "properties": properties, "required": required}


def _list(items: dict) -> dict:
    return {"type": "array", "items": items}


@dataclass(frozen=True)
class Topic:
    name: str
    schema: dict
    library_changing: bool  # flushed (and the caller waits for it) right after it is written
    description: str

    @property
    def schema_name(self) -> str:
        return self.schema["title"]


_TOPICS = [
    Topic("/tablet/state", _own("TabletState", "A state packet of the tablet.", {
        "seq": _INT, "time": _NUM, "level": _STR, "attempt": _INT, "score": _NUM,
        "birds_left": _INT, "pigs_left": _INT, "phase": _STR, "xml": _XML}, ["xml"]),
        False, "every state packet (raw XML) with its header numbers for plots"),
    Topic("/tablet/touch", _own("TouchPacket", "A touch packet: a drag on the tablet and the game's reading.", {
        "seq": _INT, "source": {"type": "string", "enum": ["teacher", "robot"]}, "level": _STR,
        "attempt": _INT, "accepted": _BOOL, "angle": _NUM, "power": _NUM, "reason": _STR,
        "duration_s": _NUM, "xml": _XML}, ["source", "xml"]),
        False, "every touch packet (raw XML), teacher's or Darwin's"),
    Topic("/tablet/shot_result", _own("ShotResult", "A shot-result packet.", {
        "seq": _INT, "touch_seq": _INT, "level": _STR, "attempt": _INT, "score_gained": _NUM,
        "score": _NUM, "pigs_killed": _INT, "blocks_destroyed": _INT, "won": _BOOL, "lost": _BOOL,
        "xml": _XML}, ["xml"]),
        False, "every shot result (raw XML) with score and pigs killed"),
    Topic("/learner/case_added", _own("CaseAdded", "A demonstration committed to the case library.", {
        "case_id": _INT, "library_size": _INT, "state_xml": _XML, "touch_xml": _XML,
        "provenance": _PROVENANCE, "problem": _VALUES, "solution": _VALUES, "recovered": _RECOVERED},
        ["case_id", "library_size", "state_xml", "touch_xml", "provenance"]),
        True, "a case committed: both packets, provenance, its encoded problem and solution"),
    Topic("/learner/case_revised", _own("CaseRevised", "The outcome of a case's shot, stored with the case.", {
        "case_id": _INT, "outcome": _OUTCOME, "result_xml": _XML, "recovered": _RECOVERED,
        "replayed": {"type": "boolean", "description": "true: the shot was in flight at a stop, and its "
                                                       "outcome replayed from its stored packets at the next start"}},
        ["case_id", "outcome"]),
        True, "a case's outcome filled in when its shot resolved"),
    Topic("/learner/trial", _own("Trial", "One of Darwin's attempts, stored beside the demonstrations.", {
        "trial_id": _INT, "state_xml": _XML, "touch_xml": _XML, "provenance": _PROVENANCE,
        "outcome": _OUTCOME, "result_xml": _XML, "retrieved": _list(_INT),
        "reused": {"type": ["integer", "null"], "description": "the case id stored as the one reused"},
        "strategy": _STR, "level": _STR, "recovered": _RECOVERED},
        ["state_xml", "touch_xml", "provenance", "outcome"]),
        True, "a Darwin shot with its outcome, the cases it reused and the strategy"),
    Topic("/learner/retrieval", _own("Retrieval", "A retrieval: the query, the k cases found and why.", {
        "strategy": _STR, "k": _INT, "state_xml": _XML, "query": _VALUES, "case_ids": _list(_INT),
        "distances": _list(_NUM), "weights": {"type": "object"}, "confidence": _NUM,
        "solution": _VALUES, "seed": {"type": ["integer", "null"], "description": "what broke ties"},
        "fit": {"type": "integer", "description": "the number of the fit that answered"}},
        ["strategy", "case_ids", "distances"]),
        False, "the state (replay re-runs it), retrieved ids, distances, weights, confidence, solution"),
    Topic("/learner/weights", _own("Weights", "Retrieval weights after a fit.", {
        "weights": {"type": "object", "description": "feature name -> weight"},
        "n_cases": {"type": "integer", "description": "the first n demonstrations the fit saw"},
        "n_trials": {"type": "integer", "description": "the first n trials the fit saw"},
        "fit": {"type": "integer", "description": "fits of this retriever so far, this one included"},
        "method": _STR}, ["weights"]),
        True, "the learned retrieval weights after every fit (plot `.weights.<feature>`)"),
    Topic("/learner/spec", _own("FeatureSpec", "The feature spec applied to the library.", {
        "xml": {"type": "string"}, "sha256": _STR, "task": _STR, "re_encoded": _INT},
        ["xml", "sha256"]),
        True, "each feature spec applied during the session, full XML (the starting one is an attachment)"),
    Topic("/learner/metrics", _own("LearnerMetrics", "Running totals for plots, derived by the recorder.", {
        "library_size": _INT, "demonstrations": _INT, "trials": _INT, "revised": _INT,
        "last_trial_score": _NUM, "last_trial_log_score": _NUM, "mean_trial_log_score": _NUM,
        "trial_success_rate": _NUM}, ["library_size", "demonstrations", "trials"]),
        False, "library size, demonstrations, trials, scores: plot these in Foxglove"),
    Topic("/session/mode", _own("ModeChange", "The session's mode, level or learner setting changed.", {
        "mode": _STR, "level": _STR, "level_index": _INT, "strategy": _STR, "k": _INT},
        ["mode", "level"]),
        False, "mode (teach / darwin / together), level, strategy and k, on every change"),
    Topic("/session/event", _own("SessionEvent", "Something that happened in the session.", {
        "event": _STR, "details": {"type": "object"}}, ["event"]),
        False, "session start / end, turns, interruptions, requests for help, errors"),
    Topic("/robot/motion", _own("RobotMotion", "A motion Darwin was commanded: the replayable trajectory.", {
        "motion_id": _INT, "kind": _STR, "arm": _STR, "start_px": _list({"type": "number"}),
        "end_px": _list({"type": "number"}), "joint_names": _list(_STR), "times": _list({"type": "number"}),
        "positions": _list(_list({"type": "number"})), "touch_down_t": _NUM, "lift_t": _NUM,
        "reach_error_m": _NUM, "cancelled": _BOOL}, ["kind", "joint_names", "times", "positions"]),
        False, "each commanded motion: joint names, times, positions, touch-down and lift times"),
    Topic("/robot/behavior", _own("RobotBehavior", "Darwin's social behaviour: emotion, speech, gesture.", {
        "event": _STR, "emotion": _STR, "speech": _STR, "gesture": _STR}, ["emotion"]),
        False, "emotion, speech line and gesture, with the event that chose them"),
    Topic("/robot/joint_states", {
        "title": "foxglove.JointStates", "description": "Darwin's joint positions (rad).", "type": "object",
        "properties": {"timestamp": _TIME, "joints": _list({
            "title": "foxglove.JointState", "type": "object",
            "properties": {"name": _STR, "position": {"type": "number"}, "velocity": {"type": "number"},
                           "effort": {"type": "number"}},
            "required": ["name"]})},
        "required": ["timestamp", "joints"]},
        False, "joint positions at up to 30 Hz while moving, 1 Hz at rest"),
    Topic("/tf", {
        "title": "foxglove.FrameTransforms", "description": "Link transforms from Darwin's kinematics.",
        "type": "object",
        "properties": {"transforms": _list({
            "title": "foxglove.FrameTransform", "type": "object",
            "properties": {"timestamp": _TIME, "parent_frame_id": _STR, "child_frame_id": _STR,
                           "translation": _VEC3, "rotation": _QUAT},
            "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]})},
        "required": ["transforms"]},
        False, "world -> torso and parent link -> child link for every URDF joint, with each joint state"),
    Topic("/robot/model", _SCENE_UPDATE, False,
          "the URDF's boxes, spheres and cylinders once at start, one entity per link frame"),
    Topic("/scene/room", _SCENE_UPDATE, False, "table, chair, tablet and its screen once at start, in `world`"),
    Topic("/robot_description", {
        "title": "foxglove.RobotDescription", "description": "Darwin's URDF, embedded.", "type": "object",
        "properties": {"url": _STR, "format": _STR,
                       "data": {"type": "string", "contentEncoding": "base64"}},
        "required": ["url", "format", "data"]},
        False, "the URDF once at start (base64), for Foxglove's 3D panel"),
    Topic("/link/udp", _own("UdpLink", "The UDP link's counters (app.udp), when they change.", {
        **{name: _INT for name in ("sent", "received", "foreign", "unsigned", "malformed", "oversized",
                                   "rejected")}, "last_error": _STR}, ["sent", "received", "foreign"]),
        False, "the UDP link's counters: datagrams sent, taken, and dropped by reason, at most 1 Hz"),
]

TOPICS: dict[str, Topic] = {t.name: t for t in _TOPICS}


def topic(name: str) -> Topic:
    """The topic called `name`; a clear error for a name that is not in the table."""
    try:
        return TOPICS[name]
    except KeyError:
        raise ValueError(f"unknown recording topic {name!r}; known: {', '.join(TOPICS)}") from None


def encode(payload: dict) -> bytes:
    """Compact JSON; a non-finite float (which JSON cannot hold) becomes null."""
    try:
        return json.dumps(payload, separators=(",", ":"), allow_nan=False).encode()
    except ValueError:
        return json.dumps(_finite(payload), separators=(",", ":"), allow_nan=False).encode()


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value
