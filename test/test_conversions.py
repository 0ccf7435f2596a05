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

"""Message conversions: frames, angles, times, torques, diagnostics; rclpy and rosbags.

Expected values are hand calculations (noted per test); the rosbags test checks that
the decoders work by attribute access on messages rosbags deserializes from CDR.
"""

import math

from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from omni_msgs_config import contract, decoding
from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference
from omni_msgs_config.ros import conversions
from omni_msgs_config.samples import Command
from omni_msgs_config.trajectory import TrajectoryReference
from omni_relay_controller.laws.interface import ControlOutput

MS = 1_000_000


def test_time_round_trip_and_split():
    stamp = conversions.ns_to_stamp(12_345_678_901)
    assert (stamp.sec, stamp.nanosec) == (12, 345_678_901)
    assert decoding.stamp_to_ns(stamp) == 12_345_678_901
    assert decoding.duration_to_ns(conversions.ns_to_duration(1_500_000_000)) == 1.5e9


@pytest.mark.parametrize('yaw', [0.0, 0.5, -2.0, math.pi, 3 * math.pi / 2])
def test_yaw_quaternion_round_trip_wraps(yaw):
    q = conversions.yaw_to_quaternion(yaw)
    # q = (0, 0, sin(yaw/2), cos(yaw/2)) by definition of a rotation about z.
    assert q[2] == pytest.approx(math.sin(yaw / 2)) and q[3] == pytest.approx(math.cos(yaw / 2))
    back = decoding.quaternion_to_yaw(*q)
    assert math.remainder(back - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    assert -math.pi <= back <= math.pi


def test_unnormalised_quaternion_and_zero_quaternion():
    q = [3 * c for c in conversions.yaw_to_quaternion(0.7)]
    assert decoding.quaternion_to_yaw(*q) == pytest.approx(0.7)
    assert math.isnan(decoding.quaternion_to_yaw(0.0, 0.0, 0.0, 0.0))


def test_odometry_twist_is_body_frame():
    # Heading 90 deg, world velocity (0, 1): in base_link that is forward, vx = 1, vy = 0.
    msg = conversions.sample_to_odometry(5 * MS, (1.0, 2.0, math.pi / 2, 0.0, 1.0, 0.3))
    assert msg.header.frame_id == contract.ODOM_FRAME
    assert msg.child_frame_id == contract.BASE_FRAME
    assert msg.twist.twist.linear.x == pytest.approx(1.0)
    assert msg.twist.twist.linear.y == pytest.approx(0.0, abs=1e-15)
    sample = decoding.odometry_to_sample(msg)
    assert sample.stamp_ns == 5 * MS and sample.defect == ''
    assert sample.state == pytest.approx((1.0, 2.0, math.pi / 2, 0.0, 1.0, 0.3))


def test_odometry_decoder_hand_case():
    # Body twist (vx, vy) = (1, 0) at psi = pi/6: world (cos, sin) = (0.8660, 0.5).
    msg = Odometry()
    o = msg.pose.pose.orientation
    o.z, o.w = math.sin(math.pi / 12), math.cos(math.pi / 12)
    msg.twist.twist.linear.x = 1.0
    msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
    state = decoding.odometry_to_sample(msg).state
    assert state[3:5] == pytest.approx((math.sqrt(3) / 2, 0.5))


def test_zero_quaternion_is_flagged():
    msg = Odometry()
    msg.pose.pose.orientation.w = 0.0
    sample = decoding.odometry_to_sample(msg)
    assert sample.defect == 'zero_quaternion' and math.isnan(sample.state[2])


def test_trajectory_round_trip_keeps_the_samples():
    circle = make_reference(Config().reference)
    core = TrajectoryReference.from_reference(circle, 2_000 * MS, 10 * MS, 50)
    msg = conversions.reference_to_trajectory(core)
    assert decoding.stamp_to_ns(msg.header.stamp) == 2_000 * MS
    assert len(msg.points) == 50 and msg.joint_names == [decoding.BASE_JOINT]
    back = decoding.trajectory_to_reference(msg)
    assert back.valid and back.start_ns == core.start_ns
    for t_ns in (2_000 * MS, 2_013 * MS, 2_400 * MS):
        a, b = core.sample(t_ns), back.sample(t_ns)
        assert b.position[:2] == pytest.approx(a.position[:2], abs=1e-15)
        # Yaw travels wrapped; the difference is a multiple of 2 pi.
        assert math.remainder(b.position[2] - a.position[2], 2 * math.pi) == \
            pytest.approx(0.0, abs=1e-12)
        assert b.velocity == pytest.approx(a.velocity, abs=1e-15)


def test_trajectory_with_an_extra_transform_has_unequal_sizes():
    core = TrajectoryReference(0, [0, 10 * MS], [(0, 0, 0)] * 2, [(0, 0, 0)] * 2)
    msg = conversions.reference_to_trajectory(core)
    msg.points[1].transforms.append(msg.points[1].transforms[0])
    assert decoding.trajectory_to_reference(msg).cause == 'unequal_sizes'


def test_joint_state_by_name_any_order_and_errors():
    names = contract.DEFAULT_WHEEL_NAMES
    msg = conversions.torques_to_joint_state(7, (1.0, -2.0, 3.0), names)
    assert list(msg.name) == list(names) and decoding.stamp_to_ns(msg.header.stamp) == 7
    shuffled = JointState(name=['wheel_2', 'wheel_0', 'wheel_1'], effort=[3.0, 1.0, -2.0])
    assert decoding.joint_state_to_torques(shuffled, names) == (1.0, -2.0, 3.0)
    unnamed = JointState(effort=[1.0, 2.0, 3.0])
    assert decoding.joint_state_to_torques(unnamed, names) == (1.0, 2.0, 3.0)
    for bad, cause in ((JointState(effort=[1.0, 2.0]), 'wrong_size'),
                       (JointState(effort=[1.0, math.nan, 2.0]), 'not_finite'),
                       (JointState(name=['a', 'b', 'c'], effort=[0.0] * 3), 'unknown_joint')):
        with pytest.raises(decoding.CommandError) as info:
            decoding.joint_state_to_torques(bad, names)
        assert info.value.cause == cause


def test_controller_state_layout():
    out = ControlOutput((1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (0.4, 0.5, 0.6), (0.7, 0.8, 0.9))
    msg = conversions.command_to_controller_state(
        Command(3_000_000_005, (0.0,) * 3, True, 'engaged', out))
    values = decoding.controller_state_to_dict(msg)
    assert list(values) == list(contract.CONTROLLER_STATE_FIELDS)
    assert (values['stamp_sec'], values['stamp_nanosec']) == (3.0, 5.0)
    assert values['x2'] == 0.2 and values['z3'] == 0.9 and values['u1'] == 1.0
    idle = decoding.controller_state_to_dict(conversions.command_to_controller_state(
        Command(0, (0.0,) * 3, False, 'no_reference')))
    assert idle['engaged'] == 0.0 and math.isnan(idle['x1'])


def test_diagnostics_builders():
    status = conversions.diagnostic_status('c', conversions.WARN, 'm', {'a': 1, 'b': 'x'})
    msg = conversions.diagnostic_array(5, [status])
    assert decoding.diagnostic_values(msg) == {'c': {'a': '1', 'b': 'x'}}


def test_decoders_accept_rosbags_messages():
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    odom = conversions.sample_to_odometry(9 * MS, (1.0, 2.0, 0.4, 0.1, 0.2, 0.3))
    decoded = store.deserialize_cdr(serialize_message(odom), 'nav_msgs/msg/Odometry')
    assert decoding.odometry_to_sample(decoded) == decoding.odometry_to_sample(odom)
    core = TrajectoryReference(4 * MS, [0, 10 * MS], [(0, 0, 0.1), (1, 1, 0.2)],
                               [(0, 0, 0), (1, 0, 0)])
    traj = conversions.reference_to_trajectory(core)
    decoded = store.deserialize_cdr(serialize_message(traj),
                                    'trajectory_msgs/msg/MultiDOFJointTrajectory')
    a, b = decoding.trajectory_to_reference(decoded), decoding.trajectory_to_reference(traj)
    assert a.valid and a.positions == b.positions and a.start_ns == b.start_ns
    # A JointState with empty position/velocity does not survive serialize_message ->
    # rosbags here (rclpy appends 8 stray bytes; rosbags' strict size check refuses), so
    # the rosbags message is built natively: the decoder only needs the attributes.
    names = contract.DEFAULT_WHEEL_NAMES
    js_type = store.types['sensor_msgs/msg/JointState']
    header = store.types['std_msgs/msg/Header'](
        stamp=store.types['builtin_interfaces/msg/Time'](sec=0, nanosec=1), frame_id='')
    native = js_type(header=header, name=list(names), position=np.array([]),
                     velocity=np.array([]), effort=np.array([1.0, 2.0, 3.0]))
    assert decoding.joint_state_to_torques(native, names) == (1.0, 2.0, 3.0)


def test_reference_with_too_many_points_is_refused_before_decoding():
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = 'odom'
    msg.points = [MultiDOFJointTrajectoryPoint() for _ in range(11)]  # empty points
    refused = decoding.trajectory_to_reference(msg, max_points=10)
    assert not refused.valid and refused.cause == 'too_many_points'
    assert '11 points' in refused.defect
    # At the limit it is decoded (and here found defective for its empty points).
    decoded = decoding.trajectory_to_reference(msg, max_points=11)
    assert decoded.cause != 'too_many_points'


def test_header_stamp_read_from_cdr_bytes():
    msg = conversions.sample_to_odometry(12 * 10 ** 9 + 345, (0.0,) * 6)
    assert decoding.cdr_header_stamp_ns(serialize_message(msg)) == 12_000_000_345


@pytest.mark.parametrize('frame_id, child', [('odom', 'base_link'), ('', ''), ('o', 'b'),
                                             ('map_frame', 'base_footprint_0'), ('abc', 'd')])
def test_raw_odometry_reader_gives_the_decoded_sample(frame_id, child):
    # Second implementation: rclpy's own decoder, then odometry_to_sample. Frame ids of
    # every length modulo 4 and 8 move the alignment of the doubles after them.
    rng = np.random.default_rng(7)
    for _ in range(20):
        msg = conversions.sample_to_odometry(int(rng.integers(0, 2 ** 40)),
                                             tuple(rng.normal(size=6)), frame_id, child)
        msg.pose.covariance = list(rng.normal(size=36))
        msg.twist.covariance = list(rng.normal(size=36))
        msg.pose.pose.position.z, msg.twist.twist.linear.z = rng.normal(size=2)
        data = serialize_message(msg)
        decoded = decoding.odometry_to_sample(deserialize_message(data, Odometry))
        raw = decoding.cdr_odometry_to_sample(data)
        assert raw == decoded
        assert raw.frame_id == frame_id and raw.child_frame_id == child


def test_raw_odometry_reader_keeps_the_defects():
    msg = conversions.sample_to_odometry(5, (0.0,) * 6)
    q = msg.pose.pose.orientation
    q.x = q.y = q.z = q.w = 0.0
    assert decoding.cdr_odometry_to_sample(serialize_message(msg)).defect == 'zero_quaternion'
    msg.pose.pose.position.x = math.nan
    raw = decoding.cdr_odometry_to_sample(serialize_message(msg))
    assert math.isnan(raw.state[0])
    with pytest.raises(ValueError, match='not a serialized nav_msgs/Odometry'):
        decoding.cdr_odometry_to_sample(serialize_message(msg)[:40])


@pytest.mark.parametrize('field', ['position.z', 'linear.z', 'angular.x', 'angular.y'])
@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf])
def test_a_non_finite_field_the_planar_state_leaves_out_is_still_a_defect(field, value):
    # diagnostics.md: odometry with NaN/inf is rejected. A NaN in z, vz, wx or wy (a
    # broken source) was read past: the sample was accepted and drove the law.
    from omni_msgs_config.samples import OdometrySample
    from omni_relay_controller.tracking import TrackingController
    msg = conversions.sample_to_odometry(5, (0.1, 0.2, 0.3, 0.4, 0.5, 0.6))
    part, name = field.split('.')
    holder = msg.pose.pose.position if part == 'position' else getattr(msg.twist.twist, part)
    setattr(holder, name, value)
    data = serialize_message(msg)
    samples = [decoding.odometry_to_sample(msg)] + \
        [decoding.cdr_odometry_to_sample(data) for _ in range(2)]  # full path, then cached
    for sample in samples:
        assert sample.defect.startswith('not_finite (z, vz, wx, wy) = '), sample.defect
        assert sample.state == decoding.odometry_to_sample(
            conversions.sample_to_odometry(5, (0.1, 0.2, 0.3, 0.4, 0.5, 0.6))).state
        core = TrackingController(Config(), odom_timeout_s=0.5)
        verdict = core.on_odometry(sample)
        assert not verdict and verdict.reason == 'not_finite' and core.odometry is None
    finite = decoding.cdr_odometry_to_sample(serialize_message(
        conversions.sample_to_odometry(6, (0.1, 0.2, 0.3, 0.4, 0.5, 0.6))))
    assert finite.defect == '' and isinstance(finite, OdometrySample)


