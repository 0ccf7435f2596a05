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

"""Reading bags: a complete bag through rosbags, checked; an incomplete one salvaged.

:func:`open_bag` reads a bag with rosbags and checks its storage file (``integrity``:
MCAP chunk, data-section and summary CRCs; sqlite3 ``integrity_check``). A bag whose
recorder did not close (no ``metadata.yaml``, an MCAP without summary or footer, a
sqlite3 file with the last transaction missing) is salvaged from its complete chunks
or committed rows (``salvage``), as it is the expected result of a kill. Damage (a
chunk that fails its CRC, a closed bag rosbags cannot read, a sqlite3 file that fails
``integrity_check``) is an error, unless the caller asks to salvage: then the undamaged
chunks are used and each lost time range is a note.
"""

from __future__ import annotations

import io
from pathlib import Path
import threading
import weakref

from rosbags.rosbag2 import Reader

try:
    from compression import zstd  # Python 3.14
except ImportError:  # what rosbags depends on before 3.14
    from backports import zstd

from omni_relay_controller.bags import integrity, rosbags_adapter
from omni_relay_controller.bags import salvage as salvaging
from omni_relay_controller.bags.bag import Bag, BagTopic, SALVAGE_HINT, UNVERIFIED_SOURCE
from omni_relay_controller.bags.errors import BagError, one_line


def storage_files(path: Path) -> list[Path]:
    """List the storage files (.mcap, .db3, file-compressed .zstd) of a bag directory."""
    return sorted(p for p in path.iterdir() if p.suffix in ('.mcap', '.db3', '.zstd'))


def open_bag(path, *, salvage: bool = False) -> Bag:
    """Open a bag directory (or a bare .mcap/.db3 file); check it; salvage it if incomplete.

    ``salvage``: read the undamaged part of a damaged bag (see the module docstring)
    instead of raising. Raises :class:`BagError` with one line for a missing path, a
    file that is not a bag, damage (without ``salvage``), or a bag from which nothing
    can be read. A bag recovered from one that could not be verified (its custom_data
    has :data:`UNVERIFIED_SOURCE`) is unverified, with a note, whatever its own CRCs.
    """
    bag = _open_bag(Path(path), salvage)
    source = bag.run.get(UNVERIFIED_SOURCE)
    if source is not None:
        bag.verified = False
        bag.notes.append(integrity.UNVERIFIED_RECOVERED.format(
            source=bag.run.get('recovered_from', 'another bag'), why=source))
    return bag


def _open_bag(path: Path, salvage: bool) -> Bag:
    path = Path(path)
    if not path.exists():
        raise BagError(f'no bag at {path}')
    closed = path.is_dir() and (path / 'metadata.yaml').exists()
    try:
        files = [path] if path.is_file() else storage_files(path)
    except OSError as error:
        raise BagError(f'cannot read {path}: {error.strerror}') from None
    if closed:
        bag = None
        try:
            bag = _open_complete(path)
            disagreement = _metadata_disagreement(bag, files)
        except Exception as error:  # noqa: B902 - rosbags raises many types on corrupt bags
            if bag is not None:
                bag.close()
            damage = [integrity.Damage(f'bag is damaged ({one_line(error)})')]
            return _damaged(path, files, damage, salvage)
        bag = _checked(bag, files, salvage)
        if disagreement and bag.status == 'complete':
            bag.notes.append(disagreement)
        return bag
    if not files:
        raise BagError(f'{path}: not a bag (no metadata.yaml, no .mcap or .db3 file)')
    storage_file = files[0]
    missing = [] if path.is_file() else ['no metadata.yaml (the recorder did not close: '
                                         'killed or crashed)']
    if storage_file.suffix == '.mcap':
        try:
            bag = _open_complete(storage_file)
        except Exception:  # noqa: B902 - fall back to the chunk scan
            return salvaging.salvage_mcap(path, storage_file, missing, allow_damage=salvage)
        bag = _checked(bag, files, salvage)
        bag.notes = missing + bag.notes
        if missing:
            bag.status = 'salvaged'
            bag.notes.append('the MCAP file itself is complete; every message kept')
        return bag
    if storage_file.suffix == '.db3':
        damage = integrity.check_sqlite(storage_file)
        if damage and not salvage:
            raise BagError(f'{storage_file}: {damage[0].line()}; {SALVAGE_HINT}')
        return salvaging.salvage_sqlite(path, storage_file,
                                        missing + [d.line() for d in damage])
    raise BagError(f'{path}: file-compressed bag without metadata.yaml; decompress '
                   f'{storage_file.name} with zstd -d and open the result')


