"""The app's section of `teachpad bench speed`: server CPU per frame at 30 Hz with one connected
browser-like client, teacher release to case committed, start of Darwin's turn to his shot
retrieved and planned, and demonstrations committed while a spec is applied as `Session.apply_spec`
does (evaluated under its budget in a child process, staged in chunks, switched in one short
transaction). Printed, never asserted."""
from __future__ import annotations

import os
import tempfile
import threading
import time
from pathlib import Path

import msgspec.msgpack
import viser
import viser._messages as vm
import websockets.sync.client

from bench.speed import Measurement

SECTION = "app"
RUN_SECONDS = 4.0
SETTLE_SECONDS = 2.0          # before the idle figure: a new browser's first sending of the whole scene
APPLY_CASES = 400            # library size for the commit-during-Apply figure
COMMIT_EVERY_S = 0.01
CAMERA_FOV = 1.0               # the browser-like client's camera: vertical field of view (rad)
CAMERA_IMAGE = (1280, 720)     # and its canvas, width x height


class Browser:
    """A browser-like websocket client: registers with a camera message (at `camera`, looking at
    `look_at`), then reads and drops everything the server sends; `send` sends any client message."""

    def __init__(self, port: int, camera=(1.0, 0.0, 0.5), look_at=(0.0, 0.0, 0.4)):
        self.camera, self.look_at = tuple(map(float, camera)), tuple(map(float, look_at))
        self.ws = websockets.sync.client.connect(f"ws://127.0.0.1:{port}", max_size=None,
                                                 origin=f"http://127.0.0.1:{port}",   # the page's own
                                                 subprotocols=[f"viser-v{viser.__version__}"])
        self.send(vm.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=self.camera, fov=CAMERA_FOV, near=0.01, far=100.0,
            image_height=CAMERA_IMAGE[1], image_width=CAMERA_IMAGE[0], look_at=self.look_at,
            up_direction=(0.0, 0.0, 1.0)))
        self.reader = threading.Thread(target=self._drain, daemon=True)
        self.reader.start()

    def send(self, message) -> None:
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def _drain(self) -> None:
        try:
            for _ in self.ws:
                pass
        except websockets.exceptions.ConnectionClosed:
            pass

    def close(self) -> None:
        self.ws.close()
        self.reader.join(timeout=10)


def _wait(cond, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.005)
    return True


def _teacher_shot(session) -> None:
    bird = session.tablet.screen.bird_px()
    session.teacher_drag_start(bird)
    session.teacher_drag_end((bird[0] - 80.0, bird[1] + 40.0))


def _commits_during_apply(learner, apply) -> tuple[list[float], float]:
    """Run `apply()` in a thread while demonstrations are acquired one after another; returns each
    acquire's wall time while it ran, and how long it ran."""
    from app.session import Session  # noqa: F401  (the same import cost as the workstation's)
    from web_tablet.level import load_level
    from web_tablet.levels import bundled_level_paths
    from web_tablet.tablet import Tablet

    tablet = Tablet(load_level(bundled_level_paths()[3]), 0)
    state = tablet.state_packet()
    touch, _ = tablet.touch(*tablet.screen.drag_for_launch(35.0, 0.7), 0.0, 0.5, "teacher")
    done = threading.Event()
    t0 = time.perf_counter()
    worker = threading.Thread(target=lambda: (apply(), done.set()))
    worker.start()
    commits = []
    while not done.is_set():
        c0 = time.perf_counter()
        learner.acquire(state, touch.packet, {"source": "teacher"})
        if not done.is_set():
            commits.append(time.perf_counter() - c0)
        time.sleep(COMMIT_EVERY_S)
    worker.join()
    return commits, time.perf_counter() - t0


