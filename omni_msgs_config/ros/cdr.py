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

"""Pre-serialized CDR of the per-period messages: laid out once, updated in place.

The control loop's messages have a fixed shape within a run (the same frame ids, joint
names and lengths every period), so their serialized bytes are laid out once and each
period writes only the stamp and the numbers into them with ``struct.pack_into``; the
publisher takes the bytes as they are (rclpy ``Publisher.publish`` accepts ``bytes`` and
hands them to ``publish_raw``: ros2/rclpy ``rclpy/rclpy/publisher.py``, Jazzy 7.1). That
skips building a message object and rclpy's C conversion of it, most of the cost of an
idiomatic publish from Python (bench/bench_tick_cost.py --parts).

Layout (XCDR1, the encoding rmw_fastrtps and rmw_cyclonedds use for these types): a
4-byte encapsulation header (``00 01 00 00``: plain CDR, little endian), then the fields
in declaration order, each primitive aligned to its size relative to the end of the
header; a string is a uint32 length counting the terminating NUL, the bytes and the NUL;
a sequence a uint32 count and its elements. Padding bytes are zero here (rmw leaves them
undefined; a reader skips them). :func:`cdr_joint_state` reads a sensor_msgs/JointState
the same way (the plant's raw subscription of wheel torques), its strings with the core's
one CDR string reader, ``trajectory_cdr.read_string``.

Plain Python (``struct``): no rclpy and no message package. Tested bit for bit against
rclpy's ``serialize_message``/``deserialize_message`` (test/test_cdr.py).
"""

from __future__ import annotations

import math
import struct
from typing import NamedTuple, Sequence

from omni_msgs_config.trajectory_cdr import read_string

#: Encapsulation header: CDR, little endian, no options.
CDR_LE = b'\x00\x01\x00\x00'
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_ZEROS = tuple(bytes(n) for n in range(8))
_NS_PER_S = 1_000_000_000
#: controller_state's values (CONTROLLER_STATE_FIELDS): stamp sec, nanosec, engaged, 12.
CONTROLLER_STATE_SIZE = 15
_NAN12 = (math.nan,) * 12


class CdrWriter:
    """Build a message's CDR once (not on the hot path); remember where fields went."""

    def __init__(self):
        self.buffer = bytearray(CDR_LE)
        self.padding = []  # absolute offsets of the alignment bytes

    @property
    def offset(self) -> int:
        """Absolute offset of the next byte."""
        return len(self.buffer)

    def align(self, size: int):
        """Pad with zeros to a multiple of ``size`` relative to the end of the header."""
        pad = -(len(self.buffer) - 4) % size
        self.padding.extend(range(len(self.buffer), len(self.buffer) + pad))
        self.buffer += bytes(pad)

    def pack(self, fmt: str, *values, align: int = 4) -> int:
        """Append ``values`` packed little endian as ``fmt``; return their offset."""
        self.align(align)
        at = len(self.buffer)
        self.buffer += struct.pack('<' + fmt, *values)
        return at

    def string(self, text: str):
        """Append a string: uint32 length with the NUL, the UTF-8 bytes, the NUL."""
        data = text.encode()
        buffer = self.buffer
        at = len(buffer)
        pad = -(at - 4) % 4
        if pad:  # inline align(4): diagnostic_array writes some 80 strings a report
            self.padding.extend(range(at, at + pad))
            buffer += _ZEROS[pad]
        buffer += _U32.pack(len(data) + 1)
        buffer += data
        buffer.append(0)

    def doubles(self, values: Sequence[float], sequence: bool = True) -> int:
        """Append doubles, a sequence with its uint32 count; return the first one's offset."""
        if sequence:
            self.pack('I', len(values))
        self.align(8)
        at = len(self.buffer)
        self.buffer += struct.pack(f'<{len(values)}d', *values)
        return at

    def header(self, frame_id: str) -> int:
        """Append std_msgs/Header with a zero stamp; return the stamp's offset."""
        at = self.pack('iI', 0, 0)
        self.string(frame_id)
        return at


def split_stamp(stamp_ns: int) -> tuple:
    """Integer ns -> (sec, nanosec) of builtin_interfaces/Time (nanosec in [0, 1e9))."""
    return divmod(int(stamp_ns), _NS_PER_S)


class ClockEncoder:
    """rosgraph_msgs/Clock (one builtin_interfaces/Time) as CDR bytes."""

    def __init__(self):
        w = CdrWriter()
        self._stamp_at = w.pack('iI', 0, 0)
        self.buffer, self.padding = w.buffer, tuple(w.padding)

    def encode(self, stamp_ns: int) -> bytes:
        """Return the message of the time ``stamp_ns`` (ns)."""
        sec, nanosec = divmod(int(stamp_ns), _NS_PER_S)
        _STAMP.pack_into(self.buffer, self._stamp_at, sec, nanosec)
        return bytes(self.buffer)


