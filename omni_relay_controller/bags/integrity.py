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

"""Integrity checks of a bag's storage file: MCAP CRCs and structure, sqlite3 pages.

MCAP: every Chunk record is decompressed and checked against its ``uncompressed_size``
and, when not 0, its ``uncompressed_crc`` (a CRC-32 of the uncompressed records); a
complete file's data-section CRC (DataEnd) and summary CRC (Footer) are checked when
not 0. Bags written here carry all three (``writer.BagWriter``); rosbags alone writes
0 ("not available"), so such a bag is checked for structure and decompression only.
sqlite3: ``PRAGMA integrity_check`` (the file's pages and indexes, not the message
bytes: a sqlite3 bag cannot be verified). :func:`check_mcap_coverage` also tells whether
a file's CRCs cover every message, so that a bag without them is reported as one whose
integrity cannot be checked (:data:`UNVERIFIED_MCAP`, :data:`UNVERIFIED_SQLITE`).

A problem is a :class:`Damage`: one line, with the log-time range a damaged chunk loses.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import sqlite3
import zlib

from omni_relay_controller.bags import mcap_format as fmt
from omni_relay_controller.bags import rosbags_adapter
from omni_relay_controller.bags.errors import one_line


#: The note of a bag whose MCAP CRCs are 0 (written by plain rosbags, not by ``record``).
UNVERIFIED_MCAP = ('integrity cannot be checked: its MCAP CRCs are 0 (written without '
                   'them, e.g. by rosbags alone), so damage inside a chunk goes unnoticed')
#: The note of a bag written from one whose integrity could not be checked (salvage's
#: ``write_recovered``): its own CRCs cover the copy, not the data it was copied from.
UNVERIFIED_RECOVERED = ('integrity cannot be checked: recovered from {source}, which could '
                        'not be verified ({why}); this copy\'s CRCs cover only the copy')
#: The note of every sqlite3 bag: rosbag2's schema stores no checksum of the messages.
UNVERIFIED_SQLITE = ('integrity cannot be checked: a sqlite3 bag stores no checksum of '
                     'its messages (integrity_check covers the file structure only)')


@dataclass(frozen=True)
class Damage:
    """One problem found in a storage file; ``start_ns``/``end_ns``: the log times lost."""

    what: str
    start_ns: int | None = None
    end_ns: int | None = None

    def line(self, bag_start_ns: int | None = None) -> str:
        """Describe the damage in one line, with the time range it loses if known."""
        if self.start_ns is None or self.end_ns is None or self.end_ns < self.start_ns:
            return self.what
        text = f'{self.what}: loses the messages logged {self.start_ns} .. {self.end_ns} ns'
        if bag_start_ns:
            text += (f' ({(self.start_ns - bag_start_ns) * 1e-9:.3f} .. '
                     f'{(self.end_ns - bag_start_ns) * 1e-9:.3f} s into the bag)')
        return text


def chunk_records(chunk: fmt.Chunk) -> tuple[bytes | None, str]:
    """Decompress a chunk and check it: (records, '') or (None, what is wrong)."""
    try:
        raw = rosbags_adapter.decompress_chunk(chunk.data, chunk.compression,
                                               chunk.uncompressed_size)
    except Exception as error:  # noqa: B902 - zstd, lz4 and rosbags raise several types
        return None, f'does not decompress ({one_line(error)})'
    if len(raw) != chunk.uncompressed_size:
        return None, (f'decompresses to {len(raw)} bytes, not its uncompressed_size '
                      f'{chunk.uncompressed_size}')
    if chunk.crc and zlib.crc32(raw) != chunk.crc:
        return None, 'fails its CRC'
    return raw, ''


def chunk_damage(chunk: fmt.Chunk, problem: str) -> Damage:
    """Return the Damage of a chunk that failed :func:`chunk_records`."""
    plausible = chunk.start_ns <= chunk.end_ns < 2 ** 63
    return Damage(f'chunk at byte {chunk.offset} {problem}',
                  chunk.start_ns if plausible else None, chunk.end_ns if plausible else None)


class _Checker(fmt.ScanSink):
    def __init__(self):
        super().__init__()
        self.damage: list[Damage] = []
        self.chunks = 0
        self.chunks_with_crc = 0

    def chunk(self, chunk):
        self.chunks += 1
        self.chunks_with_crc += chunk.crc != 0
        raw, problem = chunk_records(chunk)
        if raw is None:
            self.damage.append(chunk_damage(chunk, problem))
        return None  # the records inside need not be walked here


def check_mcap_bytes(data) -> list[Damage]:
    """Check a whole MCAP file held in memory; an empty list: nothing found."""
    return check_mcap_coverage(data)[0]


def check_mcap_coverage(data) -> tuple[list[Damage], bool]:
    """Check a whole MCAP file held in memory: (damage found, whether CRCs cover it all).

    Covered: the data-section CRC is present, or every chunk has its CRC and no message
    lies outside a chunk.
    """
    view = memoryview(data)
    size = len(view)
    if bytes(view[:len(fmt.MAGIC)]) != fmt.MAGIC:
        return [Damage('not an MCAP file (bad magic at the start)')], False
    found = fmt.layout(lambda offset, count: bytes(view[offset:offset + count]), size)
    checker = _Checker()
    end = found.data_end if found is not None else size
    try:
        stop = fmt.scan_records(view, len(fmt.MAGIC), end, checker)
    except fmt.McapFormatError as error:
        return checker.damage + [Damage(f'corrupt record ({error})')], False
    damage = checker.damage
    covered = (checker.chunks > 0 and checker.chunks == checker.chunks_with_crc
               and not checker.top_level_messages)
    if found is None:
        # A file without footer: what follows ``stop`` is cut, not damaged.
        return damage, covered
    covered = covered or bool(found.data_crc)
    if stop != found.data_end:
        damage.append(Damage(f'the records of the data section end at byte {stop}, not at '
                             f'its DataEnd record (byte {found.data_end}): a record length '
                             'is damaged'))
    if found.data_crc and zlib.crc32(view[:found.data_end]) != found.data_crc:
        where = ('outside the chunks (an index or metadata record)' if not damage
                 else 'besides the chunks above')
        damage.append(Damage(f'the data section fails its CRC: damage {where}'))
    if found.summary_start:
        start, stop = fmt.summary_crc_range(found)
        if found.summary_crc and zlib.crc32(view[start:stop]) != found.summary_crc:
            damage.append(Damage('the summary section (topics, chunk index, statistics) '
                                 'fails its CRC'))
    return damage, covered


def check_mcap(path) -> list[Damage]:
    """Check an MCAP file (see the module docstring)."""
    return check_mcap_file(path)[0]


def check_mcap_file(path) -> tuple[list[Damage], bool]:
    """Check an MCAP file: (damage, whether its CRCs cover it; :func:`check_mcap_coverage`)."""
    try:
        data = Path(path).read_bytes()
    except OSError as error:
        return [Damage(f'cannot read {path}: {error.strerror}')], False
    return check_mcap_coverage(data)


def check_sqlite(path) -> list[Damage]:
    """``PRAGMA integrity_check`` of a sqlite3 bag file, opened read-only."""
    uri = Path(path).resolve().as_uri() + '?mode=ro'
    try:
        conn = sqlite3.connect(uri, uri=True)
        try:
            rows = [row[0] for row in conn.execute('PRAGMA integrity_check').fetchall()]
        finally:
            conn.close()
    except sqlite3.Error as error:
        return [Damage(f'sqlite3 file is damaged ({one_line(error)})')]
    if rows == ['ok']:
        return []
    more = f' (+{len(rows) - 1} more)' if len(rows) > 1 else ''
    return [Damage(f'sqlite3 integrity_check fails: {one_line(rows[0])}{more}')]