def apply_section(tmp: Path) -> list[Measurement]:
    """Demonstrations committed one after another while a spec is applied to a library of
    `APPLY_CASES` cases as the workstation applies it (evaluated under its budget in a child process,
    then `Learner.apply_spec`): each commit's wall time, and how long the switch held the library."""
    from app.defaults import default_spec_path
    from learner.budget import Sample, encode_within_budget
    from learner.core import Learner
    from learner.library import CaseLibrary
    from learner.spec import parse_spec
    from web_tablet.level import load_level
    from web_tablet.levels import bundled_level_paths
    from web_tablet.tablet import Tablet

    text = default_spec_path().read_text()
    other = text.replace('k="1"', 'k="2"')
    level = load_level(bundled_level_paths()[3])
    tablet = Tablet(level, 0)
    rows = []
    for i in range(APPLY_CASES):
        start, end = tablet.screen.drag_for_launch(20 + i % 45, 0.4 + 0.001 * i)
        rows.append((tablet.state_packet(), tablet.touch(start, end, 0.0, 0.5, "teacher")[0].packet, None,
                     {"source": "teacher"}))
        tablet.load(level, 0)
    library = CaseLibrary(tmp / "apply.sqlite", "slingshot")
    learner = Learner(text, library, auto_fit=False)
    library.add_cases(rows)
    spec = parse_spec(other, "spec")

    def apply():
        cases = library.packets()
        ev = encode_within_budget(other, "spec", [Sample(f"case {c}", p, s) for c, p, s in cases], spec)
        learner.apply_spec(spec, other, {c: e for (c, _, _), e in zip(cases, ev.encoded)})

    commits, took = _commits_during_apply(learner, apply)
    locked, locked_cpu = library.reencode_locked
    alone, _ = _commits_during_apply(learner, lambda: time.sleep(took))   # the same, nothing else running
    library.close()
    load = f"load {os.getloadavg()[0]:.1f}"
    if not commits:
        return [Measurement(SECTION, "commit during Apply", float("nan"), "ms",
                            note=f"no commit fitted in an Apply of {took * 1e3:.0f} ms; {load}")]
    during = f"{len(commits)} commits during an Apply of {took * 1e3:.0f} ms on {APPLY_CASES} cases"
    return [
        Measurement(SECTION, "commit during Apply, median", _ms(commits, 0.5), "ms", note=f"{during}; {load}"),
        Measurement(SECTION, "commit during Apply, p95", _ms(commits, 0.95), "ms", target="<= 50 ms",
                    note=f"slowest {_ms(commits, 1.0):.0f} ms; {load}"),
        Measurement(SECTION, "commit with no Apply running, p95", _ms(alone, 0.95), "ms",
                    note=f"median {_ms(alone, 0.5):.1f}, slowest {_ms(alone, 1.0):.0f} ms, {len(alone)} commits"),
        Measurement(SECTION, "library lock held by Apply's switch", 1e3 * locked, "ms",
                    note=f"{1e3 * locked_cpu:.1f} ms of it CPU"),
    ]


def _ms(seconds: list[float], q: float) -> float:
    """The `q` quantile of `seconds`, in ms."""
    ordered = sorted(seconds)
    return 1e3 * ordered[round(q * (len(ordered) - 1))]


