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

"""Messages decoded to the core types, by attribute or from raw CDR bytes: no message class.

The decoders read a message's fields by attribute only, so they take rclpy messages and
the messages ``rosbags`` deserializes from a bag (same field names) alike; the ``cdr_*``
readers take the serialized bytes. Nothing here imports rclpy or a message package: the
bag tools (``analyze_bag``, ``replay --deterministic``) decode with this module and run
without ROS. The encoders, which build rclpy messages, are in
:mod:`omni_msgs_config.ros.conversions`. Times are integer nanoseconds in the core.
Frames follow REP-103/105: an Odometry pose is in ``odom``, its twist in ``base_link``;
the core state is world-frame

    xi' = cos(psi) vx - sin(psi) vy,   eta' = sin(psi) vx + cos(psi) vy,   psi' = wz.
"""

from __future__ import annotations

import functools
import math
import struct
from typing import NamedTuple, Sequence

import numpy as np
from rosbags.typesys import get_typestore, Stores

from omni_msgs_config.contract import CONTROLLER_STATE_FIELDS
from omni_msgs_config.samples import OdometrySample, TOO_MANY_POINTS, ZERO_QUATERNION
from omni_msgs_config.trajectory import rejected_trajectory, TrajectoryReference, WRONG_JOINT
from omni_msgs_config.trajectory_cdr import read_string, read_uniform

#: Joint name of the planar base in a reference trajectory.
BASE_JOINT = 'base'

# Causes of a rejected wheel command (the plant counts them).
WRONG_SIZE = 'wrong_size'
NOT_FINITE = 'not_finite'
UNKNOWN_JOINT = 'unknown_joint'


class CommandError(ValueError):
    """A wheel command that must not reach the motors; ``cause`` names the defect."""

    def __init__(self, cause: str, message: str):
        super().__init__(message)
        self.cause = cause


# --- time ---------------------------------------------------------------------------

def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time (or Duration) -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


duration_to_ns = stamp_to_ns


# --- angles -------------------------------------------------------------------------

def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw in (-pi, pi] of a quaternion, not necessarily normalised.

    yaw = atan2(2(wz + xy), w^2 + x^2 - y^2 - z^2), which scales out the norm. A zero or
    non-finite quaternion has no yaw: NaN.
    """
    norm2 = x * x + y * y + z * z + w * w
    if not (math.isfinite(norm2) and norm2 > 0.0):
        return math.nan
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def _quaternion_defect(x: float, y: float, z: float, w: float) -> str:
    norm2 = x * x + y * y + z * z + w * w
    if norm2 == 0.0:
        return ZERO_QUATERNION
    if not math.isfinite(norm2):
        return f'not_finite quaternion ({x}, {y}, {z}, {w})'
    return ''


def cdr_header_stamp_ns(cdr: bytes) -> int:
    """Stamp (ns) of a serialized message whose first field is std_msgs/Header.

    CDR: a 4-byte encapsulation header (byte 1: 0 big, 1 little endian), then the
    header's builtin_interfaces/Time as int32 sec, uint32 nanosec. Reading it from the
    raw bytes costs far less than decoding the message.
    """
    order = '<' if cdr[1] == 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', cdr, 4)
    return sec * 1_000_000_000 + nanosec


# --- odometry -----------------------------------------------------------------------

def _sample(stamp_ns, frame_id, child_frame_id, px, py, qx, qy, qz, qw, vx, vy, wz,
            unused=(0.0, 0.0, 0.0, 0.0)):
    """World-frame OdometrySample of an Odometry's fields (pose in odom, twist in base_link).

    ``unused``: position z, linear z, angular x and y, which the planar state leaves out;
    a non-finite one is still a defect (the source is broken: rejected as not finite).
    """
    psi = quaternion_to_yaw(qx, qy, qz, qw)
    c, s = math.cos(psi), math.sin(psi)
    state = (px, py, psi, c * vx - s * vy, s * vx + c * vy, wz)
    defect = _quaternion_defect(qx, qy, qz, qw)
    if not defect and not all(map(math.isfinite, unused)):
        defect = f'not_finite (z, vz, wx, wy) = {tuple(unused)}'
    return OdometrySample(stamp_ns, state, frame_id, child_frame_id, defect)


def odometry_to_sample(msg) -> OdometrySample:
    """nav_msgs/Odometry -> world-frame OdometrySample (pose in odom, twist in base_link)."""
    pose, twist = msg.pose.pose, msg.twist.twist
    q = pose.orientation
    return _sample(stamp_to_ns(msg.header.stamp), msg.header.frame_id, msg.child_frame_id,
                   pose.position.x, pose.position.y, q.x, q.y, q.z, q.w,
                   twist.linear.x, twist.linear.y, twist.angular.z,
                   (pose.position.z, twist.linear.z, twist.angular.x, twist.angular.y))


class _OdometryLayout(NamedTuple):
    """Where an Odometry's fields lie for one pair of frame ids (absolute offsets)."""

    head: bytes  # the encapsulation header
    frames: bytes  # from the first frame id's length to the end of the second's bytes
    frames_end: int
    frame_id: str
    child_frame_id: str
    stamp: struct.Struct
    fields: struct.Struct  # position, orientation, (the 36 covariances skipped), twist
    pose_at: int