class JointStateEncoder:
    """sensor_msgs/JointState of ``names`` with efforts only, as CDR bytes.

    The bytes of ``conversions.torques_to_joint_state(stamp_ns, efforts, names,
    frame_id)``, serialized: header (stamp, frame_id), name, empty position and
    velocity, effort.
    """

    def __init__(self, names: Sequence[str], frame_id: str):
        w = CdrWriter()
        self._stamp_at = w.header(frame_id)
        w.pack('I', len(names))
        for name in names:
            w.string(name)
        w.pack('I', 0)  # position
        w.pack('I', 0)  # velocity
        self._effort_at = w.doubles([0.0] * len(names))
        self.count = len(names)
        self.buffer, self.padding = w.buffer, tuple(w.padding)
        self._effort = struct.Struct(f'<{self.count}d')

    def encode(self, stamp_ns: int, efforts: Sequence[float]) -> bytes:
        """Return the message stamped ``stamp_ns`` with ``efforts`` (N*m), one per name."""
        if len(efforts) != self.count:
            raise ValueError(f'{len(efforts)} torques for {self.count} wheel names')
        buffer = self.buffer
        sec, nanosec = divmod(stamp_ns, _NS_PER_S)
        _STAMP.pack_into(buffer, self._stamp_at, sec, nanosec)
        self._effort.pack_into(buffer, self._effort_at, *efforts)
        return bytes(buffer)


class Float64ArrayEncoder:
    """std_msgs/Float64MultiArray of ``size`` values as CDR bytes.

    With ``label``: one dimension (label, size, stride = size), as controller_state
    (``conversions.command_to_controller_state``); without: no dimension, as
    wheel_commands (``conversions.torques_to_commands``). data_offset is 0.
    """

    def __init__(self, size: int, label: str | None = None):
        w = CdrWriter()
        if label is None:
            w.pack('I', 0)
        else:
            w.pack('I', 1)
            w.string(label)
            w.pack('II', size, size)
        w.pack('I', 0)  # data_offset
        self._data_at = w.doubles([0.0] * size)
        self.size = size
        self.buffer, self.padding = w.buffer, tuple(w.padding)
        self._data = struct.Struct(f'<{size}d')

    def encode(self, values: Sequence[float]) -> bytes:
        """Return the message with ``values`` (exactly ``size`` of them)."""
        self._data.pack_into(self.buffer, self._data_at, *values)
        return bytes(self.buffer)


def controller_state_values(command) -> tuple:
    """Return the 15 values of controller_state for a command (CONTROLLER_STATE_FIELDS).

    stamp sec and nanosec, engaged (1/0), then the law's errors, rates, sliding variables
    and u; NaN for those a zero-torque command has none of. The values of
    ``conversions.command_to_controller_state``.
    """
    sec, nanosec = divmod(int(command.stamp_ns), _NS_PER_S)
    out = command.output
    values = _NAN12 if out is None else (*out.errors, *out.rates, *out.sliding, *out.u)
    return (float(sec), float(nanosec), 1.0 if command.engaged else 0.0,
            *(float(v) for v in values))


class OdometryEncoder:
    """nav_msgs/Odometry of a world-frame state, as CDR bytes (the plant's odometry).

    The bytes of ``conversions.sample_to_odometry(stamp_ns, state, frame_id,
    child_frame_id)`` (pose in ``frame_id``, twist in ``child_frame_id``: the world-frame
    velocity rotated by -psi), with the constant covariances given here (zeros: none).
    """

    def __init__(self, frame_id: str, child_frame_id: str,
                 pose_covariance: Sequence[float] = (0.0,) * 36,
                 twist_covariance: Sequence[float] = (0.0,) * 36):
        w = CdrWriter()
        self._stamp_at = w.header(frame_id)
        w.string(child_frame_id)
        self._pose_at = w.doubles([0.0] * 7, sequence=False)  # position, orientation
        w.doubles([float(v) for v in pose_covariance], sequence=False)
        self._twist_at = w.doubles([0.0] * 6, sequence=False)  # linear, angular
        w.doubles([float(v) for v in twist_covariance], sequence=False)
        self.buffer, self.padding = w.buffer, tuple(w.padding)
        self._pose = struct.Struct('<7d')
        self._twist = struct.Struct('<6d')

    def encode(self, stamp_ns: int, state) -> bytes:
        """Return the message of state (xi, eta, psi, xi', eta', psi') stamped ``stamp_ns``."""
        xi, eta, psi, xi_dot, eta_dot, psi_dot = (float(v) for v in state)
        buffer = self.buffer
        sec, nanosec = divmod(int(stamp_ns), _NS_PER_S)
        _STAMP.pack_into(buffer, self._stamp_at, sec, nanosec)
        c, s = math.cos(psi), math.sin(psi)
        # The expressions of conversions.sample_to_odometry and yaw_to_quaternion, in
        # their order, so that both give the same doubles.
        self._pose.pack_into(buffer, self._pose_at, xi, eta, 0.0, 0.0, 0.0,
                             math.sin(0.5 * psi), math.cos(0.5 * psi))
        self._twist.pack_into(buffer, self._twist_at, c * xi_dot + s * eta_dot,
                              -s * xi_dot + c * eta_dot, 0.0, 0.0, 0.0, psi_dot)
        return bytes(buffer)


