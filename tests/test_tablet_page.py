"""The tablet device page's server, driven over its websocket as the page drives it (a real workstation:
game, learner, Darwin, viser), and the frames it sends: what they show, that a slow page is sent the
newest frame instead of a backlog, and that only the page's own origin may connect."""
from __future__ import annotations

import json
import threading
import time
import urllib.error
import urllib.request

import pytest
import websockets.sync.client
from websockets.exceptions import InvalidStatus

from app.frame import clip_segment, drawable_fits
from app.server import Workstation
from app.tablet_page import BadMessage, page_frame, parse_message
from viser_client import ViserTestClient
from web_tablet.game import Drawable
from web_tablet.screen import SCREEN_H, SCREEN_W

TIME_SCALE = 2.0


class PageClient:
    """One tablet page: reads frames, acknowledges each after `draw_seconds` (a slow device's drawing),
    sends pointer events in tablet pixels."""

    def __init__(self, ws: Workstation, draw_seconds: float = 0.0, origin: str | None = None):
        port = ws.tablet_page.port
        self.draw_seconds = draw_seconds
        self.frames: list[tuple[float, dict]] = []    # (arrival time, frame)
        self.errors: list[str] = []
        self.cond = threading.Condition()
        self.ws = websockets.sync.client.connect(f"ws://127.0.0.1:{port}/ws",
                                                 origin=origin or f"http://127.0.0.1:{port}")
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        try:
            for raw in self.ws:
                msg = json.loads(raw)
                with self.cond:
                    if msg["type"] == "error":
                        self.errors.append(msg["message"])
                    else:
                        self.frames.append((time.monotonic(), msg))
                    self.cond.notify_all()
                if msg["type"] == "frame":
                    time.sleep(self.draw_seconds)    # the page draws it, then asks for the next
                    self.ws.send(json.dumps({"type": "ack", "seq": msg["seq"]}))
        except websockets.ConnectionClosed:
            pass

    def last(self) -> dict:
        with self.cond:
            return self.frames[-1][1] if self.frames else {}

    def wait(self, cond, timeout=30.0, what=""):
        with self.cond:
            assert self.cond.wait_for(cond, timeout), f"timed out waiting for {what}"

    def pointer(self, phase, x, y):
        self.ws.send(json.dumps({"type": "pointer", "phase": phase, "x": x, "y": y}))

    def drag(self, start, pull, steps=4):
        self.pointer("down", *start)
        for i in range(1, steps + 1):
            self.pointer("move", start[0] + pull[0] * i / steps, start[1] + pull[1] * i / steps)
        self.pointer("up", start[0] + pull[0], start[1] + pull[1])

    def close(self):
        self.ws.close()
        self._reader.join(timeout=5)


@pytest.fixture
def station(make_station):
    return make_station(TIME_SCALE)


@pytest.fixture
def page(station):
    """One tablet page on the station, with its first frame."""
    client = PageClient(station)
    client.wait(lambda: client.frames, what="a first frame")
    yield client
    client.close()


def shoot(session):
    """The teacher's shot, straight through the session."""
    bird = session.tablet.screen.bird_px()
    assert session.teacher_drag_start(bird) and session.teacher_drag_end((bird[0] - 100.0, bird[1] + 30.0))


def until(cond, timeout, what):
    """Poll a condition of the server's state (the page client runs on its own thread)."""
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def events_of(session):
    """A waiter on the session's events: `wait(topic, **match)` returns the matching payloads, each
    with the session time it was delivered at under "_at"."""
    seen, cond = [], threading.Condition()

    def on(topic, payload):
        with cond:
            seen.append((topic, {**payload, "_at": session.now}))
            cond.notify_all()

    session.subscribe(on)

    def wait(topic, timeout=30.0, count=1, **match):
        def found():
            got = [p for t, p in seen if t == topic and all(p.get(k) == v for k, v in match.items())]
            return got if len(got) >= count else None
        with cond:
            assert cond.wait_for(found, timeout), f"no {count} {topic} {match}; got {[t for t, _ in seen][-12:]}"
            return found()
    return wait