_U32_BY_ORDER = {'<': struct.Struct('<I'), '>': struct.Struct('>I')}

#: The layout of the last Odometry decoded: the next one with the same frame ids (the
#: rest of a topic's messages) is read with one unpack (bench/bench_tick_cost.py --parts).
_odometry_layout = None


def cdr_odometry_to_sample(cdr: bytes) -> OdometrySample:
    """Decode a serialized nav_msgs/Odometry (CDR) to the sample of :func:`odometry_to_sample`.

    Reads the fields the core needs straight from the bytes (rclpy's decoder, which builds
    every nested message and both 36-double covariances, costs about 0.18 ms per message
    here, this a few microseconds; bench/bench_realtime.py profile):
    after the 4-byte encapsulation header come the stamp (int32 sec, uint32 nanosec), the
    two frame ids (uint32 length with the terminating NUL, then the bytes, each aligned to
    4), then 8-aligned doubles: position (3), orientation (4), the pose covariance (36),
    linear (3) and angular (3) velocity. ValueError for bytes too short to be one.
    """
    global _odometry_layout
    layout = _odometry_layout
    if layout is not None and cdr[12:layout.frames_end] == layout.frames \
            and cdr[:4] == layout.head:
        # The frame ids of the previous message (a topic keeps its frames): one unpack.
        try:
            sec, nanosec = layout.stamp.unpack_from(cdr, 4)
            px, py, pz, qx, qy, qz, qw, vx, vy, vz, wx, wy, wz = \
                layout.fields.unpack_from(cdr, layout.pose_at)
        except struct.error as error:
            raise ValueError(f'not a serialized nav_msgs/Odometry: {error}') from None
        return _sample(sec * 1_000_000_000 + nanosec, layout.frame_id, layout.child_frame_id,
                       px, py, qx, qy, qz, qw, vx, vy, wz, (pz, vz, wx, wy))
    order = '<' if cdr[1] == 1 else '>'
    body = memoryview(cdr)[4:]  # CDR aligns relative to the end of the header
    try:
        sec, nanosec = struct.unpack_from(order + 'iI', body, 0)
        # An empty frame id may come as length 0 (no NUL): rclpy reads it as ''.
        u32 = _U32_BY_ORDER[order]
        frame_id, offset = read_string(body, 8, u32, allow_zero_length=True)
        child_frame_id, frames_end = read_string(body, offset, u32, allow_zero_length=True)
        offset = (frames_end + 7) & ~7
        px, py, pz, qx, qy, qz, qw = struct.unpack_from(order + '7d', body, offset)
        offset += (7 + 36) * 8
        vx, vy, vz, wx, wy, wz = struct.unpack_from(order + '6d', body, offset)
    except (struct.error, ValueError) as error:  # UnicodeDecodeError is a ValueError
        raise ValueError(f'not a serialized nav_msgs/Odometry: {error}') from None
    pose_at = 4 + offset - (7 + 36) * 8
    _odometry_layout = _OdometryLayout(
        bytes(cdr[:4]), bytes(cdr[12:4 + frames_end]), 4 + frames_end, frame_id, child_frame_id,
        struct.Struct(order + 'iI'), struct.Struct(order + '7d288x6d'), pose_at)
    return _sample(sec * 1_000_000_000 + nanosec, frame_id, child_frame_id, px, py, qx, qy, qz,
                   qw, vx, vy, wz, (pz, vz, wx, wy))


