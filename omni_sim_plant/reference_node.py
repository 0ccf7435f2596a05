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

"""Reference node: a core reference (3) published as MultiDOFJointTrajectory.

It samples ``omni_msgs_config.references`` (circle (26) by default, figure_eight,
constant) on a fixed global time grid (every ``step`` s of the node clock) over a
``horizon``, with explicit stamps (the grid time of the first point), and republishes
every ``republish_period``, before the horizon runs out. Because every chunk samples the
same grid, the controller's Hermite interpolation gives the same values whichever chunk
is in force (interpolation error ~1e-9 at 10 ms, so the relay signs match the offline
``simulate``). Transient-local QoS lets a late controller receive the chunk in force.
A chunk starting at time 0 carries stamp 0, which the contract reads as "start on
receipt": under simulated time that is 0 too. In real time the reference's t = 0 is the
grid point at the node's start, and the grid is the origin plus whole steps.

``wait_for_controller`` holds the reference's t = 0 until the controller's latched
``controller_ready`` (in real time and in /clock time): until then every chunk is the
reference from t = 0 stamped 0, so the controller starts it on receipt and engages at the
configured initial error; the origin is where the node hears ``ready`` (policy:
``omni_sim_plant.reference_start``). Without it a real-time controller that engages seconds
after this node started meets the reference seconds in, from wherever the robot went.

For RViz and Foxglove it also publishes ``reference_path`` (nav_msgs/Path in odom: the
reference from now over ``path_window``, a pose every ``path_step``) at ``path_rate`` on
the wall clock (0: off).
"""

from __future__ import annotations

from dataclasses import dataclass
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Bool
from trajectory_msgs.msg import MultiDOFJointTrajectory

from omni_msgs_config import contract, decoding, trajectory
from omni_msgs_config.node_settings import (diagnostics_period_spec, executor_spec,
                                            rate_or_off_problem)
from omni_msgs_config.numerics import wrap_angle
from omni_msgs_config.params import ConfigError, ParameterSection, spec
from omni_msgs_config.references import make_reference
from omni_msgs_config.ros import cdr_reference, conversions, qos
from omni_msgs_config.ros.node_main import run_node
from omni_msgs_config.ros.parameters import NodeParameters
from omni_msgs_config.trajectory import TrajectoryReference
from omni_sim_plant import reference_start

#: Most points one chunk may carry (horizon / step + 1): the controller's default
#: ``max_reference_points``, so that a chunk this node publishes is never rejected.
MAX_REFERENCE_POINTS = 10000


