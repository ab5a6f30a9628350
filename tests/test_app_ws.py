"""The workstation driven over viser's websocket by tests/viser_client.py, as a browser drives it: a real
server on a free port, the real game, learner (SQLite file), Darwin's planner and behaviours."""
from __future__ import annotations

import csv
import io
import threading
import time

import numpy as np
import pytest

from app import tablet_space
from app.scene import SCREEN_NODE
from app.server import Workstation
from viser_client import ViserTestClient

TIME_SCALE = 4.0  # the session runs four times faster than real time; every wait is on a condition


class Events:
    """Everything the session publishes, for waiting on."""

    def __init__(self, session):
        self.items: list[tuple[str, dict]] = []
        self.cond = threading.Condition()
        session.subscribe(self._on)

    def _on(self, topic, payload):
        with self.cond:
            self.items.append((topic, payload))
            self.cond.notify_all()

    def of(self, topic, **match):
        with self.cond:
            return [p for t, p in self.items if t == topic and all(p.get(k) == v for k, v in match.items())]

    def wait(self, topic, count=1, timeout=30.0, **match):
        with self.cond:
            ok = self.cond.wait_for(lambda: len(self.of(topic, **match)) >= count, timeout)
        assert ok, f"no {count} x {topic} {match} within {timeout} s; got {[t for t, _ in self.items][-15:]}"
        return self.of(topic, **match)


@pytest.fixture
def station(make_station):
    return make_station(TIME_SCALE)


def connect(ws: Workstation) -> ViserTestClient:
    client = ViserTestClient(ws.port)
    client.wait_for(lambda: client.node(SCREEN_NODE), what="the tablet screen in the scene")
    # the server points a new browser's camera at the teacher's view; the client follows and reports back
    client.wait_for(lambda: "look_at" in client.camera and any(
        np.allclose(c.camera.position, client.camera["position"], atol=1e-6)
        for c in ws.server.get_clients().values()), what="the camera round trip")
    return client


def wait_until(client, predicate, what, timeout=30.0):
    return client.wait_for(predicate, timeout=timeout, what=what)


def teacher_drag(client: ViserTestClient, ws: Workstation, pull_px=(-85.0, 40.0), steps=5, on_update=None):
    """Drag from the bird to bird + pull on the glass, the way a pointer moves over it."""
    pose = ws.scene.pose
    bird = np.array(ws.session.tablet.screen.bird_px())
    points = [tablet_space.px_to_world(pose, bird + np.array(pull_px) * i / steps, 0.0004)
              for i in range(steps + 1)]
    client.drag(SCREEN_NODE, points, on_update=on_update)


