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

"""Pre-serialized CDR against rclpy's serializer, the second implementation, bit for bit.

Each encoder's bytes equal ``rclpy.serialization.serialize_message`` of the message the
idiomatic encoder (``conversions``) builds, at every byte but the alignment padding
(which rmw leaves undefined), and deserialize to the same fields, doubles compared by
their bits; the JointState decoder reads what ``serialize_message`` writes. Random
values include NaN, infinities, -0.0 and subnormals; random names and frame ids give
every alignment.
"""

import math
import random
import struct

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from omni_msgs_config import decoding
from omni_msgs_config.contract import CONTROLLER_STATE_FIELDS
from omni_msgs_config.ros import cdr, conversions
from omni_msgs_config.samples import Command

SPECIAL = (math.nan, math.inf, -math.inf, -0.0, 0.0, 5e-324, 1.7976931348623157e308)


def bits(values):
    return [struct.pack('<d', float(v)) for v in values]


def stamp_ns_of(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def random_double(rng):
    if rng.random() < 0.2:
        return rng.choice(SPECIAL)
    return rng.uniform(-1e3, 1e3) * 10.0 ** rng.randint(-8, 8)


def random_name(rng, longest=12):
    return ''.join(rng.choice('abcxyz_019') for _ in range(rng.randint(0, longest)))


def random_stamp_ns(rng):
    return rng.randint(-2**31, 2**31 - 1) * 1_000_000_000 + rng.randint(0, 999_999_999)


def assert_same_bytes(ours, encoder, reference):
    """Equal to rclpy's bytes everywhere but at the padding (rmw leaves it undefined)."""
    assert len(reference) >= len(ours)
    padding = set(encoder.padding)
    differing = [i for i in range(len(ours)) if ours[i] != reference[i] and i not in padding]
    assert differing == []
    assert all(ours[i] == 0 for i in padding)
    # What rclpy writes after our end is its own slack: it deserializes without it.
    assert reference[:4] == cdr.CDR_LE


@pytest.mark.parametrize('seed', range(40))
def test_joint_state_encoder_matches_serialize_message(seed):
    rng = random.Random(seed)
    names = [random_name(rng) for _ in range(rng.randint(1, 5))]
    frame_id = random_name(rng, 20)
    encoder = cdr.JointStateEncoder(names, frame_id)
    for _ in range(3):  # updated in place: every encode stands alone
        stamp_ns = random_stamp_ns(rng)
        efforts = [random_double(rng) for _ in names]
        ours = encoder.encode(stamp_ns, efforts)
        msg = conversions.torques_to_joint_state(stamp_ns, efforts, names, frame_id)
        assert_same_bytes(ours, encoder, serialize_message(msg))
        back = deserialize_message(ours, JointState)
        assert stamp_ns_of(back.header.stamp) == stamp_ns
        assert back.header.frame_id == frame_id and list(back.name) == names
        assert list(back.position) == [] and list(back.velocity) == []
        assert bits(back.effort) == bits(efforts)


def test_joint_state_encoder_refuses_a_wrong_count():
    encoder = cdr.JointStateEncoder(['a', 'b', 'c'], 'base_link')
    with pytest.raises(ValueError, match='2 torques for 3 wheel names'):
        encoder.encode(0, (1.0, 2.0))


def _command(rng, engaged):
    if not engaged:
        return Command(random_stamp_ns(rng), (0.0, 0.0, 0.0), False, 'no_reference')
    out = type('Out', (), {})()
    out.errors, out.rates = [random_double(rng) for _ in range(4)], [
        random_double(rng) for _ in range(3)]
    out.sliding, out.u = [random_double(rng) for _ in range(2)], [
        random_double(rng) for _ in range(3)]
    return Command(random_stamp_ns(rng), (0.0, 0.0, 0.0), True, 'engaged', out)


@pytest.mark.parametrize('seed', range(20))
def test_controller_state_encoder_matches_serialize_message(seed):
    rng = random.Random(seed)
    assert len(CONTROLLER_STATE_FIELDS) == cdr.CONTROLLER_STATE_SIZE
    encoder = cdr.Float64ArrayEncoder(cdr.CONTROLLER_STATE_SIZE,
                                      ' '.join(CONTROLLER_STATE_FIELDS))
    for engaged in (True, False, True):
        command = _command(rng, engaged)
        msg = conversions.command_to_controller_state(command)
        ours = encoder.encode(cdr.controller_state_values(command))
        assert_same_bytes(ours, encoder, serialize_message(msg))
        back = deserialize_message(ours, Float64MultiArray)
        assert bits(back.data) == bits(msg.data)
        assert back.layout.dim[0].label.split() == list(CONTROLLER_STATE_FIELDS)
        assert (back.layout.dim[0].size, back.layout.dim[0].stride) == (15, 15)


@pytest.mark.parametrize('seed', range(10))
def test_wheel_commands_encoder_matches_serialize_message(seed):
    rng = random.Random(seed)
    count = rng.randint(1, 6)
    encoder = cdr.Float64ArrayEncoder(count)
    torques = [random_double(rng) for _ in range(count)]
    ours = encoder.encode(torques)
    assert_same_bytes(ours, encoder, serialize_message(conversions.torques_to_commands(torques)))
    assert bits(deserialize_message(ours, Float64MultiArray).data) == bits(torques)


@pytest.mark.parametrize('seed', range(40))
def test_odometry_encoder_matches_serialize_message(seed):
    rng = random.Random(seed)
    frame_id, child = random_name(rng, 20), random_name(rng, 20)
    covariances = None
    if seed % 2:
        covariances = ([random_double(rng) for _ in range(36)],
                       [random_double(rng) for _ in range(36)])
    encoder = cdr.OdometryEncoder(frame_id, child, *(covariances or ()))
    for _ in range(3):
        stamp_ns = random_stamp_ns(rng)
        state = [rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-7, 7),
                 random_double(rng), random_double(rng), random_double(rng)]
        msg = conversions.sample_to_odometry(stamp_ns, state, frame_id, child)
        if covariances:
            msg.pose.covariance, msg.twist.covariance = covariances
        ours = encoder.encode(stamp_ns, state)
        assert_same_bytes(ours, encoder, serialize_message(msg))
        back = deserialize_message(ours, Odometry)
        p, t = back.pose.pose, back.twist.twist
        got = [p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
               p.orientation.z, p.orientation.w, t.linear.x, t.linear.y, t.linear.z,
               t.angular.x, t.angular.y, t.angular.z]
        m, n = msg.pose.pose, msg.twist.twist
        want = [m.position.x, m.position.y, m.position.z, m.orientation.x, m.orientation.y,
                m.orientation.z, m.orientation.w, n.linear.x, n.linear.y, n.linear.z,
                n.angular.x, n.angular.y, n.angular.z]
        assert bits(got) == bits(want)
        assert bits(back.pose.covariance) == bits(msg.pose.covariance)
        assert bits(back.twist.covariance) == bits(msg.twist.covariance)
        assert (back.header.frame_id, back.child_frame_id) == (frame_id, child)
        assert stamp_ns_of(back.header.stamp) == stamp_ns


