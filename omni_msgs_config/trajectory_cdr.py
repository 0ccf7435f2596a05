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


"""Bulk reader of a serialized MultiDOFJointTrajectory whose points all share one layout.

A reference decoded by rosbags' generic CDR decoder builds some ten Python objects per
point: a 10,000-point reference took 0.4-0.9 s in the controller's decode worker, and
its garbage collector passes (40-90 ms each) and the release of the message tree
(~35 ms) held the interpreter lock that long, so the SCHED_FIFO control thread missed
tens of 1 kHz periods in a row at start-up (issue 17.3; bench/bench_realtime.py
``--cases alone``, measured per 0.1 s of the run). Every point of a trajectory the
package or a planner sends has the same shape (one transform, one velocity, one or no
acceleration), so after the first point the points repeat with one stride;
:func:`read_uniform` reads them as strided numpy arrays, with no object per point.

Layout (CDR, little endian; alignment counted from the end of the 4-byte encapsulation
header; sequences are a uint32 count then the elements, strings a uint32 length with the
terminating NUL then the bytes): header (stamp int32 sec, uint32 nanosec; frame_id),
joint_names (strings), points; per point transforms (Transform: 7 doubles, 8-aligned),
velocities (Twist: 6 doubles), accelerations (Twist), time_from_start (int32 sec,
uint32 nanosec). Anything else (big endian, other counts, points of different shapes, a
length that does not match, an undecodable string) gives None: the caller then takes the
generic decoder, which judges the message. :func:`read_string` is the one CDR string
reader of the core: ``decoding.cdr_odometry_to_sample`` reads its frame ids with it. No
rclpy here.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
#: Most joint names read here; a longer list goes to the generic decoder.
MAX_NAMES = 16


class UniformTrajectory(NamedTuple):
    """The fields of a uniform MultiDOFJointTrajectory, per point as arrays (copies)."""

    stamp_ns: int
    frame_id: str
    joint_names: list
    #: (n,) int64: time_from_start of each point (ns).
    time_from_start_ns: np.ndarray
    #: (n, 7): translation x, y, z, rotation x, y, z, w.
    transforms: np.ndarray
    #: (n, 6): linear x, y, z, angular x, y, z.
    velocities: np.ndarray
    #: (n, 6), or None when no point has an acceleration.
    accelerations: np.ndarray | None


def _aligned(offset: int, size: int) -> int:
    # Offsets are absolute; CDR aligns relative to the encapsulation header's end (4).
    return 4 + ((offset - 4 + size - 1) & ~(size - 1))


def read_string(data, offset: int, u32: struct.Struct = _U32, allow_zero_length: bool = False):
    """Read the CDR string at ``offset`` (first aligned to 4): (text, offset after it).

    A uint32 length counting the terminating NUL (``u32``: its byte order), the UTF-8
    bytes, the NUL. The offsets may count from the buffer's start or from the end of the
    encapsulation header: 4 divides both, so the alignment is the same. Length 0 (no NUL:
    an empty string written without its terminator) is ValueError unless
    ``allow_zero_length``, then it is ''; so is a length past the end of ``data`` or a
    last byte that is not NUL. UnicodeDecodeError for bytes that are not UTF-8.
    """
    offset = (offset + 3) & ~3
    (length,) = u32.unpack_from(data, offset)
    start = offset + 4
    end = start + length
    if not length:
        if allow_zero_length:
            return '', start
    elif end <= len(data) and not data[end - 1]:
        return str(data[start:end - 1], 'utf-8'), end
    raise ValueError(f'bad string of length {length} at {offset}')


def _point(data, offset: int):
    """Walk one point at ``offset``: (field offsets relative to it, acceleration count, end)."""
    start = offset
    fields = []
    for kind in range(3):  # transforms, velocities, accelerations
        offset = _aligned(offset, 4)
        (count,) = _U32.unpack_from(data, offset)
        fields.append(offset - start)
        offset += 4
        if count == 0 and kind == 2:
            accelerations = 0
            fields.append(None)
            continue
        if count != 1:
            raise ValueError('not one transform, one velocity, one or no acceleration')
        offset = _aligned(offset, 8)
        fields.append(offset - start)
        offset += 56 if kind == 0 else 48
        accelerations = 1
    offset = _aligned(offset, 4)
    fields.append(offset - start)
    return tuple(fields), accelerations, offset + 8


def _strided(data, offset: int, count: int, stride: int, columns: int, dtype: str):
    """Copy ``count`` rows of ``columns`` values, one row every ``stride`` bytes."""
    item = np.dtype(dtype).itemsize
    view = np.ndarray((count, columns), dtype=dtype, buffer=data, offset=offset,
                      strides=(stride, item))
    return np.array(view)


def read_uniform(data) -> UniformTrajectory | None:
    """Read a serialized MultiDOFJointTrajectory of uniform points; None for any other.

    None also for a message of no points (the generic path says it is empty).
    """
    data = bytes(data) if not isinstance(data, bytes) else data
    if len(data) < 12 or data[0] != 0 or data[1] != 1:
        return None
    try:
        sec, nanosec = _STAMP.unpack_from(data, 4)
        frame_id, offset = read_string(data, 12)
        offset = _aligned(offset, 4)
        (n_names,) = _U32.unpack_from(data, offset)
        if n_names > MAX_NAMES:
            return None
        offset += 4
        names = []
        for _ in range(n_names):
            name, offset = read_string(data, offset)
            names.append(name)
        offset = _aligned(offset, 4)
        (n,) = _U32.unpack_from(data, offset)
        offset += 4
        if n == 0:
            return None
        first, acc, end = _point(data, offset)
        points = [(offset, first)]
        if n > 1:
            layout, acc_1, end_1 = _point(data, end)
            stride = end_1 - end
            if acc_1 != acc or (end_1 - 4) % 8 != (end - 4) % 8 \
                    or end + (n - 1) * stride != len(data):
                return None
        elif end != len(data):
            return None
    except (struct.error, ValueError, UnicodeDecodeError):
        return None
    rows = []  # per field: (n, columns) arrays, point 0 then points 1..n-1
    specs = [(1, 7, '<f8'), (3, 6, '<f8')] + ([(5, 6, '<f8')] if acc else [])
    for index, columns, dtype in specs:
        head = _strided(data, points[0][0] + first[index], 1, 8, columns, dtype)
        if n > 1:
            rest = _strided(data, end + layout[index], n - 1, stride, columns, dtype)
            head = np.concatenate([head, rest])
        rows.append(head)
    counts = [(0, 1), (2, 1)] + ([(4, 1)] if acc else [(4, 0)])
    if n > 1:
        for index, expected in counts:  # every later point has the counts of point 1
            found = _strided(data, end + layout[index], n - 1, stride, 1, '<u4')
            if not (found == expected).all():
                return None
    duration = first[-1]
    secs = [_STAMP.unpack_from(data, points[0][0] + duration)]
    d_sec = np.array([secs[0][0]], dtype=np.int64)
    d_nsec = np.array([secs[0][1]], dtype=np.int64)
    if n > 1:
        d_sec = np.concatenate([d_sec, _strided(data, end + layout[-1], n - 1, stride, 1,
                                                '<i4')[:, 0].astype(np.int64)])
        d_nsec = np.concatenate([d_nsec, _strided(data, end + layout[-1] + 4, n - 1, stride,
                                                  1, '<u4')[:, 0].astype(np.int64)])
    times = d_sec * 1_000_000_000 + d_nsec
    return UniformTrajectory(sec * 1_000_000_000 + nanosec, frame_id, names, times, rows[0],
                             rows[1], rows[2] if acc else None)
