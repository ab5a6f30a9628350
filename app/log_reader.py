"""Reading session recordings, finished or not, damaged or not, and recovering them into valid indexed files.

A recording that was not finished (the process was killed, the machine crashed) has no summary and no
footer; one that was damaged afterwards may have bad bytes anywhere. mcap's stock readers then yield
nothing, or stop at the damage. `read_log()` takes every intact record `app.log_scan` finds in the file
(it resynchronises past bad bytes), then, when the file's summary is intact, every chunk, attachment and
metadata record its indexes point to that the scan did not reach, and what it promises (its
statistics). `recover()` rewrites that into a finished, indexed file. The copy
replaces the original only when nothing is lost by it: it reads back with every message found, holds
every message, attachment and metadata record the original's index promises, and only an unfinished end
(a record cut short by a kill) was discarded. Otherwise both are kept: the original as it was, the copy
beside it as `<name>.recovered.mcap`, and the report says what the copy lacks and why.
"""
from __future__ import annotations

import io
import json
import mmap
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from mcap.reader import make_reader
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, Footer, Header, Message,
                          Metadata, MetadataIndex, Schema, Statistics)
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from app.log_scan import MAGIC, Gap, Intact, RecordError, read_record, scan
from app.recorder import encode
from app.recorder_topics import LOG_FORMAT_VERSION, TOPICS, topic

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

RECOVERED_SUFFIX = ".recovered"  # <name>.recovered.mcap: a copy kept beside a damaged original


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


@dataclass(frozen=True)
class Promise:
    """What a file's summary says it holds (None: the summary does not say)."""
    messages: int | None
    attachments: int
    metadata: int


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
    finished: bool = False  # a footer and the closing magic were reached
    problems: list[str] = field(default_factory=list)
    gaps: list[Gap] = field(default_factory=list)  # byte ranges that held nothing intact
    index: Promise | None = None  # what the summary promises, when it could be read
    dropped: int = 0  # messages found on a channel nobody defines

    @property
    def discarded_bytes(self) -> int:
        return sum(g.end - g.start for g in self.gaps)

    @property
    def damaged(self) -> bool:
        """Something once written whole was lost (not merely an unfinished end)."""
        return self.dropped > 0 or any(not g.truncated for g in self.gaps)

    def missing(self) -> list[str]:
        """What the index promises that was not found."""
        if self.index is None:
            return []
        have = {"messages": len(self.messages), "attachments": len(self.attachments),
                "metadata records": len(self.metadata)}
        want = {"messages": self.index.messages, "attachments": self.index.attachments,
                "metadata records": self.index.metadata}
        return [f"{want[k] - have[k]} of the {want[k]} {k} its index promises" for k in have
                if want[k] is not None and have[k] < want[k]]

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


def read_log(path: str | os.PathLike) -> Recording:
    """Every intact record of the recording at `path`, finished or not, damaged or not
    (`Recording.problems` says what was lost and where). Raises LogError only when the file holds no
    MCAP record at all."""
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    size = path.stat().st_size
    if size == 0:
        raise LogError(f"{path}: empty file (the recorder was killed before writing its header)")
    result = Recording(path, size)
    found: list[tuple[int, int, Message]] = []  # (offset, position in its chunk, message)
    seen: set[int] = set()
    summary: list = []  # the summary's statistics and index records, wherever the scan met them
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
        head = bytes(buf[:len(MAGIC)])
        for item in scan(buf, size):
            if isinstance(item, Gap):
                result.gaps.append(item)
                result.problems.append(_describe_gap(path, size, item))
            elif isinstance(item.record, (Statistics, ChunkIndex, AttachmentIndex, MetadataIndex)):
                summary.append(item.record)
            else:
                _take(result, item, found, seen)
        _take_indexed(result, summary, buf, size, found, seen)
    if not seen and head != MAGIC:
        raise LogError(f"{path}: not an MCAP file (starts with {head!r}, expected {MAGIC!r}; "
                       "no intact record anywhere)")
    result.messages = [m for _, _, m in sorted(found, key=lambda t: (t[0], t[1]))]
    _resolve_channels(result)
    if not result.finished and not result.problems:
        result.problems.append(f"{path}: no footer: the recording was not finished "
                               f"(all {size} bytes read, every record intact)")
    return result


def _describe_gap(path: Path, size: int, g: Gap) -> str:
    if g.truncated:
        return (f"{path}: byte {g.start} of {size}: the recording ends inside a record ({g.reason}); "
                f"{g.end - g.start} bytes of an unfinished write discarded")
    to = "the end of the file" if g.end == size else f"byte {g.end}, where an intact record begins"
    return f"{path}: byte {g.start} of {size}: unreadable ({g.reason}); skipped {g.end - g.start} bytes, to {to}"


