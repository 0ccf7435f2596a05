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


"""The reference node's pre-serialized CDR against rclpy's serializer, bit for bit.

As test_cdr: the encoders' bytes equal ``rclpy.serialization.serialize_message`` of the
message built of Python objects (``conversions.reference_to_trajectory``; a Path built
here) at every byte but the alignment padding, and deserialize to the same fields,
doubles compared by their bits. Random values include NaN, infinities, -0.0 and
subnormals; random frame ids and joint names give every alignment; each encoder encodes
several times (updated in place, every encode stands alone).
"""

import math
import random

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from test_cdr import assert_same_bytes, bits, random_double, random_name, random_stamp_ns, \
    stamp_ns_of
from trajectory_msgs.msg import MultiDOFJointTrajectory

from omni_msgs_config.ros import cdr_reference, conversions
from omni_msgs_config.trajectory import TrajectoryReference


def _triples(rng, count):
    # The yaw finite or NaN: math.sin of an infinity raises (as yaw_to_quaternion does).
    triples = [tuple(random_double(rng) for _ in range(3)) for _ in range(count)]
    return [(x, y, yaw if not math.isinf(yaw) else math.nan) for x, y, yaw in triples]


def _trajectory(rng, count, frame_id, with_accelerations):
    # Built field by field, not by the constructor: it unwraps the yaw, and a NaN
    # there would make the trajectory defective; the encoder writes what it holds.
    traj = TrajectoryReference.__new__(TrajectoryReference)
    traj.start_ns = random_stamp_ns(rng)
    traj.time_from_start_ns = tuple(sorted(rng.randint(0, 2**40) for _ in range(count)))
    traj.positions, traj.velocities = _triples(rng, count), _triples(rng, count)
    traj.accelerations = tuple(_triples(rng, count)) if with_accelerations else ()
    traj.frame_id = frame_id
    return traj


@pytest.mark.parametrize('seed', range(30))
def test_trajectory_encoder_matches_serialize_message(seed):
    rng = random.Random(seed)
    count, frame_id, joint = rng.randint(1, 12), random_name(rng, 20), random_name(rng)
    with_accelerations = seed % 3 != 0
    encoder = cdr_reference.TrajectoryEncoder(count, frame_id, joint, with_accelerations)
    for _ in range(3):
        traj = _trajectory(rng, count, frame_id, with_accelerations)
        ours = encoder.encode(traj)
        msg = conversions.reference_to_trajectory(traj, joint_name=joint)
        assert_same_bytes(ours, encoder, serialize_message(msg))
        back = deserialize_message(ours, MultiDOFJointTrajectory)
        assert stamp_ns_of(back.header.stamp) == traj.start_ns
        assert back.header.frame_id == frame_id and list(back.joint_names) == [joint]
        assert len(back.points) == count
        for point, t_ns, pos, vel, acc in zip(back.points, traj.time_from_start_ns,
                                              traj.positions, traj.velocities,
                                              traj.accelerations or [None] * count):
            assert stamp_ns_of(point.time_from_start) == t_ns
            (tf,) = point.transforms
            assert bits([tf.translation.x, tf.translation.y]) == bits(pos[:2])
            (twist,) = point.velocities
            assert bits([twist.linear.x, twist.linear.y, twist.angular.z]) == bits(vel)
            if acc is None:
                assert len(point.accelerations) == 0
            else:
                (twist,) = point.accelerations
                assert bits([twist.linear.x, twist.linear.y, twist.angular.z]) == bits(acc)


def test_trajectory_encoder_refuses_another_shape():
    rng = random.Random(0)
    encoder = cdr_reference.TrajectoryEncoder(3, 'odom', 'base', True)
    assert encoder.fits(_trajectory(rng, 3, 'odom', True))
    for other in (_trajectory(rng, 4, 'odom', True), _trajectory(rng, 3, 'map', True),
                  _trajectory(rng, 3, 'odom', False)):
        assert not encoder.fits(other)
        with pytest.raises(ValueError, match='encoder of shape'):
            encoder.encode(other)


