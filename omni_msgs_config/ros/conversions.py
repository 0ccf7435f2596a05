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

"""The encoders: core types to the rclpy messages of the contract.

Decoding (message or CDR bytes to the core types) needs no message class and lives in the
pure :mod:`omni_msgs_config.decoding`; this module builds messages, so it imports the
message packages. Times are integer nanoseconds in the core. Frames follow REP-103/105:
an Odometry pose is in ``odom``, its twist in ``base_link``; the core state is world-frame

    xi' = cos(psi) vx - sin(psi) vy,   eta' = sin(psi) vx + cos(psi) vy,   psi' = wz.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Transform, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from omni_msgs_config.contract import BASE_FRAME, CONTROLLER_STATE_FIELDS, ODOM_FRAME
from omni_msgs_config.decoding import BASE_JOINT
from omni_msgs_config.samples import Command
from omni_msgs_config.trajectory import TrajectoryReference

#: Diagnostic levels (DiagnosticStatus.OK ... STALE), bytes as rclpy wants them.
OK, WARN, ERROR, STALE = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR, \
    DiagnosticStatus.STALE


# --- time ---------------------------------------------------------------------------

def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time (nanosec in [0, 1e9))."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def ns_to_duration(ns: int) -> Duration:
    """Integer nanoseconds -> builtin_interfaces/Duration."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Duration(sec=sec, nanosec=nanosec)


# --- angles -------------------------------------------------------------------------

def yaw_to_quaternion(yaw: float) -> tuple:
    """Rotation about z by ``yaw`` rad as (x, y, z, w)."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


# --- odometry -----------------------------------------------------------------------

def sample_to_odometry(stamp_ns: int, state, frame_id: str = ODOM_FRAME,
                       child_frame_id: str = BASE_FRAME) -> Odometry:
    """World-frame state (xi, eta, psi, xi', eta', psi') -> nav_msgs/Odometry."""
    xi, eta, psi, xi_dot, eta_dot, psi_dot = (float(v) for v in state)
    msg = Odometry()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    msg.pose.pose.position.x, msg.pose.pose.position.y = xi, eta
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = yaw_to_quaternion(psi)
    c, s = math.cos(psi), math.sin(psi)
    # Twist in base_link: the world-frame velocity rotated by -psi.
    msg.twist.twist.linear.x = c * xi_dot + s * eta_dot
    msg.twist.twist.linear.y = -s * xi_dot + c * eta_dot
    msg.twist.twist.angular.z = psi_dot
    return msg


# --- reference trajectory -----------------------------------------------------------

def _twist(triple) -> Twist:
    twist = Twist()
    twist.linear.x, twist.linear.y, twist.angular.z = (float(v) for v in triple)
    return twist


def reference_to_trajectory(reference: TrajectoryReference, stamp_ns: int | None = None,
                            joint_name: str = BASE_JOINT) -> MultiDOFJointTrajectory:
    """Encode a TrajectoryReference as MultiDOFJointTrajectory (header.stamp: its start)."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = ns_to_stamp(reference.start_ns if stamp_ns is None else stamp_ns)
    msg.header.frame_id = reference.frame_id
    msg.joint_names = [joint_name]
    accelerations = reference.accelerations or [None] * len(reference.positions)
    for t_ns, pos, vel, acc in zip(reference.time_from_start_ns, reference.positions,
                                   reference.velocities, accelerations):
        point = MultiDOFJointTrajectoryPoint()
        point.time_from_start = ns_to_duration(t_ns)
        tf = Transform()
        tf.translation.x, tf.translation.y = float(pos[0]), float(pos[1])
        r = tf.rotation
        r.x, r.y, r.z, r.w = yaw_to_quaternion(pos[2])
        point.transforms = [tf]
        point.velocities = [_twist(vel)]
        if acc is not None:
            point.accelerations = [_twist(acc)]
        msg.points.append(point)
    return msg


# --- wheel torques ------------------------------------------------------------------

def torques_to_joint_state(stamp_ns: int, torques: Sequence[float],
                           wheel_names: Sequence[str], frame_id: str = BASE_FRAME
                           ) -> JointState:
    """Wheel-shaft torques (N*m) -> sensor_msgs/JointState (effort), stamped by the sample."""
    if len(torques) != len(wheel_names):
        raise ValueError(f'{len(torques)} torques for {len(wheel_names)} wheel names')
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.name = list(wheel_names)
    msg.effort = [float(t) for t in torques]
    return msg


def torques_to_commands(torques: Sequence[float]) -> Float64MultiArray:
    """Torques in wheel_names order -> Float64MultiArray for a forward effort controller."""
    msg = Float64MultiArray()
    msg.data = [float(t) for t in torques]
    return msg


def command_to_controller_state(command: Command) -> Float64MultiArray:
    """Encode a command and its law output as controller_state (CONTROLLER_STATE_FIELDS).

    Values the law did not compute (a zero-torque command) are NaN.
    """
    sec, nanosec = divmod(int(command.stamp_ns), 1_000_000_000)
    out = command.output
    if out is None:
        values = [math.nan] * 12
    else:
        values = [*out.errors, *out.rates, *out.sliding, *out.u]
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=' '.join(CONTROLLER_STATE_FIELDS),
                                          size=len(CONTROLLER_STATE_FIELDS),
                                          stride=len(CONTROLLER_STATE_FIELDS))]
    msg.data = [float(sec), float(nanosec), 1.0 if command.engaged else 0.0,
                *(float(v) for v in values)]
    return msg


# --- diagnostics --------------------------------------------------------------------

def diagnostic_status(name: str, level, message: str, values: Mapping[str, object],
                      hardware_id: str = '') -> DiagnosticStatus:
    """One DiagnosticStatus; ``values`` become KeyValue pairs (str() of each value)."""
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=str(k), value=str(v))
                                    for k, v in values.items()])


def diagnostic_array(stamp_ns: int, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """Wrap the statuses in a stamped DiagnosticArray."""
    msg = DiagnosticArray()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.status = list(statuses)
    return msg