def _take(result: Recording, item: Intact, found: list, seen: set[int]) -> None:
    if item.offset in seen:
        return
    seen.add(item.offset)
    record = item.record
    if item.note:
        result.problems.append(f"{result.path}: byte {item.offset}: chunk read by its own fields ({item.note})")
    if isinstance(record, Header):
        result.header_library = record.library
    elif isinstance(record, Chunk):
        for i, r in enumerate(item.contents):
            if isinstance(r, Message):
                found.append((item.offset, i, r))
            else:
                _define(result, r)
    elif isinstance(record, (Schema, Channel)):
        _define(result, record)
    elif isinstance(record, Message):
        found.append((item.offset, 0, record))
    elif isinstance(record, Attachment):
        result.attachments.append(record)
    elif isinstance(record, Metadata):
        result.metadata.append(record)
    elif isinstance(record, Footer):
        result.finished = item.end + len(MAGIC) <= result.size


def _define(result: Recording, record) -> None:
    table = result.schemas if isinstance(record, Schema) else result.channels
    table.setdefault(record.id, record)


def _take_indexed(result: Recording, summary: list, buf, size: int, found: list, seen: set[int]) -> None:
    """What the summary promises, and the records its indexes name that the scan did not take. (mcap's
    seeking reader would read the same summary, but refuses a file whose first bytes are damaged.)"""
    stats = [r for r in summary if isinstance(r, Statistics)]
    indexes = {kind: [r for r in summary if isinstance(r, kind)] for kind in (ChunkIndex, AttachmentIndex, MetadataIndex)}
    if not stats and not any(indexes.values()):
        return
    s = stats[-1] if stats else None
    result.index = Promise(s.message_count if s else None,
                           s.attachment_count if s else len(indexes[AttachmentIndex]),
                           s.metadata_count if s else len(indexes[MetadataIndex]))
    offsets = [("chunk", r.chunk_start_offset) for r in indexes[ChunkIndex]]
    offsets += [("attachment", r.offset) for r in indexes[AttachmentIndex]]
    offsets += [("metadata", r.offset) for r in indexes[MetadataIndex]]
    for kind, offset in offsets:
        if offset in seen:
            continue
        try:
            item = read_record(buf, offset, size)
        except RecordError as e:
            if not any(g.start <= offset < g.end for g in result.gaps):  # else said already
                result.problems.append(f"{result.path}: byte {offset}: the {kind} the index names there is "
                                       f"not intact ({e})")
            continue
        _take(result, item, found, seen)


def _resolve_channels(result: Recording) -> None:
    """Keep the messages whose channel is defined somewhere (a chunk, the summary, the topic table)."""
    lost: dict[int, int] = {}
    kept = []
    for m in result.messages:
        if m.channel_id in result.channels or _table_channel(result, m.channel_id):
            kept.append(m)
        else:
            lost[m.channel_id] = lost.get(m.channel_id, 0) + 1
    result.messages = kept
    result.dropped = sum(lost.values())
    for cid, n in sorted(lost.items()):
        result.problems.append(f"{result.path}: {n} messages on channel {cid}, defined nowhere intact, skipped")


