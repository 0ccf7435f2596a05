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

"""A recorded bag read by an independent reader and compared with rosbag2 Jazzy's layout.

The reader is the ``mcap`` library with ``mcap-ros2-support``'s decoder (pinned in
requirements.txt and constraints.txt), which shares no code with rosbags or this
package: every message of a bag that ``record`` wrote is decoded and compared with what
this process published. The metadata is compared key by key and type by type with the
version 9 layout written out below, read from rosbag2's ``jazzy`` branch (commit 64717ee8):

- rosbag2_storage/include/rosbag2_storage/yaml.hpp: ``convert<BagMetadata>::encode`` (the
  top-level keys and their order), ``convert<TopicInformation>``,
  ``convert<TopicMetadata>::encode`` (version 9: ``offered_qos_profiles`` a sequence),
  ``convert<FileInformation>::encode``, ``std::chrono::nanoseconds`` as
  ``{nanoseconds}``, a time point as ``{nanoseconds_since_epoch}``;
- rosbag2_storage/src/rosbag2_storage/qos.cpp: ``convert<rclcpp::QoS>::encode`` (policies
  as names for version 9, ``rmw_time_t`` as ``{sec, nsec}``);
- rosbag2_storage/src/rosbag2_storage/metadata_io.cpp: the ``rosbag2_bagfile_information``
  top-level key;
- rosbag2_cpp/src/rosbag2_cpp/writers/sequential_writer.cpp: ``format_storage_uri`` (the
  file ``<bag>_0`` + extension), ``ros_distro`` from ``$ROS_DISTRO``;
- rosbag2_storage_mcap/src/mcap_storage.cpp: ``create_topic`` (Channel metadata
  ``offered_qos_profiles`` and ``topic_type_hash``, schema encoding from the message
  definition), ``update_metadata`` (Metadata record ``rosbag2`` with
  ``serialized_metadata``), ``write_lock_free`` (log time = receive time).
"""

from pathlib import Path
import re
import signal
import sqlite3
import time

from bag_helpers import odometry, Publishers, RecorderProcess
import pytest
import yaml

from omni_relay_controller.bags.deterministic_replay import (BIT_EXACT, comparison_mode,
                                                             deterministic_replay)
from omni_relay_controller.bags.provenance import config_of
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.writer import BagWriter

DATA = Path(__file__).parent / 'data' / 'section4_lockstep'
N = 200
RIHS01 = re.compile(r'^RIHS01_[0-9a-f]{64}$')

# rosbag2 Jazzy's metadata version 9, as yaml.hpp / qos.cpp encode it: each map's keys in
# order, with the type of each value (a dict: a nested map; a list of one item: a
# sequence of that; 'str_map': custom_data, string to string, or null when empty, since
# yaml-cpp emits an empty unordered_map as a null node).
DURATION = {'nanoseconds': int}
TIME_POINT = {'nanoseconds_since_epoch': int}
RMW_TIME = {'sec': int, 'nsec': int}
QOS_V9 = {'history': str, 'depth': int, 'reliability': str, 'durability': str,
          'deadline': RMW_TIME, 'lifespan': RMW_TIME, 'liveliness': str,
          'liveliness_lease_duration': RMW_TIME, 'avoid_ros_namespace_conventions': bool}
TOPIC_METADATA_V9 = {'name': str, 'type': str, 'serialization_format': str,
                     'offered_qos_profiles': [QOS_V9], 'type_description_hash': str}
TOPIC_INFORMATION = {'topic_metadata': TOPIC_METADATA_V9, 'message_count': int}
FILE_INFORMATION = {'path': str, 'starting_time': TIME_POINT, 'duration': DURATION,
                    'message_count': int}
BAG_METADATA_V9 = {
    'version': int, 'storage_identifier': str, 'duration': DURATION,
    'starting_time': TIME_POINT, 'message_count': int,
    'topics_with_message_count': [TOPIC_INFORMATION], 'compression_format': str,
    'compression_mode': str, 'relative_file_paths': [str], 'files': [FILE_INFORMATION],
    'custom_data': 'str_map', 'ros_distro': str}
QOS_POLICY_NAMES = {  # rmw_qos_*_policy_to_str, or 'unknown' (qos.cpp)
    'history': {'system_default', 'keep_last', 'keep_all', 'unknown'},
    'reliability': {'system_default', 'reliable', 'best_effort', 'best_available', 'unknown'},
    'durability': {'system_default', 'transient_local', 'volatile', 'best_available',
                   'unknown'},
    'liveliness': {'system_default', 'automatic', 'manual_by_topic', 'best_available',
                   'unknown'},
}


