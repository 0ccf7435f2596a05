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

"""Where a recorded run's transient starts (bags.recorded_start), on hand-made runs.

A real loop engages when the controller holds a reference and odometry, after the
reference node started (its ``origin_s``): the start is the sample the first non-zero
command answers, at reference time stamp - origin. Synthetic streams and a synthetic bag
(the regression bag's messages as templates; stamps, poses and efforts set here), so every
expected value is counted by hand.
"""

from pathlib import Path

import numpy as np
import pytest

from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.recorded_start import (engaged_start, origin_ns_of,
                                                       read_start)
from omni_relay_controller.bags.typestore import deserialize, serialize, typestore
from omni_relay_controller.bags.writer import BagWriter

REGRESSION = Path(__file__).resolve().parent / 'data' / 'section4_lockstep'
T = 2_000_000  # 500 Hz
S = 1_000_000_000
ORIGIN = 1797527638 * S + 320_000_000  # the reference node's start, '1797527638.320'


def test_origin_seconds_are_read_exactly():
    assert origin_ns_of('1797527638.320') == ORIGIN
    # Decimal, not float: at 1.8e9 s doubles are 238 ns apart, so a float of these
    # seconds cannot hold this one.
    assert origin_ns_of('1797527638.000000001') == 1797527638 * S + 1
    assert origin_ns_of('0.000') == 0
    assert origin_ns_of(' 12.5 ') == 12_500_000_000
    with pytest.raises(ValueError, match='not a number of seconds'):
        origin_ns_of('soon')
    with pytest.raises(ValueError, match='not a number of seconds'):
        origin_ns_of('nan')


def _odometry(count, first):
    # Sample j at first + j T; its state says j (xi = j mm, psi = j mrad).
    return [(first + j * T, (j * 1e-3, 0.5, j * 1e-3, 0.0, 0.0, 0.0)) for j in range(count)]


def test_the_start_is_the_sample_the_first_engaged_command_answers():
    first = ORIGIN + 4 * S + 100 * T  # odometry from 4.2 s of reference time on
    odometry = _odometry(50, first)
    # Zeros (no reference yet) answer samples 0..9 (stamped with them), then the first
    # engaged command answers sample 12 (10 and 11 superseded), then 13, a zero, 15.
    commands = [(first + j * T, True) for j in range(10)]
    commands += [(first + 12 * T, False), (first + 13 * T, False), (first + 14 * T, True),
                 (first + 15 * T, False)]
    start = engaged_start(odometry, commands, ORIGIN)
    assert start.engage_stamp_ns == first + 12 * T
    assert start.state == (0.012, 0.5, 0.012, 0.0, 0.0, 0.0)
    # 4 s + 100 T + 12 T of reference time; to the last sample (49): 37 T.
    assert start.reference_time_s == pytest.approx(4.224, abs=1e-12)
    assert start.duration_s == pytest.approx(37 * 2e-3, abs=1e-12)
    assert start.end_stamp_ns == first + 49 * T
    assert engaged_start(odometry, commands).reference_time_s is None


