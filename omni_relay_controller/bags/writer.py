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

"""Writing bags: a rosbags Writer that keeps what it wrote if the process is killed.

rosbags' MCAP writer keeps finished chunks on disk but only writes the summary, footer
and ``metadata.yaml`` on close, and its sqlite3 writer holds every message in one open
transaction until close. :class:`BagWriter` therefore closes the MCAP chunk (and
flushes the file) every ``chunk_bytes`` or ``chunk_period_s``, and commits the sqlite3
transaction on the same schedule, so that a recorder killed with SIGKILL loses at most
the last period. Every MCAP chunk gets its CRC, and a closed file its data-section and
summary CRCs (``integrity`` checks them). A write that fails (full disk, read-only
file system) raises :class:`BagWriteError` and abandons the file as a killed recorder
leaves it: salvageable up to the failure. The bag has rosbag2 Jazzy's layout
(:mod:`~omni_relay_controller.bags.layout`: ``NAME_0.mcap`` / ``NAME_0.db3``, metadata
version 9 with ``ros_distro: jazzy``, ``topic_type_hash`` in every MCAP channel).
:meth:`BagWriter.discard` removes a bag that got no message.
"""

from __future__ import annotations

import fnmatch
from pathlib import Path
import sqlite3
import time
from typing import Sequence

from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
import yaml

from omni_relay_controller.bags import layout, mcap_format, rosbags_adapter
from omni_relay_controller.bags.errors import BagError, one_line, UsageError
from omni_relay_controller.bags.provenance import RUN_RECORD
from omni_relay_controller.bags.typestore import known_type, typestore

STORAGES = ('mcap', 'sqlite3')
#: Compression modes per storage. ``storage``: zstd MCAP chunks (what ``ros2 bag record
#: --storage-preset-profile zstd_fast`` produces); ``message``/``file``: rosbag2's
#: compression layer (``compression_mode`` in metadata.yaml), read by Jazzy too.
COMPRESSION_MODES = {'mcap': ('storage', 'message', 'file'), 'sqlite3': ('message', 'file')}
DEFAULT_CHUNK_BYTES = 256 * 1024
DEFAULT_CHUNK_PERIOD_S = 0.5
#: What a failed write raises: the file system refused (full, read-only, too large).
WRITE_ERRORS = (OSError, sqlite3.Error)


class BagWriteError(BagError):
    """Writing the bag failed; what was written before stays salvageable."""


def _reason(error: BaseException) -> str:
    if isinstance(error, OSError) and error.strerror:
        return error.strerror
    return one_line(error)


