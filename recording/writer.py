"""The recorder: the messages, attachments and metadata of a session into one MCAP file, safe against a crash
(what a workstation session gives it is `recording.session`).

`logs/<YYYY-mm-ddTHH-MM-SS>-<id>.mcap`, JSON messages with the jsonschema schemas of
`recording.topics`, zstd chunks, attachments (feature spec, URDF, levels) and metadata (software
version, learner settings).

Crash safety, as measured in the project's MCAP notes: mcap's writer keeps a whole chunk in memory, so a
killed process would lose everything since the last chunk. One writer thread therefore flushes (closes
the chunk and hands it to the OS) every `FLUSH_INTERVAL_S`, half the one second a kill may cost, so a
late wake-up of the thread under load still keeps the promise; and right after every event that changes
the case library (`is_library_event`): `record()` of such an event returns once it is in the file, so it
survives a crash of the process. The writer then fsyncs the file (the caller does not wait for that:
under load a fsync takes tens of milliseconds, and the session's thread would wait behind it), so a power cut loses at
most the library events of those milliseconds from the recording, which recovery then takes from the
SQLite library (WAL, synchronous=FULL: every committed case is on disk). `close()` finishes the file (summary, indexes, footer); it runs at exit and on
SIGTERM/SIGINT. While a file is being written it holds an exclusive `flock`, so the recovery of unfinished
logs at start (`recording.recover.recover_unfinished`) never touches a live recording.
"""
from __future__ import annotations

import atexit
import json
import logging
import mimetypes
import os
import platform
import queue
import secrets
import signal
import threading
import time
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Iterable

from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from recording.recover import recover_unfinished
from recording.summary import Tally
from recording.topics import LOG_FORMAT_VERSION, TOPICS, encode, topic

try:  # POSIX advisory locks; without them a live file is recognised only by its name being ours
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

log = logging.getLogger(__name__)

FLUSH_INTERVAL_S = 0.5
CHUNK_SIZE = 1024 * 1024
SLOW_DISK_S = 5.0  # a library event not in the file after this long is worth a warning (and still waited for)
_STOP = object()


def is_library_event(name: str, payload: dict) -> bool:
    """Does this message record a change of the case library (flushed at once, then fsynced)? The topics
    so marked in `recording.topics`, and the session's library actions (clear, new, open)."""
    return topic(name).library_changing or (name == "/session/event" and payload.get("event") == "library")


@dataclass(frozen=True)
class Attachment:
    name: str
    data: bytes
    media_type: str

    @classmethod
    def from_file(cls, path: str | os.PathLike, name: str | None = None,
                  media_type: str | None = None) -> "Attachment":
        p = Path(path)
        guessed = "application/xml" if p.suffix in (".xml", ".urdf", ".xsd") else mimetypes.guess_type(p.name)[0]
        return cls(name or p.name, p.read_bytes(), media_type or guessed or "application/octet-stream")


def software_version() -> str:
    try:
        return importlib_metadata.version("teachpad")
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


def log_path(logs_dir: str | os.PathLike, session_id: str, start: float | None = None) -> Path:
    """`<logs_dir>/<YYYY-mm-ddTHH-MM-SS>-<session_id>.mcap` in UTC."""
    stamp = time.strftime("%Y-%m-%dT%H-%M-%S", time.gmtime(start if start is not None else time.time()))
    return Path(logs_dir) / f"{stamp}-{session_id}.mcap"


