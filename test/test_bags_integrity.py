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

"""Integrity of bags: CRCs and structure of MCAP, integrity_check of sqlite3, salvage.

Expected values are derived here from the bytes (the MCAP spec's record layout, read
with struct) and from the messages written, not from the package's parser.
"""

from pathlib import Path
import random
import shutil
import struct

from bag_helpers import run_cli
import pytest

from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.typestore import serialize, typestore
from omni_relay_controller.bags.writer import BagWriter

DATA = Path(__file__).parent / 'data' / 'section4_lockstep'
MAGIC = b'\x89MCAP0\r\n'
#: Words a BagError about damage uses (one of them names the kind of damage).
DAMAGE_WORDS = ('CRC', 'damaged', 'corrupt', 'magic', 'decompress', 'record', 'summary')


def _string(text: str) -> bytes:
    data = text.encode()
    return struct.pack('<I', len(data)) + data


def _record(op: int, body: bytes) -> bytes:
    return struct.pack('<BQ', op, len(body)) + body


def _float_cdr(value: float) -> bytes:
    return b'\x00\x01\x00\x00' + struct.pack('<d', value)  # CDR LE header + float64


def test_metadata_record_after_a_top_level_channel_is_read(tmp_path):
    """A Metadata record after a top-level Channel record (the order that used to fail).

    Built by hand (MCAP spec): magic, Header, Schema, Channel, Metadata, two Messages,
    no summary or footer (a killed recorder's file).
    """
    run = {'omni_relay_controller.git_commit': 'abc123', 'omni_relay_controller.k': 'v'}
    records = [
        _record(0x01, _string('ros2') + _string('hand')),
        _record(0x03, struct.pack('<H', 1) + _string('std_msgs/msg/Float64')
                + _string('ros2msg') + _string('float64 data')),
        _record(0x04, struct.pack('<HH', 1, 1) + _string('/v') + _string('cdr')
                + struct.pack('<I', 0)),
        _record(0x0C, _string('omni_relay_controller.run') + struct.pack(
            '<I', sum(len(_string(k)) + len(_string(v)) for k, v in run.items()))
            + b''.join(_string(k) + _string(v) for k, v in run.items())),
        _record(0x05, struct.pack('<HIQQ', 1, 0, 10, 10) + _float_cdr(1.5)),
        _record(0x05, struct.pack('<HIQQ', 1, 1, 20, 20) + _float_cdr(2.5)),
    ]
    bag_dir = tmp_path / 'hand'
    bag_dir.mkdir()
    (bag_dir / 'hand.mcap').write_bytes(MAGIC + b''.join(records))
    bag = open_bag(bag_dir)
    assert bag.status == 'salvaged'
    assert bag.custom_data == run
    assert bag.run['git_commit'] == 'abc123'
    assert list(bag.messages()) == [('/v', 10, _float_cdr(1.5)), ('/v', 20, _float_cdr(2.5))]


def _small_bag(out, compression):
    """Two topics, 150 messages each, chunks of about 1 kB: several chunks."""
    types = typestore().types
    writer = BagWriter(out, compression=compression, chunk_bytes=1000,
                       custom_data={'omni_relay_controller.note': 'flip test'})
    writer.add_topic('/a', 'std_msgs/msg/Float64')
    writer.add_topic('/b', 'std_msgs/msg/String')
    for k in range(150):
        writer.write('/a', 1_000_000 + 2 * k, serialize(types['std_msgs/msg/Float64'](
            data=k * 0.25), 'std_msgs/msg/Float64'))
        writer.write('/b', 1_000_001 + 2 * k, serialize(types['std_msgs/msg/String'](
            data=f'message {k}'), 'std_msgs/msg/String'))
    writer.close()
    return next(Path(out).glob('*.mcap'))


def _contents(bag):
    return ([(topic, bag.topics[topic].msgtype, t, bytes(d)) for topic, t, d in bag.messages()],
            dict(bag.custom_data))


