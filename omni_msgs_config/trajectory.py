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

"""A reference trajectory from timed points: cubic Hermite between them, hold after the last.

This is the core form of a trajectory_msgs/MultiDOFJointTrajectory: points at
times ``start + time_from_start`` with a pose (x, y, yaw), a velocity and, optionally,
an acceleration, all in the odom frame. Between points k and k+1 (duration h, local
time s = (t - t_k) / h) the pose is the cubic Hermite polynomial of the two positions
and velocities

    p(s) = h00(s) p_k + h h10(s) v_k + h01(s) p_k1 + h h11(s) v_k1,
    h00 = 2s^3 - 3s^2 + 1, h10 = s^3 - 2s^2 + s, h01 = -2s^3 + 3s^2, h11 = s^3 - s^2,

and the velocity its derivative. Accelerations are linearly interpolated when the
points carry them, else taken from the cubic. Before the first point and after the last
the first or last pose is held with zero velocity and acceleration. Yaw arrives wrapped
(it travels as a quaternion); it is unwrapped between consecutive points, i.e. each yaw
is moved by a multiple of 2 pi to within pi of the previous one.

Validation bounds what interpolation can produce: every value finite, and within the
physical plausibility limits below (a mobile robot, not a projectile). With |p| <= P,
|v| <= V and segments of 1 ns to MAX_SEGMENT_S, every interpolated pose, velocity and
acceleration is finite, so no input reaches the law as inf or NaN.

No rclpy here: times are integer nanoseconds, so a trajectory sampled at the same
instants gives bit-identical samples whichever node or replay computes them.
"""

from __future__ import annotations

import bisect
import math
from typing import Sequence

import numpy as np

from omni_msgs_config.numerics import wrap_angle
from omni_msgs_config.references import ConstantPose, Reference, ReferenceSample

#: Causes of a rejected trajectory (the counters of the controller use them).
EMPTY = 'empty'
UNEQUAL_SIZES = 'unequal_sizes'
NON_INCREASING_TIME = 'non_increasing_time'
NOT_FINITE = 'not_finite'
IMPLAUSIBLE = 'implausible'
#: joint_names other than exactly the contract's one joint (``base``, the platform).
WRONG_JOINT = 'wrong_joint'

#: Physical plausibility limits of a reference point (odom frame).
MAX_POSITION_M = 1.0e6  # |x|, |y|; yaw arrives as a quaternion, so it is bounded
MAX_SPEED = 1.0e2  # |x'|, |y'| in m/s, |yaw'| in rad/s
MAX_ACCELERATION = 1.0e4  # m/s^2, rad/s^2
MAX_SEGMENT_S = 1.0e6  # longest time between points; also the latest time_from_start
_LIMITS = {'positions': MAX_POSITION_M, 'velocities': MAX_SPEED,
           'accelerations': MAX_ACCELERATION}

_ZERO3 = (0.0, 0.0, 0.0)


def reference_problem(reference: Reference) -> str | None:
    """Return why trajectories of ``reference`` would be rejected as implausible, or None.

    From the reference's closed-form extent and derivative bounds (``bounds``: attained,
    so tight), against the limits above: |centre| + half-width <= MAX_POSITION_M per
    axis, speeds and yaw rate <= MAX_SPEED, accelerations <= MAX_ACCELERATION, and a
    moving path's rate |omega| <= MAX_SPEED (rad/s; so omega t stays finite: with radius
    0 the bounds are 0 whatever omega, and omega = 1.8e308 made sin(omega t) raise).
    """
    spec, bounds = reference.spec, reference.bounds()
    if not isinstance(reference, ConstantPose) and not abs(spec.omega) <= MAX_SPEED:
        return (f'reference: omega {spec.omega:g} rad/s beyond the plausibility limit '
                f'{MAX_SPEED:g} rad/s')
    for axis, centre, half_width in zip('xy', spec.centre, reference.extent()):
        if not abs(centre) + half_width <= MAX_POSITION_M:
            return (f'reference: |{axis}| up to {abs(centre) + half_width:g} m (centre '
                    f'{centre:g}, half-width {half_width:g}) beyond the plausibility limit '
                    f'{MAX_POSITION_M:g} m')
    for name, value, limit in (('xi\'', bounds.xi1, MAX_SPEED), ('eta\'', bounds.eta1, MAX_SPEED),
                               ('psi\'', bounds.psi1, MAX_SPEED),
                               ('xi\'\'', bounds.xi2, MAX_ACCELERATION),
                               ('eta\'\'', bounds.eta2, MAX_ACCELERATION)):
        if not value <= limit:
            return (f'reference: |{name}| up to {value:g} beyond the plausibility limit '
                    f'{limit:g}')
    return None


class TrajectoryError(ValueError):
    """A trajectory that cannot be sampled; ``cause`` is one of the module's causes."""

    def __init__(self, cause: str, message: str):
        super().__init__(message)
        self.cause = cause


