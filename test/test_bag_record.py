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

"""Tests of ``record`` (omni_relay_controller/bags/record.py) and of the bag writer.

The recorder runs as a subprocess; this process publishes with rclpy, so the expected
counts and contents are what we published, and the expected type hashes are the ones
rclpy's C type support reports for the publishers (independent of rosbags' Python).
"""

import signal
import struct
import time

from bag_helpers import odometry, Publishers, RecorderProcess, run_cli
import pytest
import yaml

from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.provenance import package_version
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.salvage import write_recovered
from omni_relay_controller.bags.typestore import deserialize
from omni_relay_controller.bags.writer import BagWriter

N = 300  # messages per topic: small, and still several chunks with --chunk-period 0.1


@pytest.fixture
def pubs():
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float64
    node = Publishers()
    node.add('/bagtest/odom', Odometry)
    node.add('/bagtest/value', Float64)
    yield node
    node.close()


def _publish(pubs, count=N, period=0.001):
    from std_msgs.msg import Float64
    for k in range(count):
        pubs.publishers['/bagtest/odom'].publish(odometry(k))
        pubs.publishers['/bagtest/value'].publish(Float64(data=float(k)))
        time.sleep(period)


def _record(pubs, out, *extra, sig=signal.SIGINT, settle=0.5):
    rec = RecorderProcess('/bagtest/odom', '/bagtest/value', '-o', out, *extra)
    rec.wait_ready()
    pubs.wait_subscribed(['/bagtest/odom', '/bagtest/value'])
    _publish(pubs)
    time.sleep(settle)
    code = rec.stop(sig)
    return code, rec


def _check_contents(bag):
    """Every published message is in the bag, once, in order, with its fields."""
    assert bag.topics['/bagtest/odom'].count == N
    assert bag.topics['/bagtest/value'].count == N
    odom = [deserialize(d, 'nav_msgs/msg/Odometry')
            for _, _, d in bag.messages(['/bagtest/odom'])]
    # Expected fields: those odometry(k) set, k = 0..N-1 (bag_helpers.odometry).
    assert [m.twist.twist.angular.z for m in odom] == [float(k) for k in range(N)]
    assert [m.pose.pose.position.y for m in odom] == [-k * 0.5 for k in range(N)]
    assert all(m.header.frame_id == 'odom' and m.child_frame_id == 'base_link' for m in odom)
    values = [deserialize(d, 'std_msgs/msg/Float64').data
              for _, _, d in bag.messages(['/bagtest/value'])]
    assert values == [float(k) for k in range(N)]
    stamps = [t for _, t, _ in bag.messages()]
    assert stamps == sorted(stamps)
    # Receive times are system-clock ns: within the last minute.
    assert abs(stamps[-1] - time.time_ns()) < 60e9


def test_round_trip_mcap_sigint(tmp_path, pubs):
    out = tmp_path / 'bag'
    code, rec = _record(pubs, out, '--config', 'config/default.yaml')
    assert code == 0, rec.log
    bag = open_bag(out)
    assert bag.status == 'complete' and bag.storage == 'mcap'
    _check_contents(bag)
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == 'mcap'
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    # Hashes: what rclpy reports for the live publishers (C type support, RIHS01).
    for name in ('/bagtest/odom', '/bagtest/value'):
        offered = pubs.node.get_publishers_info_by_topic(name)
        assert topics[name]['topic_metadata']['type_description_hash'] == \
            str(offered[0].topic_type_hash)
        qos = topics[name]['topic_metadata']['offered_qos_profiles']
        assert [q['reliability'] for q in qos] == ['reliable']
        assert [q['durability'] for q in qos] == ['volatile']
    run = bag.run
    assert run['package_version'] == package_version()
    assert run['config_yaml'] == open('config/default.yaml').read()
    assert len(run['git_commit'].split('+')[0]) in (40, len('unknown'))
    # The machine it ran on (the recorder runs here, from the source tree).
    from omni_relay_controller.bags.provenance import machine_info, recorded_machine
    machine = recorded_machine(run)
    here = machine_info()
    for key in ('cpu_model', 'machine', 'numpy_simd_found', 'numpy_version',
                'python_version', 'libc', 'rclpy_version'):
        assert machine[key] == here[key], key