@pytest.mark.parametrize('compression', [None, 'zstd'])
def test_flipped_bytes_are_detected_or_harmless(tmp_path, compression):
    """Flip one byte at each of 50 seeded offsets of a copy; each copy fails or reads equal.

    40 offsets uniform over the file, 10 in the summary and footer (after the footer's
    summary_start, read with struct), so every section is hit. A copy either raises a
    one-line BagError that names the damage, or gives the original's messages, types,
    stamps, bytes and run metadata.
    """
    original_dir = tmp_path / 'original'
    mcap = _small_bag(original_dir, compression)
    expected = _contents(open_bag(original_dir))
    assert len(expected[0]) == 300
    data = mcap.read_bytes()
    (summary_start,) = struct.unpack_from('<Q', data, len(data) - 8 - 20)
    rng = random.Random(20240607)
    offsets = rng.sample(range(len(data)), 40) + rng.sample(range(summary_start, len(data)), 10)
    detected = 0
    for n, offset in enumerate(offsets):
        copy = tmp_path / f'copy{n}'
        shutil.copytree(original_dir, copy)
        damaged = bytearray(data)
        damaged[offset] ^= rng.randrange(1, 256)
        (copy / mcap.name).write_bytes(bytes(damaged))
        try:
            bag = open_bag(copy)
            got = _contents(bag)
        except BagError as error:
            text = str(error)
            assert '\n' not in text and any(w in text for w in DAMAGE_WORDS), (offset, text)
            detected += 1
            continue
        assert got == expected, f'byte {offset} changed the content without an error'
        assert bag.status == 'complete'
    # Every byte of such a file is under a CRC or checked: all 50 are detected.
    assert detected == len(offsets)


def _rewrite_regression_bag(out):
    """Write the regression bag's messages through BagWriter (zstd chunks with CRCs)."""
    source = open_bag(DATA)
    writer = BagWriter(out, compression='zstd', custom_data=source.custom_data)
    for topic in source.topics.values():
        writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
    for topic, stamp, data in source.messages():
        writer.write(topic, stamp, data)
    writer.close()
    return next(Path(out).glob('*.mcap')), [(t, s) for t, s, _ in source.messages()]


def _chunks(data):
    """List (offset, message_start_time, message_end_time, records offset) of the Chunks."""
    pos, found = 8, []
    while pos + 9 <= len(data):
        op, size = struct.unpack_from('<BQ', data, pos)
        if op == 0x0F:
            break
        if op == 0x06:
            start, end = struct.unpack_from('<QQ', data, pos + 9)
            (clen,) = struct.unpack_from('<I', data, pos + 9 + 28)
            found.append((pos, start, end, pos + 9 + 32 + clen + 8))
        pos += 9 + size
    return found


