"""The workstation's own session, recorded and replayed: driven tick by tick through the session API,
and through a real viser server with the websocket test client, as a browser would. The replay of each
recording must give the library the session wrote, and the same learned weights."""
from __future__ import annotations

import socket

import numpy as np
import pytest

from app import tablet_space
from recording.reader import is_finished, read_log
from app.motion import MotionPlayer
from recording.replay import replay, verify
from recording.session import record_session
from app.scene import SCREEN_NODE
from app.defaults import default_spec_path
from app.server import Workstation
from app.session import Session, Settings
from learner.core import Learner
from learner.library import CaseLibrary
from robot.scene import default_scene
from viser_client import ViserTestClient
from web_tablet.levels import bundled_level_paths

DT = 1 / 30
PULLS = [(-85.0, 40.0), (-70.0, 60.0), (-95.0, 25.0), (-60.0, 45.0)]
SMALLER_SPEC = default_spec_path().read_text().replace(
    '<feature name="level" type="string" weight="learn">', '<feature name="level" type="string" weight="0.5">')


def run_until(s: Session, cond, seconds=60.0):
    for _ in range(int(seconds / DT)):
        if cond():
            return
        s.worker.wait_idle()  # the learner's jobs finish between ticks: the order is the machine's, not luck
        s.tick(DT)
    raise AssertionError(f"not reached in {seconds} s of session time: phase {s.phase}, {s.last_error}")


def ready(s: Session) -> bool:
    return s.phase == "teacher" and s.tablet.game.phase == "aiming" and s.worker.wait_idle()


def demonstrate(s: Session, pull):
    bx, by = s.tablet.screen.bird_px()
    assert s.teacher_drag_start((bx, by))
    s.teacher_drag_move((bx + pull[0] / 2, by + pull[1] / 2))
    assert s.teacher_drag_end((bx + pull[0], by + pull[1])) is not None


def replay_matches(log, library_path, weights):
    recording = read_log(log)
    assert recording.finished and not recording.problems
    result = replay(recording)
    try:
        assert result.mismatches == []
        assert verify(result.library, library_path) == []
        assert result.learner.weights == weights
        return result.as_dict()
    finally:
        result.library.close()


def test_a_scripted_session_replays_to_the_same_library(tmp_path):
    spec = default_spec_path().read_text()
    library_path = tmp_path / "library.sqlite"
    learner = Learner(spec, CaseLibrary(library_path, "slingshot"), auto_fit=False)
    room = default_scene()
    s = Session(bundled_level_paths(), learner, MotionPlayer(room), settings=Settings(ask_for_help=False),
                spec_text=spec)
    rec = record_session(s, tmp_path / "logs", room=room)
    try:
        for i, pull in enumerate(PULLS * 2):
            run_until(s, lambda: ready(s))
            if i == 3:
                s.set_learner("knn", 2)
            if i == 5:
                assert s.apply_spec(SMALLER_SPEC) == []
            run_until(s, lambda: ready(s))
            demonstrate(s, pull)  # then Darwin takes his turn (turn_after_demo)
        run_until(s, lambda: ready(s))
        trials = s.learner.library.count("trial")
        weights = dict(s.learner.weights)
    finally:
        s.close()
        rec.close()
    report = replay_matches(rec.path, library_path, weights)
    assert report["demonstrations"] == 8 and report["trials"] == trials >= 3 and report["specs"] == 1
    assert report["strategy_changes"] == 1 and report["fits_checked"] >= 8
    assert report["retrievals"] >= trials  # each recorded retrieval carries its query and is re-run
    got = read_log(rec.path)
    topics = {m.topic for m in got.log_messages()}
    assert {"/tf", "/robot/joint_states", "/robot/motion", "/robot/behavior", "/learner/retrieval",
            "/robot_description"} <= topics
    names = [a.name for a in got.attachments]
    assert any(n.startswith("levels/") for n in names) and "feature_spec-01.xml" in names
    assert got.attachment("feature_spec-01.xml").decode() == SMALLER_SPEC


