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

from bag_helpers import copy_bag, run_cli
import pytest
from rosbags.rosbag2 import Reader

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
    # A copy of the regression bag written by plain rosbags: every MCAP CRC is 0.
    unverified = copy_bag(open_bag(DATA), tmp_path / 'plain_rosbags', crcs=False)
    bag = open_bag(unverified)
    assert not bag.verified
    assert [n for n in bag.notes if 'integrity cannot be checked' in n] == [bag.notes[0]]
    assert len(bag.notes) == 1 and 'CRCs are 0' in bag.notes[0]
    result = run_cli('replay', unverified, '--deterministic')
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


def _killed_copy(bag_dir):
    """Make a closed one-file MCAP bag look killed: no metadata.yaml, cut before DataEnd.

    The cut is found from the bytes (MCAP spec): the Footer (opcode 0x02, 20-byte body)
    before the closing magic gives summary_start; DataEnd (opcode 0x0F, 4-byte body, 13
    bytes with its header) ends right before it (or before the Footer without summary).
    """
    (bag_dir / 'metadata.yaml').unlink()
    mcap = next(bag_dir.glob('*.mcap'))
    data = mcap.read_bytes()
    footer = len(data) - len(MAGIC) - 29
    assert data[footer] == 0x02
    (summary_start,) = struct.unpack_from('<Q', data, footer + 9)
    data_end = (summary_start or footer) - 13
    assert data[data_end] == 0x0F
    mcap.write_bytes(data[:data_end])


def _float_bag(out, crcs: bool):
    """Write 20 Float64 messages on /v (k * 0.5 at 1000 + k ns), with or without CRCs."""
    if crcs:
        writer = BagWriter(out, custom_data={'omni_relay_controller.note': 'crcs'})
        writer.add_topic('/v', 'std_msgs/msg/Float64')
        for k in range(20):
            writer.write('/v', 1000 + k, _float_cdr(k * 0.5))
        writer.close()
        return
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.set_custom_data('omni_relay_controller.note', 'zero crcs')
        conn = writer.add_connection('/v', 'std_msgs/msg/Float64', typestore=typestore())
        for k in range(20):
            writer.write(conn, 1000 + k, _float_cdr(k * 0.5))


UNCHECKED_NOTE = 'integrity cannot be checked'


def test_a_killed_mcap_without_crcs_is_salvaged_as_unverified(tmp_path):
    """Issue 15 item 5 on the salvage path: a killed zero-CRC MCAP says it is unverified."""
    from omni_relay_controller.bags.integrity import UNVERIFIED_MCAP
    expected = [('/v', 1000 + k, _float_cdr(k * 0.5)) for k in range(20)]
    for crcs in (False, True):
        bag_dir = tmp_path / f'killed_crcs_{crcs}'
        _float_bag(bag_dir, crcs)
        _killed_copy(bag_dir)
        bag = open_bag(bag_dir)
        assert bag.status == 'salvaged' and list(bag.messages()) == expected
        if crcs:  # the project's writer: every chunk carries its CRC
            assert bag.verified and not [n for n in bag.notes if UNCHECKED_NOTE in n]
        else:
            assert not bag.verified
            assert [n for n in bag.notes if UNCHECKED_NOTE in n] == [UNVERIFIED_MCAP]