def test_sigterm_sqlite3_zstd_message(tmp_path, pubs):
    out = tmp_path / 'bag'
    code, rec = _record(pubs, out, '--storage', 'sqlite3', '--compression', 'zstd',
                        sig=signal.SIGTERM)
    assert code == 0, rec.log
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'sqlite3'
    # rosbag2's spelling of the mode (rosbag2_compression's compression_mode_to_string).
    assert (meta['compression_mode'], meta['compression_format']) == ('MESSAGE', 'zstd')
    bag = open_bag(out)
    assert bag.status == 'complete' and bag.storage == 'sqlite3'
    _check_contents(bag)


def test_mcap_zstd_chunks_and_max_messages(tmp_path, pubs):
    out = tmp_path / 'bag'
    rec = RecorderProcess('/bagtest/odom', '/bagtest/value', '-o', out, '--compression',
                          'zstd', '--max-messages', 2 * N)
    rec.wait_ready()
    pubs.wait_subscribed(['/bagtest/odom', '/bagtest/value'])
    _publish(pubs)
    assert rec.wait(30) == 0, rec.log
    assert 'stopped (max-messages)' in rec.log
    data = next(out.glob('*.mcap')).read_bytes()
    assert b'zstd' in data  # chunk records name their compression
    _check_contents(open_bag(out))


def test_sigkill_leaves_salvageable_mcap(tmp_path, pubs):
    out = tmp_path / 'bag'
    # Idle for more than a poll (0.5 s) after publishing: every chunk is closed by then.
    code, rec = _record(pubs, out, '--chunk-period', '0.1', sig=signal.SIGKILL, settle=1.5)
    assert code == -signal.SIGKILL
    assert not (out / 'metadata.yaml').exists()
    bag = open_bag(out)
    assert bag.status == 'salvaged'
    assert any('no metadata.yaml' in note for note in bag.notes)
    _check_contents(bag)
    recovered = tmp_path / 'recovered'
    assert write_recovered(bag, recovered) == 2 * N
    again = open_bag(recovered)
    assert again.status == 'complete'
    _check_contents(again)


def _float64_cdr(value: float) -> bytes:
    """std_msgs/Float64 as CDR by hand: little-endian encapsulation header, then the double."""
    return b'\x00\x01\x00\x00' + struct.pack('<d', value)


