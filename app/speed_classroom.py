"""The classroom figure of `teachpad bench speed`: one workstation (recording, as `teachpad serve`
does), ten browsers for `seconds`, two of them dragging on the tablet every few seconds as children
would (shots, refused drags, interruptions of Darwin), then everyone leaves. A shorter warm-up class
comes first, so the memory figure is what a class leaves behind, not the first shots' imports and
caches (reported apart). Measured each second: the server's CPU share of one core and its resident
memory; reported: the mean and peak CPU, the frame time, the memory before, at most and after the
class left. The browsers run in a child process, so every figure is the server's alone. Printed,
never asserted."""
from __future__ import annotations

import multiprocessing
import statistics
import tempfile
import threading
import time
from pathlib import Path

from bench.speed import Measurement

SECTION = "classroom"
CLIENTS = 10
DRAGGERS = 2
DEFAULT_SECONDS = 60.0
QUIET_SECONDS = 5.0          # before the browsers come (the baseline); twice that after they leave
WARMUP_SECONDS = 15.0        # a first, shorter class: first shots, fits, plots and Darwin's turns
DRAG_EVERY = 4.0             # seconds between one dragger's drags
DRAG_SECONDS = 1.0           # a drag's length, updates at the browser's 20 Hz
PULL_PX = (-80.0, 40.0)      # the pull from the bird, in tablet pixels (a shot to the right)


def _rss_mb() -> float:
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


class _Sampler(threading.Thread):
    """Every second: (seconds since start, CPU share of one core in %, resident memory in MB), and
    the time of every frame the workstation drew meanwhile."""

    def __init__(self, ws):
        super().__init__(name="classroom-sampler", daemon=True)
        self.ws = ws
        self.samples: list[tuple[float, float, float]] = []
        self.frames: list[tuple[float, float]] = []     # (seconds since start, frame seconds)
        self._done = threading.Event()
        self.t0 = time.perf_counter()

    def run(self) -> None:
        wall, cpu, drawn = time.perf_counter(), time.process_time(), self.ws.frames
        while not self._done.wait(1.0):
            w, c, n = time.perf_counter(), time.process_time(), self.ws.frames
            t = round(w - self.t0, 2)
            self.samples.append((t, 100.0 * (c - cpu) / (w - wall), _rss_mb()))
            self.frames += [(t, f) for f in self.ws.frame_seconds[-(n - drawn):]] if n > drawn else []
            wall, cpu, drawn = w, c, n

    def between(self, start: float, end: float) -> list[tuple[float, float, float]]:
        return [s for s in self.samples if start < s[0] <= end]

    def now(self) -> float:
        return time.perf_counter() - self.t0

    def stop(self) -> None:
        self._done.set()
        self.join()


def _publish_drag(ws, shared, stop: threading.Event) -> None:
    """Keep the world points of a drag from the bird (start, end) in `shared` while one can start."""
    from app import tablet_space

    while not stop.wait(0.1):
        session = ws.session
        if session.tablet.game.phase != "aiming":
            shared[0] = 0.0
            continue
        bird = session.tablet.screen.bird_px()
        start = tablet_space.px_to_world(ws.scene.pose, bird)
        end = tablet_space.px_to_world(ws.scene.pose, (bird[0] + PULL_PX[0], bird[1] + PULL_PX[1]))
        shared[1:7] = [*map(float, start), *map(float, end)]
        shared[0] = 1.0


def section(seconds: float = DEFAULT_SECONDS) -> list[Measurement]:
    from app.server import Workstation

    with tempfile.TemporaryDirectory() as tmp:
        ws = Workstation(port=0, library_path=Path(tmp) / "lib.sqlite", logs_dir=Path(tmp) / "logs").start()
        sampler, stop = _Sampler(ws), threading.Event()
        ctx = multiprocessing.get_context("spawn")
        shared = ctx.Array("d", 7, lock=False)
        publisher = threading.Thread(target=_publish_drag, args=(ws, shared, stop), daemon=True)
        try:
            sampler.start()
            publisher.start()
            time.sleep(QUIET_SECONDS)
            fresh = sampler.now()
            rounds = []
            for length in (WARMUP_SECONDS, seconds):     # the first round warms every path up
                start, shots = sampler.now(), len(ws.session.learner.library)
                code = _class(ctx, ws, shared, length)
                end = sampler.now()
                rounds.append((start, end, len(ws.session.learner.library) - shots, code))
                time.sleep(2 * QUIET_SECONDS)
        finally:
            stop.set()
            sampler.stop()
            ws.stop()
    return _measurements(sampler, fresh, rounds, seconds)