def test_clock_encoder_matches_serialize_message():
    rng = random.Random(7)
    encoder = cdr.ClockEncoder()
    for _ in range(50):
        stamp_ns = random_stamp_ns(rng)
        ours = encoder.encode(stamp_ns)
        msg = ClockMsg(clock=conversions.ns_to_stamp(stamp_ns))
        assert_same_bytes(ours, encoder, serialize_message(msg))
        assert stamp_ns_of(deserialize_message(ours, ClockMsg).clock) == stamp_ns


@pytest.mark.parametrize('seed', range(20))
def test_diagnostic_array_matches_serialize_message(seed):
    rng = random.Random(seed)
    statuses = []
    for _ in range(rng.randint(0, 3)):
        values = {random_name(rng, 15): random_name(rng, 30)
                  for _ in range(rng.randint(0, 12))}
        level = rng.choice([DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                            DiagnosticStatus.STALE, 2])
        statuses.append((level, random_name(rng, 40), random_name(rng, 40),
                         random_name(rng, 5), values))
    stamp_ns = random_stamp_ns(rng)
    writer = cdr.diagnostic_array_writer(stamp_ns, statuses)
    ours = cdr.diagnostic_array(stamp_ns, statuses)
    assert ours == bytes(writer.buffer)
    msg = conversions.diagnostic_array(stamp_ns, [
        conversions.diagnostic_status(name, level if isinstance(level, bytes) else bytes([level]),
                                      message, values, hardware_id)
        for level, name, message, hardware_id, values in statuses])
    assert_same_bytes(ours, writer, serialize_message(msg))
    back = deserialize_message(ours, DiagnosticArray)
    assert stamp_ns_of(back.header.stamp) == stamp_ns and back.header.frame_id == ''
    assert [(s.level, s.name, s.message, s.hardware_id, [(kv.key, kv.value) for kv in s.values])
            for s in back.status] == [
        (s.level, s.name, s.message, s.hardware_id, [(kv.key, kv.value) for kv in s.values])
        for s in msg.status]


