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


"""Pre-serialized CDR of the long messages of the sim: trajectory chunk, paths.

The reference node's chunk (trajectory_msgs/MultiDOFJointTrajectory) and its
visualization path (nav_msgs/Path) keep their shape within a run (the same frame id,
joint name and number of points every publish), so, as the per-period messages of
:mod:`cdr`, their bytes are laid out once and each publish writes only the stamps and
numbers in place. Building a
201-point message of Python objects and serializing it took ~15 ms of the one executor
thread of ``sim`` (several 2 ms control periods at 500 Hz, issue 17.4); writing the
bytes takes well under a millisecond. The plant's driven path (up to 2000 poses, ~11 ms
to serialize whole) is serialized a pose at a time as the poses come
(:class:`RollingPathEncoder`).

Plain Python (``struct``) on :class:`cdr.CdrWriter`'s layout rules. Tested bit for bit
against rclpy's ``serialize_message`` of ``conversions.reference_to_trajectory`` and of
Path messages built of Python objects (test/test_cdr_reference.py).
"""

from __future__ import annotations

from collections import deque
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
        return self.encode_points(reference.start_ns if stamp_ns is None else stamp_ns,
                                  reference.time_from_start_ns, reference.positions,
                                  reference.velocities, reference.accelerations)

    def encode_points(self, stamp_ns: int, times_ns, positions, velocities,
                      accelerations=()) -> bytes:
        """Return the message of these points (one each, as the encoder's shape has them).

        ``positions``, ``velocities`` and ``accelerations``: (x, y, yaw) triples, one per
        point, or no accelerations for an encoder without them.
        """
        if not len(times_ns) == len(positions) == len(velocities) == len(self._points) \
                or bool(accelerations) != self.shape[3] \
                or (accelerations and len(accelerations) != len(self._points)):
            raise ValueError(f'{len(times_ns)} points for an encoder of shape {self.shape}')
        buffer = self.buffer
        _STAMP.pack_into(buffer, self._stamp_at, *divmod(int(stamp_ns), _NS_PER_S))
        accelerations = accelerations or (None,) * len(self._points)
        sin, cos, pose, twist, stamp = math.sin, math.cos, _POSE.pack_into, \
            _TWIST.pack_into, _STAMP.pack_into
        for (at_tf, at_vel, at_acc, at_t), t_ns, pos, vel, acc in zip(
                self._points, times_ns, positions, velocities, accelerations):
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


class RollingPathEncoder:
    """nav_msgs/Path of the newest ``max_poses`` poses added, as CDR (the driven path).

    Each pose (stamped, in ``frame_id``, at (x, y, 0) turned by yaw about z) is
    serialized once, when it is added; a publish joins the kept poses' bytes behind the
    header. Every PoseStamped ends 8-aligned (its pose doubles), so all but the first
    start 8-aligned and keep their bytes as they move up; the first is written again
    when the header leaves it 4 bytes off (a frame id of 4k + 1..4 characters, not 'odom').
    """

    def __init__(self, frame_id: str, max_poses: int):
        w = CdrWriter()
        self._stamp_at = w.header(frame_id)
        self._count_at = w.pack('I', 0)
        self._header, self._header_padding = w.buffer, tuple(w.padding)
        self._phase = (len(w.buffer) - 4) % 8  # of the first pose's start
        name = frame_id.encode()
        self._frame = struct.pack('<I', len(name) + 1) + name + b'\x00'  # after the stamp
        # Pose doubles 8-aligned: the padding after the frame id, by the start's phase.
        self._pad = {phase: -(phase + 8 + len(self._frame)) % 8 for phase in (0, 4)}
        self._blocks = deque(maxlen=int(max_poses))
        self._first = deque(maxlen=int(max_poses))  # the poses, for the first one's bytes

    def __len__(self) -> int:
        """Return the number of poses kept."""
        return len(self._blocks)

    def _block(self, phase, stamp_ns, x, y, yaw) -> bytes:
        return b''.join((_STAMP.pack(*divmod(int(stamp_ns), _NS_PER_S)), self._frame,
                         bytes(self._pad[phase]),
                         _POSE.pack(x, y, 0.0, 0.0, 0.0, math.sin(0.5 * yaw),
                                    math.cos(0.5 * yaw))))

    def add(self, stamp_ns: int, x: float, y: float, yaw: float):
        """Keep a pose (x, y, yaw) stamped ``stamp_ns`` (ns); the oldest goes beyond max."""
        self._blocks.append(self._block(0, stamp_ns, x, y, yaw))
        if self._phase:
            self._first.append((stamp_ns, x, y, yaw))

    @property
    def padding(self) -> tuple:
        """Absolute offsets of the alignment bytes of the message :meth:`encode` returns."""
        offsets = list(self._header_padding)
        at = len(self._header)
        for k, block in enumerate(self._blocks):
            phase = self._phase if k == 0 else 0
            start = at + 8 + len(self._frame)
            offsets.extend(range(start, start + self._pad[phase]))
            at = start + self._pad[phase] + _POSE.size
        return tuple(offsets)

    def encode(self, stamp_ns: int) -> bytes:
        """Return the path of the kept poses stamped ``stamp_ns`` (ns)."""
        header = self._header
        _STAMP.pack_into(header, self._stamp_at, *divmod(int(stamp_ns), _NS_PER_S))
        struct.pack_into('<I', header, self._count_at, len(self._blocks))
        if not self._blocks or not self._phase:
            return b''.join((header, *self._blocks))
        blocks = iter(self._blocks)
        next(blocks)
        return b''.join((header, self._block(self._phase, *self._first[0]), *blocks))
