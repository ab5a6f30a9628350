"""The tablet device page: the game alone, filling the screen, for a real touchscreen in front of Darwin
(the paper's iPad) or a phone, and the game window of the teacher's page. viser serves only its own
client, so the page has a small HTTP + WebSocket server of its own on a second port: `GET /` is the
page (`tablet_page.html`), `/ws` the live game. Every request passes the workstation's app.access check
first, as the teacher's page does (same origin; off loopback, the token).

Server -> page: one JSON frame (`page_frame`) whenever what it shows changed, in tablet pixels. Flow
control: the page acknowledges each frame once it has drawn it, and only then gets the next one, always
the newest; a slow page skips frames instead of falling behind.

Page -> server: `{"type": "pointer", "phase": "down" | "move" | "up" | "cancel", "x": px, "y": px}`
(the teacher's finger or mouse, played as the teacher's drag: interrupting Darwin, a shot, or a refusal
with its reason) and `{"type": "ack", "seq": n}`. Every value is checked here; a bad message is answered
with `{"type": "error", "message": ...}` naming the field and changes nothing.
"""
from __future__ import annotations

import asyncio
import http
import json
import math
import numbers
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import websockets
from websockets.asyncio.server import ServerConnection, serve
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from app.defaults import DEFAULT_HOST
from app.frame import (GROUND, SKY, SLINGSHOT_PARTS, FrameView, KIND_COLOURS, aim_line_px, band_anchors_px,
                       colour_of, drawable_fits, hud_label, trajectory_px)
from web_tablet import catalog
from web_tablet.screen import SCREEN_H, SCREEN_W

PAGE = Path(__file__).with_name("tablet_page.html")
MAX_MESSAGE_BYTES = 1024
POINTER_PHASES = ("down", "move", "up", "cancel")
COORD_LIMIT = 2.0        # pointer coordinates within this many screen sizes of the screen


def _hex(rgb) -> str:
    return "#%02x%02x%02x" % tuple(int(c) for c in rgb)


def _px(points) -> list[float]:
    return [round(float(v), 1) for v in np.asarray(points, dtype=float).ravel()]


def page_frame(view: FrameView) -> dict:
    """What the page draws, in tablet pixels (origin top left, y down): the shapes in drawing order,
    the slingshot, band, aim line, paths, Darwin's finger, the HUD and the status strip's words."""
    g = view.game
    screen = g.screen
    shapes = []
    for d in g.drawables:
        if d.kind == "slingshot" or not drawable_fits(d, screen):
            continue
        colour = _hex(colour_of(d.kind, d.material, d.type, d.health))
        if d.circle is not None:
            cx, cy = screen.world_to_px(d.circle[:2])
            shapes.append(["c", colour, _px((cx, cy, d.circle[2] * screen.scale))])
        else:
            shapes.append(["p", colour, _px(screen.world_to_px(np.asarray(d.polygon, dtype=float)))])
    ax, ay = screen.anchor
    sling = [_px((*screen.world_to_px((ax + dx - w / 2, ay + dy + h / 2)), w * screen.scale, h * screen.scale))
             for dx, dy, w, h in SLINGSHOT_PARTS]
    aim = None
    if g.aim is not None:
        start, end = aim_line_px(screen, g.aim)
        aim = {"line": _px((start, end)), "power": round(g.aim.power, 3), "angle": round(g.aim.angle, 1)}
    finger = None
    if view.finger_px is not None:
        finger = {"at": _px(view.finger_px), "down": bool(view.finger_on_screen)}
    return {
        "type": "frame", "size": [SCREEN_W, SCREEN_H], "sky": _hex(SKY), "ground": _hex(GROUND),
        "ground_y": round(screen.world_to_px((0.0, catalog.GROUND_Y))[1], 1),
        "shapes": shapes, "sling": sling, "sling_colour": _hex(KIND_COLOURS["slingshot"]),
        "band": None if g.band_to_px is None else _px([*band_anchors_px(screen), g.band_to_px]),
        "aim": aim, "path": _px(trajectory_px(screen, g.trajectory[::2])),
        "previous_path": _px(trajectory_px(screen, g.previous_path[::2])), "finger": finger,
        "hud": {"score": g.score, "birds": g.birds_left, "label": hud_label(g.phase, g.level_name)},
        "hint": g.hint, "notice": g.notice, "status": view.status, "darwins_turn": view.darwins_turn,
        "speech": view.speech, "thought": view.thought,
    }