def _table_channel(result: Recording, channel_id: int) -> bool:
    """A channel whose definition was in a lost chunk: a teachpad recorder registers schema and channel
    i for topic i of `TOPICS` (same log format), so the definition can be restored from the table."""
    own = result.header_library.startswith("teachpad/") or not result.header_library
    if not own or not 1 <= channel_id <= len(TOPICS):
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
    recovered: bool        # a finished, indexed copy was written and read back whole
    out: Path | None = None  # where that copy is (the original's own path when it replaced it)
    replaced: bool = False   # the copy replaced the original: nothing the original held was lost
    messages: int = 0
    attachments: int = 0
    by_topic: dict[str, int] = field(default_factory=dict)
    last_log_time: int = 0
    discarded_bytes: int = 0
    missing: list[str] = field(default_factory=list)  # what the original's index promises the copy lacks
    damaged: bool = False  # bytes once written whole were unreadable (not merely an unfinished end)
    problems: list[str] = field(default_factory=list)
    seconds: float = 0.0
    from_library: int = 0  # messages added from the library file (committed, never recorded)
    reconciled: str = ""   # what the library reconciliation consulted
    nothing_to_do: bool = False  # finished and intact already

    @property
    def lossless(self) -> bool:
        """Recovered, and everything the original held (and promised) is in the copy."""
        return self.recovered and not self.missing and not self.damaged

    def describe(self) -> str:
        if self.nothing_to_do:
            return f"{self.path}: already finished, every record intact; nothing to recover"
        if not self.recovered:
            return f"{self.path}: not recovered, left as it was: " + "; ".join(self.problems)
        added = f", {self.from_library} more from the library" if self.from_library else ""
        what = (f"{self.messages} messages{added} and {self.attachments} attachments in {self.seconds:.2f} s; "
                f"{self.discarded_bytes} bytes discarded")
        if self.replaced:
            return f"{self.path}: recovered in place: {what}"
        lacks = "; ".join(self.missing + (["damaged bytes skipped"] if self.damaged else []))
        return (f"{self.path}: kept as it was; recovered copy {self.out}: {what}"
                + (f" (the copy lacks: {lacks})" if lacks else ""))

    def as_dict(self) -> dict:
        return {"path": str(self.path), "recovered": self.recovered, "out": str(self.out or ""),
                "replaced": self.replaced, "lossless": self.lossless, "messages": self.messages,
                "attachments": self.attachments, "by_topic": self.by_topic,
                "last_log_time": self.last_log_time, "discarded_bytes": self.discarded_bytes,
                "missing": self.missing, "damaged": self.damaged,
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
    """Rewrite a recording, unfinished or damaged, into a valid indexed file: to `out` (the original is
    kept), or in place. In place, the copy replaces the original only when nothing is lost by it (see
    the module doc); otherwise it is written beside it (`copy_path`) and both are kept. With `reconcile`,
    cases and outcomes the session's library committed but an unfinished recording never received are
    added (see `app.log_reconcile`). Raises LogError for a file that is not MCAP or is being written."""
    t0 = time.perf_counter()
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    with open(path, "rb") as held:  # held for the whole recovery: one recovery at a time, never a live file
        if not _try_lock(held):
            raise LogError(f"{path}: being written by a running recorder (or recovered); not touched")
        return _recover(path, out, reconcile, t0)


def copy_path(path: Path) -> Path:
    """Where a recovered copy goes when the original is kept: `<name>.recovered.mcap` (then -2, -3...)."""
    base = path.with_name(path.stem + RECOVERED_SUFFIX + path.suffix)
    n, candidate = 1, base
    while candidate.exists():
        n += 1
        candidate = base.with_name(f"{path.stem}{RECOVERED_SUFFIX}-{n}{path.suffix}")
    return candidate


def _recover(path: Path, out, reconcile: bool, t0: float) -> RecoveryReport:
    from app.log_reconcile import library_events

    found = read_log(path)
    report = RecoveryReport(path, False, problems=list(found.problems), discarded_bytes=found.discarded_bytes,
                            missing=found.missing(), damaged=found.damaged)
    if out is None and found.finished and not found.problems:
        report.recovered = report.nothing_to_do = True
        report.out = path
        return report
    extra: list = []
    if reconcile and not found.finished:
        try:
            extra, report.reconciled = library_events(found)
        except Exception as e:  # an unreadable library must not stop the log's own recovery
            report.problems.append(f"{path}: library not reconciled: {e}")
    in_place = out is None and not report.missing and not report.damaged
    target = Path(out) if out is not None else (path if in_place else copy_path(path))
    tmp = target.with_name(target.name + ".recovering")
    try:
        with open(tmp, "wb") as f:
            rewrite(found, f, extra)
            f.flush()
            os.fsync(f.fileno())
        _check_copy(tmp, len(found.messages) + len(extra), len(found.attachments), len(found.metadata))
        os.replace(tmp, target)
        _fsync_dir(target.parent)
    except Exception as e:
        tmp.unlink(missing_ok=True)
        report.problems.append(f"{path}: rewriting failed, original kept: {e}")
        report.seconds = time.perf_counter() - t0
        return report
    report.recovered, report.out, report.replaced = True, target, target == path
    report.messages = len(found.messages)
    report.from_library = len(extra)
    report.attachments = len(found.attachments)
    for m in found.log_messages():
        report.by_topic[m.topic] = report.by_topic.get(m.topic, 0) + 1
    report.last_log_time = found.messages[-1].log_time if found.messages else 0
    report.seconds = time.perf_counter() - t0
    return report


def _check_copy(path: Path, messages: int, attachments: int, metadata: int) -> None:
    """The copy reads back, with mcap's stock reader, holding everything written into it."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        stats = reader.get_summary().statistics
        count = sum(1 for _ in reader.iter_messages(log_time_order=False))
    got = (count, stats.message_count, stats.attachment_count, stats.metadata_count)
    if got != (messages, messages, attachments, metadata):
        raise LogError(f"{path}: read back {count} messages, {stats.attachment_count} attachments and "
                       f"{stats.metadata_count} metadata records of {messages}, {attachments} and {metadata}")


def _fsync_dir(folder: Path) -> None:
    """Make a rename durable (POSIX: the directory entry is data of the folder)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _recovered_before(path: Path) -> bool:
    """A copy of `path` was kept beside it by an earlier recovery (the original was damaged)."""
    return any(path.parent.glob(f"{path.stem}{RECOVERED_SUFFIX}*{path.suffix}"))


def recover_unfinished(logs_dir: str | os.PathLike) -> list[RecoveryReport]:
    """Recover every unfinished `*.mcap` in `logs_dir` that no live recorder holds and no earlier recovery
    kept a copy of. Files that cannot be recovered (empty, not MCAP) are reported and left as they are."""
    reports = []
    d = Path(logs_dir)
    if not d.is_dir():
        return reports
    for p in sorted(d.glob("*.mcap")):
        if is_finished(p) or _recovered_before(p):
            continue
        try:
            reports.append(recover(p))
        except LogError as e:
            if "being written" not in str(e):
                reports.append(RecoveryReport(p, False, problems=[str(e)]))
    return reports