def test_a_run_that_never_engaged_or_lost_the_sample_is_refused():
    odometry = _odometry(5, ORIGIN)
    with pytest.raises(ValueError, match='never engaged'):
        engaged_start(odometry, [(ORIGIN, True), (ORIGIN + T, True)], ORIGIN)
    with pytest.raises(ValueError, match='none of the 1 engaged commands answers'):
        engaged_start(odometry, [(ORIGIN + T // 2, False)], ORIGIN)


def test_a_recorder_that_missed_the_first_samples_starts_at_the_first_it_holds():
    # The recorder's odometry subscription matched late: samples 0..9 are not in the bag,
    # the engaged commands answering 7, 8, 9 are. The start is sample 10's command, after
    # 3 engaged commands (and 4 more the controller reports before the bag's first).
    odometry = _odometry(30, ORIGIN)[10:]
    commands = [(ORIGIN + j * T, False) for j in range(7, 30)]
    start = engaged_start(odometry, commands, ORIGIN)
    assert start.engage_stamp_ns == ORIGIN + 10 * T
    assert start.engaged_before == 3
    assert start.reference_time_s == pytest.approx(0.02, abs=1e-15)
    assert engaged_start(odometry, commands, ORIGIN, 4).engaged_before == 7
    assert engaged_start(_odometry(30, ORIGIN), commands, ORIGIN).engaged_before == 0


def _diagnostics(stamp_ns, name, values):
    types = typestore().types
    header = types['std_msgs/msg/Header'](
        types['builtin_interfaces/msg/Time'](*divmod(int(stamp_ns), S)), '')
    status = types['diagnostic_msgs/msg/DiagnosticStatus'](
        0, name, 'ok', '', [types['diagnostic_msgs/msg/KeyValue'](k, v)
                            for k, v in values.items()])
    return serialize(types['diagnostic_msgs/msg/DiagnosticArray'](header, [status]),
                     'diagnostic_msgs/msg/DiagnosticArray')


def _write_bag(path, odometry, commands, origin_text, engaged_reported=0):
    source = open_bag(REGRESSION)
    templates = {}
    for topic, _, data in source.messages(['/odom', '/wheel_torques']):
        templates.setdefault(topic, data)
    writer = BagWriter(path, custom_data=source.custom_data)
    writer.add_topic('/odom', source.topics['/odom'].msgtype)
    writer.add_topic('/wheel_torques', source.topics['/wheel_torques'].msgtype)
    writer.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
    messages = []
    for stamp, state in odometry:
        msg = deserialize(templates['/odom'], 'nav_msgs/msg/Odometry')
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, S)
        msg.pose.pose.position.x, msg.pose.pose.position.y = state[0], state[1]
        messages.append((stamp + T // 4, '/odom', serialize(msg, 'nav_msgs/msg/Odometry')))
    for stamp, zero in commands:
        msg = deserialize(templates['/wheel_torques'], 'sensor_msgs/msg/JointState')
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, S)
        msg.effort = np.array([0.0, 0.0, 0.0] if zero else [0.1, -0.2, 0.3])
        messages.append((stamp + T // 2, '/wheel_torques',
                         serialize(msg, 'sensor_msgs/msg/JointState')))
    first = odometry[0][0]
    # The controller's report (no origin) comes first; the reference node's after it.
    messages.append((first + 1, '/diagnostics', _diagnostics(
        first + 1, '/controller: tracking', {'engaged_commands': str(engaged_reported)})))
    if origin_text is not None:
        messages.append((first + 2, '/diagnostics', _diagnostics(
            first + 2, '/reference: reference', {'reference_type': 'circle',
                                                 'origin_s': origin_text})))
    for receipt, topic, data in sorted(messages, key=lambda m: (m[0], m[1])):
        writer.write(topic, receipt, data)
    writer.close()
    return path


def test_read_start_from_a_bag(tmp_path):
    first = ORIGIN + 3 * S
    odometry = [(first + j * T, (0.3 + j * 1e-3, -0.7, 0.0, 0.0, 0.0, 0.0))
                for j in range(40)]
    commands = [(first + j * T, True) for j in range(5)] + \
        [(first + j * T, False) for j in range(6, 40)]
    bag = open_bag(_write_bag(tmp_path / 'run', odometry, commands, '1797527638.320'))
    start = read_start(bag)
    assert start.engage_stamp_ns == first + 6 * T
    assert start.state[:2] == pytest.approx((0.306, -0.7), abs=1e-15)
    assert start.origin_ns == ORIGIN
    assert start.reference_time_s == pytest.approx(3.012, abs=1e-12)
    assert start.duration_s == pytest.approx(33 * 2e-3, abs=1e-12)
    no_origin = open_bag(_write_bag(tmp_path / 'no_origin', odometry, commands, None))
    assert read_start(no_origin).reference_time_s is None
    never = open_bag(_write_bag(tmp_path / 'never', odometry,
                                [(s, True) for s, _ in odometry], '1797527638.320'))
    with pytest.raises(BagError, match='never engaged'):
        read_start(never)


def test_engaged_commands_the_bag_lacks_are_counted_from_the_controller_report(tmp_path):
    # The controller's first report (logged 1 ns after the first sample, before any
    # command of the bag) says 5 engaged commands: all 5 were sent before the bag's first.
    first = ORIGIN + 3 * S
    odometry = [(first + j * T, (0.3, -0.7, 0.0, 0.0, 0.0, 0.0)) for j in range(10)]
    commands = [(first + j * T, False) for j in range(10)]
    bag = open_bag(_write_bag(tmp_path / 'late', odometry, commands, '1797527638.320', 5))
    start = read_start(bag)
    assert (start.engage_stamp_ns, start.engaged_before) == (first, 5)
    assert start.as_dict()['engaged_before'] == 5
