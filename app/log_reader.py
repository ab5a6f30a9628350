"""Reading session recordings, finished or not, and recovering unfinished ones into valid indexed files.

A recording that was not finished (the process was killed, the machine crashed) has no summary and no
footer; mcap's stock readers then yield nothing. `read_log()` reads the file linearly, record by record,
keeps every intact chunk and stops at the first truncated or garbled record, saying where. `recover()`
rewrites what it found into a finished, indexed MCAP file and replaces the original only once the new
file has been read back and holds every message found.
"""
from __future__ import annotations

import io
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from app.recorder import encode
from app.recorder_topics import LOG_FORMAT_VERSION, TOPICS, topic

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

MAGIC = b"\x89MCAP0\r\n"


class LogError(Exception):
    """A file that is not a readable recording at all (missing, empty, not MCAP, locked by a writer)."""


@dataclass
class LogMessage:
    topic: str
    schema_name: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes

    @property
    def payload(self) -> dict:
        return json.loads(self.data)


@dataclass
class Recording:
    """Everything intact found in one file, in file order, and what was wrong with the rest."""
    path: Path
    size: int
    header_library: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    attachments: list[Attachment] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    finished: bool = False  # a footer was reached
    problems: list[str] = field(default_factory=list)
    good_bytes: int = 0  # offset just after the last intact record

    def log_messages(self, topics: set[str] | None = None) -> Iterator[LogMessage]:
        for m in self.messages:
            ch = self.channels[m.channel_id]
            if topics is None or ch.topic in topics:
                schema = self.schemas.get(ch.schema_id)
                yield LogMessage(ch.topic, schema.name if schema else "", m.log_time, m.publish_time,
                                 m.sequence, m.data)

    def metadata_dict(self) -> dict[str, dict[str, str]]:
        return {m.name: dict(m.metadata) for m in self.metadata}

    def attachment(self, name: str) -> bytes | None:
        for a in self.attachments:
            if a.name == name:
                return a.data
        return None


def _open_checked(path: Path):
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    size = path.stat().st_size
    if size == 0:
        raise LogError(f"{path}: empty file (the recorder was killed before writing its header)")
    f = open(path, "rb")
    head = f.read(len(MAGIC))
    if head != MAGIC[: len(head)] or len(head) < len(MAGIC):
        f.close()
        raise LogError(f"{path}: not an MCAP file (starts with {head[:8]!r}, expected {MAGIC!r})")
    f.seek(0)
    return f, size


def read_log(path: str | os.PathLike) -> Recording:
    """Every intact record of the recording at `path`, finished or not (`Recording.problems` says what
    was lost). Raises LogError only when the file is not MCAP at all."""
    path = Path(path)
    f, size = _open_checked(path)
    result = Recording(path, size)
    with f:
        reader = StreamReader(f, emit_chunks=True, record_size_limit=size)
        records = reader.records
        while True:
            start = f.tell()
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception as e:  # EndOfFile, struct.error, bad lengths: a half-written record
                result.problems.append(_truncation(path, start, size, e))
                break
            result.good_bytes = f.tell()
            _take(result, record, start)
            if isinstance(record, Footer):
                try:  # the closing magic after the footer
                    next(records, None)
                    result.finished = True
                except Exception as e:
                    result.problems.append(_truncation(path, f.tell(), size, e))
                break
    if not result.finished and not result.problems:
        result.problems.append(f"{path}: no footer: the recording was not finished "
                               f"(all {size} bytes read, every record intact)")
    return result


def _truncation(path: Path, start: int, size: int, e: BaseException) -> str:
    if start >= size:
        return f"{path}: ends at byte {size} without a footer: the recording was not finished"
    return (f"{path}: byte {start} of {size}: record unreadable ({type(e).__name__}: {e}); "
            f"{size - start} bytes from there discarded")


