"""Bag input and output shared by ``record``, ``replay`` and ``analyze_bag``.

What a bag is here: a rosbag2 directory that Jazzy's ``ros2 bag info`` / ``ros2 bag play``
read, written with the ``rosbags`` library: ``metadata.yaml`` version 9, MCAP storage by
default (sqlite3 as an option), type names, message definitions and RIHS01 type hashes
from rosbags' Jazzy typestore, the publishers' offered QoS per topic, and the run that
produced it (package version, config, git commit) in ``custom_data``.

Durability: rosbags' MCAP writer keeps finished chunks on disk but only writes the
summary, footer and ``metadata.yaml`` on close, and its sqlite3 writer holds every
message in one open transaction until close. :class:`BagWriter` therefore closes the
MCAP chunk (and flushes the file) every ``chunk_bytes`` or ``chunk_period_s``, and commits
the sqlite3 transaction on the same schedule, so that a recorder killed with SIGKILL
loses at most the last period. :func:`open_bag` reads a complete bag with rosbags and
salvages an incomplete one (no ``metadata.yaml``, or an MCAP without summary/footer) by
scanning its complete chunks; :func:`write_recovered` turns what was salvaged into a
complete bag.

No rclpy here: the recorder and the player convert rclpy QoS objects by attribute name.
"""

from __future__ import annotations

import importlib.metadata
import io
import os
import re
import sqlite3
import struct
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.storage_mcap import decompress, get_qos
from rosbags.typesys import Stores, get_typestore

#: Prefix of this package's keys in the bag's ``custom_data``.
CUSTOM_PREFIX = 'omni_relay_controller.'
STORAGES = ('mcap', 'sqlite3')
#: Compression modes per storage. ``storage``: zstd MCAP chunks (what ``ros2 bag record
#: --storage-preset-profile zstd_fast`` produces); ``message``/``file``: rosbag2's
#: compression layer (``compression_mode`` in metadata.yaml), read by Jazzy too.
COMPRESSION_MODES = {'mcap': ('storage', 'message', 'file'), 'sqlite3': ('message', 'file')}
DEFAULT_CHUNK_BYTES = 256 * 1024
DEFAULT_CHUNK_PERIOD_S = 0.5
_MCAP_MAGIC = b'\x89MCAP0\r\n'
_TYPESTORE = None


class BagError(Exception):
    """A user-facing bag problem; the message is one line and says what to do."""


def typestore():
    """Return the Jazzy typestore of rosbags (built once: it takes a fraction of a second)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def known_type(msgtype: str) -> bool:
    """Tell whether ``msgtype`` (e.g. ``nav_msgs/msg/Odometry``) is in the Jazzy typestore."""
    return msgtype in typestore().fielddefs


def deserialize(data: bytes, msgtype: str):
    """Decode CDR bytes to a rosbags message object (attribute access like an rclpy message)."""
    return typestore().deserialize_cdr(data, msgtype)


def serialize(message, msgtype: str) -> bytes:
    """Serialize a rosbags message object to CDR bytes."""
    return bytes(typestore().serialize_cdr(message, msgtype))


# --------------------------------------------------------------------------- QoS

def _qos_time(duration) -> QosTime:
    """Convert an rclpy Duration (or int nanoseconds) to rosbag2's sec/nsec pair."""
    nanoseconds = duration if isinstance(duration, int) else int(duration.nanoseconds)
    return QosTime(nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000)


def _enum_by_name(enum_cls, value):
    name = getattr(value, 'name', str(value)).upper()
    return enum_cls[name] if name in enum_cls.__members__ else enum_cls['UNKNOWN']


