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

"""Every use of rosbags' private or internal API, in one place (rosbags 0.11.9).

The rest of the bag tools use rosbags' public API only (``rosbags.rosbag2.Reader`` /
``Writer``, ``rosbags.typesys``, ``rosbags.interfaces``). What they need beyond it is
here, so that a rosbags upgrade is checked against one module (and the test that checks
these names exist on the installed version, test/test_bags_rosbags_adapter.py):

- the storage object a :class:`rosbags.rosbag2.Writer` holds (``Writer.storage``): the
  MCAP writer's file (``bio``), pending chunk (``chunk.bio``) and ``close_chunk`` /
  ``close``; the sqlite3 writer's connection (``conn``), to close chunks and commit
  before rosbags would;
- the ``custom_data`` of a bag being read (``Reader.storage.metadata.custom``);
- ``rosbags.rosbag2.storage_mcap``'s chunk decompression and channel-metadata QoS
  parser, and ``rosbags.rosbag2.metadata.parse_qos``, for the salvage of bags that
  rosbags cannot open;
- rosbag2 Jazzy's layout (:mod:`~omni_relay_controller.bags.layout`): storage writers
  derived from rosbags' (``McapWriter``, ``Sqlite3Writer``, put in the Writer's
  ``STORAGE_PLUGINS``) that rename the storage file, add ``topic_type_hash`` to each
  Channel record (``storage_mcap.write_string`` / ``write_channel``) and rewrite the
  serialized metadata; ``Writer.metapath``, where rosbags writes its metadata.yaml.
"""

from __future__ import annotations

from contextlib import suppress
from io import BytesIO
from pathlib import Path
import sqlite3
import struct
import zlib

from rosbags.rosbag2 import metadata as _metadata
from rosbags.rosbag2 import storage_mcap as _storage_mcap
from rosbags.rosbag2 import storage_sqlite3 as _storage_sqlite3

from omni_relay_controller.bags import layout

#: The rosbags release these internals were read from (constraints.txt pins it).
ROSBAGS_VERSION = '0.11.9'

#: Offset of a Chunk record's ``uncompressed_crc`` from the record's opcode (the record
#: header: opcode u8, length u64; then message_start_time, message_end_time and
#: uncompressed_size, u64 each).
CHUNK_CRC_OFFSET = 9 + 24

#: The internal names used here: (object, attribute). The classes' instance attributes
#: are set in ``__init__``; the test checks them on instances.
MCAP_WRITER_ATTRIBUTES = ('bio', 'chunk', 'path', 'close_chunk', 'close', 'abort',
                          'channels', 'schemas')
SQLITE_WRITER_ATTRIBUTES = ('conn', 'cursor', 'path', 'abort')
WRITER_ATTRIBUTES = ('STORAGE_PLUGINS', 'metapath', 'path')
MODULE_FUNCTIONS = ((_storage_mcap, 'decompress'), (_storage_mcap, 'get_qos'),
                    (_metadata, 'parse_qos'), (_storage_mcap, 'write_string'),
                    (_storage_mcap, 'write_channel'))
McapWriter = _storage_mcap.McapWriter
Sqlite3Writer = _storage_sqlite3.Sqlite3Writer
#: Where rosbags writes its own metadata.yaml (then rewritten as metadata.yaml).
ROSBAGS_METADATA_NAME = '.rosbags_metadata.yaml'


# --------------------------------------------------------------------------- Jazzy layout

def _rename_storage_file(path: Path, bag_dir: Path, extension: str) -> Path:
    """Rename the just-created storage file to rosbag2's name; return the new path."""
    target = bag_dir / layout.storage_file_name(bag_dir.name, extension)
    path.rename(target)
    return target


class JazzyMcapWriter(McapWriter):
    """rosbags' MCAP storage writing rosbag2 Jazzy's file name, channels and metadata."""

    def __init__(self, path, compression):
        super().__init__(path, compression)
        # The file is open; renaming it keeps the handle (POSIX), nothing is written yet
        # but the header.
        self.path = _rename_storage_file(self.path, path, '.mcap')

    def add_connection(self, connection, offered_qos_profiles):
        """Write the Channel record with ``topic_type_hash`` after the offered QoS."""
        start = self.chunk.bio.tell()
        super().add_connection(connection, layout.offered_qos_text(offered_qos_profiles))
        extra = BytesIO()
        for key, value in layout.extra_channel_metadata(connection.digest).items():
            _storage_mcap.write_string(extra, key)
            _storage_mcap.write_string(extra, value)
        channel = self.channels[-1]
        self.channels[-1] = channel._replace(metadata=channel.metadata + extra.getvalue())
        # rosbags wrote the Channel record last into the open chunk: write it again.
        self.chunk.bio.seek(start)
        self.chunk.bio.truncate()
        _storage_mcap.write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def close(self, version, metadata):
        """Close with the ``rosbag2`` Metadata record in Jazzy's layout."""
        super().close(version, layout.serialized_metadata(metadata))


