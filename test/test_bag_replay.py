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

"""Tests of ``replay`` (omni_relay_controller/bags/replay_cli.py).

The regression bag test/data/section4_lockstep (made by test/data/make_section4_bag.py)
is a recording, over DDS with ``record``, of the real controller, plant and reference
nodes in lockstep (2 s of the Section 4 circle at 1 kHz, config/default.yaml); the
deterministic replay must reproduce every recorded command: bit for bit on the machine
that recorded it, within ``check.CROSS_MACHINE_ULP_BOUND`` elsewhere. The tests that need
bit-for-bit on any machine use a copy whose torques are what this machine replays
(``bag_helpers.consistent_copy``).
"""

import math
from pathlib import Path
import shutil
import time

from bag_helpers import consistent_copy, copy_bag, Publishers, run_cli, with_efforts
import pytest

from omni_relay_controller.bags.dds_playback import parse_remaps, schedule
from omni_relay_controller.bags.deterministic_replay import (BIT_EXACT, comparison_mode,
                                                             CROSS_MACHINE_ULP_BOUND,
                                                             deterministic_replay)
from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.provenance import config_of
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.typestore import deserialize, serialize, typestore
from omni_relay_controller.bags.writer import BagWriter

DATA = Path(__file__).parent / 'data' / 'section4_lockstep'


@pytest.fixture(scope='module')
def here_bag(tmp_path_factory):
    """Copy the regression bag with this machine's torques and provenance (bit exact here)."""
    return consistent_copy(DATA, tmp_path_factory.mktemp('here') / 'here')


@pytest.fixture(scope='module')
def anywhere_bag(tmp_path_factory):
    """Copy it with those torques and no machine provenance (tolerant mode)."""
    return consistent_copy(DATA, tmp_path_factory.mktemp('anywhere') / 'anywhere',
                           machine=False)


def _copy_with(tmp_path, edit, source_dir=DATA):
    """Copy a bag message by message; ``edit(topic, k, data)`` may change one."""
    source = open_bag(source_dir)
    out = tmp_path / 'edited'
    writer = BagWriter(out, custom_data=source.custom_data)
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
    """Bit for bit where it was recorded; elsewhere (no or other provenance) within the bound.

    The bag of before machine provenance was recorded on an AVX-512 machine: here it is
    compared in tolerant mode, and must pass it.
    """
    bag = open_bag(DATA)
    mode, reason = comparison_mode(bag)
    check = deterministic_replay(bag, config_of(bag), mode=mode, mode_reason=reason)
    # 2 s at 1 kHz: 2000 odometry samples, each answered by one recorded command (the
    # generator checked the bag's counts against the nodes' counters).
    if mode == BIT_EXACT:
        assert check.compared == 2000 and check.identical == 2000, check.summary()
    else:
        assert check.compared == 2000 and not check.mismatches, check.summary()
        assert check.max_ulp_distance <= CROSS_MACHINE_ULP_BOUND
    assert check.references == 2  # the reference node's chunk at t = 0 and at 1 s
    assert check.ok
    result = run_cli('replay', DATA, '--deterministic')
    assert result.returncode == 0, result.stderr
    assert '"ok": true' in result.stdout
    assert f'"mode": "{mode}"' in result.stdout
    if mode == BIT_EXACT:
        assert '"bit_identical": true' in result.stdout
    # Always said: the mode, why, and the largest differences.
    assert f'compared 2000 commands {mode}' in result.stderr
    assert 'largest difference' in result.stderr and reason in result.stderr
    assert 'replay: running on' in result.stderr and 'replay: recorded by' in result.stderr


def test_a_bag_recorded_here_replays_bit_for_bit(here_bag, anywhere_bag):
    bag = open_bag(here_bag)
    assert comparison_mode(bag)[0] == BIT_EXACT
    result = run_cli('replay', here_bag, '--deterministic')
    assert result.returncode == 0, result.stderr
    assert '"bit_identical": true' in result.stdout and '"mode": "bit-exact"' in result.stdout
    assert 'the recording machine matches this one' in result.stderr
    result = run_cli('replay', anywhere_bag, '--deterministic')
    assert result.returncode == 0, result.stderr
    assert '"mode": "tolerant"' in result.stdout and '"max_ulp_distance": 0.0' in result.stdout
    assert 'the bag records no machine provenance' in result.stderr


def _edit_torques(tmp_path, source_dir, change, only=None):
    """Copy ``source_dir`` with every (or the ``only``-th) torque command's efforts changed."""
    source = open_bag(source_dir)

    def edit(topic, k, stamp, data):
        if topic != '/wheel_torques' or (only is not None and k != only):
            return data
        msg = deserialize(data, 'sensor_msgs/msg/JointState')
        return with_efforts(data, [change(v) for v in msg.effort])
    return copy_bag(source, tmp_path / 'edited', edit=edit)