def test_a_damaged_chunk_fails_the_tools_unless_salvaged(tmp_path):
    bag_dir = tmp_path / 'rewritten'
    mcap, messages = _rewrite_regression_bag(bag_dir)
    data = bytearray(mcap.read_bytes())
    chunks = _chunks(data)
    assert len(chunks) >= 5
    offset, start, end, records = chunks[len(chunks) // 2]
    data[records + 100] ^= 0xFF  # inside the compressed records of a middle chunk
    mcap.write_bytes(bytes(data))
    with pytest.raises(BagError, match=f'chunk at byte {offset} .*{start} .. {end} ns'):
        open_bag(bag_dir)
    salvaged = open_bag(bag_dir, salvage=True)
    kept = [(t, s) for t, s, _ in salvaged.messages()]
    lost = [m for m in messages if m not in set(kept)]
    # The note's range is exactly the log times of the messages that are gone.
    assert lost and min(s for _, s in lost) == start and max(s for _, s in lost) == end
    assert any(f'{start} .. {end} ns' in note for note in salvaged.notes)
    for tool, extra in (('analyze', []), ('replay', ['--deterministic'])):
        result = run_cli(tool, bag_dir, *extra, timeout=120)
        assert result.returncode == 1, result.stderr
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and f'chunk at byte {offset}' in lines[0], lines
        assert '--salvage' in lines[0] and 'Traceback' not in result.stderr
    result = run_cli('analyze', bag_dir, '--salvage', timeout=120)
    assert result.returncode == 0, result.stderr
    assert f'{start} .. {end} ns' in result.stderr
    recovered = tmp_path / 'recovered'
    result = run_cli('analyze', bag_dir, '--write-recovered', recovered, timeout=120)
    assert result.returncode == 0, result.stderr
    assert open_bag(recovered).message_count == len(kept)


def test_sqlite3_integrity_check(tmp_path):
    types = typestore().types
    out = tmp_path / 'db'
    writer = BagWriter(out, storage='sqlite3')
    writer.add_topic('/s', 'std_msgs/msg/String')
    for k in range(2000):
        writer.write('/s', 1000 + k, serialize(types['std_msgs/msg/String'](
            data='x' * 200 + str(k)), 'std_msgs/msg/String'))
    writer.close()
    assert open_bag(out).message_count == 2000
    db3 = next(out.glob('*.db3'))
    data = bytearray(db3.read_bytes())
    page = 4096
    assert len(data) > 20 * page
    # Garble the b-tree page header of a page in the middle of the file.
    middle = (len(data) // page // 2) * page
    data[middle:middle + 16] = b'\xff' * 16
    db3.write_bytes(bytes(data))
    with pytest.raises(BagError, match='sqlite3|damaged') as caught:
        open_bag(out)
    assert '\n' not in str(caught.value)


def test_a_bag_without_crcs_is_read_with_one_warning_that_it_cannot_be_verified(tmp_path):
    # The regression bag was written by plain rosbags: every MCAP CRC is 0.
    bag = open_bag(DATA)
    assert not bag.verified
    assert [n for n in bag.notes if 'integrity cannot be checked' in n] == [bag.notes[0]]
    assert len(bag.notes) == 1 and 'CRCs are 0' in bag.notes[0]
    result = run_cli('replay', DATA, '--deterministic')
    warnings = [line for line in result.stderr.splitlines() if 'warning' in line]
    assert len(warnings) == 1 and 'integrity cannot be checked' in warnings[0], result.stderr
    # One written here carries its CRCs: verified, no note.
    out = tmp_path / 'own'
    writer = BagWriter(out)
    writer.add_topic('/v', 'std_msgs/msg/Float64')
    writer.write('/v', 10, _float_cdr(1.0))
    writer.close()
    own = open_bag(out)
    assert own.verified and own.notes == []
    # sqlite3 stores no checksum of the messages: said too.
    out = tmp_path / 'db'
    writer = BagWriter(out, storage='sqlite3')
    writer.add_topic('/v', 'std_msgs/msg/Float64')
    writer.write('/v', 10, _float_cdr(1.0))
    writer.close()
    db = open_bag(out)
    assert not db.verified and len(db.notes) == 1 and 'sqlite3' in db.notes[0]


def test_metadata_counts_and_duration_that_disagree_with_the_storage_are_noticed(tmp_path):
    import yaml
    out = tmp_path / 'bag'
    writer = BagWriter(out)
    writer.add_topic('/v', 'std_msgs/msg/Float64')
    for k in range(5):
        writer.write('/v', 1000 + 10 * k, _float_cdr(float(k)))
    writer.close()
    assert open_bag(out).notes == []
    meta_path = out / 'metadata.yaml'
    meta = yaml.safe_load(meta_path.read_text())
    info = meta['rosbag2_bagfile_information']
    info['message_count'] = 7
    info['topics_with_message_count'][0]['message_count'] = 7
    info['duration']['nanoseconds'] = 10 ** 9
    meta_path.write_text(yaml.safe_dump(meta))
    bag = open_bag(out)
    notes = [n for n in bag.notes if 'metadata.yaml disagrees' in n]
    assert len(notes) == 1, bag.notes
    assert '/v 7 vs 5' in notes[0] and 'start/end' in notes[0]
    # What reading yields is the storage file's: 5 messages, 1000 .. 1040 ns.
    assert bag.topics['/v'].count == 5 and (bag.start_ns, bag.end_ns) == (1000, 1040)
    assert len(list(bag.messages())) == 5