@dataclass(frozen=True)
class ReferenceSettings(ParameterSection):
    """Parameters of the reference node itself (top-level names).

    Limits, checked at start-up: 0.1 ms <= step <= 10 s, horizon <= 3600 s, 1 ms <=
    republish_period < horizon, and one chunk holds round(horizon / step) + 1 points,
    from 2 to :data:`MAX_REFERENCE_POINTS`; path_rate 0 (off) or at least 1e-3 Hz.
    """

    SECTION = ''
    step: float = spec(0.01, 'Time between trajectory points (the global grid)', 's',
                       minimum=1e-4, maximum=10.0, read_only=True)
    horizon: float = spec(2.0, 'Time covered by one message; horizon / step + 1 points, at '
                          f'most {MAX_REFERENCE_POINTS}', 's', minimum=0.0,
                          exclusive_minimum=True, maximum=3600.0, read_only=True)
    republish_period: float = spec(1.0, 'Publish a new chunk this often (node clock); must '
                                   'be shorter than horizon', 's', minimum=1e-3,
                                   maximum=3600.0, read_only=True)
    path_rate: float = spec(5.0, 'Rate of reference_path, the reference as nav_msgs/Path '
                            'for RViz/Foxglove (wall clock; 0: off)', 'Hz', minimum=0.0,
                            maximum=100.0, read_only=True)
    path_window: float = spec(10.0, 'reference_path covers the reference from now to this '
                              'far ahead', 's', minimum=0.0, exclusive_minimum=True,
                              maximum=3600.0, read_only=True)
    path_step: float = spec(0.05, 'Time between the poses of reference_path', 's',
                            minimum=1e-3, maximum=10.0, read_only=True)
    wait_for_controller: bool = spec(False, 'Hold the reference\'s t = 0 until the '
                                     'controller reports on controller_ready that it is '
                                     'active and holds a reference: chunks from t = 0 '
                                     'stamped 0 (start on receipt) until then',
                                     read_only=True)
    executor: str = executor_spec()
    diagnostics_period: float = diagnostics_period_spec()

    @property
    def points(self) -> int:
        """Number of points of one chunk: one beyond the horizon, so it covers all of it."""
        return int(round(self.horizon / self.step)) + 1

    def _check(self):
        problem = rate_or_off_problem('path_rate', self.path_rate)
        if problem is not None:
            raise ConfigError(problem)
        if not self.republish_period < self.horizon:
            raise ConfigError(f'republish_period ({self.republish_period:g} s) must be '
                              f'shorter than horizon ({self.horizon:g} s)')
        if self.points < 2:
            raise ConfigError(f'horizon ({self.horizon:g} s) must be at least one step '
                              f'({self.step:g} s)')
        if self.points > MAX_REFERENCE_POINTS:
            raise ConfigError(f'horizon / step + 1 = {self.points} points per chunk (horizon '
                              f'{self.horizon:g} s, step {self.step:g} s); at most '
                              f'{MAX_REFERENCE_POINTS}: use a shorter horizon or a longer '
                              f'step')


