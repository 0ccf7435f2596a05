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

"""The configured controller's topics: made at configure, destroyed at release.

:class:`ControllerTopics` holds what exists only between ``configure`` and ``cleanup``
(or ``shutdown``, ``error``): the lifecycle publishers of ``wheel_torques``,
``wheel_commands`` (optional) and ``controller_state`` (inactive until ``activate``) with
their :class:`~omni_relay_controller.command_publisher.CommandPublisher`; the raw
(CDR bytes) subscriptions of ``odom`` and ``reference``, whose callbacks are the
:class:`~omni_relay_controller.control_cycle.ControlCycle`'s; and the steady timer that
adopts decoded references while no sample or tick comes. The node makes the tracking
core and drives the lifecycle (``controller_node``).
"""

from __future__ import annotations

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from omni_msgs_config import contract
from omni_msgs_config.ros import qos
from omni_relay_controller.command_publisher import CommandPublisher
from omni_relay_controller.control_cycle import ControlCycle
from omni_relay_controller.controller_settings import controller_state_every, ControllerSettings
from omni_relay_controller.tracking import TRIGGER_TIMER

#: How often decoded references are looked for (wall time) while no sample or tick comes;
#: every sample and tick looks too, so this only bounds the idle adoption delay.
REFERENCE_POLL_PERIOD_S = 0.05


class ControllerTopics:
    """Publishers, subscriptions and the reference poll of a configured controller."""

    def __init__(self, node):
        self._node = node
        self.torque_pub = self.commands_pub = self.state_pub = None
        # The per-command messages, pre-serialized CDR laid out at configure: each command
        # writes only the stamp and the numbers. Kept over a release: controller_state's
        # count of commands carries over a reconfigure.
        self.command_out = None
        self.subscriptions = []
        self._reference_poll = None

    def open(self, cycle: ControlCycle, settings: ControllerSettings, trigger: str,
             wheel_names: tuple):
        """Configure: the (inactive) publishers, the cycle's sender and inputs."""
        node = self._node
        self.torque_pub = node.create_lifecycle_publisher(
            JointState, contract.WHEEL_TORQUES_TOPIC, qos.CONTROL_QOS)
        self.commands_pub = node.create_lifecycle_publisher(
            Float64MultiArray, contract.WHEEL_COMMANDS_TOPIC, qos.CONTROL_QOS) \
            if settings.publish_wheel_commands else None
        self.state_pub = node.create_lifecycle_publisher(
            Float64MultiArray, contract.CONTROLLER_STATE_TOPIC, qos.MONITOR_QOS)
        self.command_out = CommandPublisher(
            self.torque_pub, self.commands_pub, self.state_pub, wheel_names,
            controller_state_every(settings.controller_state_every, trigger,
                                   settings.control_rate),
            self.command_out.state_count if self.command_out is not None else 0)
        cycle.send = self.command_out.publish
        # References arrive as raw CDR and are decoded in a worker thread (their cost grows
        # with their length); a short steady timer brings each result back to this thread
        # (rclpy's EventsExecutor has no guard conditions), and so does every command.
        cycle.open_reference_intake(settings.max_reference_points, settings.realtime_priority)
        self._reference_poll = node.create_timer(
            REFERENCE_POLL_PERIOD_S, cycle.adopt_references,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Timer trigger: the callback only keeps the newest raw sample (as ros2_controllers'
        # realtime buffer does); the tick decodes and judges it. A flood then costs a
        # take per message, not a decode. Odometry trigger: every sample is answered.
        # Raw in both triggers: the core's fields are read from the bytes
        # (decoding.cdr_odometry_to_sample), far cheaper than rclpy's decoder.
        on_odometry = cycle.keep_newest_odometry if trigger == TRIGGER_TIMER \
            else cycle.on_odometry
        self.subscriptions = [
            node.create_subscription(Odometry, contract.ODOM_TOPIC, on_odometry,
                                     qos.CONTROL_QOS, raw=True),
            node.create_subscription(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC,
                                     cycle.on_reference, qos.REFERENCE_QOS_BY_DURABILITY[
                                         settings.reference_durability], raw=True)]

    def close(self, cycle: ControlCycle):
        """Release: subscriptions, the reference worker and its poll, the publishers.

        Whatever ``open`` made, also after it failed half-way.
        """
        node = self._node
        for sub in self.subscriptions:
            node.destroy_subscription(sub)
        self.subscriptions = []
        if cycle.intake is not None:
            cycle.close_reference_intake()
            node.destroy_timer(self._reference_poll)
            self._reference_poll = None
        for pub in (self.torque_pub, self.commands_pub, self.state_pub):
            if pub is not None:
                node.destroy_lifecycle_publisher(pub)
        self.torque_pub = self.commands_pub = self.state_pub = None
