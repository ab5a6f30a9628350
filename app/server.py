"""`teachpad serve`: the workstation's viser server. It builds the session (tablet, learner, Darwin),
the 3D scene, the panel and the tablet device page (app.tablet_page, on its own port, also shown as the
game window of the teacher's page), routes drags on the tablet's screen to the session, and runs the
30 Hz loop: tick the session, draw the frame in one `server.atomic()` block, offer it to the tablet
pages, refresh the panel when it changed. Binds 127.0.0.1 unless `--host` asks otherwise (viser itself
would listen on every interface).
"""
from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

import viser

from app import tablet_space
from app.motion import MotionPlayer
from app.panel import Panel
from app.recorder import record_session
from app.scene import Scene
from app.session import Session, Settings
from app.layout import add_game_window
from app.tablet_page import TabletPage
from app.serve_cli import DEFAULT_HOST, DEFAULT_LIBRARY, DEFAULT_PORT
from app.udp import UdpLink

FRAME_HZ = 30.0
PANEL_FREE_SHARE = 0.6   # of a landscape view's width left of the "large" control panel (420 px of ~1100)
LANDSCAPE_ASPECT = 1.2   # narrower views (phones upright) get the panel as a bottom sheet
log = logging.getLogger(__name__)
TASK = "slingshot"


def default_spec_path() -> Path:
    import web_tablet

    return Path(web_tablet.__file__).resolve().parent / "default_spec.xml"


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
                 time_scale: float = 1.0, logs_dir: Path | None = None, file_roots: list[Path] | None = None,
                 tablet_port: int = 0):
        """`time_scale` > 1 plays the session faster than real time (for tests and benchmarks);
        `logs_dir`: record the session there (app.recorder), None: no recording; `file_roots`: the
        folders the panel may read and write (default: the working folder and the library's);
        `tablet_port`: the tablet device page's port (0: any free one)."""
        from learner.core import Learner
        from learner.library import CaseLibrary
        from learner.spec import parse_spec
        from robot.model import URDF_PATH
        from robot.scene import default_scene

        spec_path = spec_path or default_spec_path()
        spec_text = spec_path.read_text(encoding="utf-8")
        room = default_scene()
        spec = parse_spec(spec_text, source=str(spec_path))  # errors name the file: FILE:LINE:COL
        learner = Learner(spec, CaseLibrary(library_path, TASK), strategy, k, auto_fit=False)
        self.session = Session(levels or level_paths(None), learner, MotionPlayer(room),
                               settings=settings, spec_text=spec_text)
        self.recorder = record_session(self.session, logs_dir, room=room) if logs_dir is not None else None
        self.tablet_page = TabletPage(self.session, host, tablet_port)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.scene = Scene(self.server, room, URDF_PATH)
        self.scene.set_level(self.session.tablet.screen)
        self._level_drawn = self.session.tablet.level
        roots = file_roots or [Path.cwd(), Path(library_path).resolve().parent]
        self.panel = Panel(self.server, self.session, self.set_view, roots)
        self.game_windows: dict[int, object] = {}   # each browser's own game window (Tablet view hides it)
        self.scene.screen.on_drag("left")(self._on_drag)
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(lambda client: self.game_windows.pop(client.client_id, None))
        self.udp = None
        if udp_port is not None:
            self._start_udp(host, udp_port, udp_peer or (DEFAULT_HOST, udp_port + 1))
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
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.port}"

    @property
    def tablet_url(self) -> str:
        return self.tablet_page.url(self.server.get_host())

    # ---- input ----------------------------------------------------------------------------------
    async def _on_drag(self, event) -> None:
        """A drag on the screen glass, from mouse or finger. `async` so phases arrive in order."""
        pose = self.scene.pose
        if event.phase == "start":
            self.session.teacher_drag_start(tablet_space.world_to_px(pose, event.start_position))
            return
        px = tablet_space.ray_to_px(pose, event.client.camera.position, event.end_position)
        if px is None:
            return
        if event.phase == "update":
            self.session.teacher_drag_move(px)
        else:
            self.session.teacher_drag_end(px)

    def _on_connect(self, client) -> None:
        self.game_windows[client.client_id] = add_game_window(client.gui, self.tablet_page.port)
        self.set_view(client, teacher=True)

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
        """The tablet view's camera for this browser, the control panel's side kept clear in a
        landscape view. The aspect is what the browser reports; its pixel width is not a page width
        (viser lowers the render resolution when frames are slow), so the panel's share is fixed."""
        cam = client.camera
        aspect = cam.aspect or 4 / 3
        visible = PANEL_FREE_SHARE if aspect >= LANDSCAPE_ASPECT else 1.0
        return tablet_space.camera_square_onto(self.scene.pose, cam.fov, aspect, visible)

    def _start_udp(self, host: str, port: int, peer: tuple[str, int]) -> None:
        from web_tablet.packets import parse_touch_packet

        self.udp = UdpLink(port, peer, parse_touch_packet, self.session.remote_touch, host=host)
        wanted = {"/tablet/state", "/tablet/touch", "/tablet/shot_result"}

        def forward(topic: str, payload: dict) -> None:
            if topic in wanted and not payload.get("remote"):
                self.udp.send(payload["xml"])

        self.session.subscribe(forward)

    # ---- the loop -------------------------------------------------------------------------------
    def frame(self, dt: float) -> None:
        """One frame: advance the session, draw it, refresh the panel."""
        t0 = time.perf_counter()
        self.session.tick(dt)
        view = self.session.frame()
        if self.session.tablet.level is not self._level_drawn:
            self._level_drawn = self.session.tablet.level
            self.scene.set_level(self.session.tablet.screen)
        with self.server.atomic():
            self.scene.draw(view)
        self.tablet_page.publish(view)
        self.panel.refresh()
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
        self.session.close()
        if self.recorder is not None:  # after the session: its last events are delivered first
            self.recorder.close()