def test_killed_mcap_reads_in_log_time_order_as_a_closed_one(tmp_path):
    """Salvage yields log-time order across chunks, as rosbags does for a closed bag.

    The recorder writes in the order it takes messages (one per subscription per pass of
    ``drain_queues``, first the subscription whose callback the executor ran), with rmw's
    receive stamps, so across topics the file order is not the stamp order, and a chunk
    may close between the two (what ``test_sigkill_leaves_salvageable_mcap`` met under
    load). Synthetic stamps in that shape, two chunks: chunk 1 ends with /a at 2300 after
    /b at 1100; chunk 2 opens with /b at 2000 (earlier than chunk 1's last), holds /b at
    2300 (a tie with chunk 1's last) and ends with /a at 3000 before /b at 2900.
    """
    written = [[('/a', 1000, 0.0), ('/b', 1100, 0.0), ('/a', 2300, 1.0)],
               [('/b', 2000, 1.0), ('/b', 2300, 2.0), ('/a', 3000, 2.0), ('/b', 2900, 3.0)]]
    # By hand: ascending log time, a tie in file order (chunk 1's /a first).
    expected = [('/a', 1000, 0.0), ('/b', 1100, 0.0), ('/b', 2000, 1.0), ('/a', 2300, 1.0),
                ('/b', 2300, 2.0), ('/b', 2900, 3.0), ('/a', 3000, 2.0)]
    bags = {}
    for name in ('closed', 'killed'):
        writer = BagWriter(tmp_path / name, chunk_period_s=3600.0)
        for topic in ('/a', '/b'):
            writer.add_topic(topic, 'std_msgs/msg/Float64')
        for chunk in written:
            for topic, stamp, value in chunk:
                writer.write(topic, stamp, _float64_cdr(value))
            writer.maybe_flush(force=True)  # close the chunk here
        if name == 'closed':
            writer.close()
        else:
            writer.abort()  # as SIGKILL leaves it: no summary, footer or metadata.yaml
        bags[name] = open_bag(tmp_path / name)
    assert (bags['closed'].status, bags['killed'].status) == ('complete', 'salvaged')
    for name, bag in bags.items():
        got = [(t, s, deserialize(d, 'std_msgs/msg/Float64').data) for t, s, d in bag.messages()]
        assert got == expected, name
        assert [(t, s) for t, s, _ in bag.messages(['/b'])] == \
            [(t, s) for t, s, _ in expected if t == '/b'], name
    assert write_recovered(bags['killed'], tmp_path / 'recovered') == len(expected)
    again = open_bag(tmp_path / 'recovered')
    assert [(t, s) for t, s, _ in again.messages()] == [(t, s) for t, s, _ in expected]


def test_sigkill_while_publishing_loses_at_most_the_open_chunk(tmp_path, pubs):
    out = tmp_path / 'bag'
    rec = RecorderProcess('/bagtest/odom', '/bagtest/value', '-o', out, '--chunk-period',
                          '0.1')
    rec.wait_ready()
    pubs.wait_subscribed(['/bagtest/odom', '/bagtest/value'])
    _publish(pubs, count=N)
    rec.stop(signal.SIGKILL)
    bag = open_bag(out)
    kept = bag.topics['/bagtest/odom'].count
    # Published N at 1 kHz-ish; a closed chunk every <= 0.1 s, so most survive.
    assert 0 < kept <= N
    values = [deserialize(d, 'std_msgs/msg/Float64').data
              for _, _, d in bag.messages(['/bagtest/value'])]
    assert values == [float(k) for k in range(len(values))]  # a prefix, no gaps


def test_refuses_to_overwrite(tmp_path):
    out = tmp_path / 'bag'
    out.mkdir()
    (out / 'keep.txt').write_text('mine')
    result = run_cli('record', '/nothing', '-o', out, '--discovery-timeout', '0.2')
    assert result.returncode == 1
    assert 'exists; pass --overwrite' in result.stderr
    assert 'Traceback' not in result.stderr
    assert (out / 'keep.txt').read_text() == 'mine'


def test_overwrite_refuses_a_folder_that_is_not_a_bag(tmp_path):
    """--overwrite on a folder of user files: one line, exit 2, every file kept."""
    folder = tmp_path / 'photos'
    folder.mkdir()
    (folder / 'holiday.jpg').write_bytes(b'\xff\xd8 not really a jpeg')
    (folder / 'notes.txt').write_text('mine')
    (folder / 'old_0.mcap').write_bytes(b'an mcap among user files')
    result = run_cli('record', '/nothing', '-o', folder, '--overwrite',
                     '--discovery-timeout', '0.2')
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and 'is not a bag' in lines[0] and 'nothing deleted' in lines[0]
    assert sorted(p.name for p in folder.iterdir()) == ['holiday.jpg', 'notes.txt',
                                                        'old_0.mcap']
    assert (folder / 'notes.txt').read_text() == 'mine'
    # A metadata.yaml that is not a rosbag2 one does not make a bag either.
    other = tmp_path / 'project'
    other.mkdir()
    (other / 'metadata.yaml').write_text('title: my project\n')
    result = run_cli('record', '/nothing', '-o', other, '--overwrite',
                     '--discovery-timeout', '0.2')
    assert result.returncode == 2 and 'not a rosbag2 bag' in result.stderr, result.stderr
    assert (other / 'metadata.yaml').read_text() == 'title: my project\n'