def test_odometry_decoder_follows_the_frames_from_message_to_message():
    # decoding.cdr_odometry_to_sample keeps the last message's layout: alternating frame
    # ids (each a new layout) and repeats (the kept one) must both decode as rclpy does.
    rng = random.Random(11)
    frames = [(random_name(rng, 20), random_name(rng, 20)) for _ in range(6)]
    for i in range(200):
        frame_id, child = frames[rng.randrange(len(frames))] if i % 3 else frames[0]
        stamp_ns = random_stamp_ns(rng)
        state = [random_double(rng) for _ in range(6)]
        state[2] = rng.uniform(-7.0, 7.0)  # a yaw (the encoder's sin and cos need it finite)
        msg = conversions.sample_to_odometry(stamp_ns, state, frame_id, child)
        msg.pose.pose.orientation.x = random_double(rng)  # a quaternion with every part
        msg.pose.pose.position.z = random_double(rng)
        msg.pose.covariance = [random_double(rng) for _ in range(36)]
        data = serialize_message(msg)
        ours = decoding.cdr_odometry_to_sample(data)
        want = decoding.odometry_to_sample(deserialize_message(data, Odometry))
        assert (ours.stamp_ns, ours.frame_id, ours.child_frame_id, ours.defect) == (
            want.stamp_ns, want.frame_id, want.child_frame_id, want.defect)
        assert bits(ours.state) == bits(want.state)
    with pytest.raises(ValueError, match='not a serialized nav_msgs/Odometry'):
        decoding.cdr_odometry_to_sample(data[:200])  # the kept layout, too short


@pytest.mark.parametrize('seed', range(40))
def test_joint_state_decoder_reads_serialize_message(seed):
    rng = random.Random(seed)
    msg = JointState()
    stamp_ns = random_stamp_ns(rng)
    msg.header.stamp = conversions.ns_to_stamp(stamp_ns)
    msg.header.frame_id = random_name(rng, 20)
    msg.name = [random_name(rng) for _ in range(rng.randint(0, 5))]
    msg.position = [random_double(rng) for _ in range(rng.randint(0, 4))]
    msg.velocity = [random_double(rng) for _ in range(rng.randint(0, 4))]
    msg.effort = [random_double(rng) for _ in range(rng.randint(0, 5))]
    fields = cdr.cdr_joint_state(serialize_message(msg))
    assert fields.stamp_ns == stamp_ns
    assert fields.frame_id == msg.header.frame_id
    assert list(fields.name) == list(msg.name)
    assert bits(fields.position) == bits(msg.position)
    assert bits(fields.velocity) == bits(msg.velocity)
    assert bits(fields.effort) == bits(msg.effort)


def test_joint_state_decoder_refuses_truncated_bytes():
    msg = conversions.torques_to_joint_state(5, (1.0, 2.0, 3.0), ('a', 'b', 'c'))
    data = serialize_message(msg)
    for cut in (0, 3, 9, 20, 40, 60, 70):
        with pytest.raises(ValueError, match='not a serialized sensor_msgs/JointState'):
            cdr.cdr_joint_state(data[:cut])
    # A name whose last byte is not its NUL is no CDR string (rclpy would read 'bx').
    broken = bytearray(data)
    at = data.index(b'\2\0\0\0b\0')
    broken[at + 5] = ord('x')
    with pytest.raises(ValueError, match='not a serialized sensor_msgs/JointState: bad string'):
        cdr.cdr_joint_state(bytes(broken))
