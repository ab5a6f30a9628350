"""Every intact record of an MCAP file, however it was damaged.

mcap's stream reader stops at the first bad byte and its seeking reader needs an intact summary, but a
recording that was killed, cut short or partly overwritten still holds intact records beyond the damage.
`scan()` reads the file record by record; where a record is bad it resynchronises: it looks for the next
offset where a record that can be checked on its own begins (a chunk, by its fields and CRC; an
attachment, by its CRC; a metadata, schema, channel, index or footer record that parses to exactly its
length) and goes on from there, so one bad record costs only its own bytes. A chunk is read by its own
fields, so a corrupt length field in front of it loses nothing. `read_record()` reads one record at an
offset (recovery calls it for the offsets a summary's indexes name).

A chunk is decompressed block by block, never beyond the size it declares (nor `MAX_CHUNK_BYTES`), and
parsed as it comes: only schemas, channels and messages may be inside, so a chunk of zeros (a
decompression bomb) is refused at its first block, and a chunk that decompresses to more than it
declares is refused when it passes that size.
"""
from __future__ import annotations

import io
import re
import struct
import zlib
from dataclasses import dataclass, field
from typing import Iterator

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header,
                          Message, MessageIndex, Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)

MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_BYTES = 64 << 20  # a chunk declaring more is refused unread (teachpad writes 1 MiB chunks)
BLOCK = 1 << 20             # decompressed bytes produced (and held) at a time
COMPRESSIONS = ("", "zstd", "lz4")
_CHUNK_FIXED = 8 + 8 + 8 + 4 + 4  # start time, end time, uncompressed size, CRC, compression length

_READERS = {Opcode.HEADER: Header.read, Opcode.FOOTER: Footer.read, Opcode.SCHEMA: Schema.read,
            Opcode.CHANNEL: Channel.read, Opcode.MESSAGE_INDEX: MessageIndex.read,
            Opcode.CHUNK_INDEX: ChunkIndex.read, Opcode.ATTACHMENT: Attachment.read,
            Opcode.ATTACHMENT_INDEX: AttachmentIndex.read, Opcode.STATISTICS: Statistics.read,
            Opcode.METADATA: Metadata.read, Opcode.METADATA_INDEX: MetadataIndex.read,
            Opcode.SUMMARY_OFFSET: SummaryOffset.read, Opcode.DATA_END: DataEnd.read}
# Where a resynchronisation may land: a chunk (its compression name 36 bytes in), or any other record
# that checks itself, with a length below 2**40. Messages outside chunks prove nothing and are not here.
_CANDIDATE = re.compile(
    rb"(?=\x06[\x00-\xff]{36}(?:\x00\x00\x00\x00|\x04\x00\x00\x00zstd|\x03\x00\x00\x00lz4))"
    rb"|(?=[\x01-\x04\x07-\x0f][\x00-\xff]{5}\x00\x00\x00)", re.DOTALL)


class RecordError(ValueError):
    """No intact record at this offset. `past_end`: the record it starts runs past the end of the file."""

    def __init__(self, message: str, past_end: bool = False):
        super().__init__(message)
        self.past_end = past_end


@dataclass
class Intact:
    """One intact record: where it is, and for a chunk the records inside."""
    offset: int
    end: int
    record: object
    contents: list = field(default_factory=list)
    note: str = ""  # read despite a damaged length field


@dataclass
class Gap:
    """Bytes that hold no intact record. `truncated`: the file ends inside a record (a write cut short by a
    kill), as opposed to damage in bytes that were once written whole."""
    start: int
    end: int
    reason: str
    truncated: bool = False


def _u64(buf, at: int) -> int:
    return struct.unpack_from("<Q", buf, at)[0]


def _u32(buf, at: int) -> int:
    return struct.unpack_from("<I", buf, at)[0]