def _class(ctx, ws, shared, seconds: float) -> int:
    """CLIENTS browsers in a child process for `seconds`; its exit code."""
    camera, look_at = ws.scene.teacher_camera()
    browsers = ctx.Process(target=browsers_main, name="classroom-browsers",
                           args=(ws.port, ws.scene.screen.name, tuple(map(float, camera)),
                                 tuple(map(float, look_at)), shared, seconds))
    browsers.start()
    browsers.join(seconds + 60)
    if browsers.is_alive():
        browsers.kill()
        browsers.join()
    return browsers.exitcode


def _rss_at(sampler, t: float) -> float:
    """Resident memory in the last sample at or before `t`."""
    return [s for s in sampler.samples if s[0] <= t][-1][2]


def _measurements(sampler, fresh: float, rounds, seconds: float) -> list[Measurement]:
    (w_start, w_end, _, w_code), (start, end, shots, code) = rounds
    during = sampler.between(start, end)
    cpu = [s[1] for s in during]
    frames = sorted(f for t, f in sampler.frames if start < t <= end)
    label = f"{CLIENTS} browsers, {DRAGGERS} dragging, {seconds:.0f} s"
    failed = [f"a browsers' process ended with {c}" for c in (w_code, code) if c != 0]
    before, after = _rss_at(sampler, start), sampler.samples[-1][2]
    series = [[t, round(c, 1), round(m, 1)] for t, c, m in sampler.samples]
    return [
        Measurement(SECTION, f"server CPU share, {label}, mean", statistics.fmean(cpu), "%", "<= 50 %",
                    "; ".join(failed) or f"{len(cpu)} one-second samples, {shots} cases taught; series: "
                    "[seconds, CPU %, resident MB] for the whole run (a warm-up class first)", series=series),
        Measurement(SECTION, f"server CPU share, {label}, peak second", max(cpu), "%", "<= 80 %"),
        Measurement(SECTION, f"frame (tick + draw + panel), {label}, p95",
                    1e3 * frames[int(0.95 * (len(frames) - 1))], "ms", "<= 10 ms", f"{len(frames)} frames"),
        Measurement(SECTION, "server memory before the class (after a warm-up class)", before, "MB",
                    note=f"{_rss_at(sampler, fresh):.0f} MB fresh, before the warm-up class of "
                         f"{WARMUP_SECONDS:.0f} s"),
        Measurement(SECTION, f"server memory, {label}, peak", max(s[2] for s in during), "MB"),
        Measurement(SECTION, f"server memory {2 * QUIET_SECONDS:.0f} s after the class left, above before",
                    after - before, "MB", "<= 10 MB", f"{after:.0f} MB resident"),
        Measurement(SECTION, "the same, the warm-up class from a fresh server", _rss_at(sampler, start)
                    - _rss_at(sampler, fresh), "MB", note="first shots, fits and plots included"),
    ]


# ---- the browsers (a child process) -------------------------------------------------------------

def browsers_main(port: int, screen: str, camera, look_at, shared, seconds: float) -> None:
    """CLIENTS browser-like websocket clients for `seconds`; the first DRAGGERS drag on `screen`."""
    from app.speed import Browser

    clients = [Browser(port, camera, look_at) for _ in range(CLIENTS)]
    draggers = [threading.Thread(target=_drag_loop, args=(c, screen, shared, seconds, i), daemon=True)
                for i, c in enumerate(clients[:DRAGGERS])]
    for t in draggers:
        t.start()
    time.sleep(seconds)
    for t in draggers:
        t.join()
    for c in clients:
        c.close()


def _drag_loop(browser, screen: str, shared, seconds: float, index: int) -> None:
    """A drag from the bird every DRAG_EVERY seconds (the draggers out of step), as the browser sends
    it: the hit point, then the pointer ray met with the camera-parallel plane through it."""
    import numpy as np
    import viser._messages as vm

    deadline = time.monotonic() + seconds - DRAG_SECONDS
    time.sleep(index * DRAG_EVERY / DRAGGERS)
    cam = np.asarray(browser.camera)
    forward = np.asarray(browser.look_at) - cam
    forward /= np.linalg.norm(forward)
    while time.monotonic() < deadline:
        if shared[0]:
            start, end = np.array(shared[1:4]), np.array(shared[4:7])

            def message(phase, p):
                ray = p - cam
                on_plane = cam + float(np.dot(start - cam, forward) / np.dot(ray, forward)) * ray
                return vm.SceneNodeDragMessage(
                    phase=phase, name=screen, instance_index=None, start_position=tuple(map(float, start)),
                    start_screen_pos=(0.5, 0.5), end_position=tuple(map(float, on_plane)),
                    end_screen_pos=(0.5, 0.5), button="left", modifier=None)

            browser.send(message("start", start))
            steps = int(DRAG_SECONDS * 20)
            for i in range(1, steps):
                time.sleep(DRAG_SECONDS / steps)
                browser.send(message("update", start + (end - start) * i / steps))
            browser.send(message("end", end))
        time.sleep(DRAG_EVERY)
