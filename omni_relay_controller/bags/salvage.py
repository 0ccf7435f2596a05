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

"""Salvage: the messages of a bag that rosbags cannot read whole, and writing them out.

An MCAP without summary or footer (a killed recorder) is read record by record from
the start (``mcap_format.scan_records``): every complete chunk that passes its checks
(``integrity.chunk_records``) is kept; a record cut by the kill ends the scan. A chunk
that fails (damage, not a kill) raises unless ``allow_damage``; then it is skipped and
the note names the log-time range it loses. A sqlite3 bag keeps its committed rows.
Either way the messages are yielded in log-time order (equal stamps in file order), as
rosbags yields a closed bag's, not in the order they were written.
:func:`write_recovered` writes what was salvaged as a complete bag.
"""

from __future__ import annotations

from pathlib import Path
import sqlite3
import struct

from omni_relay_controller.bags import integrity
from omni_relay_controller.bags import mcap_format as fmt
from omni_relay_controller.bags import rosbags_adapter
from omni_relay_controller.bags.bag import Bag, BagTopic, SALVAGE_HINT, UNVERIFIED_SOURCE
from omni_relay_controller.bags.errors import BagError, one_line
from omni_relay_controller.bags.provenance import CUSTOM_PREFIX, RUN_RECORD
from omni_relay_controller.bags.typestore import known_type, type_hash
from omni_relay_controller.bags.writer import BagWriter


class _Salvage(fmt.ScanSink):
    def __init__(self, mcap: Path, allow_damage: bool):
        super().__init__()
        self.mcap = mcap
        self.allow_damage = allow_damage
        self.found = []  # (log time, channel, data)
        self.damage = []
        self.chunks = 0
        self.chunks_with_crc = 0

    def message(self, channel, log_time, data):
        self.found.append((log_time, channel, data))

    def chunk(self, chunk):
        self.chunks += 1
        self.chunks_with_crc += chunk.crc != 0
        raw, problem = integrity.chunk_records(chunk)
        if raw is None:
            damage = integrity.chunk_damage(chunk, problem)
            if not self.allow_damage:
                raise BagError(f'{self.mcap}: {damage.line()}; {SALVAGE_HINT}')
            self.damage.append(damage)
        return raw


def salvage_mcap(path: Path, mcap: Path, notes: list, *, allow_damage: bool = False) -> Bag:
    """Read the complete, undamaged chunks of an MCAP (see the module docstring)."""
    try:
        data = mcap.read_bytes()
    except OSError as error:
        raise BagError(f'cannot read {mcap}: {error.strerror}') from None
    if not data.startswith(fmt.MAGIC):
        raise BagError(f'{mcap}: not an MCAP file (bad magic); nothing to salvage')
    view = memoryview(data)
    if len(data) < len(fmt.MAGIC) + fmt.RECORD_HEADER + 8:
        raise BagError(f'{mcap}: empty MCAP (header only); nothing was recorded')
    (_, hsize) = struct.unpack_from('<BQ', view, len(fmt.MAGIC))
    sink = _Salvage(mcap, allow_damage)
    start = len(fmt.MAGIC) + fmt.RECORD_HEADER + hsize
    try:
        end = fmt.scan_records(view, start, len(data), sink)
        broken = ''
    except fmt.McapFormatError as error:
        if not allow_damage:
            raise BagError(f'{mcap}: corrupt MCAP record ({error}); {SALVAGE_HINT}') \
                from None
        end, broken = None, str(error)
    topics: dict[str, BagTopic] = {}
    by_channel = {}
    for cid, (topic, sid, channel_metadata) in sink.channels.items():
        msgtype = sink.schemas.get(sid, ('',))[0]
        try:
            qos = rosbags_adapter.channel_qos(channel_metadata)
        except Exception:  # noqa: B902 - the QoS text is informative only
            qos = []
        topics.setdefault(topic, BagTopic(topic, msgtype, 0, qos, type_hash(msgtype)))
        by_channel[cid] = topic
    kept = []
    for t, cid, d in sink.found:
        if cid in by_channel:
            topics[by_channel[cid]].count += 1
            kept.append((by_channel[cid], t, d))
    # Log-time order over the whole file, as rosbags reads a closed bag (each chunk sorted,
    # the chunks merged): the recorder writes in take order, which across topics is not
    # its receive stamps' order, and a chunk may close between the two. A stable sort:
    # equal stamps stay in file order, as rosbags keeps them.
    kept.sort(key=lambda message: message[1])
    if not kept and not topics:
        raise BagError(f'{mcap}: incomplete MCAP with no complete chunk; nothing salvaged')
    notes = list(notes) + [d.line() for d in sink.damage]
    found = fmt.layout(lambda o, c: bytes(view[o:o + c]), len(data))
    if broken:
        notes.append(f'MCAP record structure broken ({broken}); salvaged {len(kept)} '
                     'messages before it, the rest is lost')
    else:
        notes.append(f'MCAP has no valid summary/footer; salvaged {len(kept)} messages '
                     f'from complete chunks, {len(data) - end} trailing bytes lost'
                     if found is None
                     else f'salvaged {len(kept)} messages from the undamaged chunks')
    # What was kept is verified if a CRC covers every message: each chunk's (and no
    # message outside the chunks), or the data section's of a complete file.
    verified = (sink.chunks == sink.chunks_with_crc and not sink.top_level_messages) or \
        bool(found is not None and found.data_crc)
    if not verified:
        notes.append(integrity.UNVERIFIED_MCAP)
    stamps = [t for _, t, _ in kept]
    custom = sink.metadata.get(RUN_RECORD, {})
    if custom:
        notes.append('run metadata read from the MCAP run record')
    bag = Bag(path, 'mcap', 'salvaged', topics, custom, min(stamps, default=0),
              max(stamps, default=0), notes, verified=verified)
    bag.iterate = lambda wanted: ((tp, t, d) for tp, t, d in kept if tp in wanted)
    return bag