def read_record(buf, pos: int, size: int, in_order: bool = False) -> Intact:
    """The record at `pos`; it must parse to exactly its length. A message outside a chunk checks nothing
    of itself, so it is read only `in_order` (reached record by record from the header). Raises
    RecordError."""
    if size - pos < 9:
        raise RecordError(f"{size - pos} bytes left, too few for a record", past_end=True)
    opcode, length = buf[pos], _u64(buf, pos + 1)
    if opcode == Opcode.CHUNK:
        return _chunk_at(buf, pos, size, length)
    if opcode == Opcode.MESSAGE and in_order:
        reader = None
    elif opcode in _READERS:
        reader = _READERS[opcode]
    else:
        raise RecordError(f"opcode 0x{opcode:02x} is not a record that can be read here")
    name = Opcode(opcode).name.lower()
    end = pos + 9 + length
    if end > size:
        raise RecordError(f"{name} record of {length} bytes runs past the end of the file", past_end=True)
    body = bytes(buf[pos + 9:end])
    stream = ReadDataStream(io.BytesIO(body))
    try:
        record = Message.read(stream, length) if reader is None else reader(stream)
    except Exception as e:  # short reads, bad UTF-8, struct errors: not this record
        raise RecordError(f"{name} record does not parse ({type(e).__name__})") from None
    if stream.count != length:
        raise RecordError(f"{name} record parses to {stream.count} of its {length} bytes")
    if isinstance(record, Attachment) and _u32(body, len(body) - 4) not in (0, zlib.crc32(body[:-4])):
        raise RecordError(f"attachment {record.name!r} fails its CRC")
    if isinstance(record, Footer) and bytes(buf[end:end + len(MAGIC)]) != MAGIC[:size - end]:
        raise RecordError("footer not followed by the closing magic")
    return Intact(pos, end, record)


def _chunk_at(buf, pos: int, size: int, length: int) -> Intact:
    """A chunk read by its own fields (its compression name, data length, declared size and CRC)."""
    at = pos + 9
    if size - at < _CHUNK_FIXED:
        raise RecordError("chunk header cut short", past_end=True)
    start_time, end_time, declared, crc, clen = struct.unpack_from("<QQQII", buf, at)
    if clen > 8 or size - (at + _CHUNK_FIXED) < clen + 8:
        raise RecordError("chunk header damaged" if clen > 8 else "chunk header cut short", past_end=clen <= 8)
    compression = bytes(buf[at + _CHUNK_FIXED:at + _CHUNK_FIXED + clen]).decode("latin-1")
    if compression not in COMPRESSIONS:
        raise RecordError(f"chunk compression {compression!r} unknown")
    data_at = at + _CHUNK_FIXED + clen + 8
    data_len = _u64(buf, data_at - 8)
    end = data_at + data_len
    if end > size:
        raise RecordError(f"chunk of {data_len} bytes runs past the end of the file", past_end=True)
    chunk = Chunk(compression=compression, data=bytes(buf[data_at:end]), message_end_time=end_time,
                  message_start_time=start_time, uncompressed_crc=crc, uncompressed_size=declared)
    contents = chunk_contents(chunk)
    note = "" if length == end - at else f"its length field says {length}, its own fields {end - at}"
    return Intact(pos, end, chunk, contents, note)


def chunk_contents(chunk: Chunk) -> list:
    """The schemas, channels and messages inside a chunk; RecordError when it is not intact."""
    declared = chunk.uncompressed_size
    if declared > MAX_CHUNK_BYTES:
        raise RecordError(f"chunk declares {declared} bytes uncompressed, more than the {MAX_CHUNK_BYTES} "
                          "read (refused unread)")
    records, pending, crc, produced = [], bytearray(), 0, 0
    for block in _decompressed(chunk, declared):
        produced += len(block)
        crc = zlib.crc32(block, crc)
        pending += block
        used = _parse_chunk_records(pending, records, declared)
        del pending[:used]
    if pending:
        raise RecordError(f"chunk ends inside a record ({len(pending)} bytes left over)")
    if chunk.uncompressed_crc and crc != chunk.uncompressed_crc:
        raise RecordError("chunk fails its CRC")
    return records