def qos_from_profile(profile) -> Qos:
    """Convert an offered QoS (rclpy QoSProfile of an endpoint) to rosbags' :class:`Qos`.

    Mapped by enum name, so rclpy is not imported here; DDS does not propagate the
    history of a remote endpoint, which therefore reads ``unknown``, depth 0, as in a
    bag recorded by ``ros2 bag record``.
    """
    return Qos(
        history=_enum_by_name(QosHistory, profile.history),
        depth=int(profile.depth),
        reliability=_enum_by_name(QosReliability, profile.reliability),
        durability=_enum_by_name(QosDurability, profile.durability),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=_enum_by_name(QosLiveliness, profile.liveliness),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def adapted_reliability(offered: Sequence[Qos]) -> str:
    """``reliable`` if every offered profile is reliable, else ``best_effort``.

    rosbag2's rule for the recorder's subscription and the player's publisher: a
    reliable endpoint matches only reliable peers, a best-effort one matches both.
    With nothing recorded (a bag written offline) the ROS default, reliable, is used.
    """
    if not offered:
        return 'reliable'
    if all(q.reliability == QosReliability.RELIABLE for q in offered):
        return 'reliable'
    return 'best_effort'


def adapted_durability(offered: Sequence[Qos]) -> str:
    """``transient_local`` if every offered profile is, else ``volatile`` (rosbag2's rule)."""
    if offered and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered):
        return 'transient_local'
    return 'volatile'


# --------------------------------------------------------------------------- run metadata

def _repo_root() -> Path:
    return Path(__file__).resolve().parents[2]


def package_version() -> str:
    """Installed distribution version, else the source tree's package.xml version."""
    try:
        return importlib.metadata.version('omni_relay_controller')
    except importlib.metadata.PackageNotFoundError:
        pass
    try:
        text = (_repo_root() / 'package.xml').read_text(encoding='utf-8')
    except OSError:
        return 'unknown'
    match = re.search(r'<version>([^<]+)</version>', text)
    return match.group(1).strip() if match else 'unknown'


def git_commit() -> str:
    """Commit of the source tree this module runs from, ``+dirty`` if modified.

    ``unknown`` for an installed copy (its directory is not a git work tree of this
    package) or when git is unavailable.
    """
    root = _repo_root()
    if not (root / '.git').exists():
        return 'unknown'
    try:
        commit = subprocess.run(['git', '-C', str(root), 'rev-parse', 'HEAD'],
                                capture_output=True, text=True, timeout=5, check=True)
        dirty = subprocess.run(['git', '-C', str(root), 'status', '--porcelain',
                                '--untracked-files=no'], capture_output=True, text=True,
                               timeout=5, check=True)
    except (OSError, subprocess.SubprocessError):
        return 'unknown'
    return commit.stdout.strip() + ('+dirty' if dirty.stdout.strip() else '')


def run_metadata(config_path: str | None = None, command: Sequence[str] | None = None
                 ) -> dict[str, str]:
    """``custom_data`` entries that record the run (all strings, as metadata v9 wants).

    The config is stored as its YAML text (so the bag is self-contained) and its path.
    """
    data = {
        'package_version': package_version(),
        'git_commit': git_commit(),
        'rosbags_version': importlib.metadata.version('rosbags'),
        'recorded_at_unix_ns': str(time.time_ns()),
    }
    if command is not None:
        data['command'] = ' '.join(command)
    if config_path is not None:
        try:
            data['config_yaml'] = Path(config_path).read_text(encoding='utf-8')
        except OSError as error:
            raise BagError(f'cannot read config {config_path}: {error.strerror}') from None
        data['config_path'] = str(Path(config_path).resolve())
    return {CUSTOM_PREFIX + key: value for key, value in data.items()}


def run_info(custom_data: dict | None) -> dict[str, str]:
    """Return this package's entries of a bag's ``custom_data``, without the prefix."""
    return {key[len(CUSTOM_PREFIX):]: value for key, value in (custom_data or {}).items()
            if key.startswith(CUSTOM_PREFIX)}