def test_a_session_with_ties_interruptions_a_spec_change_and_a_clear_replays_exactly(tmp_path):
    """Demonstrations of the same state tie at distance 0, so which case Darwin retrieves is the
    tie-break's; retrievals cut short by an interruption are never recorded. Replay must still re-run
    every recorded retrieval and fit exactly, and `--verify` must find the library the session wrote."""
    from app.cli import main

    spec = default_spec_path().read_text()
    library_path = tmp_path / "library.sqlite"
    learner = Learner(spec, CaseLibrary(library_path, "slingshot"), k=2, seed=5, auto_fit=False)
    room = default_scene()
    s = Session(bundled_level_paths(), learner, MotionPlayer(room), settings=Settings(ask_for_help=False),
                spec_text=spec)
    rec = record_session(s, tmp_path / "logs", room=room)

    def demonstrate_at_start(pull):
        run_until(s, lambda: ready(s))
        s.restart_level()
        run_until(s, lambda: ready(s))
        trials = s.learner.library.count("trial")
        demonstrate(s, pull)  # then Darwin takes his turn (turn_after_demo): wait for his shot
        run_until(s, lambda: ready(s) and s.learner.library.count("trial") > trials)

    try:
        for pull in PULLS[:3]:  # one state, three demonstrations: ties
            demonstrate_at_start(pull)
        run_until(s, lambda: ready(s))
        s.start_darwin_turn()
        assert s.phase == "thinking"
        demonstrate(s, PULLS[3])  # interrupts him while he thinks
        run_until(s, lambda: ready(s))
        s.start_darwin_turn()
        run_until(s, lambda: s.phase == "moving")
        demonstrate(s, PULLS[0])  # and while his arm moves
        run_until(s, lambda: ready(s))
        assert s.apply_spec(SMALLER_SPEC) == []
        run_until(s, lambda: ready(s) and s.spec_text == SMALLER_SPEC)
        demonstrate_at_start(PULLS[1])
        run_until(s, lambda: ready(s))
        s.library_action("clear")
        run_until(s, lambda: ready(s) and s.learner.library.count(None) == 0)
        for pull in PULLS[2:4]:
            demonstrate_at_start(pull)
        run_until(s, lambda: ready(s))
        weights = dict(s.learner.weights)
    finally:
        s.close()
        rec.close()
    got = read_log(rec.path)
    events = [m.payload["event"] for m in got.log_messages({"/session/event"})]
    assert events.count("interrupted") == 2 and "library" in events
    retrievals = [m.payload for m in got.log_messages({"/learner/retrieval"})]
    assert any(len(set(r["distances"])) < len(r["distances"]) for r in retrievals)  # ties were broken
    report = replay_matches(rec.path, library_path, weights)
    assert report["specs"] == 1 and report["clears"] == 1 and report["trials"] >= 4
    assert report["retrievals"] == len(retrievals) >= 5 and report["fits_checked"] >= 6
    assert main(["replay", str(rec.path), "--verify", str(library_path)]) == 0


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.mark.slow  # about 10 s: a real server, a real session in (sped-up) real time
def test_a_session_through_the_websocket_client_replays_to_the_same_library(tmp_path):
    library_path = tmp_path / "library.sqlite"
    ws = Workstation(port=_free_port(), library_path=library_path,
                     settings=Settings(turn_after_demo=False, ask_for_help=False),
                     time_scale=8.0, logs_dir=tmp_path / "logs").start()
    try:
        with ViserTestClient(ws.port) as client:
            client.wait_for(lambda: client.node(SCREEN_NODE), what="the tablet screen")
            s = ws.session
            for n, pull in enumerate(PULLS[:2], start=1):
                client.wait_for(lambda: ready(s), timeout=60, what="the teacher's turn")
                pose = ws.scene.pose
                bx, by = s.tablet.screen.bird_px()
                points = [tablet_space.px_to_world(pose, (bx + f * pull[0], by + f * pull[1]))
                          for f in np.linspace(0.0, 1.0, 6)]
                client.drag(SCREEN_NODE, points)
                client.wait_for(lambda: s.learner.library.count("demonstration") == n, timeout=30,
                                what=f"case {n} committed")
            for n in (1, 2):
                client.wait_for(lambda: ready(s), timeout=60, what="the teacher's turn")
                client.click("Darwin, your turn")
                client.wait_for(lambda: ready(s) and s.learner.library.count("trial") == n, timeout=60,
                                what=f"Darwin's shot {n}")
    finally:
        ws.stop()
    trials = ws.session.learner.library.count("trial")
    weights = dict(ws.session.learner.weights)
    assert is_finished(ws.recorder.path)
    report = replay_matches(ws.recorder.path, library_path, weights)
    assert report["demonstrations"] == 2 and report["trials"] == trials == 2



def test_what_the_session_publishes_validates_against_the_schemas(tmp_path):
    import json

    import jsonschema

    spec = default_spec_path().read_text()
    learner = Learner(spec, CaseLibrary(tmp_path / "library.sqlite", "slingshot"), auto_fit=False)
    room = default_scene()
    s = Session(bundled_level_paths(), learner, MotionPlayer(room), settings=Settings(ask_for_help=False),
                spec_text=spec)
    rec = record_session(s, tmp_path / "logs", room=room)
    try:
        for pull in PULLS[:2]:
            run_until(s, lambda: ready(s))
            demonstrate(s, pull)
        run_until(s, lambda: ready(s) and s.learner.library.count("trial") >= 1)
    finally:
        s.close()
        rec.close()
    got = read_log(rec.path)
    failures = {}
    for m in got.messages:
        channel = got.channels[m.channel_id]
        try:
            jsonschema.validate(json.loads(m.data), json.loads(got.schemas[channel.schema_id].data))
        except jsonschema.ValidationError as e:
            failures.setdefault(channel.topic, e.message)
    assert failures == {}
    assert len({got.channels[m.channel_id].topic for m in got.messages}) >= 14