def _parse_chunk_records(buf: bytearray, out: list, declared: int) -> int:
    """Parse the complete records at the start of `buf` into `out`; returns the bytes used."""
    pos = 0
    while len(buf) - pos >= 9:
        opcode, length = buf[pos], _u64(buf, pos + 1)
        if opcode not in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
            raise RecordError(f"chunk holds opcode 0x{opcode:02x} at byte {pos} of its records")
        if length > declared:
            raise RecordError(f"chunk record of {length} bytes in a chunk of {declared}")
        if len(buf) - pos - 9 < length:
            break  # the rest comes with the next block
        stream = ReadDataStream(io.BytesIO(bytes(buf[pos + 9:pos + 9 + length])))
        try:
            record = (Message.read(stream, length) if opcode == Opcode.MESSAGE
                      else (Schema if opcode == Opcode.SCHEMA else Channel).read(stream))
        except Exception as e:
            raise RecordError(f"chunk record at byte {pos} does not parse ({type(e).__name__})") from None
        if stream.count != length:
            raise RecordError(f"chunk record at byte {pos} parses to {stream.count} of its {length} bytes")
        out.append(record)
        pos += 9 + length
    return pos


def _decompressed(chunk: Chunk, declared: int) -> Iterator[bytes]:
    """The chunk's data, decompressed in blocks of at most BLOCK bytes, exactly `declared` bytes long."""
    if chunk.compression == "":
        if len(chunk.data) != declared:
            raise RecordError(f"uncompressed chunk holds {len(chunk.data)} bytes, declares {declared}")
        for at in range(0, declared, BLOCK):
            yield chunk.data[at:at + BLOCK]
        return
    try:
        if chunk.compression == "zstd":
            import zstandard

            reader = zstandard.ZstdDecompressor().stream_reader(chunk.data)
            more = reader.read
        else:
            import lz4.frame

            decompressor = lz4.frame.LZ4FrameDecompressor()
            first = [chunk.data]

            def more(n: int) -> bytes:
                if decompressor.eof:
                    return b""
                return decompressor.decompress(first.pop() if first else b"", max_length=n)
        produced = 0
        while produced < declared:
            block = more(min(BLOCK, declared - produced))
            if not block:
                raise RecordError(f"chunk decompresses to {produced} bytes, declares {declared}")
            produced += len(block)
            yield block
        if more(1):
            raise RecordError(f"chunk decompresses to more than the {declared} bytes it declares")
    except RecordError:
        raise
    except Exception as e:  # zstd / lz4 errors: the compressed data is damaged
        raise RecordError(f"chunk does not decompress ({type(e).__name__}: {e})") from None


def scan(buf, size: int) -> Iterator[Intact | Gap]:
    """Every intact record from the start of the file, in order, with the gaps between them. After a gap,
    only records that check themselves."""
    pos, in_order = len(MAGIC), bytes(buf[:len(MAGIC)]) == MAGIC
    if not in_order:
        yield Gap(0, min(len(MAGIC), size), "the file does not start with the MCAP magic")
    while pos < size:
        try:
            found = read_record(buf, pos, size, in_order)
        except RecordError as e:
            found = resync(buf, pos + 1, size)
            yield Gap(pos, found.offset if found else size, str(e), truncated=found is None and e.past_end)
            if found is None:
                return
            in_order = False
        yield found
        pos = found.end
        if isinstance(found.record, Footer):
            if size - pos < len(MAGIC):
                yield Gap(pos, size, "the closing magic is cut short", truncated=True)
            elif size - pos > len(MAGIC):
                yield Gap(pos + len(MAGIC), size, "bytes after the closing magic")
            return


def resync(buf, start: int, size: int) -> Intact | None:
    """The first record at or after `start` that checks itself, or None."""
    while True:
        m = _CANDIDATE.search(buf, start)
        if m is None:
            return None
        try:
            return read_record(buf, m.start(), size)
        except RecordError:
            start = m.start() + 1