def salvage_sqlite(path: Path, db3: Path, notes: list) -> Bag:
    """Read the committed rows of a sqlite3 bag whose recorder did not close."""
    try:
        conn = sqlite3.connect(Path(db3).resolve().as_uri() + '?mode=ro', uri=True)
        try:
            topic_rows = conn.execute('SELECT id, name, type, offered_qos_profiles, '
                                      'type_description_hash FROM topics').fetchall()
            rows = conn.execute('SELECT topic_id, timestamp, data FROM messages '
                                'ORDER BY timestamp, id').fetchall()  # ties: as written
        finally:
            conn.close()
    except sqlite3.Error as error:
        raise BagError(f'{db3}: not a readable sqlite3 bag ({one_line(error)}); nothing '
                       'salvaged') from None
    topics, by_id = {}, {}
    for tid, name, msgtype, qos_text, digest in topic_rows:
        try:
            qos = rosbags_adapter.parse_qos_text(qos_text)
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
    notes = list(notes) + [f'salvaged {len(kept)} committed messages from the sqlite3 file',
                           integrity.UNVERIFIED_SQLITE]
    bag = Bag(path, 'sqlite3', 'salvaged', topics, {}, kept[0][1], kept[-1][1], notes,
              verified=False)
    bag.iterate = lambda wanted: ((tp, t, d) for tp, t, d in kept if tp in wanted)
    return bag


def write_recovered(bag: Bag, output, *, storage: str = 'mcap', overwrite: bool = False) -> int:
    """Write the messages of ``bag`` (e.g. salvaged) as a complete bag; return the count.

    A ``bag`` that could not be verified (``Bag.verified`` False: zero CRCs, sqlite3)
    gives a copy whose custom_data says so (``unverified_source``: why), so that
    ``open_bag`` reads the copy as unverified too, whatever CRCs it carries.
    """
    custom = {**bag.custom_data, CUSTOM_PREFIX + 'recovered_from': str(bag.path),
              CUSTOM_PREFIX + 'recovery_notes': '; '.join(bag.notes)}
    if not bag.verified:
        why = [n for n in bag.notes if n.startswith('integrity cannot be checked')]
        custom[CUSTOM_PREFIX + UNVERIFIED_SOURCE] = '; '.join(why) or \
            'integrity cannot be checked'
    writer = BagWriter(output, storage=storage, overwrite=overwrite, custom_data=custom)
    try:
        for topic in bag.topics.values():
            if known_type(topic.msgtype):
                writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
        for topic, timestamp, data in bag.messages(list(writer.connections)):
            writer.write(topic, timestamp, data)
    finally:
        writer.close()
    return writer.message_count