class BadMessage(ValueError):
    """A message from the page that is not one of the protocol's; says which field."""


def _number(msg: dict, name: str, limit: float) -> float:
    v = msg.get(name)
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
        raise BadMessage(f"pointer {name}: {v!r} is not a finite number")
    if not -limit <= v <= limit + (SCREEN_W if name == "x" else SCREEN_H):
        raise BadMessage(f"pointer {name}: {v!r} is far off the screen")
    return float(v)


def parse_message(raw) -> dict:
    """A page's message, checked: its type, and a pointer's phase and coordinates."""
    if not isinstance(raw, str):
        raise BadMessage("message: must be JSON text")
    try:
        msg = json.loads(raw)
    except ValueError as e:
        raise BadMessage(f"message: not JSON ({e})") from None
    if not isinstance(msg, dict):
        raise BadMessage("message: must be a JSON object")
    kind = msg.get("type")
    if kind == "ack":
        seq = msg.get("seq")
        if isinstance(seq, bool) or not isinstance(seq, int):
            raise BadMessage(f"ack seq: {seq!r} is not a whole number")
        return {"type": "ack", "seq": seq}
    if kind == "pointer":
        phase = msg.get("phase")
        if phase not in POINTER_PHASES:
            raise BadMessage(f"pointer phase: {phase!r} is not one of {', '.join(POINTER_PHASES)}")
        return {"type": "pointer", "phase": phase, "x": _number(msg, "x", COORD_LIMIT * SCREEN_W),
                "y": _number(msg, "y", COORD_LIMIT * SCREEN_H)}
    raise BadMessage(f"message type: {kind!r} is not pointer or ack")


@dataclass(eq=False)
class _Page:
    """One connected page: the frame it was last sent, and whether it has drawn it yet."""
    ws: ServerConnection
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    sent: int = -1                   # seq of the last frame sent
    drawn: bool = True               # the page acknowledged it
    dragging: bool = False           # this page's pointer holds the teacher's drag


