"""A demonstration whose shot was in flight when the workstation was killed gets its outcome at the next
start, by replaying its play from the stored packets; one that cannot be replayed says so."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

from app.inflight import INTERRUPTED, settle
from children import Deadline
from recording.reader import read_log
from recording.session import record_session
from app.motion import MotionPlayer
from app.defaults import default_spec_path
from app.session import Session, Settings
from learner.core import Learner
from learner.library import CaseLibrary
from robot.scene import default_scene
from web_tablet.levels import bundled_level_paths

# A teacher playing the tablet in real time, as the workstation steps it (30 Hz): aim, drag, release
# (the case is committed), let the shot fly to its result (revised). With "kill" it stops to be killed
# while its last shot flies; with "finish" it plays that shot out too and prints its outcome.
CHILD = textwrap.dedent("""
    import sys, threading
    from app.defaults import default_spec_path
    from learner.core import Learner
    from learner.library import CaseLibrary
    from web_tablet.level import load_level
    from web_tablet.levels import bundled_level_paths
    from web_tablet.tablet import Tablet

    library, mode = sys.argv[1], sys.argv[2]
    learner = Learner(default_spec_path().read_text(), CaseLibrary(library, "slingshot"), auto_fit=False)
    level = bundled_level_paths()[1]
    tablet = Tablet(load_level(level), 1)
    shots = [(35.0, 0.9), (50.0, 0.8)]  # the second wins the level
    state = tablet.state_packet()
    for i, (angle, power) in enumerate(shots):
        for _ in range(9):  # the teacher looks, then takes the bird: the last state packet is the case's
            state = ([p for p in tablet.step(1 / 30) if p.startswith("<state")] or [state])[-1]
        start, end = tablet.screen.drag_for_launch(angle, power)
        for _ in range(12):  # the drag
            tablet.step(1 / 30)
        touch, _ = tablet.touch(start, end, 0.0, 0.4, "teacher")
        cid = learner.acquire(state, touch.packet, {"source": "teacher", "level": tablet.level.name,
                                                    "session": "killed"})
        last = i == len(shots) - 1
        if last and mode == "kill":
            print("committed", cid, flush=True)
            threading.Event().wait()
        while True:
            results = [p for p in tablet.step(1 / 30) if p.startswith("<shotResult")]
            if results:
                learner.revise(cid, results[0])
                print("outcome", cid, learner.library.case(cid).outcome.score, flush=True)
                break
""")


def _run(library, mode: str) -> list[list[str]]:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(library), mode], stdout=subprocess.PIPE, text=True)
    deadline = Deadline(proc)
    lines = []
    for line in proc.stdout:
        lines.append(line.split())
        if lines[-1][0] == "committed":
            os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=120)
    deadline.check()
    return lines


def test_a_shot_in_flight_at_a_kill_gets_its_outcome_at_the_next_start(tmp_path):
    truth = _run(tmp_path / "finished.sqlite", "finish")  # the same play, not killed: its last outcome
    killed = _run(tmp_path / "killed.sqlite", "kill")
    assert killed[-1][0] == "committed" and truth[-1][0] == "outcome"
    cid, score = int(truth[-1][1]), float(truth[-1][2])
    assert int(killed[-1][1]) == cid
    with CaseLibrary(tmp_path / "killed.sqlite", "slingshot") as lib:
        assert lib.case(cid).outcome is None  # in flight when it died

    spec = default_spec_path().read_text()
    learner = Learner(spec, CaseLibrary(tmp_path / "killed.sqlite", "slingshot"), auto_fit=False)
    room = default_scene()
    s = Session(bundled_level_paths(), learner, MotionPlayer(room), Settings(), spec_text=spec)  # the next start
    rec = record_session(s, tmp_path / "logs", room=room)
    try:
        assert learner.library.case(cid).outcome.score == score
        said = [text for _, who, text in s.history.conversation if who == "learner"]
        assert any(f"case {cid} was in flight" in t and "replayed" in t for t in said)
        assert [x.case_id for x in s.in_flight] == [cid]
    finally:
        s.close()
        rec.close()
        learner.library.close()
    got = read_log(rec.path)
    events = [m.payload for m in got.log_messages({"/session/event"}) if m.payload["event"] == "in_flight"]
    assert [(e["details"]["case_id"], e["details"]["replayed"]) for e in events] == [(cid, True)]
    revised = [m.payload for m in got.log_messages({"/learner/case_revised"})]
    assert [(r["case_id"], r["outcome"]["score"], r["replayed"]) for r in revised] == [(cid, score, True)]


def test_a_shot_that_cannot_be_replayed_is_marked_interrupted(tmp_path):
    _run(tmp_path / "killed.sqlite", "kill")
    learner = Learner(default_spec_path().read_text(), CaseLibrary(tmp_path / "killed.sqlite", "slingshot"),
                      auto_fit=False)
    try:
        first = learner.library.cases()[0]
        learner.library.revise(first.id, type(first.outcome)(first.outcome.score + 1, first.outcome.killed))
        got = settle(learner, bundled_level_paths(), "next")  # the first shot's stored outcome is not its own
        assert len(got) == 1 and got[0].result_xml is None
        assert INTERRUPTED in got[0].describe() and "replays to another outcome" in got[0].why
        assert learner.library.case(got[0].case_id).outcome is None  # nothing made up
        assert settle(learner, bundled_level_paths()[:1], "next")[0].why.startswith("its level")
    finally:
        learner.library.close()
