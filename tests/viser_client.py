"""A small websocket client that speaks viser 1.1.1's protocol, for driving a real workstation server
from tests the way a browser would: it reads the GUI and the scene the server sends, sets GUI values,
clicks buttons and sends drags on scene nodes.

Wire format (viser/infra/_infra.py): server -> client frames are
`[u64 LE raw size][u64 LE compressed size][zstd(msgpack {"messages", "timestampSec", "binaryBufferLengths"})]`
followed by raw numpy buffers, each 8-byte aligned, referenced from the messages by
`{"__binary_index": i, "dtype": ...}` placeholders. Client -> server frames are one msgpack dict each.
A client is only registered (and its GUI and drag events dispatched) after its first camera message.
With a `token`, the client first opens the token URL as a browser does and carries the cookie it gets.
"""
from __future__ import annotations

import http.client
import threading
import time
from typing import Any, Callable, Iterable

import msgspec.msgpack
import numpy as np
import viser
import viser._messages as vm
import websockets.sync.client
import zstandard


def look_at_wxyz(position, look_at, up=(0.0, 0.0, 1.0)) -> tuple[float, float, float, float]:
    """T_world_camera orientation in the OpenCV convention (+z forward, +y down) as a quaternion."""
    forward = np.asarray(look_at, float) - np.asarray(position, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, float))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rot = np.stack([right, down, forward], axis=1)
    return tuple(float(v) for v in viser.transforms.SO3.from_matrix(rot).wxyz)


