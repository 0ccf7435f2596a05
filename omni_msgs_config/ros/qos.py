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

"""The QoS profile of every topic of the contract (:mod:`omni_msgs_config.contract`).

rclpy's ``QoSProfile`` is the only type used; the names in the contract say which topic
each profile is for.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Odometry and torque commands: reliable, so that lockstep never loses the one message
#: each period depends on; a short history, since only the newest sample matters.
CONTROL_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: The reference: transient local with depth 1, so a controller that starts late still
#: receives the trajectory that is in force.
REFERENCE_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: A reference publisher with ROS's default QoS (``ros2 topic pub`` without
#: ``--qos-durability``): what a controller with ``reference_durability: volatile``
#: subscribes with. It matches transient-local publishers too, but does not get the sample
#: a transient-local publisher sent before the controller started.
REFERENCE_VOLATILE_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                                    reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.VOLATILE)
#: The controller's reference subscription QoS by its ``reference_durability`` value.
REFERENCE_QOS_BY_DURABILITY = {'transient_local': REFERENCE_QOS,
                               'volatile': REFERENCE_VOLATILE_QOS}
#: controller_ready: its newest value for a subscriber that starts late (latched).
CONTROLLER_READY_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: /clock: reliable, as rclpy's own time source subscribes to it.
CLOCK_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: Diagnostics and controller state: monitoring only.
MONITOR_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: Paths and markers: reliable and volatile as RViz's and Foxglove's defaults; only the
#: newest matters.
VISUALIZATION_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                               reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE)
