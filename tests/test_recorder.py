"""The session recorder: what it writes, when it reaches the disk, and that it matches its schemas."""
from __future__ import annotations

import json
import math
import time

import jsonschema
import numpy as np
import pinocchio as pin
import pytest
from mcap.reader import make_reader

from recording.reader import read_log
from recording.topics import TOPICS
from recording.transforms import RobotStream, RobotTransforms, robot_description, robot_model, room_model
from recording.writer import Attachment, Recorder, log_path, start_recording
from robot.model import SITTING_POSE, URDF_PATH, DarwinModel
from robot.scene import default_scene

STATE = ('<state seq="42" time="12.34" level="01-direct" levelIndex="0" attempt="3" score="5500" '
         'birdsLeft="2" pigsLeft="1" phase="aiming"><pigs><pig id="pig0" type="BasicSmall" x="4.0" '
         'y="-3.27" angle="0.0" health="1.0"/></pigs></state>')
TOUCH = ('<touch seq="43" time="12.40" source="teacher" level="01-direct" attempt="3">'
         '<start x="212.0" y="540.0" t="0.0"/><end x="150.0" y="585.0" t="0.62"/>'
         '<launch accepted="true" angle="36.0" power="0.82"/></touch>')
SHOT = ('<shotResult seq="57" time="18.10" level="01-direct" attempt="3" touchSeq="43" scoreGained="10500" '
        'score="16000" pigsKilled="1" blocksDestroyed="3" won="true" lost="false" birdsLeft="1" simSeconds="5.7"/>')


def example_payloads() -> dict[str, dict]:
    """One realistic message per topic."""
    tr = RobotTransforms()
    t = time.time_ns()
    outcome = {"score": 10500.0, "log_score": math.log10(10501.0), "killed": 1, "success": True}
    return {
        "/tablet/state": {"seq": 42, "time": 12.34, "level": "01-direct", "attempt": 3, "score": 5500.0,
                          "birds_left": 2, "pigs_left": 1, "phase": "aiming", "xml": STATE},
        "/tablet/touch": {"seq": 43, "source": "teacher", "level": "01-direct", "attempt": 3, "accepted": True,
                          "angle": 36.0, "power": 0.82, "duration_s": 0.62, "xml": TOUCH},
        "/tablet/shot_result": {"seq": 57, "touch_seq": 43, "level": "01-direct", "attempt": 3,
                                "score_gained": 10500.0, "score": 16000.0, "pigs_killed": 1,
                                "blocks_destroyed": 3, "won": True, "lost": False, "xml": SHOT},
        "/learner/case_added": {"case_id": 7, "library_size": 7, "state_xml": STATE, "touch_xml": TOUCH,
                                "provenance": {"source": "teacher", "level": "01-direct", "session": "s1"},
                                "problem": {"score": 5500.0, "pigs": [[4.0, -3.27]]},
                                "solution": {"angle": 36.0, "power": 0.82}},
        "/learner/case_revised": {"case_id": 7, "outcome": outcome, "result_xml": SHOT},
        "/learner/trial": {"trial_id": 3, "state_xml": STATE, "touch_xml": TOUCH.replace("teacher", "robot"),
                           "provenance": {"source": "robot"}, "outcome": outcome, "result_xml": SHOT, "retrieved": [7, 2],
                           "strategy": "adaptive", "level": "01-direct"},
        "/learner/retrieval": {"strategy": "adaptive", "k": 2, "query": {"score": 5500.0}, "case_ids": [7, 2],
                               "distances": [0.1, float("nan")], "weights": {"score": 0.4, "pigs": 0.6},
                               "confidence": 0.8, "solution": {"angle": 35.0, "power": 0.8}},
        "/learner/weights": {"weights": {"score": 0.4, "pigs": 0.6}, "n_cases": 7, "method": "F1"},
        "/learner/spec": {"xml": "<taskSpec/>", "sha256": "0" * 64, "task": "slingshot", "re_encoded": 7},
        "/session/mode": {"mode": "teach", "level": "01-direct", "level_index": 0, "strategy": "adaptive", "k": 4},
        "/session/event": {"event": "interrupted", "details": {"during": "moving"}},
        "/robot/motion": {"motion_id": 1, "kind": "touch", "arm": "right", "start_px": [212.0, 540.0],
                          "end_px": [150.0, 585.0], "joint_names": ["r_sho_pitch", "r_sho_roll", "r_el"],
                          "times": [0.0, 0.5], "positions": [[0.3, -0.4, -0.5], [0.4, -0.4, -0.6]],
                          "touch_down_t": 0.2, "lift_t": 0.4, "reach_error_m": 0.0, "cancelled": False},
        "/robot/behavior": {"event": "teacher_demonstrated", "emotion": "attentive", "speech": "I see!",
                            "gesture": "nod"},
        "/robot/joint_states": tr.joint_states(SITTING_POSE, t),
        "/tf": tr.frame_transforms(SITTING_POSE, t),
        "/robot_description": robot_description(URDF_PATH.read_bytes()),
        "/robot/model": robot_model(URDF_PATH.read_bytes(), t),
        "/scene/room": room_model(default_scene(), t),
        "/link/udp": {"sent": 120, "received": 3, "foreign": 1, "unsigned": 0, "malformed": 2, "oversized": 0,
                      "rejected": 1, "last_error": "datagram from 10.0.0.9:5000: not the peer 10.0.0.2"},
    }


