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

"""The bulk trajectory reader against rosbags' generic CDR decoder, field by field.

Messages are built of rclpy message objects and serialized by rclpy's
``serialize_message`` (an independent serializer); the expected values are those of
rosbags' generic decoder (``decoding._jazzy_typestore().deserialize_cdr``), doubles
compared by their bits (NaN, infinities, -0.0 included). Random frame ids and joint names
give every alignment of the points. Messages of another shape, truncated, padded or big
endian must give None (the caller's generic path), never a wrong result or an exception;
and ``cdr_to_reference`` must give the generic path's TrajectoryReference either way.
"""

import math
import random
import struct

from geometry_msgs.msg import Transform, Twist
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from test_cdr import bits, random_double, random_name
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from omni_msgs_config import decoding
from omni_msgs_config.trajectory_cdr import read_string, read_uniform


def _transform(rng):
    tf = Transform()
    tf.translation.x, tf.translation.y, tf.translation.z = (random_double(rng)
                                                            for _ in range(3))
    q = tf.rotation
    q.x, q.y, q.z, q.w = (random_double(rng) for _ in range(4))
    return tf


def _twist(rng):
    tw = Twist()
    tw.linear.x, tw.linear.y, tw.linear.z = (random_double(rng) for _ in range(3))
    tw.angular.x, tw.angular.y, tw.angular.z = (random_double(rng) for _ in range(3))
    return tw


