"""Tests of ``replay`` (omni_relay_controller/bags/replay.py).

The regression bag test/data/section4_lockstep (made by test/data/make_section4_bag.py)
holds the torques the controller computed in an in-process lockstep run; the
deterministic replay must reproduce every one of them bit for bit.
"""

import math
import shutil
import time
from pathlib import Path

import pytest

from bag_helpers import Publishers, run_cli
from omni_relay_controller.bags import bagio
from omni_relay_controller.bags.replay import deterministic_replay, parse_remaps, schedule

DATA = Path(__file__).parent / 'data' / 'section4_lockstep'


def _copy_with(tmp_path, edit):
    """Copy the regression bag message by message; ``edit(topic, k, data)`` may change one."""
    source = bagio.open_bag(DATA)
    out = tmp_path / 'edited'
    writer = bagio.BagWriter(out, custom_data=source.custom_data)
    for topic in source.topics.values():
        writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
    counts = {}
    for topic, stamp, data in source.messages():
        k = counts.get(topic, 0)
        counts[topic] = k + 1
        writer.write(topic, stamp, edit(topic, k, data))
    writer.close()
    return out


def test_deterministic_replay_reproduces_the_regression_bag_bit_for_bit():
    bag = bagio.open_bag(DATA)
    from omni_relay_controller.bags.replay import config_of
    check = deterministic_replay(bag, config_of(bag))
    # 2 s at 500 Hz: 1000 odometry samples, each answered by one recorded command.
    assert check.compared == 1000 and check.identical == 1000, check.summary()
    assert check.ok
    result = run_cli('replay', DATA, '--deterministic')
    assert result.returncode == 0, result.stderr
    assert '"bit_identical": true' in result.stdout


def test_deterministic_replay_detects_a_one_ulp_change(tmp_path):
    def nudge(topic, k, data):
        if topic != '/wheel_torques' or k != 500:
            return data
        msg = bagio.deserialize(data, 'sensor_msgs/msg/JointState')
        effort = msg.effort.copy()  # rosbags' arrays are read-only views of the CDR
        effort[1] = math.nextafter(effort[1], math.inf)
        msg.effort = effort
        return bagio.serialize(msg, 'sensor_msgs/msg/JointState')
    out = _copy_with(tmp_path, nudge)
    result = run_cli('replay', out, '--deterministic')
    assert result.returncode == 3
    assert '"mismatched": 1' in result.stdout
    assert 'mismatch at 2000000000 ns' in result.stderr  # sample 500: 1 s + 500 * 2 ms


def test_timed_replay_publishes_every_message_remapped(tmp_path):
    from std_msgs.msg import Float64
    out = tmp_path / 'bag'
    writer = bagio.BagWriter(out)
    writer.add_topic('/replay_src', 'std_msgs/msg/Float64')
    n = 200
    for k in range(n):  # 2 ms apart: 0.4 s of bag time, played at rate 2
        writer.write('/replay_src', 1_000_000_000 + k * 2_000_000,
                     bagio.serialize(bagio.typestore().types['std_msgs/msg/Float64'](
                         data=float(k)), 'std_msgs/msg/Float64'))
    writer.close()
    node = Publishers('replay_listener')
    received = []
    from rclpy.qos import QoSProfile
    node.node.create_subscription(Float64, '/replay_dst', lambda m: received.append(m.data),
                                  QoSProfile(depth=1000))
    import subprocess
    import sys
    from bag_helpers import _env, ROOT
    proc = subprocess.Popen([sys.executable, '-m', 'omni_relay_controller.bags.replay', str(out),
                             '--remap', '/replay_src:=/replay_dst', '--rate', '2',
                             '--wait-subscribers', '20', '--stats-json',
                             str(tmp_path / 'stats.json')], cwd=ROOT, env=_env(),
                            stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + 40
    while proc.poll() is None and time.monotonic() < end:
        node.executor.spin_once(timeout_sec=0.01)
    for _ in range(200):
        node.executor.spin_once(timeout_sec=0.01)
    stderr = proc.stderr.read()
    node.close()
    assert proc.returncode == 0, stderr
    assert received == [float(k) for k in range(n)]
    assert f'published {n} messages' in stderr


def test_schedule_and_remaps():
    # Hand calculation: (t - start) / rate.
    assert schedule([10, 20, 40], 10, 2.0) == [0, 5, 15]
    assert parse_remaps(['/a:=/b', 'c:=d']) == {'/a': '/b', 'c': 'd'}
    with pytest.raises(bagio.BagError, match='expected old:=new'):
        parse_remaps(['/a=/b'])


def test_missing_bag_is_one_line(tmp_path):
    result = run_cli('replay', tmp_path / 'nope')
    assert result.returncode == 1
    assert result.stderr.strip() == f'replay: error: no bag at {tmp_path / "nope"}'


def test_garbage_file_is_one_line(tmp_path):
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'bag.mcap').write_bytes(b'not an mcap at all' * 10)
    result = run_cli('replay', bag, '--deterministic')
    assert result.returncode == 1
    assert 'not an MCAP file' in result.stderr and 'Traceback' not in result.stderr


def test_truncated_bag_is_reported_and_salvaged(tmp_path):
    bag = tmp_path / 'cut'
    shutil.copytree(DATA, bag)
    mcap = bag / 'section4_lockstep.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(len(data) * 0.7)])
    result = run_cli('replay', bag, '--deterministic')
    assert 'bag is damaged' in result.stderr and 'Traceback' not in result.stderr
    salvaged = bagio.open_bag(bag)
    assert salvaged.status == 'salvaged'
    assert 0 < salvaged.topics['/odom'].count < 1000
    # What survives still replays bit for bit.
    assert result.returncode == 0, result.stderr


def test_unknown_message_type_is_one_line(tmp_path):
    from rosbags.rosbag2 import Writer
    out = tmp_path / 'bag'
    with Writer(out, version=9) as writer:
        conn = writer.add_connection('/odd', 'odd_msgs/msg/Thing', msgdef='int32 x',
                                     rihs01='RIHS01_' + '0' * 64)
        writer.write(conn, 1, b'\x00\x01\x00\x00\x05\x00\x00\x00')
    result = run_cli('replay', out)
    assert result.returncode == 1
    assert 'odd_msgs/msg/Thing, which is not installed' in result.stderr
    assert 'Traceback' not in result.stderr