def test_the_page_is_served_and_only_its_own_origin_may_connect(station, page):
    port = station.tablet_page.port
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/") as r:
        body = r.read().decode()
        assert r.status == 200 and "<canvas" in body and "connect-src 'self'" in r.headers["Content-Security-Policy"]
    with pytest.raises(urllib.error.HTTPError) as missing:
        urllib.request.urlopen(f"http://127.0.0.1:{port}/secrets")
    assert missing.value.code == 404
    with pytest.raises(InvalidStatus) as refused:
        PageClient(station, origin="http://evil.example")
    assert refused.value.response.status_code == 403
    assert page.frames[0][1]["type"] == "frame"


def test_a_drag_on_the_page_is_the_teachers_shot_with_an_aim_line_while_pulling(station, page):
    s = station.session
    wait = events_of(s)
    first = page.last()
    assert first["status"] == "your turn" and first["hint"] == "Drag the bird back and let go"
    assert first["size"] == [SCREEN_W, SCREEN_H] and any(kind == "c" for kind, _, _ in first["shapes"])
    bird = s.tablet.screen.bird_px()
    page.pointer("down", *bird)
    page.pointer("move", bird[0] - 60.0, bird[1] + 30.0)
    page.wait(lambda: page.last().get("aim"), what="the aim line while pulling")
    aim = page.last()["aim"]
    assert 0.5 < aim["power"] < 0.7 and aim["angle"] > 0 and page.last()["band"]
    page.pointer("up", bird[0] - 60.0, bird[1] + 30.0)
    touch = wait("/tablet/touch", source="teacher")[0]
    assert touch["accepted"] and abs(touch["power"] - aim["power"]) < 1e-3
    wait("/learner/case_added")
    page.wait(lambda: not page.last().get("hint") and page.last().get("path"),
              what="the flight drawn, the hint gone")


def test_a_refused_drag_on_the_page_says_why(station, page):
    page.drag((900.0, 100.0), (-50.0, 20.0))
    page.wait(lambda: page.last().get("notice") == "Start the drag on the bird", what="the reason")
    assert station.session.tablet.game.attempt == 0


def test_bad_messages_are_answered_and_change_nothing(station, page):
    for raw in ["not json", "[1, 2]", json.dumps({"type": "hack"}),
                json.dumps({"type": "pointer", "phase": "down", "x": "1e999", "y": 5}),
                json.dumps({"type": "pointer", "phase": "down", "x": 5, "y": 1e308}),
                json.dumps({"type": "pointer", "phase": "fly", "x": 5, "y": 5}),
                json.dumps({"type": "ack", "seq": True})]:
        page.ws.send(raw)
    page.wait(lambda: len(page.errors) == 7, what="seven answers")
    assert "message: not JSON" in page.errors[0] and "pointer x" in page.errors[3]
    assert "pointer y: 1e+308 is far off the screen" in page.errors[4] and "pointer phase" in page.errors[5]
    assert station.tablet_page.rejected == 7 and station.session.drag is None
    assert station.session.tablet.game.attempt == 0


def test_messages_are_checked_field_by_field():
    assert parse_message('{"type": "pointer", "phase": "move", "x": 1, "y": 2.5}')["y"] == 2.5
    for raw, where in [('{"type": "pointer", "phase": "up", "x": true, "y": 0}', "pointer x"),
                       ('{"type": "pointer", "phase": "up", "x": 0}', "pointer y"),
                       ('{"type": "ack"}', "ack seq"), ("7", "JSON object")]:
        with pytest.raises(BadMessage, match=where):
            parse_message(raw)