class BagWriter:
    """A rosbag2 writer (rosbags) that keeps what it wrote if the process is killed.

    ``compression``: None or ``zstd``; ``compression_mode`` defaults to ``storage`` for
    MCAP (zstd chunks) and ``message`` for sqlite3. Chunks are closed and flushed every
    ``chunk_bytes`` (uncompressed) or ``chunk_period_s``, whichever comes first.
    """

    def __init__(self, path, *, storage: str = 'mcap', compression: str | None = None,
                 compression_mode: str | None = None, overwrite: bool = False,
                 custom_data: dict[str, str] | None = None,
                 chunk_bytes: int = DEFAULT_CHUNK_BYTES,
                 chunk_period_s: float = DEFAULT_CHUNK_PERIOD_S):
        self.path = Path(path)
        if storage not in STORAGES:
            raise BagError(f'unknown storage {storage!r}; choose one of {", ".join(STORAGES)}')
        check_output(self.path, overwrite)
        if self.path.exists():
            remove_bag(self.path)
        self.storage = storage
        self.failed: BaseException | None = None
        self._created = False
        self._writer = Writer(self.path, version=layout.METADATA_VERSION, storage_plugin=(
            StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3))
        rosbags_adapter.use_jazzy_layout(self._writer)
        if compression is not None:
            if compression != 'zstd':
                raise BagError(f'unknown compression {compression!r}; only zstd is supported')
            mode = compression_mode or ('storage' if storage == 'mcap' else 'message')
            if mode not in COMPRESSION_MODES[storage]:
                raise BagError(f'compression mode {mode!r} does not work with {storage}; '
                               f'choose one of {", ".join(COMPRESSION_MODES[storage])}')
            self._writer.set_compression(CompressionMode[mode.upper()], CompressionFormat.ZSTD)
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        self.chunk_bytes = int(chunk_bytes)
        self.chunk_period_s = float(chunk_period_s)
        try:
            self._created = True  # Writer.open creates the directory (refused if it exists)
            self._writer.open()
            if storage == 'mcap':
                rosbags_adapter.install_mcap_crcs(self._writer, mcap_format.write_section_crcs)
                if custom_data:
                    stream = rosbags_adapter.mcap_file(self._writer)
                    stream.write(mcap_format.metadata_record(RUN_RECORD, custom_data))
                    stream.flush()
        except WRITE_ERRORS as error:
            self._fail(error)
            self._remove_created()
            raise BagWriteError(f'cannot create the bag {self.path}: {_reason(error)}') \
                from None
        self._last_flush = time.monotonic()
        self._pending = 0
        self.connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}

    def _fail(self, error: BaseException) -> None:
        self.failed = error
        rosbags_adapter.abort(self._writer)

    def _write_error(self, error: BaseException) -> BagWriteError:
        self._fail(error)
        return BagWriteError(f'cannot write to {self.path}: {_reason(error)}; stopped after '
                             f'{self.message_count} messages, the bag is incomplete (as if '
                             'killed): analyze_bag --write-recovered DIR salvages it')

    def add_topic(self, topic: str, msgtype: str, offered_qos: Sequence = ()):
        """Register a topic; its type must be in the Jazzy typestore."""
        if not known_type(msgtype):
            raise BagError(f'topic {topic} has type {msgtype}, which is not in the Jazzy '
                           'typestore of rosbags; leave the topic out')
        try:
            connection = self._writer.add_connection(topic, msgtype, typestore=typestore(),
                                                     offered_qos_profiles=list(offered_qos))
        except WRITE_ERRORS as error:
            raise self._write_error(error) from None
        self.connections[topic] = connection
        self.counts[topic] = 0
        return connection

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized message received at ``timestamp_ns``."""
        try:
            self._writer.write(self.connections[topic], int(timestamp_ns), data)
        except WRITE_ERRORS as error:
            raise self._write_error(error) from None
        self.counts[topic] += 1
        self._pending += 1
        self.maybe_flush()

    def maybe_flush(self, force: bool = False) -> None:
        """Close the pending chunk (commit the transaction) if it is big or old enough."""
        if rosbags_adapter.storage(self._writer) is None or not self._pending:
            return
        now = time.monotonic()
        big = self.storage == 'mcap' and \
            rosbags_adapter.pending_chunk_bytes(self._writer) >= self.chunk_bytes
        if not (force or big or now - self._last_flush >= self.chunk_period_s):
            return
        try:
            if self.storage == 'mcap':
                rosbags_adapter.close_chunk_and_flush(self._writer)
            else:
                rosbags_adapter.commit(self._writer)
        except WRITE_ERRORS as error:
            raise self._write_error(error) from None
        self._pending = 0
        self._last_flush = now

    def close(self) -> None:
        """Write the summary, footer and metadata.yaml (nothing after a failed write)."""
        if rosbags_adapter.storage(self._writer) is None:
            return
        try:
            self._writer.close()
            rosbags_adapter.finish_metadata(self.path)
        except WRITE_ERRORS as error:
            self._fail(error)
            raise BagWriteError(f'cannot finish {self.path}: {_reason(error)}; the bag is '
                                'incomplete (as if killed): analyze_bag --write-recovered '
                                'DIR salvages it') from None

    def abort(self) -> None:
        """Close the file as a killed recorder would leave it (no summary, no yaml)."""
        rosbags_adapter.abort(self._writer)

    def discard(self) -> None:
        """Close without finishing and delete the bag this writer created.

        For a recording that failed before its first message, so that nothing blocks
        the next run. A bag that holds messages is kept (:class:`BagError`).
        """
        if self.message_count:
            raise BagError(f'{self.path} holds {self.message_count} messages; not deleted')
        rosbags_adapter.abort(self._writer)
        self._remove_created()

    def _remove_created(self) -> None:
        if not (self._created and self.path.is_dir()):
            return
        try:
            remove_bag(self.path)
        except BagError:
            pass  # not ours after all, or not removable: leave it

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


#: What a bag directory may hold besides the files its metadata.yaml lists: storage
#: files and what rosbags, sqlite3 and this writer leave while writing.
BAG_FILE_PATTERNS = ('metadata.yaml', '*.mcap', '*.db3', '*.mcap.zstd', '*.db3.zstd',
                     '*.db3-journal', '*.db3-wal', '*.db3-shm',
                     rosbags_adapter.ROSBAGS_METADATA_NAME, 'metadata.yaml.tmp')


def bag_files(path: Path) -> list[Path]:
    """Return the files of bag directory ``path``; :class:`UsageError` if it is not a bag.

    A bag: its metadata.yaml (rosbag2's ``rosbag2_bagfile_information``) and the files it
    lists, or, without metadata.yaml (a killed recorder), storage files; either way
    nothing else (:data:`BAG_FILE_PATTERNS`). An empty directory holds no file.
    """
    children = sorted(path.iterdir())
    listed = set()
    meta = path / 'metadata.yaml'
    if meta.exists():
        try:
            info = yaml.safe_load(meta.read_text(encoding='utf-8'))[layout.TOP_KEY]
            listed = {str(name) for name in info.get('relative_file_paths') or []}
        except Exception:  # noqa: B902 - anything unreadable is not recognisably a bag
            raise UsageError(f'{path} has a metadata.yaml that is not a rosbag2 bag\'s; '
                             'not deleting it (choose another output path)') from None
    foreign = [child.name for child in children if child.name not in listed and not (
        child.is_file() and any(fnmatch.fnmatch(child.name, p) for p in BAG_FILE_PATTERNS))]
    if foreign:
        more = f' and {len(foreign) - 1} more' if len(foreign) > 1 else ''
        raise UsageError(f'{path} is not a bag (it holds {foreign[0]!r}{more}); --overwrite '
                         'replaces only a bag, nothing deleted (choose another output path)')
    return children


def check_output(path, overwrite: bool = False) -> None:
    """Refuse an output path that :class:`BagWriter` would refuse, deleting nothing.

    An existing file (:class:`UsageError`), an existing directory without ``overwrite``
    (:class:`BagError`), or with it a directory that is not a bag (:func:`bag_files`).
    ``record`` calls it before it waits for the controller, so that these fail at once.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f'{path} is a file, not a bag directory; choose another '
                         'output path')
    if path.exists():
        if not overwrite:
            raise BagError(f'{path} exists; pass --overwrite to replace it')
        bag_files(path)


def remove_bag(path: Path) -> None:
    """Delete an existing bag directory that --overwrite replaces (only a bag: :func:`bag_files`).

    Anything else (a file, a directory holding other files) is refused with
    :class:`UsageError` before anything is deleted.
    """
    path = Path(path)
    if not path.is_dir():
        raise UsageError(f'{path} is a file, not a bag directory; not deleting it')
    try:
        for child in bag_files(path):
            child.unlink()
        path.rmdir()
    except OSError as error:
        raise BagError(f'cannot replace {path}: {_reason(error)}') from None