# --- reference trajectory -----------------------------------------------------------

def trajectory_to_reference(msg, max_points: int | None = None) -> TrajectoryReference:
    """trajectory_msgs/MultiDOFJointTrajectory -> TrajectoryReference (never raises).

    A message with more than ``max_points`` points is not decoded: the result is a
    rejected trajectory (cause ``too_many_points``), so its cost is bounded.

    The transforms, velocities and accelerations of all points are flattened in order,
    so a point with a missing or extra entry shows as unequal sizes; a point without
    accelerations drops them all (the cubic's are used). Yaw comes from the rotation
    quaternion (NaN for a zero quaternion, which the trajectory rejects as not finite).

    ``joint_names`` must be exactly ``[BASE_JOINT]`` (the platform is the one joint the
    contract knows): any other list, empty or naming another joint, is rejected whole
    (cause ``wrong_joint``) rather than driving the base with another joint's plan.
    """
    if max_points is not None and len(msg.points) > max_points:
        return rejected_trajectory(TOO_MANY_POINTS, f'{len(msg.points)} points, more than '
                                   f'max_reference_points = {max_points}',
                                   msg.header.frame_id)
    names = list(msg.joint_names)
    if names != [BASE_JOINT]:
        # A bounded excerpt: a hostile list may be long, its names huge.
        shown = [name[:40] for name in names[:3]] + (['...'] if len(names) > 3 else [])
        return rejected_trajectory(WRONG_JOINT, f'joint_names {shown} ({len(names)} names), '
                                   f'expected [{BASE_JOINT!r}]', msg.header.frame_id)
    times, positions, velocities, accelerations = [], [], [], []
    all_have_acc = True
    for point in msg.points:
        times.append(duration_to_ns(point.time_from_start))
        for tf in point.transforms:
            q = tf.rotation
            positions.append((tf.translation.x, tf.translation.y,
                              quaternion_to_yaw(q.x, q.y, q.z, q.w)))
        for tw in point.velocities:
            velocities.append((tw.linear.x, tw.linear.y, tw.angular.z))
        if len(point.accelerations) == 0:
            all_have_acc = False
        for tw in point.accelerations:
            accelerations.append((tw.linear.x, tw.linear.y, tw.angular.z))
    return TrajectoryReference(stamp_to_ns(msg.header.stamp), times, positions, velocities,
                               accelerations if all_have_acc else (), msg.header.frame_id)


def uniform_to_reference(uniform, max_points: int | None = None) -> TrajectoryReference:
    """:func:`trajectory_to_reference` of a message read by ``trajectory_cdr.read_uniform``.

    The same checks, messages and values (yaw by :func:`quaternion_to_yaw` point by
    point), from the arrays instead of a message's objects.
    """
    n = len(uniform.time_from_start_ns)
    if max_points is not None and n > max_points:
        return rejected_trajectory(TOO_MANY_POINTS, f'{n} points, more than '
                                   f'max_reference_points = {max_points}', uniform.frame_id)
    names = list(uniform.joint_names)
    if names != [BASE_JOINT]:
        shown = [name[:40] for name in names[:3]] + (['...'] if len(names) > 3 else [])
        return rejected_trajectory(WRONG_JOINT, f'joint_names {shown} ({len(names)} names), '
                                   f'expected [{BASE_JOINT!r}]', uniform.frame_id)
    tf = uniform.transforms
    x, y, z, w = tf[:, 3], tf[:, 4], tf[:, 5], tf[:, 6]
    # quaternion_to_yaw's expression elementwise (IEEE arithmetic: the same doubles; an
    # overflow gives inf silently, as Python's floats do), its atan2 from math point by
    # point (numpy's may differ in the last bit).
    with np.errstate(all='ignore'):
        norm2 = x * x + y * y + z * z + w * w
        has_yaw = (np.isfinite(norm2) & (norm2 > 0.0)).tolist()
        numerator = (2.0 * (w * z + x * y)).tolist()
        denominator = (w * w + x * x - y * y - z * z).tolist()
    atan2, nan = math.atan2, math.nan
    yaw = [atan2(a, b) if ok else nan for a, b, ok in zip(numerator, denominator, has_yaw)]
    positions = np.column_stack([tf[:, 0], tf[:, 1], np.array(yaw, dtype=float)])
    accelerations = None if uniform.accelerations is None else \
        uniform.accelerations[:, [0, 1, 5]]
    return TrajectoryReference.from_arrays(uniform.stamp_ns, uniform.time_from_start_ns,
                                           positions, uniform.velocities[:, [0, 1, 5]],
                                           accelerations, uniform.frame_id)