def _message(rng, count, counts=lambda i: (1, 1, 1), names=None):
    """Build a MultiDOFJointTrajectory of ``count`` points; ``counts(i)``: (tf, vel, acc)."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp.sec = rng.randint(-2**31, 2**31 - 1)
    msg.header.stamp.nanosec = rng.randint(0, 999_999_999)
    msg.header.frame_id = random_name(rng)
    msg.joint_names = names if names is not None else [
        random_name(rng) for _ in range(rng.randint(0, 3))]
    for i in range(count):
        n_tf, n_vel, n_acc = counts(i)
        point = MultiDOFJointTrajectoryPoint()
        point.transforms = [_transform(rng) for _ in range(n_tf)]
        point.velocities = [_twist(rng) for _ in range(n_vel)]
        point.accelerations = [_twist(rng) for _ in range(n_acc)]
        point.time_from_start.sec = rng.randint(-2**31, 2**31 - 1)
        point.time_from_start.nanosec = rng.randint(0, 999_999_999)
        msg.points.append(point)
    return msg


def _generic(data):
    return decoding._jazzy_typestore().deserialize_cdr(data, decoding._TRAJECTORY_TYPE)


def _vector3(v):
    return [v.x, v.y, v.z]


def _same_reference(a, b):
    """Whether two TrajectoryReferences hold the same values (doubles by their bits)."""
    def flat(triples):
        return bits([v for triple in triples for v in triple])
    return (a.start_ns, a.time_from_start_ns, a.frame_id, a.cause, a.defect) == \
        (b.start_ns, b.time_from_start_ns, b.frame_id, b.cause, b.defect) and \
        all(flat(getattr(a, k)) == flat(getattr(b, k)) and
            len(getattr(a, k)) == len(getattr(b, k))
            for k in ('positions', 'velocities', 'accelerations'))


@pytest.mark.parametrize('seed', range(40))
def test_read_uniform_equals_the_generic_decoder(seed):
    rng = random.Random(seed)
    with_acc = seed % 2 == 0
    count = rng.choice([1, 2, 3, rng.randint(4, 60)])
    data = serialize_message(_message(rng, count, lambda i: (1, 1, 1 if with_acc else 0)))
    ours, generic = read_uniform(data), _generic(data)
    assert ours is not None
    assert ours.stamp_ns == generic.header.stamp.sec * 1_000_000_000 + \
        generic.header.stamp.nanosec
    assert ours.frame_id == generic.header.frame_id
    assert ours.joint_names == list(generic.joint_names)
    assert ours.time_from_start_ns.tolist() == [
        p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec
        for p in generic.points]
    expected_tf = [_vector3(p.transforms[0].translation) + [
        p.transforms[0].rotation.x, p.transforms[0].rotation.y, p.transforms[0].rotation.z,
        p.transforms[0].rotation.w] for p in generic.points]
    assert [bits(row) for row in ours.transforms.tolist()] == [bits(r) for r in expected_tf]
    expected_vel = [_vector3(p.velocities[0].linear) + _vector3(p.velocities[0].angular)
                    for p in generic.points]
    assert [bits(row) for row in ours.velocities.tolist()] == [bits(r) for r in expected_vel]
    if with_acc:
        expected_acc = [_vector3(p.accelerations[0].linear) +
                        _vector3(p.accelerations[0].angular) for p in generic.points]
        assert [bits(r) for r in ours.accelerations.tolist()] == [bits(r)
                                                                  for r in expected_acc]
    else:
        assert ours.accelerations is None


@pytest.mark.parametrize('seed', range(20))
def test_cdr_to_reference_equals_the_generic_path(seed):
    # Valid references (the base joint, plausible values, increasing times) and defective
    # ones alike: the same TrajectoryReference, defect and message included.
    rng = random.Random(100 + seed)
    count = rng.randint(1, 40)
    msg = _message(rng, count, lambda i: (1, 1, seed % 2), names=[decoding.BASE_JOINT])
    if seed % 4 < 2:  # plausible: the reference's ranges, increasing times, finite
        for i, point in enumerate(msg.points):
            point.transforms[0].translation.x = rng.uniform(-5, 5)
            point.transforms[0].translation.y = rng.uniform(-5, 5)
            q = point.transforms[0].rotation
            yaw = rng.uniform(-4, 4)
            q.x, q.y, q.z, q.w = 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)
            for tw in list(point.velocities) + list(point.accelerations):
                tw.linear.x, tw.linear.y, tw.angular.z = (rng.uniform(-1, 1)
                                                          for _ in range(3))
            point.time_from_start.sec, point.time_from_start.nanosec = i, rng.randint(0, 9)
    data = serialize_message(msg)
    assert read_uniform(data) is not None
    expected = decoding.trajectory_to_reference(_generic(data), 1000)
    got = decoding.cdr_to_reference(data, 1000)
    assert _same_reference(got, expected)
    if seed % 4 < 2:
        assert got.valid and len(got.positions) == count
    # Refusals before any value is read: too many points, another joint.
    fewer = max(count - 1, 0)
    refused = decoding.cdr_to_reference(data, fewer)
    assert refused.cause == 'too_many_points'
    assert _same_reference(refused, decoding.trajectory_to_reference(_generic(data), fewer))
    other = serialize_message(_message(rng, 2, names=['base', 'arm']))
    assert _same_reference(decoding.cdr_to_reference(other, 1000),
                           decoding.trajectory_to_reference(_generic(other), 1000))


@pytest.mark.parametrize('counts', [
    lambda i: (2, 1, 1) if i == 3 else (1, 1, 1),   # an extra transform
    lambda i: (1, 0, 1) if i == 0 else (1, 1, 1),   # the first point without velocity
    lambda i: (1, 1, 0) if i == 5 else (1, 1, 1),   # one point without acceleration
    lambda i: (1, 1, 1) if i == 5 else (1, 1, 0),   # one point with
    lambda i: (1, 1, 2),                            # two accelerations each
    lambda i: (0, 0, 0),                            # empty points
])
def test_other_shapes_take_the_generic_path(counts):
    rng = random.Random(7)
    msg = _message(rng, 8, counts, names=[decoding.BASE_JOINT])
    data = serialize_message(msg)
    assert read_uniform(data) is None
    assert _same_reference(decoding.cdr_to_reference(data, 1000),
                           decoding.trajectory_to_reference(_generic(data), 1000))


def test_no_points_takes_the_generic_path():
    data = serialize_message(_message(random.Random(3), 0, names=[decoding.BASE_JOINT]))
    assert read_uniform(data) is None
    assert decoding.cdr_to_reference(data, 10).cause == \
        decoding.trajectory_to_reference(_generic(data), 10).cause


def test_truncated_padded_and_big_endian_bytes_give_none():
    rng = random.Random(11)
    data = serialize_message(_message(rng, 3, names=['base']))
    assert read_uniform(data) is not None
    for end in range(len(data)):
        assert read_uniform(data[:end]) is None, end
    assert read_uniform(data + b'\0' * 8) is None
    assert read_uniform(b'\0\0' + data[2:]) is None  # big-endian encapsulation
    # A count field that does not hold what the layout needs (a later point's transform
    # count set to 2 in place): None, not values read at the wrong offsets.
    broken = bytearray(data)
    first = read_uniform(data)
    at = len(data) - 184 + 0  # the last point's transforms count (points are 184 B)
    assert struct.unpack_from('<I', broken, at) == (1,)
    struct.pack_into('<I', broken, at, 2)
    assert read_uniform(bytes(broken)) is None
    assert first.time_from_start_ns.shape == (3,)


def test_read_string_hand_cases():
    # Hand-built CDR strings: a uint32 length counting the NUL, the bytes, the NUL.
    data = b'\0\1\0\0' + b'\3\0\0\0ab\0' + b'\0' + b'\0\0\0\0' + b'\1\0\0\0\0'
    assert read_string(data, 4) == ('ab', 11)
    with pytest.raises(ValueError, match='bad string of length 0 at 12'):
        read_string(data, 11)  # aligned to 12 first: length 0, no NUL
    assert read_string(data, 11, allow_zero_length=True) == ('', 16)
    assert read_string(data, 16) == ('', 21)  # '' as rclpy writes it: length 1, NUL
    assert read_string(b'\0\0\0\3ab\0', 0, struct.Struct('>I')) == ('ab', 7)
    for bad in (b'\3\0\0\0abc', b'\4\0\0\0ab\0', b'\3\0\0\0\xff\xfe\0'):
        with pytest.raises(ValueError):  # no NUL, past the end, not UTF-8
            read_string(bad, 0, allow_zero_length=True)


def test_a_frame_id_of_zero_length_takes_the_generic_path():
    rng = random.Random(5)
    msg = _message(rng, 2, names=['base'])
    msg.header.frame_id = ''
    data = serialize_message(msg)
    assert data[12:17] == b'\1\0\0\0\0' and read_uniform(data) is not None
    # Length 0 instead: what follows moves 4 bytes up to the first transform's count,
    # then 4 pad bytes put its doubles back at 44 (8-aligned after the header).
    assert data[36:44] == struct.pack('<II', 2, 1)  # points, first point's transforms
    zero = data[:12] + bytes(4) + data[20:44] + bytes(4) + data[44:]
    again = deserialize_message(zero, MultiDOFJointTrajectory)  # rclpy: '' and the rest
    assert again.header.frame_id == '' and again.joint_names == ['base']
    assert [bits(_vector3(p.transforms[0].translation) + _vector3(p.accelerations[0].angular))
            for p in again.points] == \
        [bits(_vector3(p.transforms[0].translation) + _vector3(p.accelerations[0].angular))
         for p in msg.points]
    # The bulk reader refuses it; the generic decoder (rosbags) judges: it refuses too.
    assert read_uniform(zero) is None
    assert decoding.cdr_to_reference(zero, 10).cause == 'undecodable'


def test_the_package_references_take_the_bulk_path():
    from omni_msgs_config import contract
    from omni_msgs_config.params import Config
    from omni_msgs_config.references import make_reference
    from omni_msgs_config.ros import conversions
    from omni_msgs_config.trajectory import TrajectoryReference

    for count, acc in ((201, True), (50, False), (1, True)):
        ref = TrajectoryReference.from_reference(make_reference(Config().reference),
                                                 10**18, 10_000_000, count,
                                                 contract.ODOM_FRAME, 10**18)
        if not acc:
            ref = TrajectoryReference(ref.start_ns, ref.time_from_start_ns, ref.positions,
                                      ref.velocities, (), ref.frame_id)
        data = serialize_message(conversions.reference_to_trajectory(ref))
        assert read_uniform(data) is not None
        assert _same_reference(decoding.cdr_to_reference(data, 1000),
                               decoding.trajectory_to_reference(_generic(data), 1000))


def _arrays(rng, n, defect=None):
    times = sorted(rng.sample(range(0, 10**12), n))
    pos = [[rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-20, 20)]
           for _ in range(n)]
    vel = [[rng.uniform(-5, 5) for _ in range(3)] for _ in range(n)]
    acc = [[rng.uniform(-50, 50) for _ in range(3)] for _ in range(n)]
    i = rng.randrange(n)
    if defect == 'nan_yaw':
        pos[i][2] = math.nan
    elif defect == 'inf_velocity':
        vel[i][1] = math.inf
    elif defect == 'far':
        pos[i][0] = 2.0e6
    elif defect == 'fast':
        vel[i][2] = -101.0
    elif defect == 'hard':
        acc[i][0] = 1.0e5
    elif defect == 'repeated_time' and n > 1:
        times[i] = times[i - 1] if i else times[1]
        times.sort()
    elif defect == 'negative_time':
        times[0] = -1
    elif defect == 'late_time':
        times[-1] = 10**15 + 1
    return times, pos, vel, acc


@pytest.mark.parametrize('defect', [None, 'nan_yaw', 'inf_velocity', 'far', 'fast', 'hard',
                                    'repeated_time', 'negative_time', 'late_time'])
@pytest.mark.parametrize('seed', range(6))
def test_from_arrays_equals_the_constructor(seed, defect):
    import numpy as np

    from omni_msgs_config.trajectory import TrajectoryReference

    rng = random.Random(seed)
    n = rng.choice([1, 2, rng.randint(3, 300)])
    times, pos, vel, acc = _arrays(rng, n, defect)
    for with_acc in (True, False):
        expected = TrajectoryReference(123, times, pos, vel, acc if with_acc else (), 'f')
        got = TrajectoryReference.from_arrays(
            123, np.array(times, dtype=np.int64), np.array(pos), np.array(vel),
            np.array(acc) if with_acc else None, 'f')
        assert _same_reference(got, expected)
        # The arrays are plausible unless a defect was put in (one the trajectory sees).
        seen = defect is not None and not (defect == 'repeated_time' and n == 1) and not (
            defect == 'hard' and not with_acc)
        assert got.valid == (not seen)
        # Exactly the constructor's tuples of floats and ints (the sampler indexes them).
        assert all(type(p) is tuple and all(type(v) is float for v in p)
                   for p in got.positions + got.velocities + got.accelerations)
        assert all(type(t) is int for t in got.time_from_start_ns)