def _take(result: Recording, record, offset: int) -> None:
    if isinstance(record, Header):
        result.header_library = record.library
    elif isinstance(record, Chunk):
        try:
            inner = breakup_chunk(record, validate_crc=True)
        except Exception as e:  # CRC mismatch, undecompressible data, garbled inner records
            result.problems.append(f"{result.path}: byte {offset}: chunk skipped ({e})")
            return
        for r in inner:
            _take(result, r, offset)
    elif isinstance(record, Schema):
        result.schemas[record.id] = record
    elif isinstance(record, Channel):
        result.channels[record.id] = record
    elif isinstance(record, Message):
        if record.channel_id in result.channels or _table_channel(result, record.channel_id):
            result.messages.append(record)
        else:
            result.problems.append(f"{result.path}: byte {offset}: message on unknown channel "
                                   f"{record.channel_id} skipped")
    elif isinstance(record, Attachment):
        result.attachments.append(record)
    elif isinstance(record, Metadata):
        result.metadata.append(record)


def _table_channel(result: Recording, channel_id: int) -> bool:
    """A channel whose definition was in a lost chunk: a teachpad recorder registers schema and channel
    i for topic i of `TOPICS` (same log format), so the definition can be restored from the table."""
    if not result.header_library.startswith("teachpad/") or not 1 <= channel_id <= len(TOPICS):
        return False
    if result.metadata_dict().get("log_format", {}).get("version") != LOG_FORMAT_VERSION:
        return False
    t = list(TOPICS.values())[channel_id - 1]
    result.schemas.setdefault(channel_id, Schema(id=channel_id, name=t.schema_name,
                                                 encoding=SchemaEncoding.JSONSchema,
                                                 data=json.dumps(t.schema).encode()))
    result.channels[channel_id] = Channel(id=channel_id, topic=t.name, message_encoding=MessageEncoding.JSON,
                                          schema_id=channel_id, metadata={})
    result.problems.append(f"{result.path}: channel {channel_id} ({t.name}) restored from the topic table")
    return True


def is_finished(path: str | os.PathLike) -> bool:
    """True when the file has a footer and a readable summary (cheap: reads only the end)."""
    try:
        with open(path, "rb") as f:
            return make_reader(f).get_summary() is not None
    except Exception:
        return False


def _try_lock(f) -> bool:
    """Take the exclusive lock a live recorder (or a recovery in progress) holds; False if held."""
    if fcntl is None:
        return True
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def in_use(path: str | os.PathLike) -> bool:
    """True while a live recorder holds the file's lock."""
    with open(path, "rb") as f:
        return not _try_lock(f)  # closing the file releases a lock taken here


@dataclass
class RecoveryReport:
    path: Path
    recovered: bool
    messages: int = 0
    attachments: int = 0
    by_topic: dict[str, int] = field(default_factory=dict)
    last_log_time: int = 0
    discarded_bytes: int = 0
    problems: list[str] = field(default_factory=list)
    seconds: float = 0.0
    from_library: int = 0  # messages added from the library file (committed, never recorded)
    reconciled: str = ""   # what the library reconciliation consulted

    def describe(self) -> str:
        if not self.recovered:
            return f"{self.path}: not recovered: " + "; ".join(self.problems)
        added = f", {self.from_library} more from the library" if self.from_library else ""
        return (f"{self.path}: recovered {self.messages} messages{added} and {self.attachments} attachments "
                f"in {self.seconds:.2f} s; {self.discarded_bytes} bytes discarded")

    def as_dict(self) -> dict:
        return {"path": str(self.path), "recovered": self.recovered, "messages": self.messages,
                "attachments": self.attachments, "by_topic": self.by_topic,
                "last_log_time": self.last_log_time, "discarded_bytes": self.discarded_bytes,
                "from_library": self.from_library, "reconciled": self.reconciled,
                "problems": self.problems, "seconds": round(self.seconds, 3)}