def test_every_topic_has_an_example():
    assert set(example_payloads()) | {"/learner/metrics"} == set(TOPICS)


def test_round_trip_metadata_attachments_and_messages(tmp_path):
    spec = Attachment("feature_spec.xml", b"<taskSpec/>", "application/xml")
    path = log_path(tmp_path, "s1")
    with Recorder(path, session_id="s1", metadata={"learner": {"strategy": "adaptive", "k": 4}},
                  attachments=[spec, Attachment.from_file(URDF_PATH)]) as rec:
        for name, payload in example_payloads().items():
            assert rec.record(name, payload)
    with open(path, "rb") as f:  # the stock, seeking reader: the file is finished and indexed
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
        attachments = {a.name: a for a in reader.iter_attachments()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert topics == set(TOPICS)
    assert attachments["darwin.urdf"].data == URDF_PATH.read_bytes()
    assert attachments["darwin.urdf"].media_type == "application/xml"
    assert attachments["feature_spec.xml"].data == b"<taskSpec/>"
    assert meta["learner"] == {"strategy": "adaptive", "k": "4"}
    assert meta["session"]["session_id"] == "s1" and meta["log_format"]["version"] == "1"
    assert meta["software"]["package_version"]
    got = read_log(path)
    assert got.finished and not got.problems
    payloads = {m.topic: m.payload for m in got.log_messages()}
    assert payloads["/learner/case_added"]["state_xml"] == STATE  # raw XML verbatim
    assert payloads["/learner/retrieval"]["distances"] == [0.1, None]  # NaN is not JSON: null
    times = [m.log_time for m in got.log_messages()]
    assert times == sorted(times) and abs(times[0] - time.time_ns()) < 60e9  # Unix-epoch nanoseconds


def test_messages_validate_against_the_schemas_in_the_file(tmp_path):
    path = tmp_path / "v.mcap"
    with Recorder(path, session_id="v") as rec:
        for name, payload in example_payloads().items():
            rec.record(name, payload)
    got = read_log(path)
    checked = set()
    for m in got.messages:
        channel = got.channels[m.channel_id]
        schema = got.schemas[channel.schema_id]
        assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
        body = json.loads(schema.data)
        assert body["title"] == schema.name
        jsonschema.Draft202012Validator.check_schema(body)
        jsonschema.validate(json.loads(m.data), body)
        checked.add(channel.topic)
    assert checked == set(TOPICS)


def test_schemas_reject_a_malformed_message():
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"case_id": "seven", "library_size": 1, "state_xml": "", "touch_xml": "",
                             "provenance": {}}, TOPICS["/learner/case_added"].schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"transforms": [{"parent_frame_id": "world"}]}, TOPICS["/tf"].schema)


def test_foxglove_types_use_foxglove_names():
    assert TOPICS["/tf"].schema_name == "foxglove.FrameTransforms"
    assert TOPICS["/robot/joint_states"].schema_name == "foxglove.JointStates"
    assert TOPICS["/robot_description"].schema_name == "foxglove.RobotDescription"
    assert all("." not in n.strip("/") for n in TOPICS)  # Foxglove message paths use dots for fields


# every message that records a change of the case library, named here (not read from the topic table)
LIBRARY_EVENTS = [("/learner/case_added", None), ("/learner/case_revised", None), ("/learner/trial", None),
                  ("/learner/weights", None), ("/learner/spec", None),
                  ("/session/event", {"event": "library", "details": {"action": "clear", "path": "", "result": ""}})]