# --------------------------------------------------------------------------- writing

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
        if self.path.exists():
            if not overwrite:
                raise BagError(f'{self.path} exists; pass --overwrite to replace it')
            _remove_bag(self.path)
        self.storage = storage
        self._writer = Writer(self.path, version=9, storage_plugin=(
            StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3))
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
        self._writer.open()
        if storage == 'mcap' and custom_data:
            _write_mcap_metadata(self._writer.storage.bio, RUN_RECORD, custom_data)
        self._last_flush = time.monotonic()
        self._pending = 0
        self.connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}

    def add_topic(self, topic: str, msgtype: str, offered_qos: Sequence[Qos] = ()):
        """Register a topic; its type must be in the Jazzy typestore."""
        if not known_type(msgtype):
            raise BagError(f'topic {topic} has type {msgtype}, which is not in the Jazzy '
                           'typestore of rosbags; leave the topic out')
        connection = self._writer.add_connection(topic, msgtype, typestore=typestore(),
                                                 offered_qos_profiles=list(offered_qos))
        self.connections[topic] = connection
        self.counts[topic] = 0
        return connection

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized message received at ``timestamp_ns``."""
        self._writer.write(self.connections[topic], int(timestamp_ns), data)
        self.counts[topic] += 1
        self._pending += 1
        self.maybe_flush()

    def maybe_flush(self, force: bool = False) -> None:
        """Close the pending chunk (commit the transaction) if it is big or old enough."""
        storage = self._writer.storage
        if storage is None or not self._pending:
            return
        now = time.monotonic()
        if self.storage == 'mcap':
            big = storage.chunk.bio.tell() >= self.chunk_bytes
        else:
            big = False
        if not (force or big or now - self._last_flush >= self.chunk_period_s):
            return
        if self.storage == 'mcap':
            # rosbags closes chunks only past 1 MiB; close it here so that a kill loses
            # at most one period, and flush Python's buffer so the OS has the bytes.
            storage.close_chunk()
            storage.bio.flush()
        else:
            storage.conn.commit()
        self._pending = 0
        self._last_flush = now

    def close(self) -> None:
        """Write the summary, footer and metadata.yaml."""
        if self._writer.storage is not None:
            self._writer.close()

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


#: Name of the MCAP metadata record that repeats custom_data at the start of the file,
#: so that a bag whose recorder was killed (no metadata.yaml) still says what run it is.
RUN_RECORD = 'omni_relay_controller.run'


def _write_mcap_metadata(bio, name: str, values: dict[str, str]) -> None:
    """Append an MCAP Metadata record (op 0x0C: name, map<string, string>) and flush."""
    def string(text: str) -> bytes:
        data = text.encode()
        return struct.pack('<I', len(data)) + data
    entries = b''.join(string(k) + string(v) for k, v in values.items())
    body = string(name) + struct.pack('<I', len(entries)) + entries
    bio.write(struct.pack('<BQ', _OP_METADATA, len(body)) + body)
    bio.flush()


def _remove_bag(path: Path) -> None:
    """Delete an existing bag directory (or file) that --overwrite replaces."""
    if path.is_dir():
        for child in path.iterdir():
            if child.is_dir():
                raise BagError(f'{path} contains a directory {child.name}; not a bag, '
                               'refusing to delete it')
        for child in path.iterdir():
            child.unlink()
        path.rmdir()
    else:
        path.unlink()


# --------------------------------------------------------------------------- reading

@dataclass
class BagTopic:
    """One topic of a bag."""

    name: str
    msgtype: str
    count: int
    offered_qos: list = field(default_factory=list)
    type_hash: str = ''


@dataclass
class Bag:
    """An opened bag: complete (read by rosbags) or salvaged (complete chunks only).

    ``notes`` say what was wrong and what was recovered, one line each.
    """

    path: Path
    storage: str
    status: str  # 'complete' or 'salvaged'
    topics: dict[str, BagTopic]
    custom_data: dict[str, str]
    start_ns: int
    end_ns: int
    notes: list = field(default_factory=list)
    _iterate: object = None

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def run(self) -> dict[str, str]:
        """This package's run metadata (package_version, git_commit, config_yaml...)."""
        return run_info(self.custom_data)

    def messages(self, topics: Sequence[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, timestamp ns, CDR bytes) in timestamp order (per chunk when salvaged)."""
        wanted = set(self.topics if topics is None else topics)
        try:
            yield from self._iterate(wanted)
        except BagError:
            raise
        except Exception as error:  # rosbags raises several types on corrupt data
            raise BagError(f'{self.path}: cannot read messages: {_one_line(error)}') from None


def _one_line(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return (text[0] if text else type(error).__name__)


def _storage_files(path: Path) -> list[Path]:
    return sorted(p for p in path.iterdir() if p.suffix in ('.mcap', '.db3', '.zstd'))


def open_bag(path) -> Bag:
    """Open a bag directory (or a bare .mcap/.db3 file); salvage it if incomplete.

    Raises :class:`BagError` with one line for a missing path, a file that is not a bag,
    or a bag from which nothing can be read.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'no bag at {path}')
    if path.is_dir() and (path / 'metadata.yaml').exists():
        try:
            return _open_complete(path)
        except Exception as error:  # noqa: B902 - rosbags raises many types on corrupt bags
            files = [p for p in _storage_files(path) if p.suffix == '.mcap']
            reason = _one_line(error)
            if not files:
                raise BagError(f'{path}: unreadable bag: {reason}') from None
            return _salvage_mcap(path, files[0], [f'bag is damaged ({reason})'])
    files = [path] if path.is_file() else _storage_files(path)
    if not files:
        raise BagError(f'{path}: not a bag (no metadata.yaml, no .mcap or .db3 file)')
    storage_file = files[0]
    missing = [] if path.is_file() else ['no metadata.yaml (the recorder did not close: '
                                         'killed or crashed)']
    if storage_file.suffix == '.mcap':
        try:
            bag = _open_complete(storage_file)
            bag.notes = missing + bag.notes
            if missing:
                bag.status = 'salvaged'
                bag.notes.append('the MCAP file itself is complete; every message kept')
            return bag
        except Exception:  # noqa: B902 - fall back to the chunk scan
            return _salvage_mcap(path, storage_file, missing)
    if storage_file.suffix == '.db3':
        return _salvage_sqlite(path, storage_file, missing)
    raise BagError(f'{path}: file-compressed bag without metadata.yaml; decompress '
                   f'{storage_file.name} with zstd -d and open the result')