class Recorder:
    """Writes one session to one MCAP file. `record()` may be called from any thread."""

    def __init__(self, path: str | os.PathLike, *, session_id: str,
                 metadata: dict[str, dict[str, str]] | None = None,
                 attachments: Iterable[Attachment] = (), flush_interval_s: float = FLUSH_INTERVAL_S):
        self.path = Path(path)
        self.session_id = session_id
        self.flush_interval_s = flush_interval_s
        self.error: BaseException | None = None
        self.flushes = 0
        self.fsyncs = 0  # library events pushed to the disk
        self.messages = 0
        self._tally = Tally()
        self.before_close: list = []  # callables run by close() while recording is still possible
        self._lock = threading.RLock()  # reentrant: a signal handler may close() inside record()
        self._closed = False
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._t0_wall = time.time_ns()
        self._t0_mono = time.monotonic_ns()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "xb")  # never overwrite a recording
        if fcntl is not None:
            fcntl.flock(self._file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        self._writer = Writer(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=f"teachpad/{software_version()}")
        self._channels: dict[str, int] = {}
        self._sequences: dict[str, int] = {}
        for name in TOPICS:  # in table order: schema and channel i are topic i (see recording.reader)
            self._channel(name)
        self._write_metadata(metadata or {})
        for a in attachments:
            self._write_attachment(a, self._t0_wall)
        # An early crash must still leave the header, metadata and attachments on disk.
        self._writer.flush()
        os.fsync(self._file.fileno())
        self._thread = threading.Thread(target=self._run, name="recorder-writer", daemon=True)
        self._thread.start()

    # ---- the producer side (any thread) ----

    def now_ns(self) -> int:
        """Nanoseconds since the Unix epoch on a monotonic clock anchored at start (NTP cannot reorder)."""
        return self._t0_wall + time.monotonic_ns() - self._t0_mono

    @property
    def closed(self) -> bool:
        return self._closed

    def record(self, name: str, payload: dict, publish_time_ns: int | None = None) -> bool:
        """Log `payload` on topic `name`. Returns False (and drops it) once the recorder is closed or failed.
        A library event (`is_library_event`) returns once it is in the file (the fsync follows)."""
        data = encode(payload)
        done = threading.Event() if is_library_event(name, payload) else None
        with self._lock:  # one lock: log times are increasing in queue order, hence in file order
            if self._closed or self.error is not None:
                return False
            log_time = self.now_ns()
            metrics = self._tally.observe(name, payload)
            # the flush that makes a library event durable comes after its derived metrics
            self._queue.put((name, log_time, publish_time_ns or log_time, data, None if metrics else done))
            if metrics is not None:
                self._queue.put(("/learner/metrics", log_time, log_time, encode(metrics), done))
        if done is not None:
            self._wait_for_disk(done, name)
        return True

    def sync(self) -> bool:
        """Return once everything recorded so far is in the file (False: the writer has stopped or failed)."""
        done = threading.Event()
        with self._lock:
            if self.error is not None or not self._thread.is_alive():
                return False
            self._queue.put(("sync", done))
        self._wait_for_disk(done, "everything recorded")
        return self.error is None

    def _wait_for_disk(self, done: threading.Event, what: str) -> None:
        """Wait until the writer has `what` in the file, however slow the disk is, but not beyond the
        writer's life (it wakes every waiter when it stops or fails); say so when it takes long."""
        waited = 0.0
        while not done.wait(1.0):
            waited += 1.0
            if not self._thread.is_alive():
                return
            if waited == SLOW_DISK_S:
                log.warning("recorder: %s not in the file after %.0f s; still waiting", what, waited)

    def attach(self, attachment: Attachment) -> None:
        """Add an attachment now (written at once, outside chunks)."""
        with self._lock:
            if not self._closed:
                self._queue.put(("attach", attachment, self.now_ns()))

    def close(self, attachments: Iterable[Attachment] = ()) -> None:
        """Finish the file: pending messages, final attachments, summary and footer. Idempotent."""
        with self._lock:
            if self._closed:
                return
            hooks, self.before_close = self.before_close, []
            for hook in hooks:
                try:
                    hook()
                except Exception:  # the file must be finished whatever a hook does
                    log.exception("recorder: a closing hook failed")
            self._closed = True
            for a in attachments:
                self._queue.put(("attach", a, self.now_ns()))
            self._queue.put(_STOP)
        self._thread.join()

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- the writer thread ----

    def _run(self) -> None:
        last_flush = time.monotonic()
        pending = False
        try:
            while True:
                timeout = max(0.0, self.flush_interval_s - (time.monotonic() - last_flush)) if pending else None
                try:
                    item = self._queue.get(timeout=timeout)
                except queue.Empty:
                    item = None
                if item is _STOP:
                    break
                if item is not None and item[0] == "sync":
                    self._flush()
                    last_flush, pending = time.monotonic(), False
                    item[1].set()
                    continue
                if item is not None:
                    pending = True
                    if item[0] == "attach":
                        self._write_attachment(item[1], item[2])
                    else:
                        self._write_message(*item[:4])
                        if item[4] is not None:  # a library event: in the file, then on the disk
                            self._flush()
                            last_flush, pending = time.monotonic(), False
                            item[4].set()
                            os.fsync(self._file.fileno())
                            self.fsyncs += 1
                if pending and time.monotonic() - last_flush >= self.flush_interval_s:
                    self._flush()
                    last_flush, pending = time.monotonic(), False
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
        except BaseException as e:  # a full disk must not take the session down; say so instead
            self.error = e
            log.error("recorder: writing %s failed: %s", self.path, e)
        finally:
            self._release_waiters()
            self._file.close()  # also releases the flock

    def _release_waiters(self) -> None:
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if isinstance(item, tuple) and item[0] == "sync":
                item[1].set()
            elif isinstance(item, tuple) and len(item) == 5 and item[4] is not None:
                item[4].set()

    def _flush(self) -> None:
        """Close the open chunk and hand it to the OS."""
        self._writer.flush()
        self.flushes += 1

    def _channel(self, name: str) -> int:
        cid = self._channels.get(name)
        if cid is None:
            t = topic(name)
            sid = self._writer.register_schema(name=t.schema_name, encoding=SchemaEncoding.JSONSchema,
                                               data=json.dumps(t.schema).encode())
            cid = self._writer.register_channel(topic=name, message_encoding=MessageEncoding.JSON,
                                                schema_id=sid)
            self._channels[name] = cid
        return cid

    def _write_message(self, name: str, log_time: int, publish_time: int, data: bytes) -> None:
        seq = self._sequences.get(name, 0) + 1
        self._sequences[name] = seq
        self._writer.add_message(channel_id=self._channel(name), log_time=log_time, data=data,
                                 publish_time=publish_time, sequence=seq)
        self.messages += 1

    def _write_attachment(self, a: Attachment, t: int) -> None:
        self._writer.add_attachment(create_time=t, log_time=t, name=a.name, media_type=a.media_type,
                                    data=a.data)

    def _write_metadata(self, extra: dict[str, dict[str, str]]) -> None:
        import mcap

        base = {
            "log_format": {"version": LOG_FORMAT_VERSION},
            "session": {"session_id": self.session_id,
                        "start_iso": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(self._t0_wall / 1e9))},
            "software": {"package_version": software_version(), "python": platform.python_version(),
                         "mcap_version": getattr(mcap, "__version__", "unknown"),
                         "platform": platform.platform()},
        }
        for name, values in extra.items():
            base.setdefault(name, {}).update({str(k): str(v) for k, v in values.items()})
        for name, values in base.items():
            self._writer.add_metadata(name, values)