def _path(stamp_ns, stamps_ns, positions, frame_id):
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = conversions.ns_to_stamp(stamp_ns)
    for t_ns, (x, y, yaw) in zip(stamps_ns, positions):
        pose = PoseStamped()
        pose.header.frame_id = frame_id
        pose.header.stamp = conversions.ns_to_stamp(t_ns)
        pose.pose.position.x, pose.pose.position.y = x, y
        q = pose.pose.orientation
        q.x, q.y, q.z, q.w = conversions.yaw_to_quaternion(yaw)
        msg.poses.append(pose)
    return msg


@pytest.mark.parametrize('seed', range(30))
def test_path_encoder_matches_serialize_message(seed):
    rng = random.Random(seed)
    count, frame_id = rng.randint(1, 12), random_name(rng, 20)
    encoder = cdr_reference.PathEncoder(count, frame_id)
    for _ in range(3):
        stamp_ns = random_stamp_ns(rng)
        stamps = [random_stamp_ns(rng) for _ in range(count)]
        positions = _triples(rng, count)
        ours = encoder.encode(stamp_ns, stamps, positions)
        msg = _path(stamp_ns, stamps, positions, frame_id)
        assert_same_bytes(ours, encoder, serialize_message(msg))
        back = deserialize_message(ours, Path)
        assert stamp_ns_of(back.header.stamp) == stamp_ns and back.header.frame_id == frame_id
        assert len(back.poses) == count
        for pose, t_ns, (x, y, yaw) in zip(back.poses, stamps, positions):
            assert stamp_ns_of(pose.header.stamp) == t_ns
            assert pose.header.frame_id == frame_id
            q = pose.pose.orientation
            assert bits([pose.pose.position.x, pose.pose.position.y, q.z, q.w]) == \
                bits([x, y, *conversions.yaw_to_quaternion(yaw)[2:]])


def test_path_encoder_refuses_a_wrong_count():
    encoder = cdr_reference.PathEncoder(3, 'odom')
    with pytest.raises(ValueError, match='2 stamps and 2 poses for a path of 3'):
        encoder.encode(0, [0, 1], [(0.0, 0.0, 0.0)] * 2)


def test_the_reference_node_publishes_the_bytes_of_its_messages(context):
    # The node's path and chunk bytes against serialize_message of the messages it built
    # before (reference_path; conversions.reference_to_trajectory of the same chunk).
    from rclpy.parameter import Parameter

    from omni_msgs_config import contract
    from omni_sim_plant.reference_node import ReferenceNode
    node = ReferenceNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('path_rate', value=5.0)])
    try:
        for now_ns in (0, 1_234_567_891, 7_000_000_003):
            ours = node.reference_path_cdr(now_ns)
            assert_same_bytes(ours, node._path_encoder,
                              serialize_message(node.reference_path(now_ns)))
        assert len(deserialize_message(ours, Path).poses) == 201
        traj = TrajectoryReference.from_reference(node.reference, 1_220_000_000,
                                                  node.step_ns, node.count,
                                                  contract.ODOM_FRAME, node.origin_ns)
        encoder = node._chunk_encoder
        assert encoder is not None and encoder.fits(traj)
        assert_same_bytes(encoder.encode(traj), encoder,
                          serialize_message(conversions.reference_to_trajectory(traj)))
    finally:
        node.destroy_node()