def test_one_ulp_everywhere_passes_the_tolerant_mode_and_fails_bit_exact(
        tmp_path, anywhere_bag):
    # Every torque component moved by one ulp of itself: at most 1 x ulp(torque_limit).
    out = _edit_torques(tmp_path, anywhere_bag, lambda v: math.nextafter(v, math.inf))
    result = run_cli('replay', out, '--deterministic')
    assert result.returncode == 0, result.stderr
    assert '"mode": "tolerant"' in result.stdout and '"identical": 0' in result.stdout
    assert '"mismatched": 0' in result.stdout and '"ok": true' in result.stdout
    assert 'largest difference 1 x ulp(torque_limit)' in result.stderr
    result = run_cli('replay', out, '--deterministic', '--bit-exact')
    assert result.returncode == 3, result.stderr
    assert '"mode": "bit-exact"' in result.stdout and '"mismatched": 2000' in result.stdout
    assert '--bit-exact asked for it' in result.stderr


def test_a_relative_change_of_1e_9_fails_both_modes(tmp_path, anywhere_bag):
    out = _edit_torques(tmp_path, anywhere_bag, lambda v: v * (1 + 1e-9), only=500)
    for extra in ((), ('--bit-exact',)):
        result = run_cli('replay', out, '--deterministic', *extra)
        assert result.returncode == 3, result.stderr
        assert '"mismatched": 1' in result.stdout
        assert 'mismatch at 500000000 ns' in result.stderr


def test_bit_exact_needs_deterministic():
    result = run_cli('replay', DATA, '--bit-exact')
    assert result.returncode == 2
    assert result.stderr.strip() == 'replay: error: --bit-exact needs --deterministic'


def test_deterministic_replay_detects_a_one_ulp_change(tmp_path, here_bag):
    def nudge(topic, k, data):
        if topic != '/wheel_torques' or k != 500:
            return data
        msg = deserialize(data, 'sensor_msgs/msg/JointState')
        effort = msg.effort.copy()  # rosbags' arrays are read-only views of the CDR
        effort[1] = math.nextafter(effort[1], math.inf)
        msg.effort = effort
        return serialize(msg, 'sensor_msgs/msg/JointState')
    # Recorded here (machine provenance of this machine): compared bit for bit.
    out = _copy_with(tmp_path, nudge, here_bag)
    result = run_cli('replay', out, '--deterministic')
    assert result.returncode == 3
    assert '"mismatched": 1' in result.stdout
    # Torques message 500 answers plant sample 500, stamped 500 * 1 ms (k / rate).
    assert 'mismatch at 500000000 ns' in result.stderr


def _zero_joint_state(stamp_ns):
    from omni_msgs_config.contract import DEFAULT_WHEEL_NAMES
    store = typestore()
    JointState = store.types['sensor_msgs/msg/JointState']
    Header = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    import numpy as np
    msg = JointState(header=Header(stamp=Time(sec=stamp_ns // 10**9,
                                              nanosec=stamp_ns % 10**9), frame_id=''),
                     name=list(DEFAULT_WHEEL_NAMES), position=np.zeros(0),
                     velocity=np.zeros(0), effort=np.zeros(3))
    return serialize(msg, 'sensor_msgs/msg/JointState')


_MSGTYPES = {'/clock': 'rosgraph_msgs/msg/Clock', '/odom': 'nav_msgs/msg/Odometry',
             '/wheel_torques': 'sensor_msgs/msg/JointState'}


def _stamp_of(topic, data):
    from omni_msgs_config.decoding import stamp_to_ns
    msg = deserialize(data, _MSGTYPES[topic])
    return stamp_to_ns(msg.clock if topic == '/clock' else msg.header.stamp)


def _with_odometry_gap(source, out, custom_data=None):
    """Copy of bag ``source`` at ``out`` without the odometry of 100..119 ms and its answers.

    The controller's answer to that gap is written in: one zero command stamped with the
    99 ms sample after the /clock of 110 ms (the sample is then 11 ms > odom_timeout old),
    and the shutdown zero stamped with the last sample. ``custom_data`` entries are added
    to the source's. Returns the opened copy.
    """
    gap = range(100_000_000, 120_000_000)
    writer = BagWriter(out, custom_data={**source.custom_data, **(custom_data or {})})
    for topic in source.topics.values():
        writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
    last = None
    for topic, stamp, data in source.messages():
        if topic in ('/odom', '/wheel_torques') and _stamp_of(topic, data) in gap:
            continue
        writer.write(topic, stamp, data)
        if topic == '/clock' and _stamp_of(topic, data) == 110_000_000:
            writer.write('/wheel_torques', stamp + 1, _zero_joint_state(99_000_000))
        last = stamp
    writer.write('/wheel_torques', last + 1, _zero_joint_state(1_999_000_000))
    writer.close()
    return open_bag(out)