#: Bytes of one point in CDR with one transform, velocity and acceleration: 184. A
#: message longer than ``max_points * MAX_POINT_BYTES`` (plus a header allowance) cannot
#: hold ``max_points`` such points and is refused before decoding.
MAX_POINT_BYTES = 256
_HEADER_BYTES = 4096
_TRAJECTORY_TYPE = 'trajectory_msgs/msg/MultiDOFJointTrajectory'


@functools.lru_cache(maxsize=1)
def _jazzy_typestore():
    # Built on first use (a fraction of a second), not at import.
    return get_typestore(Stores.ROS2_JAZZY)


def cdr_to_reference(data: bytes, max_points: int) -> TrajectoryReference:
    """Decode a serialized MultiDOFJointTrajectory (CDR) to a TrajectoryReference; never raise.

    The size is checked before anything is decoded. A message whose points all have one
    layout (every one the package sends) is read in bulk (``trajectory_cdr.read_uniform``,
    then :func:`uniform_to_reference`); any other goes to rosbags' pure-Python decoder,
    which judges it. Same result either way (test/test_trajectory_cdr.py).
    """
    if len(data) > max_points * MAX_POINT_BYTES + _HEADER_BYTES:
        return rejected_trajectory(TOO_MANY_POINTS, f'{len(data)} bytes: more than '
                                   f'max_reference_points = {max_points} points can take')
    uniform = read_uniform(data)
    if uniform is not None:
        return uniform_to_reference(uniform, max_points)
    try:
        msg = _jazzy_typestore().deserialize_cdr(bytes(data), _TRAJECTORY_TYPE)
    except Exception as error:  # noqa: B902 -- any undecodable message is one rejection
        return rejected_trajectory('undecodable', f'not a {_TRAJECTORY_TYPE}: '
                                   f'{type(error).__name__}: {error}')
    return trajectory_to_reference(msg, max_points)


# --- wheel torques, controller state, diagnostics ------------------------------------

def joint_state_to_torques(msg, wheel_names: Sequence[str]) -> tuple:
    """sensor_msgs/JointState -> torques in ``wheel_names`` order; CommandError if unsafe.

    Named efforts are matched by name (any order); an unnamed message must list one
    effort per wheel in order. Wrong size, unknown or missing names and NaN/inf raise
    :class:`CommandError` with the cause.
    """
    effort = [float(e) for e in msg.effort]
    names = list(msg.name)
    if names:
        if len(names) != len(effort):
            raise CommandError(WRONG_SIZE, f'{len(names)} names but {len(effort)} efforts')
        if len(names) != len(wheel_names):
            raise CommandError(WRONG_SIZE, f'{len(names)} joints for {len(wheel_names)} wheels')
        by_name = dict(zip(names, effort))
        missing = [n for n in wheel_names if n not in by_name]
        extra = [n for n in names if n not in wheel_names]
        if missing or extra or len(by_name) != len(names):
            raise CommandError(UNKNOWN_JOINT, f'joint names {names} do not match wheel_names '
                               f'{list(wheel_names)}')
        effort = [by_name[n] for n in wheel_names]
    elif len(effort) != len(wheel_names):
        raise CommandError(WRONG_SIZE, f'{len(effort)} efforts for {len(wheel_names)} wheels')
    if not all(math.isfinite(e) for e in effort):
        raise CommandError(NOT_FINITE, f'effort not finite: {effort}')
    return tuple(effort)


def controller_state_to_dict(msg) -> dict:
    """controller_state -> {label: value}, reading the labels from the layout."""
    labels = msg.layout.dim[0].label.split() if msg.layout.dim else CONTROLLER_STATE_FIELDS
    return dict(zip(labels, msg.data))


def diagnostic_values(msg) -> dict:
    """{status name: {key: value}} of a DiagnosticArray (for tests and tools)."""
    return {s.name: {kv.key: kv.value for kv in s.values} for s in msg.status}
