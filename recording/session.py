"""Recording a workstation session: what the session publishes becomes recording messages.

`record_session()` opens the recording (spec, URDF and the starting library attached, the learner
settings as metadata), records the robot's description, the room and where the session stands, and
subscribes to the session's events (`attach_recorder`): joint states become `foxglove.JointStates` and
`/tf`, library events are completed with what the library stored (`recording.learner_state.as_stored`),
each level played and each spec applied is attached. At close it records what the library committed
that the session never announced, as recovery would. The session is any object with the workstation
session's `subscribe`, `learner` and mode fields; nothing of `app/` is imported.
"""
from __future__ import annotations

import logging
import os
from pathlib import Path

from recording.learner_state import LIBRARY_ATTACHMENT, SPEC_ATTACHMENT, as_stored, learner_metadata, library_snapshot
from recording.reader import read_log
from recording.reconcile import library_events
from recording.topics import TOPICS
from recording.writer import Attachment, Recorder, start_recording

log = logging.getLogger(__name__)
LIBRARY_TOPICS = ("/learner/case_added", "/learner/trial", "/learner/case_revised")  # read back from SQLite


def attach_recorder(session, recorder: Recorder, robot_stream=None, first_events=()):
    """Record everything `session` publishes (its `subscribe(callback)` hook, topics of
    `recording.topics`). Joint states arrive as `{"names": [...], "positions": [...]}` and are recorded
    as `foxglove.JointStates` plus `/tf` from the robot's kinematics; cases, trials and revisions are
    completed with what the session's library stored for them; each level file is attached the
    first time it is played (when the session has `levels`), each applied spec as `feature_spec-NN.xml`. `first_events` are (topic, payload) pairs
    handled as if published before everything else. Returns the unsubscribe function."""
    from recording.transforms import RobotStream

    stream = robot_stream or RobotStream(recorder)
    unknown: set[str] = set()
    attached: set[int] = set()
    specs = [0]  # specs applied so far, for their attachment names

    def on_event(name: str, payload: dict) -> None:
        if name == "/robot/joint_states" and "names" in payload:
            stream.update(dict(zip(payload["names"], map(float, payload["positions"]))))
            return
        if name not in TOPICS:
            if name not in unknown:  # say it once, not at 30 Hz
                unknown.add(name)
                log.warning("recorder: session topic %s is not a recording topic; not recorded", name)
            return
        if name in LIBRARY_TOPICS and hasattr(session, "learner"):
            try:
                payload = as_stored(session.learner.library, name, payload)
            except Exception as e:  # record what the session said, and why it is not the stored form
                log.warning("recorder: %s not read back from the library: %s", name, e)
        recorder.record(name, payload)
        if name == "/learner/spec" and payload.get("xml"):
            specs[0] += 1
            recorder.attach(Attachment(f"feature_spec-{specs[0]:02d}.xml", payload["xml"].encode("utf-8"),
                                       "application/xml"))
        index = payload.get("level_index")
        if name == "/session/mode" and isinstance(index, int) and index not in attached:
            attached.add(index)
            _attach_level(recorder, getattr(session, "levels", []), index)

    for name, payload in first_events:
        on_event(name, payload)
    return session.subscribe(on_event)


def _attach_level(recorder: Recorder, levels, index: int) -> None:
    if 0 <= index < len(levels):
        path = Path(levels[index])
        recorder.attach(Attachment.from_file(path, name=f"levels/{index:02d}-{path.name}"))


def record_session(session, logs_dir: str | os.PathLike | None = "logs", room=None,
                   session_id: str | None = None, recover: bool = True) -> Recorder:
    """Start recording a workstation session (`app.session.Session`): recover unfinished logs, open
    `logs_dir/<time>-<id>.mcap` with the spec, URDF and starting library attached and the learner
    settings as metadata, record the robot description and the session's current mode, and subscribe
    to its events. `room` (robot.scene.Scene) places Darwin's torso in the world for `/tf`. The caller
    closes the recorder after `session.close()` (so every event is delivered first)."""
    from recording.transforms import RobotStream, RobotTransforms, robot_description, robot_model, room_model
    from robot.model import URDF_PATH

    learner = session.learner
    attachments = [Attachment(SPEC_ATTACHMENT, session.spec_text.encode("utf-8"), "application/xml"),
                   Attachment.from_file(URDF_PATH)]
    snapshot = library_snapshot(learner.library)
    if snapshot is not None:
        attachments.append(Attachment(LIBRARY_ATTACHMENT, snapshot, "application/json"))
    # the session's id names the recording too: its cases carry it (provenance), so recovery can tell them
    recorder = start_recording(logs_dir, session_id or session.session_id,
                               metadata={"learner": learner_metadata(learner)},
                               attachments=attachments, recover=recover, shutdown_handlers=False)
    urdf = URDF_PATH.read_bytes()
    recorder.record("/robot_description", robot_description(urdf))
    recorder.record("/robot/model", robot_model(urdf, recorder.now_ns()))
    if room is not None:
        recorder.record("/scene/room", room_model(room, recorder.now_ns()))
    recorder.record("/session/event", {"event": "session_start", "details": {
        "library": str(learner.library.path), "cases": learner.library.count(None)}})
    placement = (room.robot_rotation, room.robot_position) if room is not None else None
    stream = RobotStream(recorder, RobotTransforms(torso_in_world=placement) if placement else None)
    # the session announced its first mode, and settled the shots a stop left in flight, before anyone
    # listened: record where it stands now
    mode = {"mode": session.mode, "level": session.level_name, "level_index": session.level_index,
            "strategy": learner.strategy, "k": learner.k}
    attach_recorder(session, recorder, stream, first_events=[("/session/mode", mode)] + _in_flight_events(session))
    recorder.before_close.append(lambda: _complete_from_library(recorder))
    return recorder


def _in_flight_events(session) -> list[tuple[str, dict]]:
    """What the session's start did with the shots an earlier stop left in flight (`app.inflight`)."""
    events = []
    for settled in getattr(session, "in_flight", []):
        events.append(("/session/event", {"event": "in_flight", "details": {
            "case_id": settled.case_id, "replayed": settled.result_xml is not None, "why": settled.why}}))
        if settled.result_xml is not None:
            events.append(("/learner/case_revised", {"case_id": settled.case_id, "outcome": {"score": None},
                                                     "result_xml": settled.result_xml, "replayed": True}))
    return events


def _complete_from_library(recorder: Recorder) -> None:
    """At the end of a session: record what the library committed that the session never announced
    (a job finished as the session closed), as recovery would, then the end of the session."""
    if recorder.sync():
        try:
            events, _ = library_events(read_log(recorder.path))
        except Exception as e:  # the recording itself is complete; say what could not be checked
            log.warning("recorder: library not reconciled at close: %s", e)
            events = []
        for name, _, payload in events:
            recorder.record(name, payload)
    recorder.record("/session/event", {"event": "session_end", "details": {}})