def test_full_teaching_loop(station):
    ws, s = station, station.session
    events = Events(s)
    with connect(ws) as client:
        teacher_drag(client, ws)
        touch = events.wait("/tablet/touch", source="teacher")[0]
        assert touch["accepted"] and 0 < touch["power"] <= 1
        case = events.wait("/learner/case_added")[0]
        assert case["provenance"]["source"] == "teacher" and "<state" in case["state_xml"]
        revised = events.wait("/learner/case_revised")[0]
        assert revised["case_id"] == case["case_id"]
        wait_until(client, lambda: client.any_markdown("**1** demonstrations"), "the library count in the panel")

        wait_until(client, lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming", "the teacher's turn")
        client.click("Darwin, your turn")
        retrieval = events.wait("/learner/retrieval")[0]
        assert retrieval["case_ids"] == [case["case_id"]]
        motion = events.wait("/robot/motion", kind="touch")[0]
        assert motion["touch_down_t"] < motion["lift_t"] and len(motion["times"]) == len(motion["positions"])
        # his finger reaches the screen: the fingertip marker is shown and the band follows it
        wait_until(client, lambda: (client.node("/fingertip") or {}).get("visible"), "Darwin's fingertip marker")
        robot_touch = events.wait("/tablet/touch", source="robot")[0]
        assert robot_touch["accepted"]
        trial = events.wait("/learner/trial", timeout=60)[0]
        assert trial["retrieved"] == [case["case_id"]] and trial["provenance"]["source"] == "robot"
        assert s.learner.library.count("trial") == 1
        (stored,) = s.learner.library.cases("trial")
        assert stored.outcome is not None and stored.reused == case["case_id"]


def test_interruption_mid_motion(station):
    ws, s = station, station.session
    events = Events(s)
    with connect(ws) as client:
        client.set_value("Level", "4. 04-mixed")  # five birds: room for three shots
        wait_until(client, lambda: s.level_index == 3, "the level chosen in the panel")
        teacher_drag(client, ws)
        events.wait("/learner/case_revised", timeout=60)
        wait_until(client, lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming", "the teacher's turn")
        s.settings.turn_after_demo = True   # his turn should resume after the interrupting demonstration
        client.click("Darwin, your turn")
        wait_until(client, lambda: s.phase == "moving", "Darwin moving his arm")
        teacher_drag(client, ws, pull_px=(-95.0, 20.0))
        event = events.wait("/session/event", event="interrupted")[0]
        assert event["details"]["phase"] == "moving"
        retreat = events.wait("/robot/motion", kind="retreat")[0]
        assert retreat["cancelled"]
        assert any(p["event"] == "interrupted" for p in events.of("/robot/behavior"))
        cases = events.wait("/learner/case_added", count=2)
        assert cases[1]["library_size"] == 2
        assert not events.of("/tablet/touch", source="robot"), "the interrupted drag must not reach the game"
        # afterwards his turn comes back, as the setting asks
        events.wait("/session/event", count=2, timeout=60, event="turn")


def test_spec_applied_live_and_bad_spec_refused(station):
    ws, s = station, station.session
    events = Events(s)
    with connect(ws) as client:
        teacher_drag(client, ws)
        events.wait("/learner/case_added")
        active = s.learner.spec
        good = s.spec_text

        bad = good.replace('<metric name="equality"/>', '<metric name="cosine"/>', 1)
        at = bad.index('name="cosine"')  # the error's place, counted in the text itself
        line, col = bad.count("\n", 0, at) + 1, at - bad.rfind("\n", 0, at)
        client.set_value("Feature spec", bad)
        wait_until(client, lambda: ws.panel.spec_text.value == bad, "the edited spec on the server")
        client.click("Apply")
        shown = wait_until(client, lambda: client.any_markdown("The spec has errors"), "the spec errors")
        assert f"spec:{line}:{col}: " in shown and "unknown metric" in shown, shown
        assert s.learner.spec is active and s.spec_text == good

        fewer = _without_feature(good, "birdsLeft")
        client.set_value("Feature spec", fewer)
        wait_until(client, lambda: ws.panel.spec_text.value == fewer, "the edited spec on the server")
        client.click("Apply")
        applied = events.wait("/learner/spec")[0]
        wait_until(client, lambda: client.any_markdown("**Applied.**"), "the panel saying it is applied")
        assert applied["re_encoded"] >= 1 and "birdsLeft" not in applied["xml"]
        assert "birdsLeft" not in [f.name for f in s.learner.spec.problem]
        assert s.spec_text == fewer
        (case,) = s.learner.library.cases("demonstration")
        assert "birdsLeft" not in case.problem


def _without_feature(spec: str, name: str) -> str:
    start = spec.index(f'<feature name="{name}"')
    end = spec.index("</feature>", start) + len("</feature>")
    return spec[:start] + spec[end:]


def test_two_clients_share_one_world(station):
    ws, s = station, station.session
    events = Events(s)
    with connect(ws) as teacher, connect(ws) as observer:
        assert len(ws.server.get_clients()) == 2
        seen = observer.received
        teacher_drag(teacher, ws)
        events.wait("/learner/case_added")
        wait_until(observer, lambda: observer.any_markdown("**1** demonstrations"), "the observer's panel")
        assert observer.received > seen
        # the observer's tablet view moves only the observer's camera
        before = np.array(teacher.camera["position"])
        observer.click("Tablet view")
        wait_until(observer, lambda: not np.allclose(observer.camera["position"], before), "the observer's camera")
        assert np.allclose(teacher.camera["position"], before)
        normal = ws.scene.pose.normal
        offset = np.array(observer.camera["position"]) - np.array(observer.camera["look_at"])
        assert np.dot(offset / np.linalg.norm(offset), normal) > 0.999  # square onto the screen


def test_library_export_clear_new_and_open(station, tmp_path):
    ws, s = station, station.session
    events = Events(s)
    with connect(ws) as client:
        teacher_drag(client, ws)
        events.wait("/learner/case_added")
        csv_path = tmp_path / "cases.csv"
        client.set_value("CSV file", str(csv_path))
        wait_until(client, lambda: ws.panel.export_path.value == str(csv_path), "the CSV path on the server")
        client.click("Save CSV on the server")
        events.wait("/session/event", event="library")
        assert len(csv_path.read_text().strip().splitlines()) == 2   # header + the one case
        client.click("Export CSV")                                    # a download for this browser
        got = wait_until(client, lambda: client.downloaded("cases.csv"), "the CSV download")
        (row,) = csv.DictReader(io.StringIO(got.decode()))
        assert row["level"] == "01-direct" and row["problem.level"] == "01-direct"   # no JSON quotes
        reported = wait_until(client, lambda: client.any_markdown("sent to your browser"), "the Library tab's report")
        assert "1 cases sent to your browser as cases.csv" in reported
        assert not any("sent to your browser" in t for _, _, t in s.history.conversation)

        yes = client.gui_uuid("Yes, delete every case")
        assert client.gui_props(yes).get("visible") is False
        client.click("Clear library")
        wait_until(client, lambda: client.gui_props(yes).get("visible"), "the confirmation")
        assert s.learner.library.count("demonstration") == 1   # nothing deleted before confirming
        client.click("Yes, delete every case")
        events.wait("/session/event", count=3, event="library")   # save, download, clear
        assert s.learner.library.count("demonstration") == 0

        missing = tmp_path / "missing.sqlite"
        client.set_value("Library file", str(missing))
        wait_until(client, lambda: ws.panel.library_path.value == str(missing), "the path on the server")
        client.click("Open library")
        wait_until(client, lambda: "no such library file" in s.last_error, "the refusal")
        assert s.learner.library.path == tmp_path / "library.sqlite" and not missing.exists()

        other = tmp_path / "other.sqlite"
        client.set_value("Library file", str(other))
        wait_until(client, lambda: ws.panel.library_path.value == str(other), "the path on the server")
        client.click("New library")
        events.wait("/session/event", count=4, event="library")
        assert s.learner.library.path == other and other.exists()
        wait_until(client, lambda: client.any_markdown("other.sqlite"), "the new library in the panel")


def test_spec_file_save_and_load_only_inside_the_allowed_folders(station, tmp_path):
    ws, s = station, station.session
    with connect(ws) as client:
        saved = tmp_path / "my_spec.xml"
        client.set_value("Spec file", str(saved))
        wait_until(client, lambda: ws.panel.spec_path.value == str(saved), "the path on the server")
        client.click("Save spec")
        wait_until(client, lambda: saved.exists() and client.any_markdown("Saved to"), "the saved spec")
        assert saved.read_text() == s.spec_text

        saved.write_text(s.spec_text.replace('k="1"', 'k="3"'))
        client.click("Load spec")
        wait_until(client, lambda: 'k="3"' in ws.panel.spec_text.value, "the loaded spec in the editor")
        wait_until(client, lambda: client.any_markdown("Spec OK"), "the loaded spec checked")
        assert 'k="3"' not in s.spec_text   # loading fills the editor; only Apply changes the learner

        for outside in ("/etc/hosts", "/etc/teachpad.xml", str(tmp_path / ".." / "elsewhere.xml")):
            client.set_value("Spec file", outside)
            wait_until(client, lambda: ws.panel.spec_path.value == outside, "the path on the server")
            client.click("Load spec")
            wait_until(client, lambda: client.any_markdown("Cannot load"), "the refusal")
            shown = client.any_markdown("Cannot load")
            assert "outside the folders" in shown or "must be a .xml file" in shown
            ws.panel.spec_status.content = ""
            wait_until(client, lambda: not client.any_markdown("Cannot load"), "the status cleared")
        assert 'k="3"' in ws.panel.spec_text.value


def test_bad_values_from_a_browser_change_nothing(station):
    ws, s = station, station.session
    with connect(ws) as client:
        client.set_value("k", -3)
        wait_until(client, lambda: "k:" in s.last_error, "the refusal of k")
        client.set_value("Mode", "Chess")
        wait_until(client, lambda: s.last_error.startswith("mode:"), "the refusal of the mode")
        client.set_value("Level", "99. nowhere")
        wait_until(client, lambda: s.last_error.startswith("level:"), "the refusal of the level")
        ws.session.worker.wait_idle()
        assert (s.learner.k, s.mode, s.level_index) == (1, "teach", 0)
        shown = wait_until(client, lambda: client.any_markdown("level:"), "the error in the panel")
        assert "color:#b00" in shown


@pytest.fixture
def real_time_station(make_station):
    return make_station(1.0)


def test_a_slow_browser_is_sent_fewer_newer_frames_and_catches_up_within_a_second(real_time_station):
    """A browser that takes 0.1 s over each frame (a third of the loop's rate) while a bird flies: the
    3D frames wait for it (app.pacing) instead of piling up, so when the world comes to rest it shows
    the last state within a second."""
    ws, s = real_time_station, real_time_station.session
    slow = ViserTestClient(ws.port, frame_seconds=0.1)
    try:
        slow.wait_for(lambda: slow.node(SCREEN_NODE), what="the scene")
        (client_id,) = ws.server.get_clients()
        # a scene at rest sends nothing, so no round trip is timed before the flight
        before, pings = slow.received, len(ws.pacer.lags().get(client_id, ()))
        bird = s.tablet.screen.bird_px()
        assert s.teacher_drag_start(bird) and s.teacher_drag_end((bird[0] - 100.0, bird[1] + 30.0))
        wait_until(slow, lambda: s.tablet.game.phase == "flying", "the bird flying")
        wait_until(slow, lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming", "the world at rest", 60)
        at_rest = time.monotonic()
        batch = next(b for key, b in ws.scene._batches.items() if key == "circle")
        name, final = batch.handle.name, np.asarray(batch.last[0], np.float32).ravel()

        def shows_final():
            node = slow.node(name)
            got = node and node["props"].get("batched_positions")
            return got is not None and len(got) == len(final) and np.allclose(got, final, atol=1e-6)
        wait_until(slow, shows_final, "the slow browser showing the bird at rest", 10)
        caught_up = time.monotonic() - at_rest
        assert caught_up <= 1.0, f"{caught_up:.2f} s behind"
        assert ws.pacer.skipped > 0, "frames were skipped for it"
        lags = ws.pacer.lags()[client_id][pings:]
        # a round trip covers the few frames sent within PACE_S (~6 at 0.1 s each) plus a loaded machine's
        # scheduling; a backlog instead grows through the flight to seconds
        assert lags and max(lags) < 2.0, f"round trips while the bird flew: {lags}"
        assert slow.received - before < 0.5 * ws.frames, "fewer frames than the loop drew"
    finally:
        slow.close()
