# Copyright 2026 omni_relay_controller maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The MCAP record layout (https://mcap.dev/spec) the bag tools read and write themselves.

Records are opcode u8, length u64, body. This module walks them (for the salvage of a
file without summary or footer, and for the integrity check), builds the Metadata record
that carries the run at the start of a recording, and fills in the CRCs that rosbags
leaves at 0: the data section's (DataEnd) and the summary's (Footer). No rosbags here.
"""

from __future__ import annotations

from dataclasses import dataclass
import struct
import zlib

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 7, 8
OP_METADATA = 0x0C
OP_DATA_END = 0x0F
#: Record header: opcode u8 and body length u64.
RECORD_HEADER = 9
#: Footer record: header, summary_start u64, summary_offset_start u64, summary_crc u32.
FOOTER_SIZE = RECORD_HEADER + 20
#: DataEnd record: header, data_section_crc u32.
DATA_END_SIZE = RECORD_HEADER + 4


class McapFormatError(ValueError):
    """A record whose fields do not fit its length (damaged or cut)."""


def read_string(buf, pos: int, limit: int) -> tuple[str, int]:
    """Read a u32-prefixed UTF-8 string at ``pos`` that must end by ``limit``."""
    if pos + 4 > limit:
        raise McapFormatError(f'string length at byte {pos} past the record end')
    (size,) = struct.unpack_from('<I', buf, pos)
    if pos + 4 + size > limit:
        raise McapFormatError(f'string at byte {pos} ({size} bytes) past the record end')
    try:
        return bytes(buf[pos + 4:pos + 4 + size]).decode(), pos + 4 + size
    except UnicodeDecodeError:
        raise McapFormatError(f'string at byte {pos} is not UTF-8') from None


def _string_bytes(text: str) -> bytes:
    data = text.encode()
    return struct.pack('<I', len(data)) + data


def metadata_record(name: str, values: dict[str, str]) -> bytes:
    """Build an MCAP Metadata record (op 0x0C: name, map<string, string>)."""
    entries = b''.join(_string_bytes(k) + _string_bytes(v) for k, v in values.items())
    body = _string_bytes(name) + struct.pack('<I', len(entries)) + entries
    return struct.pack('<BQ', OP_METADATA, len(body)) + body


@dataclass(frozen=True)
class Chunk:
    """The fields of a Chunk record (``data`` is the compressed payload)."""

    offset: int  # of the record's opcode in the file
    start_ns: int
    end_ns: int
    uncompressed_size: int
    crc: int
    compression: str
    data: bytes


def parse_chunk(buf, pos: int, body: int, size: int) -> Chunk:
    """Parse the Chunk record whose opcode is at ``pos`` and body at ``body``."""
    end = body + size
    if body + 28 > end:
        raise McapFormatError(f'chunk at byte {pos} shorter than its fixed fields')
    start_ns, end_ns, raw_size, crc = struct.unpack_from('<QQQI', buf, body)
    compression, p = read_string(buf, body + 28, end)
    if p + 8 > end:
        raise McapFormatError(f'chunk at byte {pos}: records length past the record end')
    (csize,) = struct.unpack_from('<Q', buf, p)
    if p + 8 + csize != end:
        raise McapFormatError(f'chunk at byte {pos}: records length {csize} does not fit '
                              f'the record ({end - p - 8} bytes)')
    return Chunk(pos, start_ns, end_ns, raw_size, crc, compression,
                 bytes(buf[p + 8:p + 8 + csize]))


def parse_metadata(buf, body: int, size: int) -> tuple[str, dict[str, str]]:
    """Parse a Metadata record body: its name and its string map."""
    end = body + size
    name, p = read_string(buf, body, end)
    if p + 4 > end:
        raise McapFormatError('metadata map length past the record end')
    (msize,) = struct.unpack_from('<I', buf, p)
    p, stop = p + 4, p + 4 + msize
    if stop > end:
        raise McapFormatError('metadata map past the record end')
    values = {}
    while p < stop:
        key, p = read_string(buf, p, stop)
        values[key], p = read_string(buf, p, stop)
    return name, values


class ScanSink:
    """What :func:`scan_records` found; override the hooks to keep more."""

    def __init__(self):
        self.schemas: dict[int, tuple[str, str]] = {}
        self.channels: dict[int, tuple[str, int, bytes]] = {}  # topic, schema, metadata
        self.metadata: dict[str, dict[str, str]] = {}
        #: Message records outside any chunk (counted by :func:`scan_records`): no chunk
        #: CRC covers them.
        self.top_level_messages = 0

    def message(self, channel: int, log_time: int, data: bytes) -> None:
        """Take a Message record (top level or in a chunk)."""

    def chunk(self, chunk: Chunk):
        """Take a Chunk record: return its uncompressed records, or None to skip it."""
        return None


def scan_records(data, start: int, end: int, sink: ScanSink, *, top_level: bool = True
                 ) -> int:
    """Walk the records in ``data[start:end]``; return where the last complete one ends.

    Stops at a record cut by the end (a killed recorder), at DataEnd or at the Footer.
    Schema and Channel records fill ``sink.schemas`` / ``sink.channels``; Metadata
    records (top level only) ``sink.metadata``; messages of a chunk are handed over in
    log-time order. A record whose fields do not fit raises :class:`McapFormatError`.
    """
    pos = start
    while pos + RECORD_HEADER <= end:
        op, size = struct.unpack_from('<BQ', data, pos)
        body = pos + RECORD_HEADER
        if body + size > end:
            break  # a record cut by the kill
        stop = body + size
        if op == OP_SCHEMA:
            if body + 2 > stop:
                raise McapFormatError(f'schema at byte {pos} too short')
            (sid,) = struct.unpack_from('<H', data, body)
            name, p = read_string(data, body + 2, stop)
            encoding, p = read_string(data, p, stop)
            sink.schemas[sid] = (name, encoding)
        elif op == OP_CHANNEL:
            if body + 4 > stop:
                raise McapFormatError(f'channel at byte {pos} too short')
            cid, sid = struct.unpack_from('<HH', data, body)
            topic, p = read_string(data, body + 4, stop)
            _encoding, p = read_string(data, p, stop)
            if p + 4 > stop:
                raise McapFormatError(f'channel at byte {pos}: metadata past the record end')
            (msize,) = struct.unpack_from('<I', data, p)
            if p + 4 + msize > stop:
                raise McapFormatError(f'channel at byte {pos}: metadata past the record end')
            channel_metadata = bytes(data[p + 4:p + 4 + msize])
            sink.channels[cid] = (topic, sid, channel_metadata)
        elif op == OP_MESSAGE:
            if body + 22 > stop:
                raise McapFormatError(f'message at byte {pos} too short')
            cid, _seq, log_time = struct.unpack_from('<HIQ', data, body)
            sink.top_level_messages += top_level
            sink.message(cid, log_time, bytes(data[body + 22:stop]))
        elif op == OP_CHUNK and top_level:
            raw = sink.chunk(parse_chunk(data, pos, body, size))
            if raw is not None:
                inner = _ChunkMessages(sink)
                scan_records(memoryview(raw), 0, len(raw), inner, top_level=False)
                for log_time, cid, payload in sorted(inner.found, key=lambda m: m[0]):
                    sink.message(cid, log_time, payload)
        elif op == OP_METADATA and top_level:
            name, values = parse_metadata(data, body, size)
            sink.metadata[name] = values
        elif op in (OP_DATA_END, OP_FOOTER) and top_level:
            return stop
        pos = stop
    return pos


class _ChunkMessages(ScanSink):
    """The records inside one chunk: schemas and channels go to the outer sink."""

    def __init__(self, outer: ScanSink):
        super().__init__()
        self.schemas, self.channels, self.found = outer.schemas, outer.channels, []

    def message(self, channel, log_time, data):
        self.found.append((log_time, channel, data))


@dataclass(frozen=True)
class Layout:
    """Where the sections of a complete MCAP file are (None: not a complete file)."""

    size: int
    summary_start: int  # 0: no summary section
    data_end: int  # offset of the DataEnd record
    data_crc: int  # as stored (0: not available)
    summary_crc: int  # as stored (0: not available)


def layout(read_at, size: int) -> Layout | None:
    """Find footer and DataEnd of a file of ``size`` bytes; None if it is not complete.

    ``read_at(offset, count)`` returns the bytes there.
    """
    if size < len(MAGIC) * 2 + FOOTER_SIZE + DATA_END_SIZE:
        return None
    tail = read_at(size - len(MAGIC) - FOOTER_SIZE, FOOTER_SIZE + len(MAGIC))
    if tail[-len(MAGIC):] != MAGIC:
        return None
    op, length, summary_start, _summary_offset, summary_crc = struct.unpack_from(
        '<BQQQI', tail, 0)
    if op != OP_FOOTER or length != 20:
        return None
    footer = size - len(MAGIC) - FOOTER_SIZE
    data_end = (summary_start if summary_start else footer) - DATA_END_SIZE
    if not len(MAGIC) <= data_end <= footer - DATA_END_SIZE:
        return None
    record = read_at(data_end, DATA_END_SIZE)
    op, length, data_crc = struct.unpack_from('<BQI', record, 0)
    if op != OP_DATA_END or length != 4:
        return None
    return Layout(size, summary_start, data_end, data_crc, summary_crc)


def crc_of(read_at, start: int, stop: int, block: int = 1 << 20) -> int:
    """CRC-32 of the bytes ``[start, stop)``, read in blocks."""
    crc = 0
    pos = start
    while pos < stop:
        data = read_at(pos, min(block, stop - pos))
        if not data:
            break
        crc = zlib.crc32(data, crc)
        pos += len(data)
    return crc


def summary_crc_range(found: Layout) -> tuple[int, int]:
    """Return the bytes the footer's summary CRC covers: summary start to its CRC field."""
    return found.summary_start, found.size - len(MAGIC) - 4


def write_section_crcs(path) -> bool:
    """Fill in the data-section CRC (DataEnd) and the summary CRC (Footer) of a closed file.

    Per the spec: the data section's CRC covers every byte from the start of the file
    (magic included) to the DataEnd record; the summary CRC every byte from the start
    of the summary section up to the footer's CRC field. Returns False (file unchanged)
    if the file is not a complete MCAP.
    """
    with open(path, 'r+b') as stream:
        size = stream.seek(0, 2)

        def read_at(offset, count):
            stream.seek(offset)
            return stream.read(count)
        found = layout(read_at, size)
        if found is None:
            return False
        data_crc = crc_of(read_at, 0, found.data_end)
        stream.seek(found.data_end + RECORD_HEADER)
        stream.write(struct.pack('<I', data_crc))
        if found.summary_start:
            start, stop = summary_crc_range(found)
            summary_crc = crc_of(read_at, start, stop)
            stream.seek(stop)
            stream.write(struct.pack('<I', summary_crc))
    return True