class JazzySqlite3Writer(Sqlite3Writer):
    """rosbags' sqlite3 storage writing rosbag2 Jazzy's file name and ``ros_distro``."""

    def __init__(self, path, compression):
        super().__init__(path, compression)
        self.conn.execute('UPDATE schema SET ros_distro = ?', (layout.ROS_DISTRO,))
        self.conn.commit()
        self.conn.close()
        # Closed before the rename, so that the journal follows the file's name.
        self.path = _rename_storage_file(self.path, path, '.db3')
        self.conn = sqlite3.connect(f'file:{self.path}', uri=True)
        self.cursor = self.conn.cursor()

    def add_connection(self, connection, offered_qos_profiles):
        """Write the topics row with the offered QoS in rosbag2's key order."""
        super().add_connection(connection, layout.offered_qos_text(offered_qos_profiles))

    def close(self, version, metadata):
        """Close with the ``metadata`` row in Jazzy's layout."""
        super().close(version, layout.serialized_metadata(metadata))


def use_jazzy_layout(writer) -> None:
    """Make a rosbags Writer (not yet open) write rosbag2 Jazzy's layout.

    Its storage writers are :class:`JazzyMcapWriter` / :class:`JazzySqlite3Writer`;
    rosbags' metadata.yaml goes to :data:`ROSBAGS_METADATA_NAME`, which
    :func:`finish_metadata` rewrites as ``metadata.yaml`` after the Writer closed.
    """
    plugins = dict(writer.STORAGE_PLUGINS)
    for plugin, cls in list(plugins.items()):
        if cls is McapWriter:
            plugins[plugin] = JazzyMcapWriter
        elif cls is Sqlite3Writer:
            plugins[plugin] = JazzySqlite3Writer
    writer.STORAGE_PLUGINS = plugins
    writer.metapath = writer.path / ROSBAGS_METADATA_NAME


def finish_metadata(bag_dir) -> None:
    """Replace rosbags' metadata file of a closed bag by ``metadata.yaml`` in Jazzy's layout."""
    source = Path(bag_dir) / ROSBAGS_METADATA_NAME
    text = layout.metadata_file_text(source.read_text(encoding='utf-8'))
    tmp = Path(bag_dir) / 'metadata.yaml.tmp'
    tmp.write_text(text, encoding='utf-8')
    tmp.replace(Path(bag_dir) / 'metadata.yaml')
    source.unlink()


# --------------------------------------------------------------------------- writing

def storage(writer):
    """Return the storage object of an open rosbags Writer (None when closed)."""
    return writer.storage


def pending_chunk_bytes(writer) -> int:
    """Bytes (uncompressed) in the MCAP writer's open chunk."""
    return writer.storage.chunk.bio.tell()


def mcap_file(writer):
    """Return the MCAP writer's file object (buffered, opened for writing)."""
    return writer.storage.bio


def close_chunk_and_flush(writer) -> None:
    """Close the open MCAP chunk now and hand the file's buffer to the OS.

    rosbags closes a chunk only past 1 MiB; closing it earlier bounds what a killed
    recorder loses.
    """
    writer.storage.close_chunk()
    writer.storage.bio.flush()


def commit(writer) -> None:
    """Commit the sqlite3 writer's open transaction (rosbags commits only on close)."""
    writer.storage.conn.commit()


def install_mcap_crcs(writer, after_close) -> None:
    """Give every chunk of an open MCAP Writer its CRC; call ``after_close(path)`` on close.

    rosbags writes ``uncompressed_crc`` 0 ("not available"). The wrapper of the
    storage's ``close_chunk`` (an instance attribute, so rosbags' own calls from ``write``
    and ``close`` take it too) computes the CRC-32 of the uncompressed chunk and writes it
    into the record just written. ``after_close`` runs when the storage has closed its
    file, before rosbags compresses it (``--compression-mode file``) and writes
    metadata.yaml: the place to fill in the data-section and summary CRCs.
    """
    store = writer.storage
    close_chunk, close = store.close_chunk, store.close

    def close_chunk_with_crc():
        with store.chunk.bio.getbuffer() as view:
            crc = zlib.crc32(view)
        start = store.bio.tell()
        close_chunk()
        end = store.bio.tell()
        store.bio.seek(start + CHUNK_CRC_OFFSET)
        store.bio.write(struct.pack('<I', crc))
        store.bio.seek(end)

    def close_and_finish(*args, **kwargs):
        close(*args, **kwargs)
        after_close(store.path)

    store.close_chunk = close_chunk_with_crc
    store.close = close_and_finish


def abort(writer) -> None:
    """Close the storage without writing summary, footer or metadata.yaml.

    After a failed write (full disk): what reached the file stays as a killed recorder
    leaves it; errors of the abort itself (the same full disk) are suppressed.
    """
    store, writer.storage = writer.storage, None
    if store is None:
        return
    if isinstance(store, McapWriter):
        with suppress(Exception):
            store.bio.close()
        with suppress(Exception):
            store.bio.raw.close()
    else:
        with suppress(Exception):
            store.abort()


# --------------------------------------------------------------------------- reading

def custom_data(reader) -> dict:
    """Return the ``custom_data`` of metadata.yaml of an open rosbags Reader."""
    return dict(reader.storage.metadata.custom or {})


def decompress_chunk(data: bytes, compression: str, size: int) -> bytes:
    """Decompress an MCAP chunk ('' / lz4 / zstd) and check its size (CRC left to caller)."""
    return _storage_mcap.decompress(data, compression, size, 0)


def channel_qos(metadata: bytes) -> list:
    """Parse the offered QoS profiles stored in an MCAP Channel record's metadata map."""
    return _storage_mcap.get_qos(metadata)


def parse_qos_text(text) -> list:
    """Parse the offered QoS profiles of a sqlite3 bag's ``topics.offered_qos_profiles``."""
    return _metadata.parse_qos(text)