def rewrite(found: Recording, out: io.BufferedIOBase, extra: list[tuple[str, int, dict]] = ()) -> None:
    """Write everything in `found`, then the `extra` (topic, log time, payload) messages, into a new,
    finished, indexed MCAP stream."""
    w = Writer(out, compression=CompressionType.ZSTD)
    w.start(profile="", library=found.header_library or "teachpad")
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    for m in found.metadata:
        w.add_metadata(m.name, dict(m.metadata))
    for a in found.attachments:
        w.add_attachment(create_time=a.create_time, log_time=a.log_time, name=a.name,
                         media_type=a.media_type, data=a.data)
    for m in found.messages:
        if m.channel_id not in channel_ids:
            ch = found.channels[m.channel_id]
            if ch.schema_id and ch.schema_id not in schema_ids:
                s = found.schemas[ch.schema_id]
                schema_ids[ch.schema_id] = w.register_schema(s.name, s.encoding, s.data)
            channel_ids[m.channel_id] = w.register_channel(ch.topic, ch.message_encoding,
                                                           schema_ids.get(ch.schema_id, 0), dict(ch.metadata))
        w.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
    by_topic = {found.channels[old].topic: new for old, new in channel_ids.items()}
    sequences = {found.channels[m.channel_id].topic: m.sequence for m in found.messages}
    for name, log_time, payload in extra:
        if name not in by_topic:
            t = topic(name)
            sid = w.register_schema(t.schema_name, SchemaEncoding.JSONSchema, json.dumps(t.schema).encode())
            by_topic[name] = w.register_channel(name, MessageEncoding.JSON, sid)
        sequences[name] = sequences.get(name, 0) + 1
        w.add_message(by_topic[name], log_time, encode(payload), log_time, sequences[name])
    w.finish()


def recover(path: str | os.PathLike, out: str | os.PathLike | None = None,
            reconcile: bool = True) -> RecoveryReport:
    """Rewrite an unfinished recording into a valid indexed file: to `out`, or in place (the original is
    replaced only after the new file was read back with every message). With `reconcile`, cases and
    outcomes the session's library committed but the recording never received are added (see
    `app.log_reconcile`). Raises LogError for a file that is not MCAP or is being written."""
    t0 = time.perf_counter()
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    with open(path, "rb") as held:  # held for the whole recovery: one recovery at a time, never a live file
        if not _try_lock(held):
            raise LogError(f"{path}: being written by a running recorder (or recovered); not touched")
        return _recover(path, out, reconcile, t0)


def _recover(path: Path, out, reconcile: bool, t0: float) -> RecoveryReport:
    from app.log_reconcile import library_events

    found = read_log(path)
    target = Path(out) if out is not None else path
    tmp = target.with_name(target.name + ".recovering")
    report = RecoveryReport(path, False, problems=list(found.problems),
                            discarded_bytes=found.size - found.good_bytes)
    extra: list = []
    if reconcile and not found.finished:
        try:
            extra, report.reconciled = library_events(found)
        except Exception as e:  # an unreadable library must not stop the log's own recovery
            report.problems.append(f"{path}: library not reconciled: {e}")
    try:
        with open(tmp, "wb") as f:
            rewrite(found, f, extra)
            f.flush()
            os.fsync(f.fileno())
        with open(tmp, "rb") as f:
            reader = make_reader(f)
            stats = reader.get_summary().statistics
            count = sum(1 for _ in reader.iter_messages(log_time_order=False))
        expected = len(found.messages) + len(extra)
        if count != expected or stats.message_count != count:
            raise LogError(f"{tmp}: read back {count} of {expected} messages")
        os.replace(tmp, target)
    except Exception as e:
        tmp.unlink(missing_ok=True)
        report.problems.append(f"{path}: rewriting failed, original kept: {e}")
        report.seconds = time.perf_counter() - t0
        return report
    report.recovered = True
    report.messages = len(found.messages)
    report.from_library = len(extra)
    report.attachments = len(found.attachments)
    for m in found.log_messages():
        report.by_topic[m.topic] = report.by_topic.get(m.topic, 0) + 1
    report.last_log_time = found.messages[-1].log_time if found.messages else 0
    report.seconds = time.perf_counter() - t0
    return report


def recover_unfinished(logs_dir: str | os.PathLike) -> list[RecoveryReport]:
    """Recover, in place, every unfinished `*.mcap` in `logs_dir` that no live recorder holds.
    Files that cannot be recovered (empty, not MCAP) are reported and left as they are."""
    reports = []
    d = Path(logs_dir)
    if not d.is_dir():
        return reports
    for p in sorted(d.glob("*.mcap")):
        if is_finished(p):
            continue
        try:
            reports.append(recover(p))
        except LogError as e:
            if "being written" not in str(e):
                reports.append(RecoveryReport(p, False, problems=[str(e)]))
    return reports