class TabletPage:
    """The page's server, on its own thread and event loop; `publish(view)` from the 30 Hz loop."""

    def __init__(self, session, access, host: str = DEFAULT_HOST, port: int = 0):
        """`access`: the workstation's app.access.Access, checked before every request (same origin,
        loopback Host, off loopback the token: the cookie the teacher's page set holds for this port
        too, since cookies are per host)."""
        self.session = session
        self.access = access
        self._html = PAGE.read_bytes()
        self._pages: set[_Page] = set()
        self._frame: tuple[int, str] | None = None   # (seq, JSON text) of the newest frame
        self._last_body = ""
        self._seq = 0
        self.frames_sent = 0
        self.rejected = 0            # bad messages answered with an error
        self._loop = asyncio.new_event_loop()
        self._stop: asyncio.Event | None = None
        started = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(host, port, started), name="tablet-page",
                                        daemon=True)
        self._thread.start()
        started.wait(10.0)
        if self._error is not None:
            raise OSError(f"tablet page on {host}:{port}: {self._error}") from self._error

    # ---- the server thread ----------------------------------------------------------------------
    def _run(self, host: str, port: int, started: threading.Event) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._serve(host, port, started))
        except OSError as e:          # the port is taken: reported by the constructor
            self._error = e
            started.set()

    async def _serve(self, host: str, port: int, started: threading.Event) -> None:
        self._stop = asyncio.Event()
        async with serve(self._connection, host, port, process_request=self._http,
                         max_size=MAX_MESSAGE_BYTES, compression=None) as server:
            self.port = server.sockets[0].getsockname()[1]
            started.set()
            await self._stop.wait()

    def _http(self, connection: ServerConnection, request: Request) -> Response | None:
        refused = self.access.check(request)
        if refused is not None:
            return refused
        path = request.path.partition("?")[0]
        if path == "/ws":
            return None   # the websocket handshake goes on
        if path in ("/", "/index.html"):
            # the teacher's page (viser's, on another port of the same host) may frame it; no one else
            host = (request.headers.get("Host") or "").rsplit(":", 1)[0] or "127.0.0.1"
            return _response(http.HTTPStatus.OK, self._html, "text/html; charset=utf-8", {
                "Content-Security-Policy": "default-src 'none'; script-src 'unsafe-inline'; "
                f"style-src 'unsafe-inline'; connect-src 'self'; frame-ancestors 'self' http://{host}:*",
                "Cache-Control": "no-store"})
        return _response(http.HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")

    async def _connection(self, ws: ServerConnection) -> None:
        page = _Page(ws)
        self._pages.add(page)
        sender = asyncio.create_task(self._send_frames(page))
        page.wake.set()
        try:
            async for raw in ws:
                await self._on_message(page, raw)
        except websockets.ConnectionClosed:
            pass
        finally:
            sender.cancel()
            self._pages.discard(page)
            if page.dragging:   # the page went away mid-drag: nothing is shot
                self.session.teacher_drag_cancel()

    async def _send_frames(self, page: _Page) -> None:
        while True:
            await page.wake.wait()
            page.wake.clear()
            frame = self._frame
            if frame is None or not page.drawn or frame[0] == page.sent:
                continue
            page.sent, page.drawn = frame[0], False
            try:
                await page.ws.send(frame[1])
            except websockets.ConnectionClosed:
                return
            self.frames_sent += 1

    async def _on_message(self, page: _Page, raw) -> None:
        try:
            msg = parse_message(raw)
        except BadMessage as e:
            self.rejected += 1
            await page.ws.send(json.dumps({"type": "error", "message": str(e)}))
            return
        if msg["type"] == "ack":
            if msg["seq"] == page.sent:
                page.drawn = True
                page.wake.set()
            return
        self._pointer(page, msg["phase"], (msg["x"], msg["y"]))

    def _pointer(self, page: _Page, phase: str, px: tuple[float, float]) -> None:
        s = self.session
        if phase == "down":
            if any(p.dragging for p in self._pages if p is not page):
                return   # one finger holds the bird at a time, whichever tablet it is on
            page.dragging = True
            s.teacher_drag_start(px)
        elif not page.dragging:
            return
        elif phase == "move":
            s.teacher_drag_move(px)
        elif phase == "up":
            page.dragging = False
            s.teacher_drag_end(px)
        else:
            page.dragging = False
            s.teacher_drag_cancel()

    def _new_frame(self, frame: tuple[int, str]) -> None:
        self._frame = frame
        for page in self._pages:
            page.wake.set()

    # ---- from the 30 Hz loop --------------------------------------------------------------------
    def publish(self, view: FrameView) -> None:
        """Offer the pages this frame; sent only if it differs from the last one, and only to pages
        that have drawn the one before."""
        if not self._pages:
            return
        body = json.dumps(page_frame(view), separators=(",", ":"))
        if body == self._last_body:
            return
        self._last_body = body
        self._seq += 1
        text = f'{{"seq":{self._seq},{body[1:]}'
        self._loop.call_soon_threadsafe(self._new_frame, (self._seq, text))

    @property
    def connected(self) -> int:
        return len(self._pages)

    @property
    def newest_seq(self) -> int:
        """The number of the newest frame offered to the pages."""
        return self._seq

    def stop(self) -> None:
        if self._stop is not None and self._loop.is_running():
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout=5.0)


def _response(status: http.HTTPStatus, body: bytes, content_type: str, extra: dict | None = None) -> Response:
    headers = Headers({"Content-Type": content_type, "Content-Length": str(len(body)),
                       "X-Content-Type-Options": "nosniff", **(extra or {})})
    return Response(status.value, status.phrase, headers, body)