def test_raw_odometry_reader_frame_ids_of_zero_length_and_without_nul():
    # A frame id of length 0 (no NUL) is '' for rclpy's decoder, the second implementation.
    # 'abc' as child keeps the doubles where they were: offsets 12-27 hold len 1, NUL, 3
    # pad, len 4, 'abc' NUL for ''; len 0, len 4, 'abc' NUL, 4 pad for the zero length.
    msg = conversions.sample_to_odometry(7, (0.5, -1.0, 0.25, 2.0, 3.0, -4.0), '', 'abc')
    data = serialize_message(msg)
    assert data[12:17] == b'\1\0\0\0\0' and data[20:28] == b'\4\0\0\0abc\0'  # 17-19: pad
    zero = data[:12] + b'\0\0\0\0\4\0\0\0abc\0' + bytes(4) + data[28:]
    expected = decoding.odometry_to_sample(deserialize_message(zero, Odometry))
    assert expected == decoding.odometry_to_sample(msg)
    for _ in range(2):  # the full path, then the same frames from the cached layout
        assert decoding.cdr_odometry_to_sample(zero) == expected
    # A frame id whose last byte is not its NUL is no CDR string: refused, not cut short.
    other = conversions.sample_to_odometry(7, (0.0,) * 6, 'odom', 'base_link')
    broken = bytearray(serialize_message(other))
    assert broken[16:21] == b'odom\0'
    broken[20] = ord('x')
    with pytest.raises(ValueError, match='not a serialized nav_msgs/Odometry: bad string'):
        decoding.cdr_odometry_to_sample(bytes(broken))


@pytest.mark.parametrize('names', [['left_arm_joint'], [], ['base', 'arm'], ['Base'],
                                   ['x' * 10_000] * 5])
def test_a_reference_for_another_joint_is_rejected_by_both_decoders(names):
    # The contract's one joint is the platform, 'base': any other list is refused whole.
    good = conversions.reference_to_trajectory(
        TrajectoryReference.from_reference(make_reference(Config().reference), 1, 10 ** 7, 5))
    assert decoding.trajectory_to_reference(good).valid
    assert decoding.cdr_to_reference(serialize_message(good), max_points=10).valid
    bad = conversions.reference_to_trajectory(
        TrajectoryReference.from_reference(make_reference(Config().reference), 1, 10 ** 7, 5))
    bad.joint_names = names
    for decoded in (decoding.trajectory_to_reference(bad),
                    decoding.cdr_to_reference(serialize_message(bad), max_points=1000)):
        assert not decoded.valid and decoded.cause == 'wrong_joint'
        assert "expected ['base']" in decoded.defect and len(decoded.defect) < 300