def install_shutdown(recorder: Recorder, signals: Iterable[int] = (signal.SIGTERM, signal.SIGINT)) -> None:
    """Finish `recorder` at interpreter exit and on `signals`, then let each signal do what it did before
    (SIGINT still raises KeyboardInterrupt; SIGTERM still terminates). Call from the main thread."""
    atexit.register(recorder.close)
    for signum in signals:
        previous = signal.getsignal(signum)

        def handler(num, frame, previous=previous):
            recorder.close()
            if callable(previous):
                previous(num, frame)
            elif previous != signal.SIG_IGN:
                signal.signal(num, signal.SIG_DFL)
                os.kill(os.getpid(), num)

        signal.signal(signum, handler)


def start_recording(logs_dir: str | os.PathLike = "logs", session_id: str | None = None, *,
                    metadata: dict[str, dict[str, str]] | None = None,
                    attachments: Iterable[Attachment] = (), recover: bool = True,
                    shutdown_handlers: bool = True) -> Recorder:
    """What a session calls at start: recover any unfinished log in `logs_dir`, open a new recording,
    and (from the main thread) finish it at exit and on SIGTERM/SIGINT."""
    if recover:
        for report in recover_unfinished(logs_dir):
            log.warning("recorder: %s", report.describe())
    session_id = session_id or secrets.token_hex(3)
    recorder = Recorder(log_path(logs_dir, session_id), session_id=session_id, metadata=metadata,
                        attachments=attachments)
    if shutdown_handlers and threading.current_thread() is threading.main_thread():
        install_shutdown(recorder)
    return recorder
