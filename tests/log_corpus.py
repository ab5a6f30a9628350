"""Damaged recordings, as they happen: a recording of a short teaching session (real state packets,
Darwin's joint states and /tf, cases; the spec, URDF and level attached), finished or killed mid-write,
then damaged in one way each. Each `Case` says which of the clean file's chunks it leaves intact, so a
test can check that recovery keeps every message of each of them."""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import zstandard
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from recording.transforms import RobotTransforms
from recording.writer import Attachment, Recorder
from app.defaults import default_spec_path
from robot.model import SITTING_POSE, URDF_PATH
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.tablet import Tablet

CASES_IN_SESSION = 30
FRAMES_PER_CASE = 12


def record_session(path: Path) -> Path:
    """A finished recording of about 30 chunks (each case is flushed, which closes a chunk)."""
    level_path = bundled_level_paths()[1]
    tablet = Tablet(load_level(level_path))
    transforms = RobotTransforms()
    attachments = [Attachment.from_file(default_spec_path(), "feature_spec.xml"), Attachment.from_file(URDF_PATH),
                   Attachment.from_file(level_path, f"levels/01-{level_path.name}")]
    with Recorder(path, session_id="corpus", flush_interval_s=3600, attachments=attachments,
                  metadata={"learner": {"task": "slingshot"}}) as rec:
        for case in range(1, CASES_IN_SESSION + 1):
            for i in range(FRAMES_PER_CASE):
                q = {**SITTING_POSE, "r_el": -0.5 - 0.01 * i}
                t = rec.now_ns()
                rec.record("/robot/joint_states", transforms.joint_states(q, t), t)
                rec.record("/tf", transforms.frame_transforms(q, t), t)
                xml = tablet.state_packet()
                rec.record("/tablet/state", {"seq": case * 100 + i, "xml": xml})
            rec.record("/learner/case_added", {"case_id": case, "library_size": case, "state_xml": xml,
                                               "touch_xml": "<touch/>", "provenance": {"source": "teacher"}})
    return path


@dataclass
class Case:
    name: str
    data: bytes
    intact: list[int]        # offsets (in the clean file) of the chunks left intact
    finished: bool           # the damaged file still has its summary and footer
    lossless: bool = False   # nothing once written whole is damaged: recovery may replace it in place
    baseline: bytes | None = None  # what mcap's readers are asked instead (the bomb costs them minutes;
                                   # without it they read at least as much as with it)


def chunk_offsets(path: Path) -> list[tuple[int, int]]:
    """(start, length) of every chunk record of a finished file, from its summary."""
    with open(path, "rb") as f:
        return [(c.chunk_start_offset, c.chunk_length) for c in SeekingReader(f).get_summary().chunk_indexes]


def chunk_messages(path: Path, offsets: list[int]) -> list[tuple[int, bytes]]:
    """(log time, data) of every message in the chunks at `offsets` of the clean file (read with mcap)."""
    wanted, out = set(offsets), []
    with open(path, "rb") as f:
        reader = StreamReader(f, emit_chunks=True).records
        while True:
            at = f.tell()
            record = next(reader, None)
            if record is None:
                return out
            if isinstance(record, Chunk) and at in wanted:
                out += [(r.log_time, r.data) for r in breakup_chunk(record) if isinstance(r, Message)]


def stock_readable(data: bytes, tmp: Path) -> set[tuple[int, bytes]]:
    """Every message mcap's own readers get from `data`: the indexed reader, and the linear one read
    as far as it goes (what a user could read before recovery)."""
    path = tmp / "stock.mcap"
    path.write_bytes(data)
    got: set = set()
    for make in (lambda f: SeekingReader(f).iter_messages(log_time_order=False),
                 lambda f: NonSeekingReader(f).iter_messages(log_time_order=False)):
        with open(path, "rb") as f:
            try:
                for _, _, m in make(f):
                    got.add((m.log_time, m.data))
            except Exception:  # what it read until it gave up is what it could read
                pass
    path.unlink()
    return got