def _open_complete(path: Path) -> Bag:
    reader = Reader(path)
    reader.open()
    try:
        topics = {}
        for conn in reader.connections:
            topic = topics.get(conn.topic)
            if topic is None:
                topics[conn.topic] = BagTopic(conn.topic, conn.msgtype, conn.msgcount,
                                              list(conn.ext.offered_qos_profiles), conn.digest)
            else:
                topic.count += conn.msgcount
        storage = 'sqlite3' if path.suffix == '.db3' else 'mcap'
        if path.is_dir():
            storage = 'sqlite3' if any(p.suffix == '.db3' or p.name.endswith('.db3.zstd')
                                       for p in path.iterdir()) else 'mcap'
        custom = dict(reader.storage.metadata.custom or {})
        # rosbags reports end_time one past the last stamp.
        bag = Bag(path, storage, 'complete', topics, custom,
                  reader.start_time if reader.message_count else 0,
                  reader.end_time - 1 if reader.message_count else 0)
    finally:
        reader.close()

    def iterate(wanted):
        with Reader(path) as rd:
            conns = [c for c in rd.connections if c.topic in wanted]
            if not conns:
                return
            for conn, timestamp, data in rd.messages(connections=conns):
                yield conn.topic, timestamp, data
    bag._iterate = iterate
    return bag


# MCAP records (https://mcap.dev/spec): opcode u8, length u64, body.
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_METADATA = 0x0C


def _string(buf: memoryview, pos: int) -> tuple[str, int]:
    (size,) = struct.unpack_from('<I', buf, pos)
    return bytes(buf[pos + 4:pos + 4 + size]).decode(), pos + 4 + size