@pytest.mark.parametrize('seed', range(30))
def test_rolling_path_encoder_matches_serialize_message(seed):
    # Frame ids of every length mod 8 put the first pose 8-aligned or 4 bytes off; more
    # poses than max_poses drop the oldest.
    rng = random.Random(seed)
    frame_id, max_poses = random_name(rng, 20), rng.randint(1, 6)
    encoder = cdr_reference.RollingPathEncoder(frame_id, max_poses)
    kept = []
    for _ in range(4):
        stamp_ns = random_stamp_ns(rng)
        ours = encoder.encode(stamp_ns)
        msg = _path(stamp_ns, [p[0] for p in kept], [p[1:] for p in kept], frame_id)
        assert_same_bytes(ours, encoder, serialize_message(msg))
        back = deserialize_message(ours, Path)
        assert stamp_ns_of(back.header.stamp) == stamp_ns and back.header.frame_id == frame_id
        assert len(back.poses) == len(encoder) == len(kept)
        for pose, (t_ns, x, y, yaw) in zip(back.poses, kept):
            assert stamp_ns_of(pose.header.stamp) == t_ns
            q = pose.pose.orientation
            assert bits([pose.pose.position.x, pose.pose.position.y, q.z, q.w]) == \
                bits([x, y, *conversions.yaw_to_quaternion(yaw)[2:]])
        for _ in range(rng.randint(0, 4)):
            pose = (random_stamp_ns(rng), *_triples(rng, 1)[0])
            encoder.add(*pose)
            kept = (kept + [pose])[-max_poses:]


def test_the_plant_publishes_the_bytes_of_its_driven_path(context):
    # Poses fed between publishes, more than path_length in all: the bytes equal
    # serialize_message of driven_path (the Path of the sampler's poses) every time.
    from rclpy.parameter import Parameter

    from omni_sim_plant.plant_node import PlantNode
    node = PlantNode(context=context, parameter_overrides=[
        Parameter('path_length', value=5), Parameter('visualization_rate', value=1.0)])
    try:
        rng = random.Random(3)
        stamp_ns = 0
        for fed in (0, 2, 1, 4, 7):
            for _ in range(fed):
                stamp_ns += rng.randint(1, 10**9)
                node._path.add(stamp_ns, *_triples(rng, 1)[0])
            ours = node.driven_path_cdr()
            assert_same_bytes(ours, node._path_cdr, serialize_message(node.driven_path()))
        assert len(deserialize_message(ours, Path).poses) == 5
    finally:
        node.destroy_node()


class _Defective:
    """A reference whose samples the trajectory finds defective (NaN, or too fast)."""

    def __init__(self, core, bad):
        self.core, self.bad = core, bad

    def sample(self, t):
        s = self.core.sample(t)
        return s._replace(velocity=(self.bad, *s.velocity[1:])) if t > 0.5 else s


class _Wrapped:
    """A reference whose yaw jumps at +-pi (math.remainder): the trajectory unwraps it."""

    def __init__(self, core):
        self.core = core

    def sample(self, t):
        s = self.core.sample(t)
        return s._replace(position=(*s.position[:2], math.remainder(4.0 * t, 2 * math.pi)))


@pytest.mark.parametrize('kind', ['circle', 'figure_eight', 'constant'])
def test_the_reference_node_chunk_bytes_are_those_of_its_trajectory(context, kind):
    # chunk_cdr's fast path (no TrajectoryReference) against serialize_message of the
    # message conversions.reference_to_trajectory builds of the node's TrajectoryReference,
    # with a yaw that jumps at +-pi (unwrapped the trajectory's way); a defective reference
    # too (NaN, a speed beyond the plausibility limit: no unwrapping) takes the
    # trajectory's path, the same bytes.
    from rclpy.parameter import Parameter

    from omni_sim_plant.reference_node import ReferenceNode
    node = ReferenceNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('reference.type', value=kind)])
    try:
        core = node.reference
        for reference in (core, _Wrapped(core), _Defective(_Wrapped(core), math.nan),
                          _Defective(_Wrapped(core), 1e3), core):
            node.reference = reference
            for now_ns in (0, 1_234_567_891, 77_777_777_777, 1_000_000_000_003):
                ours = node.chunk_cdr(now_ns)
                expected = serialize_message(conversions.reference_to_trajectory(
                    node.chunk(now_ns)))
                assert_same_bytes(ours, node._chunk_encoder, expected)
                assert len(ours) == len(expected)
    finally:
        node.destroy_node()