def test_a_slow_page_is_sent_the_newest_frame_and_catches_up_within_a_second(station):
    """A page that takes 0.4 s to draw a frame, while a bird flies and the world changes at 30 Hz: it is
    never sent a backlog (each frame it gets is the newest of its moment), and when the world comes to
    rest its last frame is the server's last within a second."""
    s = station.session
    slow = PageClient(station, draw_seconds=0.4)
    try:
        slow.wait(lambda: slow.frames, what="a first frame")
        shoot(s)
        until(lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming", 60, "the shot at rest")
        at_rest, newest = time.monotonic(), station.tablet_page.newest_seq
        slow.wait(lambda: slow.frames[-1][1]["seq"] >= newest, timeout=5.0, what="the newest frame")
        caught_up = slow.frames[-1][0] - at_rest
        assert caught_up <= 1.0, f"the slow page caught up only {caught_up:.2f} s after the world came to rest"
        seqs = [f["seq"] for _, f in slow.frames]
        assert seqs == sorted(seqs) and len(seqs) < newest / 3, "frames were skipped, not queued"
        gaps = [b - a for (a, _), (b, _) in zip(slow.frames, slow.frames[1:])]
        assert min(gaps) >= 0.35, "one frame in flight at a time"
    finally:
        slow.close()


def test_a_page_that_never_draws_gets_one_frame_not_a_flood(station):
    s = station.session
    stuck = PageClient(station, draw_seconds=3600)
    try:
        stuck.wait(lambda: stuck.frames, what="a first frame")
        shoot(s)
        until(lambda: station.tablet_page.newest_seq >= stuck.frames[0][1]["seq"] + 20, 30, "the world moving")
        assert len(stuck.frames) == 1
    finally:
        stuck.ws.close()


def test_nothing_is_drawn_off_the_screen(station):
    s = station.session
    screen = s.tablet.screen
    off = screen.px_to_world((SCREEN_W + 30.0, 200.0))
    edge = screen.px_to_world((SCREEN_W - 2.0, 200.0))
    gone = Drawable("bird", "b9", "BirdRed", "", *off, 0.0, 1.0, circle=(*off, 0.3))
    half = Drawable("bird", "b8", "BirdRed", "", *edge, 0.0, 1.0, circle=(*edge, 0.3))
    assert not drawable_fits(gone, screen) and not drawable_fits(half, screen)
    view = s.frame()
    view.game.drawables.extend([gone, half])
    view.game.trajectory = [screen.px_to_world((500.0, 300.0)), off, screen.px_to_world((600.0, 300.0))]
    frame = page_frame(view)
    xs = [v for _, _, shape in frame["shapes"] for v in shape[0::2]]
    assert max(xs) <= SCREEN_W and frame["path"] == [500.0, 300.0, 600.0, 300.0]
    assert clip_segment((100.0, 100.0), (2000.0, 100.0)) == ((100.0, 100.0), (float(SCREEN_W), 100.0))
    assert clip_segment((-10.0, -10.0), (-5.0, -50.0)) is None


def test_darwin_is_interrupted_by_a_drag_begun_a_second_and_a_half_into_his_turn(station):
    """'Darwin, your turn' pressed in the panel; 1.5 s (session time) after his turn began, a drag on the
    tablet page stops him before his finger reaches the screen, and the drag becomes a demonstration."""
    s = station.session
    wait = events_of(s)
    page = PageClient(station)
    try:
        bird = s.tablet.screen.bird_px()
        page.drag(bird, (-85.0, 40.0))                       # a first case, so he has something to reuse
        wait("/learner/case_revised", timeout=60)
        until(lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming", 60, "the teacher's turn")
        with ViserTestClient(station.port) as panel:
            panel.click("Darwin, your turn")
            began = wait("/session/event", event="turn")[0]["_at"]
            while s.now < began + 1.5:                      # session time, not the test's clock
                time.sleep(0.002)
            assert s.phase in ("thinking", "moving") and not s.body.finger_on_screen()
            page.pointer("down", *bird)
            interrupted = wait("/session/event", event="interrupted")[0]
            assert interrupted["_at"] - began >= 1.5 and not [
                p for p in wait("/session/event") if p["event"] == "touch_down"], "he had not touched yet"
            page.pointer("move", bird[0] - 70.0, bird[1] + 35.0)
            page.pointer("up", bird[0] - 70.0, bird[1] + 35.0)
            cases = wait("/learner/case_added", timeout=60, count=2)
            assert interrupted["details"]["phase"] in ("thinking", "moving")
            assert cases[1]["provenance"]["source"] == "teacher"
            assert not [p for p in wait("/tablet/touch") if p["source"] == "robot"], "his drag never reached the game"
    finally:
        page.close()
