"""`teachpad serve`: the workstation's viser server. It builds the session (tablet, learner, Darwin),
the 3D scene, the panel and the tablet device page (app.tablet_page, on its own port, also shown as the
game window of the teacher's page), routes drags on the tablet's screen to the session, and runs the
30 Hz loop: tick the session, draw the frame in one `server.atomic()` block, offer it to the tablet
pages, refresh the panel when it changed. Binds 127.0.0.1 unless `--host` asks otherwise (viser itself
would listen on every interface); every request to either server passes app.access first (same
origin; off loopback, the token).
"""
from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

import numpy as np


from app import tablet_space
from app.access import Access, guarded_server, is_loopback, new_token, url_with_token
from app.defaults import DEFAULT_HOST, DEFAULT_LIBRARY, DEFAULT_PORT, default_spec_path
from app.memory import Releaser
from app.motion import MotionPlayer
from app.pacing import Pacer
from app.page_files import PageFiles
from app.panel import Panel
from recording.session import record_session
from app.scene import Scene
from app.session import Session, Settings
from app.layout import add_game_window
from app.tablet_page import TabletPage
from app.udp import UdpLink

FRAME_HZ = 30.0
PANEL_FREE_SHARE = 0.6   # of a landscape view's width left of the "large" control panel (420 px of ~1100)
LANDSCAPE_ASPECT = 1.2   # narrower views (phones upright) get the panel at the bottom
PANEL_FREE_TOP = 0.45    # of an upright view's height above the panel (it rises to about half the height)
log = logging.getLogger(__name__)
TASK = "slingshot"
LINK_REPORT_S = 1.0     # the UDP link's counters reach the panel and the recording at most this often
AUTO_TOKEN = object()   # a token of its own when listening beyond loopback, none on loopback


def read_spec(path: Path):
    """A spec file: parsed (its errors name FILE:LINE:COL) and its text as written."""
    from learner.spec import load_spec

    spec = load_spec(path)
    try:
        return spec, path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:   # another encoding its XML declaration names: keep the parsed spec
        return spec, spec.to_xml()


def active_spec(library, given, given_path: Path | None):
    """(spec, text, where it came from) for a session on `library`: the library's own active spec
    unless `--spec` gave one (`given`: (spec, text)), which then replaces it, re-encoding every case
    from its stored packets; a new library takes the bundled spec."""
    if given is None and library.spec is not None:
        _, applied, _ = library.spec_history()[-1]
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(applied))
        return library.spec, library.spec_text, f"the library's active spec (applied {when}, {library.count()} cases)"
    spec, text = given or read_spec(default_spec_path())
    name = given_path if given is not None else "the bundled default spec"
    if library.spec is None:
        origin = f"{name} (the library had none)"
    elif library.spec == spec:
        origin = f"{name} (the same as the library's)"
    else:
        origin = f"{name}, replacing the library's spec ({library.count()} cases re-encoded)"
    if library.spec != spec:
        library.reencode(spec, text=text)
    return spec, text, origin


def level_paths(given: list[str] | None) -> list[Path]:
    """The bundled levels, then every level file (or folder of them) given with `--levels`."""
    from web_tablet.levels import bundled_level_paths

    paths = list(bundled_level_paths())
    for item in given or []:
        p = Path(item)
        if p.is_dir():
            found = sorted(q for q in p.rglob("*.xml") if not q.name.endswith("_solution.xml"))
            if not found:
                raise ValueError(f"--levels {p}: no .xml level files in this folder")
            paths += found
        elif p.is_file():
            paths.append(p)
        else:
            raise ValueError(f"--levels {p}: no such file or folder")
    return paths