def _overlaps(chunk: tuple[int, int], lo: int, hi: int) -> bool:
    return chunk[0] < hi and lo < chunk[0] + chunk[1]


def bomb_chunk(uncompressed: int, declared: int | None = None, fill: bytes = b"\0") -> bytes:
    """A chunk record of `uncompressed` bytes of `fill` repeated, zstd-compressed to a few kB, declaring
    `declared` (default: the truth) with the right CRC: a decompression bomb."""
    compressor = zstandard.ZstdCompressor().compressobj()
    block, crc, parts = (fill * ((1 << 20) // len(fill) + 1))[:1 << 20], 0, []
    for _ in range(uncompressed >> 20):
        parts.append(compressor.compress(block))
        crc = zlib.crc32(block, crc)
    parts.append(compressor.flush())
    data = b"".join(parts)
    body = struct.pack("<QQQII", 0, 0, uncompressed if declared is None else declared, crc, 4) + b"zstd"
    body += struct.pack("<Q", len(data)) + data
    return bytes([6]) + struct.pack("<Q", len(body)) + body


def corpus(clean: Path) -> list[Case]:
    """The damaged-log corpus: each way a recording gets hurt, on a copy of `clean` (finished)."""
    data = clean.read_bytes()
    chunks = chunk_offsets(clean)
    every = [c[0] for c in chunks]
    last_start, last_len = chunks[-1]
    killed = data[:last_start + last_len // 2]  # the writer died inside its last chunk
    before_last = every[:-1]
    cases = []

    header = bytearray(killed)
    header[20:60] = b"\xab" * 40  # 40 bytes overwritten near the start: the header record
    cases.append(Case("header bytes overwritten (killed log)", bytes(header), before_last, False))

    mid_start, _ = chunks[len(chunks) // 2]
    length = bytearray(killed)
    length[mid_start + 1:mid_start + 9] = struct.pack("<Q", 0x00FF_FFFF_FFFF)  # its length field, not its fields
    cases.append(Case("corrupt chunk length mid-file (killed log)", bytes(length), before_last, False, True))

    finished_length = bytearray(data)
    finished_length[mid_start + 1:mid_start + 9] = struct.pack("<Q", 7)
    cases.append(Case("corrupt chunk length mid-file (finished log)", bytes(finished_length), every, True, True))

    index = bytearray(killed)
    after = mid_start + chunks[len(chunks) // 2][1]  # the message index records after that chunk
    index[after + 1:after + 9] = struct.pack("<Q", 3)
    cases.append(Case("corrupt message-index length mid-file (killed log)", bytes(index), before_last, False))

    garbled = bytearray(data)
    g_start, g_len = chunks[len(chunks) // 3]
    garbled[g_start + g_len // 2:g_start + g_len // 2 + 16] = b"\x5a" * 16
    cases.append(Case("garbled chunk (finished log)", bytes(garbled),
                      [c[0] for c in chunks if c[0] != g_start], True))

    third = len(data) // 3
    cases.append(Case("first third zeroed (finished log)", bytes(third) + data[third:],
                      [c[0] for c in chunks if not _overlaps(c, 0, third)], True))

    for name, bomb in [("256 MB zstd bomb chunk (killed log)", bomb_chunk(256 << 20)),
                       ("32 MB chunk of zeros, size and CRC right (killed log)", bomb_chunk(32 << 20)),
                       ("chunk of messages declaring 1 kB, decompressing to 32 MB (killed log)",
                        bomb_chunk(32 << 20, declared=1024, fill=MESSAGE_RECORD))]:
        cases.append(Case(name, killed[:mid_start] + bomb + killed[mid_start:], before_last, False,
                          baseline=killed))
    return cases


# a message record on channel 1 (9 bytes of header, 22 of fields, 1 of data): what a bomb may repeat
MESSAGE_RECORD = bytes([5]) + struct.pack("<QHIQQ", 23, 1, 1, 0, 0) + b"x"