def _scan_records(data: memoryview, start: int, end: int, schemas: dict, channels: dict,
                  sink, metadata: dict | None = None) -> int:
    """Walk records in ``data[start:end]``; return where the last complete one ends."""
    pos = start
    while pos + 9 <= end:
        op, size = struct.unpack_from('<BQ', data, pos)
        body = pos + 9
        if body + size > end:
            break  # a record cut by the kill
        if op == _OP_SCHEMA:
            (sid,) = struct.unpack_from('<H', data, body)
            name, p = _string(data, body + 2)
            encoding, p = _string(data, p)
            schemas[sid] = (name, encoding)
        elif op == _OP_CHANNEL:
            cid, sid = struct.unpack_from('<HH', data, body)
            topic, p = _string(data, body + 4)
            encoding, p = _string(data, p)
            (msize,) = struct.unpack_from('<I', data, p)
            metadata = bytes(data[p + 4:p + 4 + msize])
            channels[cid] = (topic, sid, get_qos(metadata))
        elif op == _OP_MESSAGE:
            cid, _seq, log_time = struct.unpack_from('<HIQ', data, body)
            sink(cid, log_time, bytes(data[body + 22:body + size]))
        elif op == _OP_CHUNK:
            _start, _end, raw_size, crc = struct.unpack_from('<QQQI', data, body)
            compression, p = _string(data, body + 28)
            (csize,) = struct.unpack_from('<Q', data, p)
            raw = decompress(bytes(data[p + 8:p + 8 + csize]), compression, raw_size, crc)
            chunk = []
            _scan_records(memoryview(raw), 0, len(raw), schemas, channels,
                          lambda c, t, d: chunk.append((t, c, d)))
            chunk.sort(key=lambda m: m[0])
            for t, c, d in chunk:
                sink(c, t, d)
        elif op == _OP_METADATA and metadata is not None:
            name, p = _string(data, body)
            (msize,) = struct.unpack_from('<I', data, p)
            p, stop = p + 4, p + 4 + msize
            values = {}
            while p < stop:
                key, p = _string(data, p)
                values[key], p = _string(data, p)
            metadata[name] = values
        elif op == _OP_FOOTER:
            return body + size
        pos = body + size
    return pos


def _salvage_mcap(path: Path, mcap: Path, notes: list) -> Bag:
    """Read the complete records (chunks) of an MCAP without a valid summary or footer."""
    try:
        data = mcap.read_bytes()
    except OSError as error:
        raise BagError(f'cannot read {mcap}: {error.strerror}') from None
    if not data.startswith(_MCAP_MAGIC):
        raise BagError(f'{mcap}: not an MCAP file (bad magic); nothing to salvage')
    view = memoryview(data)
    if len(data) < 9 + 8:
        raise BagError(f'{mcap}: empty MCAP (header only); nothing was recorded')
    (_, hsize) = struct.unpack_from('<BQ', view, 8)
    schemas, channels, messages, metadata = {}, {}, [], {}
    try:
        end = _scan_records(view, 8 + 9 + hsize, len(data), schemas, channels,
                            lambda c, t, d: messages.append((t, c, d)), metadata)
    except Exception as error:  # noqa: B902 - a corrupt chunk ends the salvage
        raise BagError(f'{mcap}: corrupt MCAP data ({_one_line(error)}); '
                       'nothing salvaged') from None
    lost = len(data) - end
    topics: dict[str, BagTopic] = {}
    by_channel = {}
    for cid, (topic, sid, qos) in channels.items():
        msgtype = schemas.get(sid, ('',))[0]
        digest = typestore().hash_rihs01(msgtype) if known_type(msgtype) else ''
        topics.setdefault(topic, BagTopic(topic, msgtype, 0, qos, digest))
        by_channel[cid] = topic
    kept = []
    for t, cid, d in messages:
        if cid in by_channel:
            topics[by_channel[cid]].count += 1
            kept.append((by_channel[cid], t, d))
    if not kept and not topics:
        raise BagError(f'{mcap}: incomplete MCAP with no complete chunk; nothing salvaged')
    notes = list(notes) + [f'MCAP has no valid summary/footer; salvaged {len(kept)} messages '
                           f'from complete chunks, {lost} trailing bytes lost']
    stamps = [t for _, t, _ in kept]
    custom = metadata.get(RUN_RECORD, {})
    if custom:
        notes.append('run metadata read from the MCAP run record')
    bag = Bag(path, 'mcap', 'salvaged', topics, custom, min(stamps, default=0),
              max(stamps, default=0), notes)
    bag._iterate = lambda wanted: ((tp, t, d) for tp, t, d in kept if tp in wanted)
    return bag