class Workstation:
    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, levels: list[Path] | None = None,
                 spec_path: Path | None = None, library_path: Path = DEFAULT_LIBRARY,
                 strategy: str | None = None, k: int | None = None, udp_port: int | None = None,
                 udp_peer: tuple[str, int] | None = None, settings: Settings | None = None,
                 time_scale: float = 1.0, logs_dir: Path | None = None, working_folder: Path | None = None,
                 token=AUTO_TOKEN, udp_sign: bool = False, tablet_port: int = 0):
        """`time_scale` > 1 plays the session faster than real time (for tests and benchmarks);
        `logs_dir`: record the session there (recording.writer), None: no recording; the panel may
        read and write files in `working_folder` (default: the current one) and the library's folder;
        `token`: the secret every client must hold (a string), None for none; by default one is made
        when `host` is not loopback; `udp_sign`: the UDP link signs its datagrams with the token and
        takes only signed ones (app.udp); `tablet_port`: the tablet device page's port (0: any free one)."""
        from learner.core import Learner
        from learner.library import CaseLibrary
        from robot.model import URDF_PATH
        from robot.scene import default_scene

        if token is AUTO_TOKEN:
            token = None if is_loopback(host) else new_token()
        if udp_sign and token is None:
            raise ValueError("--udp-sign: the datagrams are signed with the token; give one with --token")
        given = read_spec(spec_path) if spec_path is not None else None   # before the library: a bad spec changes nothing
        library = CaseLibrary(library_path, TASK)
        spec, spec_text, self.spec_origin = active_spec(library, given, spec_path)
        room = default_scene()
        learner = Learner(spec, library, strategy, k, auto_fit=False)
        self.session = Session(levels or level_paths(None), learner, MotionPlayer(room),
                               settings=settings, spec_text=spec_text)
        self.recorder = record_session(self.session, logs_dir, room=room) if logs_dir is not None else None
        self.access = Access(token, loopback_only=is_loopback(host))
        self.tablet_page = TabletPage(self.session, self.access, host, tablet_port)
        self.server = guarded_server(self.access, host, port)
        self.scene = Scene(self.server, room, URDF_PATH)
        self.scene.set_level(self.session.tablet.screen)
        self._level_drawn = self.session.tablet.level
        self.pacer = Pacer(self.server)
        self.udp = None
        if udp_port is not None:
            self._start_udp(host, udp_port, udp_peer or (DEFAULT_HOST, udp_port + 1),
                            token.encode() if udp_sign else None)
        self._link_shown: dict | None = None
        self._link_at = 0.0
        files = PageFiles(working_folder or Path.cwd(), Path(library_path).resolve().parent)
        self.panel = Panel(self.server, self.session, self.set_view, files)
        self.game_windows: dict[int, object] = {}   # each browser's own game window (Tablet view hides it)
        self.scene.screen.on_drag("left")(self._on_drag)
        self.server.on_client_connect(self._on_connect)
        self.releaser = Releaser()   # a browser's buffers go back to the OS once it leaves
        self.server.on_client_disconnect(self._on_disconnect)
        self.time_scale = time_scale
        self.frames = 0
        self.frame_seconds: list[float] = []   # caller-thread time per frame, newest last (bounded)
        self._running = False
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        host = "127.0.0.1" if host in ("0.0.0.0", "") else "[::1]" if host in ("::", "::1") else host
        return f"http://{host}:{self.port}"

    @property
    def token_url(self) -> str:
        """The URL to open: with the token when one is asked for (never shown to any page)."""
        return url_with_token(self.url, self.access.token)

    @property
    def tablet_url(self) -> str:
        """The tablet device page: the workstation's host, the page's own port."""
        return self.url.rsplit(":", 1)[0] + f":{self.tablet_page.port}/"

    @property
    def tablet_token_url(self) -> str:
        """The tablet page's URL to open on the tablet, with the token when one is asked for."""
        return url_with_token(self.tablet_url, self.access.token)

    # ---- input ----------------------------------------------------------------------------------
    async def _on_drag(self, event) -> None:
        """A drag on the screen glass, from mouse or finger. `async` so phases arrive in order. A page
        may send any numbers: a point that is not finite (or a ray that misses the glass) does not
        move the drag, and a release there ends it where it was last seen."""
        pose = self.scene.pose
        finite = np.all(np.isfinite([*event.start_position, *event.end_position, *event.client.camera.position]))
        if event.phase == "start":
            if finite:
                self.session.teacher_drag_start(tablet_space.world_to_px(pose, event.start_position))
            return
        px = tablet_space.ray_to_px(pose, event.client.camera.position, event.end_position) if finite else None
        if event.phase == "update":
            if px is not None:
                self.session.teacher_drag_move(px)
            return
        drag = self.session.drag
        if px is None and drag is not None:
            px = drag.now_px
        if px is not None:
            self.session.teacher_drag_end(px)

    def _on_connect(self, client) -> None:
        self.game_windows[client.client_id] = add_game_window(client.gui, self.tablet_page.port)
        self.set_view(client, teacher=True)

    def _on_disconnect(self, client) -> None:
        self.game_windows.pop(client.client_id, None)
        self.releaser.soon()

    def set_view(self, client, teacher: bool = False) -> None:
        """Point one browser's camera: the default teacher's view (beside the game window), or square
        onto the 3D tablet (the game window folded away)."""
        window = self.game_windows.get(client.client_id)
        if window is not None and teacher:
            window.expand()
        elif window is not None:
            window.minimize()
        if teacher:
            position, look_at = self.scene.teacher_camera(client.camera.fov, client.camera.aspect or 16 / 10)
            up = (0.0, 0.0, 1.0)
        else:
            position, look_at, up = self.tablet_view(client)
        with client.atomic():
            client.camera.up_direction = tuple(up)
            client.camera.position = tuple(position)
            client.camera.look_at = tuple(look_at)

    def tablet_view(self, client):
        """The tablet view's camera for this browser, the control panel's part kept clear: its side in
        a landscape view, the bottom in an upright one. The aspect is what the browser reports; its
        pixel width is not a page width (viser lowers the render resolution when frames are slow), so
        the panel's share is fixed."""
        cam = client.camera
        aspect = cam.aspect or 4 / 3
        if aspect >= LANDSCAPE_ASPECT:
            return tablet_space.camera_square_onto(self.scene.pose, cam.fov, aspect, visible=PANEL_FREE_SHARE)
        return tablet_space.camera_square_onto(self.scene.pose, cam.fov, aspect, visible_top=PANEL_FREE_TOP)

    def _start_udp(self, host: str, port: int, peer: tuple[str, int], key: bytes | None) -> None:
        from web_tablet.packets import parse_touch_packet

        self.udp = UdpLink(port, peer, parse_touch_packet, self.session.remote_touch, host=host, key=key)
        wanted = {"/tablet/state", "/tablet/touch", "/tablet/shot_result"}

        def forward(topic: str, payload: dict) -> None:
            if topic in wanted and not payload.get("remote"):
                self.udp.send(payload["xml"])

        self.session.subscribe(forward)

    def _report_link(self) -> None:
        """The UDP link's counters, when they changed (at most once a second): to the panel, and
        published (so recorded) as `/link/udp`."""
        now = time.monotonic()
        if self.udp is None or now - self._link_at < LINK_REPORT_S:
            return
        self._link_at = now
        counters = self.udp.counters.snapshot()
        if counters != self._link_shown:
            self._link_shown = counters
            self.panel.show_link(counters)
            self.session.publish("/link/udp", counters)

    # ---- the loop -------------------------------------------------------------------------------
    def frame(self, dt: float) -> None:
        """One frame: advance the session, draw it (the 3D scene only when every browser has shown the
        last one, app.pacing), offer it to the tablet pages, refresh the panel."""
        t0 = time.perf_counter()
        self.session.tick(dt)
        view = self.session.frame()
        if self.session.tablet.level is not self._level_drawn:
            self._level_drawn = self.session.tablet.level
            self.scene.set_level(self.session.tablet.screen)
        if not self.pacer.behind():
            with self.server.atomic():
                sent = self.scene.draw(view)
            if sent:
                self.pacer.sent()
        self.tablet_page.publish(view)
        self.panel.refresh()
        self._report_link()
        self.frames += 1
        self.frame_seconds.append(time.perf_counter() - t0)
        del self.frame_seconds[:-300]

    def start(self) -> "Workstation":
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="frame-loop", daemon=True)
        self._thread.start()
        return self

    def _loop(self) -> None:
        period = 1.0 / FRAME_HZ
        last = next_at = time.perf_counter()
        while self._running:
            now = time.perf_counter()
            try:
                self.frame(min(now - last, 0.1) * self.time_scale)   # a stall never fast-forwards the game
            except Exception as e:  # shown in the panel; the loop (and every browser) carries on
                log.exception("frame failed")
                self.session.last_error = f"frame: {e}"
            last = now
            next_at += period
            delay = next_at - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_at = time.perf_counter()

    def stop(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self.udp is not None:
            self.udp.close()
        self.tablet_page.stop()
        self.server.stop()
        self.releaser.close()
        self.session.close()
        if self.recorder is not None:  # after the session: its last events are delivered first
            self.recorder.close()