def test_stale_odometry_zero_and_shutdown_zero_are_replayed(tmp_path, here_bag):
    """An odometry gap while /clock runs on, and the controller's final zero torques.

    Expected from controller_node.py: in odometry mode its timer publishes zero torques
    once when the held sample is older than odom_timeout (10 ms) on the sim clock,
    stamped with that sample (tracking.command: reason odometry_timeout), and
    publish_zero at shutdown sends zeros stamped with the newest sample. Here the samples
    of 100..119 ms (and their answers) are cut out: at /clock 110 ms the 99 ms sample is
    11 ms old, so one zero command stamped 99 ms follows that /clock.
    """
    bag = _with_odometry_gap(open_bag(here_bag), tmp_path / 'gap')
    check = deterministic_replay(bag, config_of(bag))
    assert check.stale_commands == 1 and check.shutdown_zero == 1, check.summary()
    # 2000 samples minus the 20 cut out, plus the stale zero.
    assert check.compared == 1981 and check.ok, check.summary()
    # Without /clock the stale watch cannot run: the recorded zero is then unmatched.
    no_clock = deterministic_replay(bag, config_of(bag), clock_topic=None)
    assert no_clock.unmatched_recorded == 1 and not no_clock.ok


def test_timed_replay_publishes_every_message_remapped(tmp_path):
    from std_msgs.msg import Float64
    out = tmp_path / 'bag'
    writer = BagWriter(out)
    writer.add_topic('/replay_src', 'std_msgs/msg/Float64')
    n = 200
    for k in range(n):  # 2 ms apart: 0.4 s of bag time, played at rate 2
        writer.write('/replay_src', 1_000_000_000 + k * 2_000_000,
                     serialize(typestore().types['std_msgs/msg/Float64'](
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
    proc = subprocess.Popen([sys.executable, '-m', 'omni_relay_controller.bags.replay_cli',
                             str(out),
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
    with pytest.raises(BagError, match='expected old:=new'):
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
    # A closed bag (metadata.yaml present) that cannot be read whole is damage: exit 1
    # and one line, unless --salvage.
    result = run_cli('replay', bag, '--deterministic')
    assert result.returncode == 1, result.stderr
    assert 'bag is damaged' in result.stderr and '--salvage' in result.stderr
    assert len(result.stderr.splitlines()) == 1 and 'Traceback' not in result.stderr
    with pytest.raises(BagError, match='bag is damaged'):
        open_bag(bag)
    salvaged = open_bag(bag, salvage=True)
    assert salvaged.status == 'salvaged'
    assert 0 < salvaged.topics['/odom'].count < 2000
    # What survives still replays bit for bit.
    result = run_cli('replay', bag, '--deterministic', '--salvage')
    assert 'bag is damaged' in result.stderr and 'Traceback' not in result.stderr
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


def test_loop_start_offset_and_clock(tmp_path):
    """--loop --start-offset --clock: order and counts per loop, /clock monotonic per loop.

    Bag: 20 Float64 values k at 1 s + k * 5 ms. --start-offset 0.05 skips k < 10;
    --clock 200 publishes bag time every 5 ms from the offset up to each message's stamp
    (replay.Player.play_once), i.e. 1.05 s, 1.055 s, ..., 1.095 s: 10 per loop, and each
    loop starts again at 1.05 s (rosbag2's --loop: time jumps back). Stopped by SIGINT
    after at least 3 loops; the last loop may be partial. No wall times are checked.
    """
    import signal
    import subprocess
    import sys

    from bag_helpers import _env, ROOT
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64
    out = tmp_path / 'bag'
    writer = BagWriter(out)
    writer.add_topic('/loop_src', 'std_msgs/msg/Float64')
    Float = typestore().types['std_msgs/msg/Float64']
    for k in range(20):
        writer.write('/loop_src', 1_000_000_000 + k * 5_000_000,
                     serialize(Float(data=float(k)), 'std_msgs/msg/Float64'))
    writer.close()
    node = Publishers('loop_listener')
    values, clocks = [], []
    node.node.create_subscription(Float64, '/loop_src', lambda m: values.append(m.data),
                                  QoSProfile(depth=1000))
    node.node.create_subscription(Clock, '/clock', lambda m: clocks.append(
        m.clock.sec * 10**9 + m.clock.nanosec), QoSProfile(depth=1000))
    proc = subprocess.Popen([sys.executable, '-m', 'omni_relay_controller.bags.replay_cli',
                             str(out), '--loop', '--start-offset', '0.05', '--clock', '200',
                             '--wait-subscribers', '20'], cwd=ROOT, env=_env(),
                            stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 60
        while len(values) < 30 and proc.poll() is None and time.monotonic() < end:
            node.executor.spin_once(timeout_sec=0.01)
        proc.send_signal(signal.SIGINT)
        proc.wait(20)
        for _ in range(100):
            node.executor.spin_once(timeout_sec=0.01)
    finally:
        if proc.poll() is None:
            proc.kill()
        stderr = proc.stderr.read()
        node.close()
    assert proc.returncode == 0, stderr
    loop = [float(k) for k in range(10, 20)]
    full, rest = divmod(len(values), 10)
    assert full >= 3, values
    assert values == loop * full + loop[:rest]
    # /clock: split where time jumps back; every complete loop is the 10-tick grid.
    runs, current = [], []
    for c in clocks:
        if current and c < current[-1]:
            runs.append(current)
            current = []
        current.append(c)
    runs.append(current)
    grid = [1_050_000_000 + j * 5_000_000 for j in range(10)]
    # The first loop may lack its first ticks: a /clock reader that the player's writer
    # already counts (--wait-subscribers) can still match that writer after them (one run
    # beside two CPU hogs lost the 1.05 s tick). Every later loop is whole.
    assert runs[0] == grid[len(grid) - len(runs[0]):] and len(runs[0]) >= 5, runs
    assert all(r == grid for r in runs[1:-1]) and runs[-1] == grid[:len(runs[-1])], runs
    assert len(runs) >= full
    assert f'published {len(values)} messages' in stderr  # nothing published was lost


# --- the recorded stale-odometry policy (issue 17, item 1) -------------------------------

def test_a_bag_without_controller_settings_replays_with_the_policy_it_was_recorded_with():
    from omni_relay_controller.bags.deterministic_replay import recorded_freshness
    # Before issue 17: odom_timeout 10 ms (the node's default then) and no grace.
    assert recorded_freshness({}) == {'odom_timeout_s': 0.01}
    assert recorded_freshness({}, 0.05) == {'odom_timeout_s': 0.05}
    settings = ('{"control_rate": 500.0, "max_clock_skew": 0.05, "odom_grace_periods": 25, '
                '"odom_timeout": 0.5, "trigger": "auto"}')
    # 25 periods at 500 Hz = 25 * 2 ms = 50 ms.
    assert recorded_freshness({'controller_settings': settings}) == {
        'odom_timeout_s': 0.5, 'odom_grace_s': 0.05, 'max_clock_skew_s': 0.05}
    for bad in ('{', '{"odom_timeout": "x"}', '{"odom_timeout": 0.5, '
                '"odom_grace_periods": 0, "control_rate": 500}', '[]'):
        with pytest.raises(BagError, match='controller_settings'):
            recorded_freshness({'controller_settings': bad})


def test_record_stores_the_controllers_stale_odometry_settings():
    import json

    from omni_relay_controller.bags.run_config import recorded_config
    values = {'gains.v': 1.05, 'odom_timeout': 0.5, 'odom_grace_periods': 25,
              'control_rate': 500.0, 'trigger': 'auto', 'max_clock_skew': 0.05,
              'use_sim_time': True}
    entries, _ = recorded_config('/controller', values)
    assert json.loads(entries['controller_settings']) == {
        'odom_timeout': 0.5, 'odom_grace_periods': 25, 'control_rate': 500.0,
        'trigger': 'auto', 'max_clock_skew': 0.05}


def test_the_replay_uses_the_grace_the_bag_records(tmp_path, here_bag):
    """The gap bag of the stale test above, once with a recorded 25 ms grace.

    Samples of 100..119 ms cut out, one zero stamped 99 ms recorded after /clock 110 ms (as
    the 10 ms policy answers). With odom_grace_periods 25 at 1 kHz (25 ms) the 99 ms
    sample is at most 21 ms old before the 120 ms sample: held, no zero, so the recorded
    zero is unmatched. Without the settings the same bag replays as before.
    """
    from omni_relay_controller.bags.provenance import CUSTOM_PREFIX
    source = open_bag(here_bag)
    settings = ('{"control_rate": 1000.0, "max_clock_skew": 0.05, "odom_grace_periods": 25, '
                '"odom_timeout": 0.5, "trigger": "odometry"}')
    bags = {}
    for name, extra in (('old', {}), ('graced', {CUSTOM_PREFIX + 'controller_settings':
                                                 settings})):
        bags[name] = _with_odometry_gap(source, tmp_path / name, extra)
    old = deterministic_replay(bags['old'], config_of(bags['old']))
    assert old.stale_commands == 1 and old.ok, old.summary()
    graced = deterministic_replay(bags['graced'], config_of(bags['graced']))
    assert graced.stale_commands == 0 and graced.unmatched_recorded == 1, graced.summary()
    assert not graced.ok
