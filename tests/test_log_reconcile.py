"""Recovery adds what the library committed for the session but the recording never heard of, whatever
the wall clock did meanwhile; log times come from a monotonic clock anchored once."""
from __future__ import annotations

import time

from recording.learner_state import SPEC_ATTACHMENT, as_stored, learner_metadata
from recording.reader import read_log
from recording.recover import recover
from recording.writer import Attachment, Recorder
from app.defaults import default_spec_path
from learner.core import Learner
from learner.library import CaseLibrary
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.tablet import Tablet

STEP_S = 15.7  # the wall-clock step of the finding


def state_and_touch(n: int) -> list[tuple[str, str]]:
    """`n` (state packet, touch packet) pairs of real shots on a bundled level."""
    tablet = Tablet(load_level(bundled_level_paths()[1]))
    pairs = []
    for i in range(n):
        state = tablet.state_packet()
        start, end = tablet.screen.drag_for_launch(30.0 + 10 * i, 0.8)
        touch, _ = tablet.touch(start, end, run=True)
        pairs.append((state, touch.packet))
    return pairs


def test_a_wall_clock_step_does_not_leave_a_committed_case_out(tmp_path):
    spec = default_spec_path().read_text()
    learner = Learner(spec, CaseLibrary(tmp_path / "library.sqlite", "slingshot"), auto_fit=False)
    rec = Recorder(tmp_path / "live.mcap", session_id="s-step", metadata={"learner": learner_metadata(learner)},
                   attachments=[Attachment(SPEC_ATTACHMENT, spec.encode(), "application/xml")])
    (state, touch), (state2, touch2), (state3, touch3) = state_and_touch(3)
    first = learner.acquire(state, touch, {"source": "teacher", "session": "s-step"})
    rec.record("/learner/case_added", as_stored(learner.library, "/learner/case_added", {
        "case_id": first, "library_size": 1, "state_xml": state, "touch_xml": touch}))
    # NTP steps the wall clock 15.7 s forward; the next case is committed, then the process is killed
    # before the recorder hears of it. Meanwhile another session committed a case to the same file.
    stepped = learner.acquire(state2, touch2, {"source": "teacher", "session": "s-step",
                                               "time": time.time() + STEP_S})
    other = learner.acquire(state3, touch3, {"source": "teacher", "session": "another"})
    assert rec.sync()
    killed = tmp_path / "killed.mcap"
    killed.write_bytes(rec.path.read_bytes())  # what kill -9 leaves: every flush, no footer
    rec.close()
    learner.library.close()

    report = recover(killed)
    assert report.recovered and report.replaced and report.from_library == 1
    cases = [(m.payload["case_id"], m.payload.get("recovered", False))
             for m in read_log(killed).log_messages({"/learner/case_added"})]
    assert cases == [(first, False), (stepped, True)] and other not in dict(cases)


def test_log_times_follow_the_monotonic_clock_not_the_wall_clock(tmp_path, monkeypatch):
    with Recorder(tmp_path / "clock.mcap", session_id="clock") as rec:
        rec.record("/session/event", {"event": "before"})
        wall = time.time_ns()
        monkeypatch.setattr(time, "time_ns", lambda: wall - int(3600e9))  # the wall clock steps back an hour
        monkeypatch.setattr(time, "time", lambda: (wall - int(3600e9)) / 1e9)
        rec.record("/session/event", {"event": "after"})
    before, after = [m.log_time for m in read_log(tmp_path / "clock.mcap").log_messages({"/session/event"})]
    assert 0 < after - before < 60e9  # still after, by what the monotonic clock measured