def check_layout(value, spec, where='rosbag2_bagfile_information'):
    """Assert that ``value`` has exactly the keys (in order) and types of ``spec``."""
    if spec == 'str_map':
        assert value is None or (isinstance(value, dict) and all(
            isinstance(k, str) and isinstance(v, str) for k, v in value.items())), where
    elif isinstance(spec, dict):
        assert isinstance(value, dict), where
        assert list(value) == list(spec), f'{where}: keys {list(value)} != {list(spec)}'
        for key, sub in spec.items():
            check_layout(value[key], sub, f'{where}.{key}')
    elif isinstance(spec, list):
        assert isinstance(value, list), where
        for k, item in enumerate(value):
            check_layout(item, spec[0], f'{where}[{k}]')
    else:
        # bool is an int in Python: check it apart.
        assert isinstance(value, spec) and (spec is bool or not isinstance(value, bool)), \
            f'{where}: {value!r} is not {spec.__name__}'


def check_values(info, storage, bag_name):
    """Assert the values rosbag2 Jazzy writes, beyond the layout."""
    assert info['version'] == 9 and info['ros_distro'] == 'jazzy'
    assert info['storage_identifier'] == storage
    extension = {'mcap': '.mcap', 'sqlite3': '.db3'}[storage]
    assert info['relative_file_paths'] == [f'{bag_name}_0{extension}']
    assert [f['path'] for f in info['files']] == info['relative_file_paths']
    topics = info['topics_with_message_count']
    assert info['message_count'] == sum(t['message_count'] for t in topics) == \
        info['files'][0]['message_count']
    assert info['duration'] == info['files'][0]['duration']
    assert info['starting_time'] == info['files'][0]['starting_time']
    for topic in topics:
        meta = topic['topic_metadata']
        assert meta['serialization_format'] == 'cdr'
        assert RIHS01.match(meta['type_description_hash']), meta
        for qos in meta['offered_qos_profiles']:
            for policy, names in QOS_POLICY_NAMES.items():
                assert qos[policy] in names, (policy, qos)


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Record N Odometry and N Float64 messages published here; yield what was published."""
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float64
    pubs = Publishers('jazzy_layout_publisher')
    out = tmp_path_factory.mktemp('layout') / 'run'
    try:
        pubs.add('/layout/odom', Odometry)
        pubs.add('/layout/value', Float64, reliable=False)
        rec = RecorderProcess('/layout/odom', '/layout/value', '-o', out, '--config',
                              'config/default.yaml', '--chunk-period', '0.1')
        rec.wait_ready()
        pubs.wait_subscribed(['/layout/odom', '/layout/value'])
        for k in range(N):
            pubs.publishers['/layout/odom'].publish(odometry(k))
            pubs.publishers['/layout/value'].publish(Float64(data=k * 0.25))
            time.sleep(0.002)
        time.sleep(0.5)
        hashes = {t: str(pubs.node.get_publishers_info_by_topic(t)[0].topic_type_hash)
                  for t in pubs.publishers}
        code = rec.stop(signal.SIGINT)
    finally:
        pubs.close()
    assert code == 0, rec.log
    yield out, hashes


def _mcap_reader(stream):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    return make_reader(stream, decoder_factories=[DecoderFactory()])


def test_every_message_decodes_with_the_mcap_libraries(recorded):
    out, hashes = recorded
    assert sorted(p.name for p in out.iterdir()) == ['metadata.yaml', 'run_0.mcap']
    odom, values, log_times = [], [], []
    with open(out / 'run_0.mcap', 'rb') as stream:
        reader = _mcap_reader(stream)
        assert reader.get_header().profile == 'ros2'
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            log_times.append(message.log_time)
            if channel.topic == '/layout/odom':
                assert schema.name == 'nav_msgs/msg/Odometry'
                odom.append(decoded)
            else:
                assert (channel.topic, schema.name) == ('/layout/value', 'std_msgs/msg/Float64')
                values.append(decoded.data)
    assert log_times == sorted(log_times)
    # The published fields (bag_helpers.odometry(k)), every message once, in order. The
    # best-effort topic may lose messages on a loaded machine, so it is checked as an
    # ordered subset of what was published.
    assert len(odom) == N
    for k, msg in enumerate(odom):
        stamp = msg.header.stamp
        assert (stamp.sec, stamp.nanosec) == (k // 1000, (k % 1000) * 1_000_000)
        assert (msg.header.frame_id, msg.child_frame_id) == ('odom', 'base_link')
        assert msg.pose.pose.position.x == k * 0.001
        assert msg.pose.pose.position.y == -k * 0.5
        assert msg.pose.pose.position.z == 0.0 and msg.pose.pose.orientation.w == 1.0
        assert msg.twist.twist.angular.z == float(k) and msg.twist.twist.linear.x == 0.0
        assert list(msg.pose.covariance) == [0.0] * 36
    published = [k * 0.25 for k in range(N)]
    assert values and all(v in published for v in values) and values == sorted(values)
    assert len(values) > N // 2


def test_channels_carry_the_type_hash_and_offered_qos(recorded):
    out, hashes = recorded
    with open(out / 'run_0.mcap', 'rb') as stream:
        summary = _mcap_reader(stream).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == set(hashes)
    for topic, channel in channels.items():
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        # The hash rclpy's C type support reports for the live publisher.
        assert channel.metadata['topic_type_hash'] == hashes[topic]
        assert channel.message_encoding == 'cdr'
        profiles = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        check_layout(profiles, [QOS_V9], f'{topic} offered_qos_profiles')
        assert [q['reliability'] for q in profiles] == \
            ['reliable' if topic == '/layout/odom' else 'best_effort']
        assert summary.schemas[channel.schema_id].encoding == 'ros2msg'


def test_metadata_yaml_has_rosbag2_jazzy_version_9_layout(recorded):
    out, hashes = recorded
    document = yaml.safe_load((out / 'metadata.yaml').read_text())
    assert list(document) == ['rosbag2_bagfile_information']
    info = document['rosbag2_bagfile_information']
    check_layout(info, BAG_METADATA_V9)
    check_values(info, 'mcap', 'run')
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert {name: t['topic_metadata']['type_description_hash']
            for name, t in topics.items()} == hashes
    assert topics['/layout/odom']['message_count'] == N
    # The values match the file as the independent reader sees it.
    with open(out / 'run_0.mcap', 'rb') as stream:
        reader = _mcap_reader(stream)
        stats = reader.get_summary().statistics
        assert info['message_count'] == stats.message_count
        assert info['starting_time']['nanoseconds_since_epoch'] == stats.message_start_time
        assert info['duration']['nanoseconds'] == \
            stats.message_end_time - stats.message_start_time
        # The Metadata record ``rosbag2`` holds the same map (rosbag2's update_metadata).
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    serialized = yaml.safe_load(records['rosbag2']['serialized_metadata'])
    check_layout(serialized, BAG_METADATA_V9, 'serialized_metadata')
    assert serialized == info
    assert info['custom_data']['omni_relay_controller.config_yaml'] == \
        Path('config/default.yaml').read_text()


def test_sqlite3_bag_has_the_same_layout(tmp_path):
    out = tmp_path / 'sq'
    writer = BagWriter(out, storage='sqlite3')
    writer.add_topic('/v', 'std_msgs/msg/Float64')
    writer.write('/v', 5, b'\x00\x01\x00\x00' + bytes(8))
    writer.close()
    assert sorted(p.name for p in out.iterdir()) == ['metadata.yaml', 'sq_0.db3']
    info = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    check_layout(info, BAG_METADATA_V9)
    check_values(info, 'sqlite3', 'sq')
    assert info['custom_data'] is None  # no custom data: null, as yaml-cpp writes it
    conn = sqlite3.connect(out / 'sq_0.db3')
    try:
        assert conn.execute('SELECT schema_version, ros_distro FROM schema').fetchall() == \
            [(4, 'jazzy')]
        ((version, text),) = conn.execute('SELECT metadata_version, metadata FROM metadata')
    finally:
        conn.close()
    assert version == 9 and yaml.safe_load(text) == info


def test_the_regression_bag_keeps_its_old_file_name_and_a_copy_replays_bit_for_bit(
        tmp_path):
    # Written by rosbags' naming (NAME.mcap); listed in its relative_file_paths.
    assert sorted(p.name for p in DATA.iterdir()) == ['metadata.yaml',
                                                      'section4_lockstep.mcap']
    source = open_bag(DATA)
    assert source.status == 'complete' and source.topics['/odom'].count == 2000
    out = tmp_path / 'copy'
    writer = BagWriter(out, custom_data=source.custom_data)
    for topic in source.topics.values():
        writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
    for topic, stamp, data in source.messages():
        writer.write(topic, stamp, data)
    writer.close()
    assert (out / 'copy_0.mcap').is_file()
    copy = open_bag(out)
    # The copy replays as the original does: bit for bit where the original was recorded,
    # else in tolerant mode with the same differences (the bytes were copied as they are).
    mode, _ = comparison_mode(copy)
    check = deterministic_replay(copy, config_of(copy), mode=mode)
    original = deterministic_replay(source, config_of(source), mode=mode)
    if mode == BIT_EXACT:
        assert check.compared == 2000 and check.identical == 2000, check.summary()
    assert check.ok and check.compared == 2000, check.summary()
    assert (check.identical, check.max_ulp_distance, check.max_abs_difference) == \
        (original.identical, original.max_ulp_distance, original.max_abs_difference)