def test_a_bag_recovered_from_an_unverified_one_stays_unverified(tmp_path):
    """write_recovered of a zero-CRC bag: the copy has CRCs and still reads as unverified."""
    from omni_relay_controller.bags.salvage import write_recovered
    for crcs in (False, True):
        bag_dir = tmp_path / f'killed_crcs_{crcs}'
        _float_bag(bag_dir, crcs)
        _killed_copy(bag_dir)
        recovered = tmp_path / f'recovered_crcs_{crcs}'
        assert write_recovered(open_bag(bag_dir), recovered) == 20
        again = open_bag(recovered)
        assert again.status == 'complete'
        notes = [n for n in again.notes if UNCHECKED_NOTE in n]
        if crcs:
            assert again.verified and notes == []
            assert 'unverified_source' not in again.run
        else:
            assert not again.verified and len(notes) == 1, again.notes
            assert f'recovered from {bag_dir}' in notes[0] and 'CRCs are 0' in notes[0]
            assert 'CRCs are 0' in again.run['unverified_source']
        # A copy of the copy keeps saying so.
        twice = tmp_path / f'twice_{crcs}'
        write_recovered(again, twice)
        assert open_bag(twice).verified == crcs
    # The user's path: analyze_bag --write-recovered of a zero-CRC copy of the regression
    # bag, then analyze_bag of what it wrote warns and reports it unverified.
    unverified = copy_bag(open_bag(DATA), tmp_path / 'plain_rosbags', crcs=False)
    recovered = tmp_path / 'recovered_regression'
    result = run_cli('analyze', unverified, '--write-recovered', recovered, timeout=120)
    assert result.returncode == 0, result.stderr
    result = run_cli('analyze', recovered, timeout=120)
    assert result.returncode == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines()
                if 'warning' in line and UNCHECKED_NOTE in line]
    assert len(warnings) == 1 and f'recovered from {unverified}' in warnings[0], \
        result.stderr
    import json
    assert json.loads(result.stdout)['integrity'] == 'unverified'


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_bag_is_read_many_times_through_the_reader_it_opened(tmp_path, monkeypatch, storage):
    """Every messages() pass of a complete bag reuses its open rosbags reader.

    Opening one parses metadata.yaml (pure-Python YAML): once per bag, not once per pass.
    Two passes at a time, and a pass after close(), read through a reader of their own.
    """
    types = typestore().types
    out = tmp_path / storage
    writer = BagWriter(out, storage=storage)
    writer.add_topic('/a', 'std_msgs/msg/Float64')
    writer.add_topic('/b', 'std_msgs/msg/Float64')
    for k in range(20):
        writer.write('/a', 1000 + 2 * k, _float_cdr(k * 0.5))
        writer.write('/b', 1001 + 2 * k, serialize(types['std_msgs/msg/Float64'](
            data=-k * 1.0), 'std_msgs/msg/Float64'))
    writer.close()
    written_a = [('/a', 1000 + 2 * k, _float_cdr(k * 0.5)) for k in range(20)]
    written_b = [('/b', 1001 + 2 * k, _float_cdr(-k * 1.0)) for k in range(20)]
    opens = []
    original = Reader.open
    monkeypatch.setattr(Reader, 'open', lambda self: opens.append(self.path) or original(self))
    bag = open_bag(out)
    opened = len(opens)
    assert out in opens  # the directory (metadata.yaml) was opened once
    both = sorted(written_a + written_b, key=lambda m: m[1])
    for _ in range(3):
        assert [(t, s, bytes(d)) for t, s, d in bag.messages()] == both
        assert [(t, s, bytes(d)) for t, s, d in bag.messages(['/b'])] == written_b
    assert len(opens) == opened
    pairs = list(zip(bag.messages(['/a']), bag.messages(['/b'])))
    assert [(a[1], bytes(a[2]), b[1], bytes(b[2])) for a, b in pairs] == [
        (a[1], a[2], b[1], b[2]) for a, b in zip(written_a, written_b)]
    assert opens[opened:] == [out]  # the second pass at a time opened its own
    with bag:
        pass
    assert [(t, s, bytes(d)) for t, s, d in bag.messages(['/a'])] == written_a
    assert opens[opened + 1:] == [out]


def test_damage_found_on_a_later_pass_is_one_line_on_every_pass(tmp_path):
    out = tmp_path / 'later'
    writer = BagWriter(out, chunk_bytes=200)
    writer.add_topic('/v', 'std_msgs/msg/Float64')
    for k in range(100):
        writer.write('/v', 1000 + k, _float_cdr(1000.0 + k))
    writer.close()
    bag = open_bag(out)
    assert len(list(bag.messages())) == 100
    mcap = next(out.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    at = data.index(struct.pack('<d', 1050.0))  # inside an uncompressed chunk
    data[at] ^= 0x01
    mcap.write_bytes(bytes(data))
    lines = []
    for _ in range(2):
        with pytest.raises(BagError, match='cannot read messages') as caught:
            list(bag.messages())
        lines.append(str(caught.value))
    assert '\n' not in lines[0] and 'checksum' in lines[0].lower() and lines[1] == lines[0]