def rejected_trajectory(cause: str, defect: str, frame_id: str = 'odom'
                        ) -> 'TrajectoryReference':
    """Return a trajectory refused before decoding (e.g. too many points), with its cause."""
    trajectory = TrajectoryReference(0, (), (), (), (), frame_id)
    trajectory.cause, trajectory.defect = cause, defect
    return trajectory


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


class TrajectoryReference:
    """Timed points (odom frame) sampled by Hermite interpolation; see the module docstring.

    ``start_ns`` is the header stamp (0 means "start on receipt", see :meth:`started_at`);
    ``time_from_start_ns`` the point times; ``positions``/``velocities`` (x, y, yaw)
    triples, one per point; ``accelerations`` one per point or empty. The constructor
    never raises: a defective trajectory records ``cause`` and ``defect`` (one line naming
    the defect) so a controller can reject it whole and count the cause; :meth:`sample`
    refuses it.
    """

    def __init__(self, start_ns: int, time_from_start_ns: Sequence[int],
                 positions: Sequence[Sequence[float]], velocities: Sequence[Sequence[float]],
                 accelerations: Sequence[Sequence[float]] = (), frame_id: str = 'odom'):
        self.start_ns = int(start_ns)
        self.time_from_start_ns = tuple(int(t) for t in time_from_start_ns)
        self.positions = tuple(tuple(float(c) for c in p) for p in positions)
        self.velocities = tuple(tuple(float(c) for c in v) for v in velocities)
        self.accelerations = tuple(tuple(float(c) for c in a) for a in accelerations)
        self.frame_id = frame_id
        self.cause, self.defect = self._validate()
        if self.cause is None:
            self._unwrap_yaw()

    def _validate(self):
        n = len(self.time_from_start_ns)
        if n == 0:
            return EMPTY, 'trajectory has no points'
        sizes = {'positions': len(self.positions), 'velocities': len(self.velocities)}
        if self.accelerations:
            sizes['accelerations'] = len(self.accelerations)
        wrong = {k: v for k, v in sizes.items() if v != n}
        if wrong:
            listed = ', '.join(f'{v} {k}' for k, v in wrong.items())
            return UNEQUAL_SIZES, f'unequal sizes: {n} points but {listed}'
        for kind in ('positions', 'velocities', 'accelerations'):
            for i, triple in enumerate(getattr(self, kind)):
                if len(triple) != 3:
                    return UNEQUAL_SIZES, f'{kind}[{i}] has {len(triple)} values, not 3'
                if not _finite(triple):
                    return NOT_FINITE, f'{kind}[{i}] is not finite: {triple}'
                # Yaw travels as a quaternion: only x and y positions are bounded here.
                values = triple[:2] if kind == 'positions' else triple
                if any(abs(v) > _LIMITS[kind] for v in values):
                    return IMPLAUSIBLE, (f'{kind}[{i}] = {triple} beyond the plausibility '
                                         f'limit {_LIMITS[kind]:g}')
        times = self.time_from_start_ns
        if times[0] < 0 or times[-1] > MAX_SEGMENT_S * 1e9:
            return IMPLAUSIBLE, (f'time_from_start outside [0, {MAX_SEGMENT_S:g}] s: '
                                 f'{times[0]} ... {times[-1]} ns')
        for i in range(1, n):
            if not times[i] > times[i - 1]:
                return NON_INCREASING_TIME, (f'time_from_start not increasing at point {i}: '
                                             f'{times[i]} ns after {times[i - 1]} ns')
        return None, None

    def _unwrap_yaw(self):
        unwrapped = [self.positions[0]]
        for x, y, yaw in self.positions[1:]:
            previous = unwrapped[-1][2]
            unwrapped.append((x, y, previous + wrap_angle(yaw - previous)))
        self.positions = tuple(unwrapped)

    @property
    def valid(self) -> bool:
        """Whether the trajectory can be sampled."""
        return self.cause is None

    def started_at(self, start_ns: int) -> 'TrajectoryReference':
        """Return the same points with another start time (for a zero "start now" stamp)."""
        copy = object.__new__(TrajectoryReference)
        copy.__dict__.update(self.__dict__)
        copy.start_ns = int(start_ns)
        return copy

    @property
    def end_ns(self) -> int:
        """Absolute time of the last point."""
        return self.start_ns + self.time_from_start_ns[-1]

    def sample(self, t_ns: int) -> ReferenceSample:
        """Pose, velocity and acceleration at absolute time ``t_ns`` (ns)."""
        if self.cause is not None:
            raise TrajectoryError(self.cause, self.defect)
        local = int(t_ns) - self.start_ns
        times = self.time_from_start_ns
        last = len(times) - 1
        if local < times[0]:
            return ReferenceSample(self.positions[0], _ZERO3, _ZERO3)
        if local > times[-1]:
            return ReferenceSample(self.positions[-1], _ZERO3, _ZERO3)
        k = min(bisect.bisect_right(times, local) - 1, last)
        if local == times[k]:
            # A point itself: its values exactly (no rounding through the basis).
            if self.accelerations:
                acc = self.accelerations[k]
            elif last == 0:
                acc = _ZERO3
            else:
                acc = self._cubic_acceleration(min(k, last - 1), 1.0 if k == last else 0.0)
            return ReferenceSample(self.positions[k], self.velocities[k], acc)
        h_ns = times[k + 1] - times[k]
        h = h_ns * 1e-9
        s = (local - times[k]) / h_ns
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
        p0, p1 = self.positions[k], self.positions[k + 1]
        v0, v1 = self.velocities[k], self.velocities[k + 1]
        pos = tuple(h00 * a + h * h10 * b + h01 * c + h * h11 * d
                    for a, b, c, d in zip(p0, v0, p1, v1))
        vel = tuple((d00 * a + h * d10 * b + d01 * c + h * d11 * d) / h
                    for a, b, c, d in zip(p0, v0, p1, v1))
        if self.accelerations:
            a0, a1 = self.accelerations[k], self.accelerations[k + 1]
            acc = tuple(a + s * (b - a) for a, b in zip(a0, a1))
        else:
            acc = self._cubic_acceleration(k, s)
        return ReferenceSample(pos, vel, acc)

    def _cubic_acceleration(self, k: int, s: float) -> tuple:
        """Second derivative of segment k's cubic at local time s."""
        h = (self.time_from_start_ns[k + 1] - self.time_from_start_ns[k]) * 1e-9
        e00, e10, e01, e11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
        return tuple((e00 * a + h * e10 * b + e01 * c + h * e11 * d) / (h * h)
                     for a, b, c, d in zip(self.positions[k], self.velocities[k],
                                           self.positions[k + 1], self.velocities[k + 1]))

    @classmethod
    def from_arrays(cls, start_ns: int, time_from_start_ns, positions, velocities,
                    accelerations=None, frame_id: str = 'odom') -> 'TrajectoryReference':
        """Build the constructor's trajectory of arrays ((n,) int64, (n, 3)), checked in bulk.

        For a trajectory that passes every check of the constructor (tested vectorised here)
        the same values, built by C-level conversions instead of a Python call per value:
        a 10,000-point reference in a few milliseconds instead of ~0.15 s of interpreter
        time, which a decode worker shares with the control thread (issue 17.3). Any
        other (a check fails, a shape is wrong) goes through the constructor, which names
        the defect. ``accelerations`` None: none (the cubic's are used).
        """
        times = np.asarray(time_from_start_ns)
        pos, vel = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
        acc = None if accelerations is None else np.asarray(accelerations, dtype=float)
        n = times.shape[0] if times.ndim == 1 else -1
        if not (n > 0 and times.dtype.kind == 'i' and pos.shape == (n, 3)
                and vel.shape == (n, 3) and (acc is None or acc.shape == (n, 3))
                and np.isfinite(pos).all() and np.isfinite(vel).all()
                and (acc is None or np.isfinite(acc).all())
                and np.abs(pos[:, :2]).max() <= MAX_POSITION_M
                and np.abs(vel).max() <= MAX_SPEED
                and (acc is None or np.abs(acc).max() <= MAX_ACCELERATION)
                and int(times[0]) >= 0 and not int(times[-1]) > MAX_SEGMENT_S * 1e9
                and (n == 1 or bool((np.diff(times) > 0).all()))):
            return cls(start_ns, times.tolist() if times.ndim == 1 else times,
                       pos.tolist(), vel.tolist(), () if acc is None else acc.tolist(),
                       frame_id)
        trajectory = cls.__new__(cls)
        trajectory.start_ns = int(start_ns)
        trajectory.time_from_start_ns = tuple(times.tolist())
        rows = pos.tolist()
        unwrapped = [tuple(rows[0])]
        previous = rows[0][2]
        for x, y, yaw in rows[1:]:  # _unwrap_yaw's expression, point after point
            previous = previous + wrap_angle(yaw - previous)
            unwrapped.append((x, y, previous))
        trajectory.positions = tuple(unwrapped)
        trajectory.velocities = tuple(map(tuple, vel.tolist()))
        trajectory.accelerations = () if acc is None else tuple(map(tuple, acc.tolist()))
        trajectory.frame_id = frame_id
        trajectory.cause, trajectory.defect = None, None
        return trajectory

    @classmethod
    def from_reference(cls, reference: Reference, start_ns: int, step_ns: int,
                       count: int, frame_id: str = 'odom', origin_ns: int = 0
                       ) -> 'TrajectoryReference':
        """``count`` points of a core reference (3) on the grid start_ns + i * step_ns.

        The reference's own time is t - ``origin_ns`` (its t = 0 happens at origin_ns).
        """
        if step_ns <= 0 or count < 1:
            raise ValueError(f'need step_ns > 0 and count >= 1, got {step_ns}, {count}')
        times = [i * step_ns for i in range(count)]
        samples = [reference.sample((start_ns + t - origin_ns) * 1e-9) for t in times]
        return cls(start_ns, times, [s.position for s in samples],
                   [s.velocity for s in samples], [s.acceleration for s in samples], frame_id)