def section() -> list[Measurement]:
    from app.server import Workstation
    from app.session import Settings

    out: list[Measurement] = []
    with tempfile.TemporaryDirectory() as tmp:
        out += apply_section(Path(tmp))
    with tempfile.TemporaryDirectory() as tmp:
        ws = Workstation(port=0, library_path=Path(tmp) / "lib.sqlite",
                         settings=Settings(turn_after_demo=False, ask_for_help=False)).start()
        try:
            client = Browser(ws.port)
            _wait(lambda: ws.server.get_clients())
            joined = time.perf_counter()     # idle starts once the new browser has the scene
            _wait(lambda: time.perf_counter() - joined >= SETTLE_SECONDS, SETTLE_SECONDS + 1)
            n0, c0, t0 = ws.frames, time.process_time(), time.perf_counter()
            _wait(lambda: time.perf_counter() - t0 >= RUN_SECONDS, RUN_SECONDS + 1)
            frames = ws.frames - n0
            cpu = time.process_time() - c0
            wall = time.perf_counter() - t0
            out.append(Measurement(SECTION, "server CPU per frame, 30 Hz, one client (idle level)",
                                   1e3 * cpu / max(frames, 1), "ms", note=f"{frames} frames"))
            out.append(Measurement(SECTION, "server CPU share of one core at 30 Hz", 100 * cpu / wall, "%",
                                   target="<= 5 %", note=f"idle level, {SETTLE_SECONDS:.0f} s after the browser joined"))
            commits, turns = [], {True: [], False: []}
            c1, t1 = time.process_time(), time.perf_counter()
            for round_ in range(4):
                _wait(lambda: ws.session.phase == "teacher" and ws.session.tablet.game.phase == "aiming", 30)
                _teacher_shot(ws.session)
                ws.session.worker.wait_idle()
                _wait(lambda: ws.session.commit_latency is not None)
                commits.append(ws.session.commit_latency)
                ws.session.commit_latency = None
                _wait(lambda: ws.session.phase in ("teacher", "over"), 30)
                if ws.session.phase == "over":
                    ws.session.restart_level()
                # Every other turn is asked for while Darwin still reacts to the teacher's shot: he
                # finishes his gesture first, so that latency is reported apart from the system's own.
                at_rest = round_ % 2 == 0
                if at_rest:
                    _wait(lambda: not ws.session.body.moving, 10)
                ws.session.plan_latency = None
                ws.session.start_darwin_turn()
                if _wait(lambda: ws.session.plan_latency is not None, 10):
                    turns[at_rest].append(ws.session.plan_latency)
                _wait(lambda: ws.session.phase in ("teacher", "over"), 30)
                if ws.session.phase == "over":
                    ws.session.restart_level()
            cpu, wall = time.process_time() - c1, time.perf_counter() - t1
            out.append(Measurement(SECTION, "server CPU share while playing (shots, Darwin's turns)",
                                   100 * cpu / wall, "%", target="<= 25 %",
                                   note=f"{wall:.0f} s, learner and physics included"))
            recent = sorted(ws.frame_seconds)
            out.append(Measurement(SECTION, "frame (tick + draw + panel) while playing, median",
                                   1e3 * recent[len(recent) // 2], "ms", note=f"last {len(recent)} frames"))
            out.append(Measurement(SECTION, "frame (tick + draw + panel) while playing, p95",
                                   1e3 * recent[int(0.95 * (len(recent) - 1))], "ms", target="<= 10 ms"))
            out.append(Measurement(SECTION, f"teacher release -> case committed (median of {len(commits)})",
                                   1e3 * sorted(commits)[len(commits) // 2], "ms", target="<= 20 ms"))
            if turns[True]:
                out.append(Measurement(SECTION, "Darwin's turn start -> his shot planned, at rest",
                                       1e3 * sorted(turns[True])[len(turns[True]) // 2], "ms",
                                       target="<= 150 ms", note="retrieval, reuse and touch planning"))
            if turns[False]:
                out.append(Measurement(SECTION, "the same, asked for during his reaction gesture",
                                       1e3 * sorted(turns[False])[len(turns[False]) // 2], "ms",
                                       note="planned while he still gestures"))
            client.close()
        finally:
            ws.stop()
    return out


def workstation_cpu(tmp: Path, record: bool, seconds: float) -> float:
    """Process CPU seconds per wall second of a workstation with one client while Darwin plays turn
    after turn for `seconds` (the session's busiest state: motion, joint states and /tf at 30 Hz),
    recording or not (`recording.speed` compares the two)."""
    from app.server import Workstation
    from app.session import Settings

    tmp.mkdir(parents=True, exist_ok=True)
    tag = "on" if record else "off"
    ws = Workstation(port=0, library_path=tmp / f"ab-{tag}.sqlite", logs_dir=tmp / f"ab-{tag}" if record else None,
                     settings=Settings(turn_after_demo=False, ask_for_help=False)).start()
    try:
        client = Browser(ws.port)
        _wait(lambda: ws.server.get_clients())
        s = ws.session
        _wait(lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming", 30)
        _teacher_shot(s)
        s.worker.wait_idle()
        c0, t0 = time.process_time(), time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            _wait(lambda: s.phase in ("teacher", "over"), 30)
            if s.phase == "over" or s.tablet.game.phase != "aiming":
                s.restart_level()
            s.start_darwin_turn()
            _wait(lambda: s.phase not in ("teacher",), 2)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        client.close()
    finally:
        ws.stop()
    return cpu / wall