class ReferenceNode(Node):
    """Publishes the reference of ``reference.*`` parameters; see the module docstring."""

    def __init__(self, node_name: str = 'reference', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        self.params = NodeParameters(self, ('reference',), ReferenceSettings)
        settings = self.params.settings
        # A reference whose chunks a controller rejects (implausible) is refused at start
        # and at run time: reference.omega 1.8e308 raised in sin() at every publish.
        problem = _reference_problem(self.params.config)
        if problem is not None:
            raise ConfigError(problem)
        self.params.validators.append(lambda config, _settings: _reference_problem(config))
        self.step_ns = int(round(settings.step * 1e9))
        self.count = settings.points
        self.reference = make_reference(self.params.config.reference)
        self.published = 0
        self._chunk_encoder = self._path_encoder = None
        # The reference's t = 0: simulated time 0, or (real time) the grid point at the
        # node's start, so that a circle starts at its t = 0 pose rather than at the
        # epoch's seconds; with wait_for_controller, where controller_ready comes.
        self.start = reference_start.initial_start(
            self.get_clock().now().nanoseconds, self.step_ns,
            self.get_parameter('use_sim_time').value, settings.wait_for_controller)
        if self.start.waiting:
            self.create_subscription(Bool, contract.CONTROLLER_READY_TOPIC,
                                     self._on_controller_ready, qos.CONTROLLER_READY_QOS)
        self.pub = self.create_publisher(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC,
                                         qos.REFERENCE_QOS)
        self.params.listeners.append(self._on_parameters)
        # Where the timers' work runs: now, or (sim, real time) a callable that runs it in
        # the slack of the loop's period (plant_node.run_in_slack; slack_work).
        self.run_in_slack = None
        self.create_timer(settings.republish_period, lambda: self._run(self.publish_chunk))
        self.publish_chunk()
        self.path_pub = None
        if settings.path_rate > 0.0:
            self.path_pub = self.create_publisher(Path, contract.REFERENCE_PATH_TOPIC,
                                                  qos.VISUALIZATION_QOS)
            self.create_timer(1.0 / settings.path_rate, lambda: self._run(self.publish_path),
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                              qos.MONITOR_QOS)
        self.create_timer(settings.diagnostics_period, self.publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def origin_ns(self) -> int:
        """The reference's t = 0 on the node clock (ns); 0 while it waits for the controller."""
        return reference_start.chunk_origin(self.start)

    def _on_parameters(self, config, settings, names):
        self.reference = make_reference(config.reference)
        self.publish_chunk()

    def _on_controller_ready(self, msg):
        was_waiting = self.start.waiting
        self.start = reference_start.on_controller_ready(
            self.start, msg.data, self.get_clock().now().nanoseconds)
        if was_waiting and not self.start.waiting:
            self.get_logger().info(f'controller ready: reference t = 0 at '
                                   f'{self.origin_ns * 1e-9:.3f} s')
            self.publish_chunk()

    def _run(self, work):
        if self.run_in_slack is None:
            work()
        else:
            self.run_in_slack(work)

    def chunk_start(self, now_ns: int | None = None) -> int:
        """Return the grid time at or before now (ns), one step back: the chunk's start.

        0 (start on receipt) while waiting for the controller (reference_start).
        """
        now = self.get_clock().now().nanoseconds if now_ns is None else now_ns
        return reference_start.chunk_start(self.start, now, self.step_ns)

    def chunk(self, now_ns: int | None = None) -> TrajectoryReference:
        """Return the chunk in force at now as a TrajectoryReference (what chunk_cdr writes)."""
        return TrajectoryReference.from_reference(self.reference, self.chunk_start(now_ns),
                                                  self.step_ns, self.count,
                                                  contract.ODOM_FRAME, self.origin_ns)

    def chunk_cdr(self, now_ns: int | None = None) -> bytes:
        """Return :meth:`chunk` serialized as conversions.reference_to_trajectory has it.

        Pre-serialized (cdr_reference) and, for a plausible reference, without building
        the TrajectoryReference: its per-value checks, the message's objects and rclpy's
        serialization held the one executor thread of ``sim`` for ~20 ms (issue 17.4).
        The same samples and the same yaw unwrapping (trajectory._unwrap_yaw's
        expression), so the same bytes; a reference the trajectory would find defective
        takes the TrajectoryReference path, as before.
        """
        start = self.chunk_start(now_ns)
        times = [i * self.step_ns for i in range(self.count)]
        sample, origin = self.reference.sample, self.origin_ns
        samples = [sample((start + t - origin) * 1e-9) for t in times]
        shape = (self.count, contract.ODOM_FRAME, decoding.BASE_JOINT, True)
        encoder = self._chunk_encoder
        if encoder is None or encoder.shape != shape:
            encoder = self._chunk_encoder = cdr_reference.TrajectoryEncoder(*shape)
        try:
            values = np.array([(*s.position, *s.velocity, *s.acceleration) for s in samples],
                              dtype=float)
        except (TypeError, ValueError):  # not triples: the trajectory says what is wrong
            values = None
        if values is None or values.shape != (self.count, 9) \
                or not np.isfinite(values).all() \
                or np.abs(values[:, 0:2]).max() > trajectory.MAX_POSITION_M \
                or np.abs(values[:, 3:6]).max() > trajectory.MAX_SPEED \
                or np.abs(values[:, 6:9]).max() > trajectory.MAX_ACCELERATION \
                or times[-1] > trajectory.MAX_SEGMENT_S * 1e9:
            return self._chunk_cdr_of(self.chunk(now_ns))
        rows = values.tolist()
        positions = [tuple(rows[0][0:3])]
        previous = positions[0][2]
        for row in rows[1:]:
            previous = previous + wrap_angle(row[2] - previous)
            positions.append((row[0], row[1], previous))
        return encoder.encode_points(start, times, positions, [row[3:6] for row in rows],
                                     [row[6:9] for row in rows])

    def _chunk_cdr_of(self, chunk: TrajectoryReference) -> bytes:
        encoder = self._chunk_encoder
        if encoder is None or not encoder.fits(chunk):
            encoder = self._chunk_encoder = cdr_reference.TrajectoryEncoder(
                len(chunk.time_from_start_ns), chunk.frame_id, decoding.BASE_JOINT,
                bool(chunk.accelerations))
        return encoder.encode(chunk)

    def publish_chunk(self):
        """Publish points from the grid time at or before now (one step back) on."""
        self.pub.publish(self.chunk_cdr())
        self.published += 1

    def publish_diagnostics(self):
        """One DiagnosticArray: the reference in force, the chunks published, the grid."""
        spec_ = self.params.config.reference
        now = self.get_clock().now().nanoseconds
        values = {'reference_type': spec_.type, 'published_chunks': self.published,
                  'points_per_chunk': self.count, 'step_s': f'{self.step_ns * 1e-9:g}'}
        if self.start.waiting:  # no origin yet (bags.recorded_start reads the first one)
            values['waiting_for_controller'] = 'true'
            message = f'{spec_.type} held at t = 0 (stamp 0): waiting for controller_ready'
        else:
            # Exact decimal ns (bags.recorded_start.origin_ns_of reads it back).
            values['origin_s'] = f'{self.origin_ns // 10**9}.{self.origin_ns % 10**9:09d}'
            values['reference_time_s'] = f'{(now - self.origin_ns) * 1e-9:.3f}'
            message = f'publishing {spec_.type}'
        self.diag_pub.publish(conversions.diagnostic_array(now, [
            conversions.diagnostic_status(
                f'{self.get_fully_qualified_name()}: reference', conversions.OK,
                message, values)]))

    def _path_poses(self, now_ns: int | None = None) -> tuple:
        """Return (stamp, pose stamps, (x, y, yaw) poses) of reference_path at now (ns)."""
        settings = self.params.settings
        now = self.get_clock().now().nanoseconds if now_ns is None else now_ns
        step_ns = int(round(settings.path_step * 1e9))
        origin = reference_start.path_origin(self.start, now)
        start = max(origin, now)
        stamps = [start + k * step_ns
                  for k in range(int(settings.path_window / settings.path_step) + 1)]
        sample = self.reference.sample
        return start, stamps, [sample((stamp - origin) * 1e-9).position for stamp in stamps]

    def reference_path(self, now_ns: int | None = None) -> Path:
        """Return the reference from now over ``path_window`` as nav_msgs/Path (odom)."""
        start, stamps, positions = self._path_poses(now_ns)
        msg = Path()
        msg.header.frame_id = contract.ODOM_FRAME
        msg.header.stamp = conversions.ns_to_stamp(start)
        poses = []
        for stamp, (x, y, yaw) in zip(stamps, positions):
            pose = PoseStamped()
            pose.header.frame_id = contract.ODOM_FRAME
            pose.header.stamp = conversions.ns_to_stamp(stamp)
            pose.pose.position.x, pose.pose.position.y = x, y
            q = pose.pose.orientation
            q.x, q.y, q.z, q.w = conversions.yaw_to_quaternion(yaw)
            poses.append(pose)
        msg.poses = poses
        return msg

    def reference_path_cdr(self, now_ns: int | None = None) -> bytes:
        """Return :meth:`reference_path` serialized, written in place (cdr_reference)."""
        start, stamps, positions = self._path_poses(now_ns)
        if self._path_encoder is None or self._path_encoder.count != len(stamps):
            self._path_encoder = cdr_reference.PathEncoder(len(stamps), contract.ODOM_FRAME)
        return self._path_encoder.encode(start, stamps, positions)

    def publish_path(self):
        """Publish reference_path (the visualization timer, wall clock).

        As pre-serialized bytes: building 201 PoseStamped objects and serializing them held
        the one executor thread of ``sim`` for ~11 ms (issue 17.4).
        """
        self.path_pub.publish(self.reference_path_cdr())


def _reference_problem(config) -> str | None:
    """Why the reference of ``config`` would give implausible chunks (None: it would not)."""
    return trajectory.reference_problem(make_reference(config.reference))


def main(args=None) -> int:
    """Entry point ``reference``."""
    return run_node(ReferenceNode, args if args is not None else sys.argv, 'reference',
                    ('reference',), ReferenceSettings, __doc__)


if __name__ == '__main__':
    sys.exit(main())