@pytest.mark.parametrize("name,payload", LIBRARY_EVENTS, ids=[n + (" clear" if p else "") for n, p in LIBRARY_EVENTS])
def test_library_event_is_in_the_file_when_record_returns_then_fsynced(tmp_path, monkeypatch, name, payload):
    import os

    path = tmp_path / "live.mcap"
    rec = Recorder(path, session_id="live", flush_interval_s=3600)  # no timed flush in this test
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd))[1])  # the disk's edge
    try:
        for i in range(20):
            rec.record("/tablet/state", {"seq": i, "xml": STATE})
        before = read_log(path)
        assert not before.messages  # still in the open chunk
        rec.record(name, payload or example_payloads()[name])
        live = read_log(path)  # read while the recorder is still running: no footer yet
        assert not live.finished
        topics = [m.topic for m in live.log_messages()]
        assert topics.count("/tablet/state") == 20 and name in topics
        assert rec.sync() and synced == [rec._file.fileno()]  # then handed to the disk (sync itself does not)
    finally:
        rec.close()
    assert read_log(path).finished


def test_other_events_wait_for_the_timed_flush(tmp_path, monkeypatch):
    import os

    path = tmp_path / "live.mcap"
    synced = []
    with Recorder(path, session_id="live", flush_interval_s=3600) as rec:
        monkeypatch.setattr(os, "fsync", synced.append)
        rec.record("/session/event", {"event": "turn", "details": {}})
        rec.record("/learner/retrieval", example_payloads()["/learner/retrieval"])
        assert read_log(path).messages == []  # the chunk is still open: no flush for these
        assert rec.sync() and synced == []    # nor a fsync


def test_stream_is_flushed_without_further_events(tmp_path):
    path = tmp_path / "tick.mcap"
    rec = Recorder(path, session_id="tick", flush_interval_s=0.05)
    try:
        rec.record("/tablet/state", {"seq": 1, "xml": STATE})
        deadline = time.monotonic() + 10
        while not read_log(path).messages:
            assert time.monotonic() < deadline, "the timed flush never wrote the pending message"
            time.sleep(0.02)
        assert rec.flushes >= 1
    finally:
        rec.close()


def test_metrics_are_derived_from_library_events(tmp_path):
    path = tmp_path / "m.mcap"
    ex = example_payloads()
    with Recorder(path, session_id="m") as rec:
        rec.record("/learner/case_added", {**ex["/learner/case_added"], "case_id": 1, "library_size": 1})
        rec.record("/learner/case_added", {**ex["/learner/case_added"], "case_id": 2, "library_size": 2})
        rec.record("/learner/trial", ex["/learner/trial"])
        failed = {**ex["/learner/trial"], "outcome": {"score": 0.0, "success": False}}
        rec.record("/learner/trial", failed)
    metrics = [m.payload for m in read_log(path).log_messages({"/learner/metrics"})]
    assert [m["library_size"] for m in metrics] == [1, 2, 2, 2]
    assert [m["trials"] for m in metrics] == [0, 0, 1, 2]
    assert metrics[-1]["trial_success_rate"] == 0.5
    assert metrics[-1]["mean_trial_log_score"] == pytest.approx(math.log10(10501.0) / 2)


def test_closed_recorder_drops_and_says_so(tmp_path):
    rec = Recorder(tmp_path / "c.mcap", session_id="c")
    rec.close()
    rec.close()  # idempotent
    assert rec.record("/tablet/state", {"xml": STATE}) is False
    assert read_log(tmp_path / "c.mcap").finished


def test_unknown_topic_is_refused(tmp_path):
    with Recorder(tmp_path / "u.mcap", session_id="u") as rec:
        with pytest.raises(ValueError, match="unknown recording topic '/nope'"):
            rec.record("/nope", {})


def test_a_recording_is_never_overwritten(tmp_path):
    path = log_path(tmp_path, "same", start=0)
    assert path.name == "1970-01-01T00-00-00-same.mcap"
    Recorder(path, session_id="same").close()
    with pytest.raises(FileExistsError):
        Recorder(path, session_id="same")


def test_start_recording_names_the_file_and_recovers_old_ones(tmp_path):
    crashed = tmp_path / "2026-01-01T00-00-00-old.mcap"
    rec = Recorder(crashed, session_id="old", flush_interval_s=3600)
    rec.record("/learner/case_added", example_payloads()["/learner/case_added"])
    data = crashed.read_bytes()  # as a killed process leaves it: no footer
    rec.close()
    crashed.write_bytes(data)
    new = start_recording(tmp_path, "new", shutdown_handlers=False)
    try:
        assert new.path.name.endswith("-new.mcap") and new.path.parent == tmp_path
        old = read_log(crashed)
        assert old.finished and [m.topic for m in old.log_messages()] == ["/learner/case_added",
                                                                           "/learner/metrics"]
    finally:
        new.close()


def _compose(transforms: dict, frame: str) -> pin.SE3:
    M = pin.SE3.Identity()
    while frame != "world":
        d = transforms[frame]
        q, p = d["rotation"], d["translation"]
        M = pin.SE3(pin.Quaternion(q["w"], q["x"], q["y"], q["z"]).matrix(),
                    np.array([p["x"], p["y"], p["z"]])) * M
        frame = d["parent_frame_id"]
    return M