def _salvage_sqlite(path: Path, db3: Path, notes: list) -> Bag:
    """Read the committed rows of a sqlite3 bag whose recorder did not close."""
    try:
        conn = sqlite3.connect(f'file:{db3}?mode=ro', uri=True)
        try:
            topic_rows = conn.execute('SELECT id, name, type, offered_qos_profiles, '
                                      'type_description_hash FROM topics').fetchall()
            rows = conn.execute('SELECT topic_id, timestamp, data FROM messages '
                                'ORDER BY timestamp').fetchall()
        finally:
            conn.close()
    except sqlite3.Error as error:
        raise BagError(f'{db3}: not a readable sqlite3 bag ({error}); nothing salvaged') \
            from None
    from rosbags.rosbag2.metadata import parse_qos
    topics, by_id = {}, {}
    for tid, name, msgtype, qos_text, digest in topic_rows:
        try:
            qos = parse_qos(qos_text)
        except Exception:  # noqa: B902 - the QoS text is informative only
            qos = []
        topics[name] = BagTopic(name, msgtype, 0, qos, digest)
        by_id[tid] = name
    kept = [(by_id[tid], t, bytes(d)) for tid, t, d in rows if tid in by_id]
    for name, _, _ in kept:
        topics[name].count += 1
    if not kept:
        raise BagError(f'{db3}: incomplete sqlite3 bag with no committed message; '
                       'nothing salvaged')
    notes = list(notes) + [f'salvaged {len(kept)} committed messages from the sqlite3 file']
    bag = Bag(path, 'sqlite3', 'salvaged', topics, {}, kept[0][1], kept[-1][1], notes)
    bag._iterate = lambda wanted: ((tp, t, d) for tp, t, d in kept if tp in wanted)
    return bag


def write_recovered(bag: Bag, output, *, storage: str = 'mcap', overwrite: bool = False) -> int:
    """Write the messages of ``bag`` (e.g. salvaged) as a complete bag; return the count."""
    writer = BagWriter(output, storage=storage, overwrite=overwrite, custom_data={
        **bag.custom_data, CUSTOM_PREFIX + 'recovered_from': str(bag.path),
        CUSTOM_PREFIX + 'recovery_notes': '; '.join(bag.notes)})
    try:
        for topic in bag.topics.values():
            if known_type(topic.msgtype):
                writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
        for topic, timestamp, data in bag.messages(list(writer.connections)):
            writer.write(topic, timestamp, data)
    finally:
        writer.close()
    return writer.message_count


def describe(bag: Bag) -> str:
    """Summarize a bag like ``ros2 bag info`` does."""
    out = io.StringIO()
    duration = (bag.end_ns - bag.start_ns) / 1e9 if bag.message_count else 0.0
    out.write(f'bag: {bag.path} ({bag.storage}, {bag.status})\n')
    out.write(f'messages: {bag.message_count}, duration: {duration:.3f} s\n')
    for topic in bag.topics.values():
        out.write(f'  {topic.name}  {topic.msgtype}  {topic.count}\n')
    for note in bag.notes:
        out.write(f'note: {note}\n')
    return out.getvalue()


def environment_domain() -> str:
    """ROS_DOMAIN_ID in effect (for messages that say why nothing was discovered)."""
    return os.environ.get('ROS_DOMAIN_ID', '0')


__all__ = ['BagError', 'BagWriter', 'Bag', 'BagTopic', 'open_bag', 'write_recovered',
           'describe', 'run_metadata', 'run_info', 'qos_from_profile', 'adapted_reliability',
           'adapted_durability', 'typestore', 'known_type', 'deserialize', 'serialize']
