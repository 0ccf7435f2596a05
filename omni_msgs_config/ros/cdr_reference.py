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


"""Pre-serialized CDR of the reference node's messages: the trajectory chunk and the path.

A chunk (trajectory_msgs/MultiDOFJointTrajectory) and the visualization path
(nav_msgs/Path) keep their shape within a run (the same frame id, joint name and number
of points every publish), so, as the per-period messages of :mod:`cdr`, their bytes are
laid out once and each publish writes only the stamps and numbers in place. Building a
201-point message of Python objects and serializing it took ~15 ms of the one executor
thread of ``sim`` (several 2 ms control periods at 500 Hz, issue 17.4); writing the
bytes takes well under a millisecond.

Plain Python (``struct``) on :class:`cdr.CdrWriter`'s layout rules. Tested bit for bit
against rclpy's ``serialize_message`` of ``conversions.reference_to_trajectory`` and of
the node's ``reference_path`` (test/test_cdr_reference.py).
"""

from __future__ import annotations

import math
import struct
from typing import Sequence

from omni_msgs_config.ros.cdr import CdrWriter

_NS_PER_S = 1_000_000_000
_STAMP = struct.Struct('<iI')
_POSE = struct.Struct('<7d')
_TWIST = struct.Struct('<6d')


class TrajectoryEncoder:
    """MultiDOFJointTrajectory of ``count`` points of one joint, as CDR bytes.

    The bytes of ``conversions.reference_to_trajectory(reference, joint_name=joint_name)``
    for a TrajectoryReference of ``count`` points in ``frame_id``, with accelerations
    (one per point) or without (``with_accelerations`` False): per point one transform
    (x, y, 0; the yaw's quaternion), one velocity twist, the acceleration twist or none,
    and time_from_start.
    """

    def __init__(self, count: int, frame_id: str, joint_name: str,
                 with_accelerations: bool):
        w = CdrWriter()
        self._stamp_at = w.header(frame_id)
        w.pack('I', 1)
        w.string(joint_name)
        w.pack('I', count)
        self._points = []  # (transform, velocity, acceleration or None, duration) offsets
        for _ in range(count):
            w.pack('I', 1)
            transform = w.doubles([0.0] * 7, sequence=False)
            w.pack('I', 1)  # one velocity twist
            velocity = w.doubles([0.0] * 6, sequence=False)
            if with_accelerations:
                w.pack('I', 1)
                acceleration = w.doubles([0.0] * 6, sequence=False)
            else:
                w.pack('I', 0)
                acceleration = None
            duration = w.pack('iI', 0, 0)
            self._points.append((transform, velocity, acceleration, duration))
        self.shape = (count, frame_id, joint_name, with_accelerations)
        self.buffer, self.padding = w.buffer, tuple(w.padding)

    def fits(self, reference) -> bool:
        """Tell whether ``reference`` (a TrajectoryReference) has this encoder's shape."""
        return self.shape[:2] == (len(reference.time_from_start_ns), reference.frame_id) \
            and bool(reference.accelerations) == self.shape[3]

    def encode(self, reference, stamp_ns: int | None = None) -> bytes:
        """Return the message of ``reference`` (header.stamp: its start, or ``stamp_ns``)."""
        if not self.fits(reference):
            raise ValueError(f'a trajectory of {len(reference.time_from_start_ns)} points in '
                             f'{reference.frame_id!r} for an encoder of shape {self.shape}')
        buffer = self.buffer
        start = reference.start_ns if stamp_ns is None else stamp_ns
        _STAMP.pack_into(buffer, self._stamp_at, *divmod(int(start), _NS_PER_S))
        accelerations = reference.accelerations or (None,) * len(self._points)
        sin, cos, pose, twist, stamp = math.sin, math.cos, _POSE.pack_into, \
            _TWIST.pack_into, _STAMP.pack_into
        for (at_tf, at_vel, at_acc, at_t), t_ns, pos, vel, acc in zip(
                self._points, reference.time_from_start_ns, reference.positions,
                reference.velocities, accelerations):
            # The expressions of conversions.reference_to_trajectory (yaw_to_quaternion,
            # _twist), so that both give the same doubles.
            yaw = pos[2]
            pose(buffer, at_tf, pos[0], pos[1], 0.0, 0.0, 0.0, sin(0.5 * yaw), cos(0.5 * yaw))
            twist(buffer, at_vel, vel[0], vel[1], 0.0, 0.0, 0.0, vel[2])
            if at_acc is not None:
                twist(buffer, at_acc, acc[0], acc[1], 0.0, 0.0, 0.0, acc[2])
            stamp(buffer, at_t, *divmod(int(t_ns), _NS_PER_S))
        return bytes(buffer)


class PathEncoder:
    """nav_msgs/Path of ``count`` poses, every one stamped and in ``frame_id``, as CDR.

    The bytes of a Path whose header and every PoseStamped's header carry ``frame_id``,
    the poses at (x, y, 0) turned by yaw about z (``conversions.yaw_to_quaternion``).
    """

    def __init__(self, count: int, frame_id: str):
        w = CdrWriter()
        self._stamp_at = w.header(frame_id)
        w.pack('I', count)
        self._poses = []  # (stamp, pose) offsets
        for _ in range(count):
            stamp = w.header(frame_id)
            self._poses.append((stamp, w.doubles([0.0] * 7, sequence=False)))
        self.count = count
        self.buffer, self.padding = w.buffer, tuple(w.padding)

    def encode(self, stamp_ns: int, stamps_ns: Sequence[int],
               positions: Sequence[Sequence[float]]) -> bytes:
        """Return the path stamped ``stamp_ns``: poses (x, y, yaw) at ``stamps_ns`` (ns)."""
        if not len(stamps_ns) == len(positions) == self.count:
            raise ValueError(f'{len(stamps_ns)} stamps and {len(positions)} poses for a '
                             f'path of {self.count}')
        buffer = self.buffer
        _STAMP.pack_into(buffer, self._stamp_at, *divmod(int(stamp_ns), _NS_PER_S))
        sin, cos, pose, stamp = math.sin, math.cos, _POSE.pack_into, _STAMP.pack_into
        for (at_stamp, at_pose), t_ns, (x, y, yaw) in zip(self._poses, stamps_ns, positions):
            stamp(buffer, at_stamp, *divmod(int(t_ns), _NS_PER_S))
            pose(buffer, at_pose, x, y, 0.0, 0.0, 0.0, sin(0.5 * yaw), cos(0.5 * yaw))
        return bytes(buffer)