def test_output_that_is_a_file_is_a_usage_error(tmp_path):
    target = tmp_path / 'report.pdf'
    target.write_text('keep me')
    for extra in ((), ('--overwrite',)):
        result = run_cli('record', '/nothing', '-o', target, *extra,
                         '--discovery-timeout', '0.2')
        assert result.returncode == 2, result.stderr
        assert result.stderr.strip() == (f'record: error: {target} is a file, not a bag '
                                         'directory; choose another output path')
        assert target.read_text() == 'keep me'


def test_remove_bag_removes_a_bag_and_only_a_bag(tmp_path):
    from omni_relay_controller.bags.errors import UsageError
    from omni_relay_controller.bags.writer import remove_bag
    closed = tmp_path / 'closed'
    writer = BagWriter(closed, storage='sqlite3')
    writer.add_topic('/v', 'std_msgs/msg/Float64')
    writer.close()
    remove_bag(closed)
    assert not closed.exists()
    killed = tmp_path / 'killed'  # a killed recorder's: no metadata.yaml, its storage file
    killed.mkdir()
    (killed / 'killed_0.mcap').write_bytes(b'\x89MCAP0\r\n')
    remove_bag(killed)
    assert not killed.exists()
    mixed = tmp_path / 'mixed'
    writer = BagWriter(mixed)
    writer.close()
    (mixed / 'README').write_text('a user file in a bag folder')
    with pytest.raises(UsageError, match="holds 'README'"):
        remove_bag(mixed)
    assert sorted(p.name for p in mixed.iterdir()) == ['README', 'metadata.yaml',
                                                       'mixed_0.mcap']


def test_overwrite_replaces_a_bag(tmp_path, pubs):
    out = tmp_path / 'bag'
    _record(pubs, out)
    code, rec = _record(pubs, out, '--overwrite', '--storage', 'sqlite3')
    assert code == 0, rec.log
    assert sorted(p.suffix for p in out.iterdir()) == ['.db3', '.yaml']
    _check_contents(open_bag(out))


def test_no_publisher_is_a_clear_error(tmp_path):
    result = run_cli('record', '/no_such_topic', '-o', tmp_path / 'bag',
                     '--discovery-timeout', '0.5')
    assert result.returncode == 1
    assert 'no publisher of /no_such_topic' in result.stderr
    assert 'Traceback' not in result.stderr


def test_bad_arguments_exit_nonzero(tmp_path):
    result = run_cli('record', '/x', '--duration', '-1', '-o', tmp_path / 'b')
    assert result.returncode == 2 and '--duration must be > 0' in result.stderr
    result = run_cli('record', '--regex', '(', '-o', tmp_path / 'b')
    assert result.returncode == 2 and 'invalid regular expression' in result.stderr


def test_writer_rejects_unknown_type(tmp_path):
    writer = BagWriter(tmp_path / 'bag')
    with pytest.raises(BagError, match='not in the Jazzy typestore'):
        writer.add_topic('/x', 'no_pkg/msg/Nothing')
    writer.close()


def test_contract_topics_are_the_default():
    from omni_msgs_config import contract
    from omni_relay_controller.bags.record import contract_topics
    topics = contract_topics()
    assert contract.ODOM_TOPIC in topics and '/clock' in topics