class ViserTestClient:
    """One simulated browser tab. State is updated by a reader thread; use `wait_for` to wait on it."""

    def __init__(self, port: int, host: str = "127.0.0.1", timeout: float = 10.0,
                 camera_position=(0.9, 0.0, 0.45), camera_look_at=(0.15, 0.0, 0.0),
                 token: str | None = None, origin: str | None = None, frame_seconds: float = 0.0):
        """`frame_seconds`: how long this client takes over each frame it receives (a slow browser)."""
        self.timeout = timeout
        self.frame_seconds = frame_seconds
        self.applied: list[tuple[float, dict]] = []   # (time, message) of every message applied, in order
        self.gui: dict[str, dict] = {}        # uuid -> {"type": ..., "props": {...}}
        self.scene: dict[str, dict] = {}      # name -> {"type", "props", "position", "wxyz", "visible"}
        self.camera: dict[str, Any] = {}      # the last camera pose the server asked for
        self.downloads: dict[str, dict] = {}  # transfer uuid -> {"filename", "parts", "part_count"}
        self.received = 0
        self._cond = threading.Condition()
        self._closed = False
        cookies = {"Cookie": token_cookie(host, port, token)} if token is not None else None
        self._ws = websockets.sync.client.connect(
            f"ws://{host}:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
            open_timeout=timeout, origin=origin, additional_headers=cookies)
        self._reader = threading.Thread(target=self._read_loop, daemon=True)
        self._reader.start()
        self.send_camera(camera_position, camera_look_at)

    # -- connection ---------------------------------------------------------------------------------
    def close(self) -> None:
        self._closed = True
        self._ws.close()
        self._reader.join(timeout=self.timeout)

    def __enter__(self) -> "ViserTestClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def send(self, message: vm.Message) -> None:
        self._ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def send_camera(self, position, look_at, up=(0.0, 0.0, 1.0), width: int = 1280, height: int = 720) -> None:
        self.camera_position = tuple(float(v) for v in position)
        self.camera_look_at = tuple(float(v) for v in look_at)
        self.camera_sent = getattr(self, "camera_sent", 0) + 1
        self.send(vm.ViewerCameraMessage(
            wxyz=look_at_wxyz(position, look_at, up), position=self.camera_position, fov=1.0,
            near=0.01, far=100.0, image_height=height, image_width=width,
            look_at=self.camera_look_at, up_direction=tuple(float(v) for v in up)))

    def wait_for(self, predicate: Callable[[], Any], timeout: float | None = None, what: str = "") -> Any:
        """Block until `predicate()` is truthy (checked after every received frame); return its value."""
        deadline = time.monotonic() + (timeout or self.timeout)
        with self._cond:
            while True:
                value = predicate()
                if value:
                    return value
                left = deadline - time.monotonic()
                if left <= 0 or self._closed:
                    raise TimeoutError(f"timed out waiting for {what or predicate}")
                self._cond.wait(min(left, 0.2))

    # -- reading ------------------------------------------------------------------------------------
    def _read_loop(self) -> None:
        try:
            for frame in self._ws:
                messages = decode_frame(frame)
                if self.frame_seconds:
                    time.sleep(self.frame_seconds)
                with self._cond:
                    before = dict(self.camera)
                    now = time.monotonic()
                    for m in messages:
                        self._apply(m)
                        self.applied.append((now, m))
                    moved = self.camera != before
                    self.received += 1
                    self._cond.notify_all()
                for m in messages:   # a browser answers localStorage reads in order, after the rest
                    if m.get("type") == "LocalStorageGetItemRequestMessage":
                        self.send(vm.LocalStorageGetItemResponseMessage(None, None, m["request_uuid"]))
                if moved:  # a browser moves its camera as told and reports the new pose back
                    self.send_camera(self.camera.get("position", self.camera_position),
                                     self.camera.get("look_at", self.camera_look_at),
                                     up=self.camera.get("up", (0.0, 0.0, 1.0)))
        except websockets.exceptions.ConnectionClosed:
            pass
        finally:
            with self._cond:
                self._closed = True
                self._cond.notify_all()

    def _apply(self, m: dict) -> None:
        kind = m.get("type", "")
        if "uuid" in m and kind.startswith("Gui") and "props" in m:
            props = dict(m["props"])
            if "value" in m:   # an input's initial value travels beside its props
                props["value"] = m["value"]
            self.gui[m["uuid"]] = {"type": kind, "props": props}
        elif kind == "GuiUpdateMessage" and m["uuid"] in self.gui:
            self.gui[m["uuid"]]["props"].update(m["updates"])
        elif kind == "GuiRemoveMessage":
            self.gui.pop(m["uuid"], None)
        elif kind == "RemoveSceneNodeMessage":
            self.scene.pop(m["name"], None)
        elif "name" in m and "props" in m and kind.endswith("Message"):
            self.scene[m["name"]] = {"type": kind, "props": dict(m["props"]), "position": None,
                                     "wxyz": None, "visible": True}
        elif kind == "SceneNodeUpdateMessage" and m["name"] in self.scene:
            self.scene[m["name"]]["props"].update(m["updates"])
        elif kind == "SetPositionMessage" and m["name"] in self.scene:
            self.scene[m["name"]]["position"] = tuple(m["position"])
        elif kind == "SetOrientationMessage" and m["name"] in self.scene:
            self.scene[m["name"]]["wxyz"] = tuple(m["wxyz"])
        elif kind == "SetSceneNodeVisibilityMessage" and m["name"] in self.scene:
            self.scene[m["name"]]["visible"] = m["visible"]
        elif kind == "FileTransferStartDownload":
            self.downloads[m["transfer_uuid"]] = {"filename": m["filename"], "part_count": m["part_count"], "parts": {}}
        elif kind == "FileTransferPart" and m["transfer_uuid"] in self.downloads:
            self.downloads[m["transfer_uuid"]]["parts"][m["part_index"]] = bytes(m["content"])
        elif kind == "SetCameraPositionMessage":
            self.camera["position"] = tuple(m["position"])
        elif kind == "SetCameraLookAtMessage":
            self.camera["look_at"] = tuple(m["look_at"])
        elif kind == "SetCameraUpDirectionMessage":
            self.camera["up"] = tuple(m["position"])

    # -- GUI ----------------------------------------------------------------------------------------
    def find_gui(self, label: str, kind: str | None = None) -> tuple[str, dict] | None:
        with self._cond:
            for uuid, g in self.gui.items():
                if g["props"].get("label") == label and (kind is None or g["type"] == kind):
                    return uuid, g["props"]
        return None

    def gui_uuid(self, label: str, kind: str | None = None) -> str:
        found = self.wait_for(lambda: self.find_gui(label, kind), what=f"GUI element {label!r}")
        return found[0]

    def gui_value(self, label: str, kind: str | None = None) -> Any:
        uuid = self.gui_uuid(label, kind)
        with self._cond:
            return self.gui[uuid]["props"].get("value")

    def gui_props(self, uuid: str) -> dict:
        with self._cond:
            return dict(self.gui[uuid]["props"])

    def set_value(self, label: str, value: Any, kind: str | None = None) -> None:
        self.send(vm.GuiUpdateMessage(self.gui_uuid(label, kind), {"value": value}))

    def click(self, label: str) -> None:
        self.send(vm.GuiUpdateMessage(self.gui_uuid(label, "GuiButtonMessage"), {"value": True}))

    def markdown_texts(self) -> list[str]:
        with self._cond:
            return [g["props"].get("_markdown", "") for g in self.gui.values()
                    if g["type"] == "GuiMarkdownMessage"]

    def any_markdown(self, needle: str) -> str | None:
        return next((t for t in self.markdown_texts() if needle in t), None)

    def downloaded(self, filename: str) -> bytes | None:
        """The content of a finished download the server offered under `filename`."""
        with self._cond:
            for d in self.downloads.values():
                if d["filename"] == filename and len(d["parts"]) == d["part_count"]:
                    return b"".join(d["parts"][i] for i in range(d["part_count"]))
        return None

    # -- scene --------------------------------------------------------------------------------------
    def node(self, name: str) -> dict | None:
        with self._cond:
            n = self.scene.get(name)
            return None if n is None else {**n, "props": dict(n["props"])}

    def drag(self, name: str, world_points: Iterable, phases_done: Callable[[], None] | None = None,
             on_update: Callable[[int], None] | None = None) -> None:
        """Drag node `name` through `world_points` (the first is where the pointer went down on it), as
        the browser does: `start_position` is the hit point, each `end_position` the pointer ray's
        intersection with the camera-parallel plane through that hit point."""
        points = [np.asarray(p, float) for p in world_points]
        cam = np.asarray(self.camera_position)
        forward = np.asarray(self.camera_look_at) - cam
        forward /= np.linalg.norm(forward)
        grab = points[0]

        def on_drag_plane(p):
            ray = p - cam
            t = float(np.dot(grab - cam, forward) / np.dot(ray, forward))
            return tuple(float(v) for v in cam + t * ray)

        def message(phase, p):
            return vm.SceneNodeDragMessage(
                phase=phase, name=name, instance_index=None,
                start_position=tuple(float(v) for v in grab), start_screen_pos=(0.5, 0.5),
                end_position=on_drag_plane(p), end_screen_pos=(0.5, 0.5), button="left", modifier=None)

        self.send(message("start", points[0]))
        for i, p in enumerate(points[1:-1]):
            self.send(message("update", p))
            if on_update:
                on_update(i)
        self.send(message("end", points[-1]))