def _metadata_disagreement(bag: Bag, files) -> str:
    """Compare metadata.yaml's counts and times with the storage file's own; '' if equal.

    The storage file's (MCAP summary statistics, sqlite3 rows) are what reading yields:
    the bag's per-topic counts are set to them, and the line says what differed.
    """
    if len(files) != 1 or files[0].suffix not in ('.mcap', '.db3'):
        return ''  # file-compressed or split bags: nothing cheap to compare with
    with Reader(files[0]) as own:
        counts: dict[str, int] = {}
        for conn in own.connections:
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
        start = own.start_time if own.message_count else 0
        end = own.end_time - 1 if own.message_count else 0
    problems = []
    listed = {name: topic.count for name, topic in bag.topics.items()}
    if listed != {name: counts.get(name, 0) for name in listed} or set(counts) - set(listed):
        differ = [f'{name} {listed.get(name, 0)} vs {counts.get(name, 0)}'
                  for name in sorted(set(listed) | set(counts))
                  if listed.get(name, 0) != counts.get(name, 0)]
        problems.append('message counts ' + ', '.join(differ))
        for name, topic in bag.topics.items():
            topic.count = counts.get(name, 0)
    if (bag.start_ns, bag.end_ns) != (start, end):
        problems.append(f'start/end {bag.start_ns}..{bag.end_ns} ns vs {start}..{end} ns')
        bag.start_ns, bag.end_ns = start, end
    if not problems:
        return ''
    return (f'metadata.yaml disagrees with {files[0].name} ({"; ".join(problems)}, '
            'metadata first): edited or damaged metadata; using the storage file\'s')


def _check_files(files) -> tuple[list, list]:
    """Check the storage files: (damage, notes of files whose integrity cannot be checked)."""
    damage, unverified = [], []
    for storage_file in files:
        covered = True
        if storage_file.suffix == '.mcap':
            found, covered = integrity.check_mcap_file(storage_file)
            damage += found
        elif storage_file.suffix == '.db3':
            damage += integrity.check_sqlite(storage_file)
            unverified.append(integrity.UNVERIFIED_SQLITE)
            covered = True  # noted above
        elif storage_file.name.endswith('.mcap.zstd'):
            found, covered = integrity.check_mcap_coverage(_unzstd(storage_file))
            damage += found
        if not covered:
            unverified.append(integrity.UNVERIFIED_MCAP)
    return damage, sorted(set(unverified))


def _unzstd(path: Path) -> bytes:
    with zstd.open(path, 'rb') as stream:
        return stream.read()


def _checked(bag: Bag, files, salvage: bool) -> Bag:
    """Run the integrity check on a bag rosbags opened; salvage or raise on damage."""
    unverified = []
    try:
        damage, unverified = _check_files(files)
    except Exception as error:  # noqa: B902 - e.g. a file-compressed bag that is not zstd
        damage = [integrity.Damage(f'storage file unreadable ({one_line(error)})')]
    if not damage:
        bag.notes.extend(unverified)
        bag.verified = not unverified
        return bag
    bag.close()  # the undamaged part is read by the salvager, or nothing is
    return _damaged(bag.path, files, damage, salvage, bag.start_ns)


def _damaged(path: Path, files, damage, salvage: bool, start_ns: int | None = None) -> Bag:
    lines = [d.line(start_ns) for d in damage]
    if not salvage:
        more = f' (+{len(lines) - 1} more problems)' if len(lines) > 1 else ''
        raise BagError(f'{path}: {lines[0]}{more}; {SALVAGE_HINT}')
    mcaps = [p for p in files if p.suffix == '.mcap']
    db3s = [p for p in files if p.suffix == '.db3']
    if mcaps:
        return salvaging.salvage_mcap(path, mcaps[0], lines, allow_damage=True)
    if db3s:
        return salvaging.salvage_sqlite(path, db3s[0], lines)
    raise BagError(f'{path}: {lines[0]}; nothing to salvage')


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
        custom = rosbags_adapter.custom_data(reader)
        # rosbags reports end_time one past the last stamp.
        bag = Bag(path, storage, 'complete', topics, custom,
                  reader.start_time if reader.message_count else 0,
                  reader.end_time - 1 if reader.message_count else 0)
    except BaseException:
        reader.close()
        raise
    held = _HeldReader(path, reader)
    bag.iterate = held.messages
    bag.release = weakref.finalize(bag, held.close)
    return bag


class _HeldReader:
    """The rosbags reader a complete bag opened, kept open for each messages() pass.

    Opening a Reader parses metadata.yaml (ruamel.yaml in pure Python, ~13 ms) and reads
    the storage summary; a bag is read several times (analysis, timing statistics), so it
    is opened once. rosbags allows repeated ``messages()`` on one open reader. A pass that
    starts while another is still running (or after ``close``) opens its own reader, as
    every pass did before: an unindexed MCAP is read through the shared file position.
    """

    def __init__(self, path: Path, reader: Reader):
        self.path = path
        self.reader = reader
        self.busy = threading.Lock()

    def messages(self, wanted):
        if not self.busy.acquire(blocking=False):
            yield from self._fresh(wanted)
            return
        try:
            if not self.reader.is_open:
                yield from self._fresh(wanted)
                return
            yield from _select(self.reader, wanted)
        finally:
            self.busy.release()

    def _fresh(self, wanted):
        with Reader(self.path) as reader:
            yield from _select(reader, wanted)

    def close(self) -> None:
        if self.reader.is_open:
            self.reader.close()


def _select(reader: Reader, wanted):
    """(topic, stamp, data) of the ``wanted`` topics from an open reader."""
    conns = [c for c in reader.connections if c.topic in wanted]
    if not conns:
        return
    for conn, timestamp, data in reader.messages(connections=conns):
        yield conn.topic, timestamp, data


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