def test_round_trip_of_a_lockstep_run_of_the_real_nodes(tmp_path):
    """Record the real controller/plant/reference nodes over DDS and read every message back.

    The expected counts are the nodes' publish calls and counters (record_lockstep); the
    expected contents are what the nodes handed to their publishers (the controller's
    command listeners, the plant's step listeners) and the contract (plant stamps
    k / rate). A 1 ms retry period makes the plant
    re-send odometry that is not answered within 1 ms of wall time, so duplicates (answered
    again by the controller) are in the bag too.
    """
    import struct

    from bag_helpers import LOCKSTEP_TOPICS, record_lockstep

    from omni_msgs_config import decoding
    from omni_msgs_config.params import load_config
    from omni_relay_controller.bags.deterministic_replay import deterministic_replay
    from omni_relay_controller.bags.provenance import config_of
    config = load_config('config/default.yaml')
    out = tmp_path / 'lockstep'
    run = record_lockstep(out, config, 0.3, config_path='config/default.yaml',
                          plant_parameters={'retry_period': 0.001})
    assert run.recorder_code == 0, run.recorder_log
    bag = open_bag(out)
    assert bag.status == 'complete'
    assert {t: bag.topics[t].count for t in LOCKSTEP_TOPICS} == run.published, \
        (run.counters, run.recorder_log)
    decoded = {t: [deserialize(d, bag.topics[t].msgtype)
                   for _, _, d in bag.messages([t])] for t in LOCKSTEP_TOPICS}
    steps = run.counters['plant']['steps']
    retries = run.counters['plant'].get('odometry_retries', 0)
    assert steps == 300
    odom_stamps = [decoding.stamp_to_ns(m.header.stamp) for m in decoded['/odom']]
    # Plant stamps: k * 1e9 / rate = k ms at 1 kHz; a re-send repeats the current one.
    assert odom_stamps == sorted(odom_stamps)
    assert sorted(set(odom_stamps)) == [k * 1_000_000 for k in range(steps)]
    assert len(odom_stamps) - steps == retries
    # The nodes' own counters agree with their publishers' calls.
    assert run.published['/odom'] == steps + retries
    assert run.published['/wheel_torques'] == run.published['/controller_state'] == \
        run.counters['controller_commands']
    assert run.published['/reference'] == run.counters['reference_published']
    # /clock (published before the odometry of its stamp, every clock_period): increasing
    # sample stamps from 0.
    clocks = [decoding.stamp_to_ns(m.clock) for m in decoded['/clock']]
    assert clocks[0] == 0 and clocks == sorted(set(clocks)) and set(clocks) <= set(odom_stamps)
    # Positions go into the message as they are (conversions.sample_to_odometry): exact.
    first_of = {}
    for m in decoded['/odom']:
        first_of.setdefault(decoding.stamp_to_ns(m.header.stamp), m)
    for t_ns, state, _tau in run.steps:
        pose = first_of[t_ns].pose.pose.position
        assert (pose.x, pose.y) == (state[0], state[1])

    def bits(values):
        return struct.pack(f'<{len(values)}d', *values)
    recorded = sorted((decoding.stamp_to_ns(m.header.stamp), bits(m.effort))
                      for m in decoded['/wheel_torques'])
    published = sorted((c.stamp_ns, bits(c.torques)) for c in run.commands)
    assert recorded == published
    assert len(decoded['/controller_state']) == len(run.commands)
    assert decoding.stamp_to_ns(decoded['/reference'][0].header.stamp) == 0  # "on receipt"
    # The config is the controller's, read from its parameters, and the file matched.
    assert bag.run['config_source'] == ('node /controller (its parameters; --config '
                                        'config/default.yaml matches them)')
    assert config_of(bag) == config
    check = deterministic_replay(bag, config_of(bag))
    assert check.ok and check.compared == len(run.commands), check.summary()
    # Every re-send is in the bag (KEEP_ALL); the controller's KEEP_LAST 10 queue may have
    # dropped some, and it answered each sample it took once (ControlCycle.on_odometry).
    duplicates = run.counters['controller_duplicates']
    assert check.duplicate_odometry == retries and duplicates <= retries
    assert len(run.commands) == steps + duplicates
    assert check.unanswered_duplicates == retries - duplicates
