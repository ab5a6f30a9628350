"""Reading session recordings, finished or not, damaged or not.

A recording that was not finished (the process was killed, the machine crashed) has no summary and no
footer; one that was damaged afterwards may have bad bytes anywhere. mcap's stock readers then yield
nothing, or stop at the damage. `read_log()` takes every intact record `recording.scan` finds in the file
(it resynchronises past bad bytes), then, when the file's summary is intact, every chunk, attachment and
metadata record its indexes point to that the scan did not reach, and what it promises (its
statistics). `recording.recover` rewrites what it read into a finished file. The reader knows nothing of
the writer: both follow `recording.topics`.
"""
from __future__ import annotations

import json
import mmap
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from mcap.reader import make_reader
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, Footer, Header, Message,
                          Metadata, MetadataIndex, Schema, Statistics)
from mcap.well_known import MessageEncoding, SchemaEncoding

from recording.scan import MAGIC, Gap, Intact, RecordError, read_record, scan
from recording.topics import LOG_FORMAT_VERSION, TOPICS, topic

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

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


def try_lock(f) -> bool:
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
        return not try_lock(f)  # closing the file releases a lock taken here
