"""Recovering session recordings, unfinished or damaged, into valid indexed files.

`recover()` reads the file as `recording.reader` does (every intact record, past bad bytes), adds what
the case library committed that an unfinished recording never received (`recording.reconcile`), and
rewrites it into a finished, indexed file. The copy replaces the original only when nothing is lost by
it: it reads back with every message found, holds every message, attachment and metadata record the
original's index promises, and only an unfinished end (a record cut short by a kill) was discarded.
Otherwise both are kept: the original as it was, the copy beside it as `<name>.recovered.mcap`, and the
report says what the copy lacks and why. `recover_unfinished()` does that for a folder at start.
"""
from __future__ import annotations

import io
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from recording.reader import LogError, Recording, is_finished, read_log, try_lock
from recording.reconcile import library_events
from recording.topics import encode, topic

RECOVERED_SUFFIX = ".recovered"  # <name>.recovered.mcap: a copy kept beside a damaged original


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
    added (see `recording.reconcile`). Raises LogError for a file that is not MCAP or is being written."""
    t0 = time.perf_counter()
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    with open(path, "rb") as held:  # held for the whole recovery: one recovery at a time, never a live file
        if not try_lock(held):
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