def http_get(host: str, port: int, path: str = "/", headers: dict | None = None):
    """One HTTP GET, redirects not followed: (status, headers, body)."""
    conn = http.client.HTTPConnection(host, port, timeout=10)
    try:
        conn.request("GET", path, headers=headers or {})
        r = conn.getresponse()
        return r.status, r.headers, r.read()
    finally:
        conn.close()


def token_cookie(host: str, port: int, token: str) -> str:
    """Open `/?token=...` and return the cookie (`name=value`) the answer sets."""
    status, headers, _ = http_get(host, port, f"/?token={token}")
    cookie = headers.get("Set-Cookie")
    if status != 303 or cookie is None:
        raise PermissionError(f"the token URL answered {status} without a cookie")
    return cookie.split(";", 1)[0]


def decode_frame(frame: bytes) -> list[dict]:
    """Decode one server -> client frame into its list of message dicts (numpy buffers restored flat)."""
    raw_size = int.from_bytes(frame[0:8], "little")
    comp_size = int.from_bytes(frame[8:16], "little")
    payload = msgspec.msgpack.decode(
        zstandard.ZstdDecompressor().decompress(frame[16:16 + comp_size], max_output_size=raw_size))
    buffers = []
    offset = 16 + comp_size
    for n in payload.get("binaryBufferLengths", ()):
        offset += (8 - offset % 8) % 8
        buffers.append(frame[offset:offset + n])
        offset += n
    return [_restore(m, buffers) for m in payload["messages"]]


def _restore(value, buffers):
    if isinstance(value, dict):
        if "__binary_index" in value and "dtype" in value:
            return np.frombuffer(buffers[value["__binary_index"]], dtype=np.dtype(value["dtype"]))
        return {k: _restore(v, buffers) for k, v in value.items()}
    if isinstance(value, list):
        return [_restore(v, buffers) for v in value]
    return value