def diagnostic_status(name: str, level, message: str, values, hardware_id: str = '') -> tuple:
    """One status for :func:`diagnostic_array`, in ``conversions.diagnostic_status``'s order."""
    return (level, name, message, hardware_id, values)


def diagnostic_array(stamp_ns: int, statuses) -> bytes:
    """Serialize a diagnostic_msgs/DiagnosticArray (header frame_id empty) to CDR bytes.

    See :func:`diagnostic_array_writer`.
    """
    return bytes(diagnostic_array_writer(stamp_ns, statuses).buffer)


def diagnostic_array_writer(stamp_ns: int, statuses) -> CdrWriter:
    """Write a diagnostic_msgs/DiagnosticArray (header frame_id empty) as CDR.

    ``statuses``: (level, name, message, hardware_id, values) each, level an int or the
    one-byte ``bytes`` rclpy uses (DiagnosticStatus.OK ... STALE), values a mapping whose
    keys and values are written as str(). The bytes of ``conversions.diagnostic_array``
    of the same statuses; written whole each time (the strings change), still several
    times cheaper than building the message's objects in Python (bench_tick_cost --parts).
    """
    w = CdrWriter()
    sec, nanosec = divmod(int(stamp_ns), _NS_PER_S)
    w.pack('iI', sec, nanosec)
    w.string('')
    statuses = list(statuses)
    w.pack('I', len(statuses))
    for level, name, message, hardware_id, values in statuses:
        w.buffer.append(level[0] if isinstance(level, bytes) else int(level))
        w.string(name)
        w.string(message)
        w.string(hardware_id)
        w.pack('I', len(values))
        for key, value in values.items():
            w.string(str(key))
            w.string(str(value))
    return w


class JointStateFields(NamedTuple):
    """A decoded sensor_msgs/JointState; ``name`` and ``effort`` as the message has them."""

    stamp_ns: int
    frame_id: str
    name: tuple
    position: tuple
    velocity: tuple
    effort: tuple


def cdr_joint_state(cdr: bytes) -> JointStateFields:
    """Decode a serialized sensor_msgs/JointState; ValueError if it is not one.

    Either byte order (the encapsulation header's second byte). The fields keep the
    message's names, so ``decoding.joint_state_to_torques`` reads them as a message.
    """
    try:
        order = '<' if cdr[1] == 1 else '>'
        body = memoryview(cdr)[4:]
        sec, nanosec = struct.unpack_from(order + 'iI', body, 0)
        offset = 8
        u32 = struct.Struct(order + 'I')
        frame_id, offset = read_string(body, offset, u32)
        offset = (offset + 3) & ~3
        (count,) = u32.unpack_from(body, offset)
        offset += 4
        if count > len(body):
            raise ValueError(f'{count} names')
        names = []
        for _ in range(count):
            name, offset = read_string(body, offset, u32)
            names.append(name)
        arrays = []
        for _ in range(3):
            offset = (offset + 3) & ~3
            (count,) = u32.unpack_from(body, offset)
            offset += 4
            if count:
                offset = (offset + 7) & ~7
            if offset + 8 * count > len(body):
                raise ValueError(f'{count} doubles at {offset}')
            arrays.append(struct.unpack_from(f'{order}{count}d', body, offset))
            offset += 8 * count
    except (struct.error, ValueError, IndexError) as error:  # UnicodeDecodeError too
        raise ValueError(f'not a serialized sensor_msgs/JointState: {error}') from None
    return JointStateFields(sec * _NS_PER_S + nanosec, frame_id, tuple(names), *arrays)