def test_frame_transforms_compose_to_the_robots_kinematics():
    offset = (np.eye(3), np.array([0.1, 0.0, 0.7]))
    tr = RobotTransforms(torso_in_world=offset)
    pose = {**SITTING_POSE, "r_el": -1.0, "head_pan": 0.3}
    msg = tr.frame_transforms(pose, 1_500_000_000_123)
    by_child = {t["child_frame_id"]: t for t in msg["transforms"]}
    assert len(by_child) == len(msg["transforms"])  # a tree: each frame has one parent
    assert msg["transforms"][0]["timestamp"] == {"sec": 1500, "nsec": 123}
    model = DarwinModel()
    for frame in ("r_hand_tip", "camera", "l_sole"):
        R, p = model.frame_pose(frame, pose)
        M = _compose(by_child, frame)
        np.testing.assert_allclose(M.translation, p + offset[1], atol=1e-5)
        np.testing.assert_allclose(M.rotation, R, atol=1e-5)


def test_robot_stream_rates(tmp_path):
    class Clock:
        t = 0

    with Recorder(tmp_path / "r.mcap", session_id="r") as rec:
        rec.now_ns = lambda: Clock.t  # a controlled clock: the rate rule, not the wall clock, is tested
        stream = RobotStream(rec)
        assert stream.update(SITTING_POSE)  # first
        Clock.t += int(0.5e9)
        assert not stream.update(SITTING_POSE)  # still, within a second
        Clock.t += int(0.6e9)
        assert stream.update(SITTING_POSE)  # still, a second later: the idle beat
        Clock.t += int(0.01e9)
        assert not stream.update({**SITTING_POSE, "r_el": -0.7})  # moving, but faster than 30 Hz
        Clock.t += int(0.03e9)
        assert stream.update({**SITTING_POSE, "r_el": -0.7})
    got = read_log(tmp_path / "r.mcap")
    assert [m.topic for m in got.log_messages({"/tf", "/robot/joint_states"})].count("/tf") == 3


def test_attach_recorder_records_what_the_session_publishes(tmp_path):
    from app.events import EventBus
    from recording.session import attach_recorder

    bus = EventBus()
    path = tmp_path / "bus.mcap"
    rec = Recorder(path, session_id="bus")
    unsubscribe = attach_recorder(bus, rec)
    ex = example_payloads()
    bus.publish("/session/mode", ex["/session/mode"])
    bus.publish("/robot/joint_states", {"names": list(SITTING_POSE), "positions": list(SITTING_POSE.values())})
    bus.publish("/learner/case_added", ex["/learner/case_added"])
    bus.publish("/not/a/topic", {"x": 1})  # ignored (with one warning), never a crash
    assert bus.flush()
    unsubscribe()
    bus.close()
    rec.close()
    topics = [m.topic for m in read_log(path).log_messages()]
    assert topics == ["/session/mode", "/robot/joint_states", "/tf", "/learner/case_added", "/learner/metrics"]
    joints = next(read_log(path).log_messages({"/robot/joint_states"})).payload["joints"]
    assert {j["name"]: j["position"] for j in joints} == pytest.approx(SITTING_POSE)


def test_robot_model_is_the_urdf_geometry_on_the_link_frames():
    from lxml import etree

    msg = robot_model(URDF_PATH.read_bytes(), 5)
    root = etree.fromstring(URDF_PATH.read_bytes())
    by_link = {e["frame_id"]: e for e in msg["entities"]}
    for link in root.findall("link"):
        visuals = link.findall("visual")
        e = by_link.get(link.get("name"))
        assert len(visuals) == (0 if e is None else len(e["cubes"]) + len(e["spheres"]) + len(e["cylinders"]))
    head = by_link["head"]
    assert all(e["frame_locked"] for e in msg["entities"])
    sphere = head["spheres"][0]
    assert sphere["size"] == {"x": 0.084, "y": 0.084, "z": 0.084}
    assert sphere["pose"]["position"] == {"x": -0.021, "y": 0.0, "z": 0.022}
    cylinder = head["cylinders"][0]  # rpy 0 1.5708 0: a quarter turn about y
    q = cylinder["pose"]["orientation"]
    assert q["y"] == pytest.approx(math.sin(1.5708 / 2), abs=1e-5) and q["x"] == q["z"] == pytest.approx(0.0)
    assert q["w"] == pytest.approx(math.cos(1.5708 / 2), abs=1e-5)
    assert {c["color"]["b"] for c in by_link["head"]["cylinders"]} >= {1.0}  # the blue eyes
    with pytest.raises(ValueError, match="over the"):
        robot_model(b" " * 3_000_000, 0)
