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

"""The ROS 2 contract: topic names, frame ids, message layouts (QoS: :mod:`.ros.qos`).

Topic names are relative, so a namespace (``__ns:=/robot1``) moves a whole robot;
``/clock`` and ``/diagnostics`` are global by ROS convention. Frames follow REP-103/105:
odometry poses in ``odom``, twists in ``base_link``.
"""

#: nav_msgs/Odometry from the plant (or a robot's driver).
ODOM_TOPIC = 'odom'
#: trajectory_msgs/MultiDOFJointTrajectory: the reference to track.
REFERENCE_TOPIC = 'reference'
#: sensor_msgs/JointState: wheel-shaft torques (effort, N*m) from the controller.
WHEEL_TORQUES_TOPIC = 'wheel_torques'
#: std_msgs/Float64MultiArray in wheel_names order, for ros2_control's forward effort
#: controller (remap to ``<controller>/commands``); published when enabled by parameter.
WHEEL_COMMANDS_TOPIC = 'wheel_commands'
#: std_msgs/Float64MultiArray with the layout :data:`CONTROLLER_STATE_FIELDS`.
CONTROLLER_STATE_TOPIC = 'controller_state'
#: std_msgs/Bool, latched: True while the controller is active and holds a reference
#: (a lockstep plant with ``wait_for_controller`` starts simulated time on it).
CONTROLLER_READY_TOPIC = 'controller_ready'
#: rosgraph_msgs/Clock, published by the plant in lockstep.
CLOCK_TOPIC = '/clock'
#: diagnostic_msgs/DiagnosticArray from every node, about once a second.
DIAGNOSTICS_TOPIC = '/diagnostics'
#: std_srvs/Trigger on the plant, private to the node (``/plant/reset``): back to its
#: initial state.
RESET_SERVICE = '~/reset'
#: nav_msgs/Path of the reference, in odom, from the reference node (visualization).
REFERENCE_PATH_TOPIC = 'reference_path'
#: nav_msgs/Path the simulated robot drove, in odom, from the plant (bounded, decimated).
DRIVEN_PATH_TOPIC = 'driven_path'
#: visualization_msgs/MarkerArray of the simulated robot in odom: body, wheels and the
#: commanded wheel forces as arrows.
ROBOT_MARKERS_TOPIC = 'robot_markers'

ODOM_FRAME = 'odom'
BASE_FRAME = 'base_link'

#: Default joint names of the three wheels (the ``wheel_names`` parameter).
DEFAULT_WHEEL_NAMES = ('wheel_0', 'wheel_1', 'wheel_2')

#: Layout of a controller_state message: one value per label, in this order. The stamp
#: (of the odometry sample the command answers) is split in seconds and nanoseconds so
#: both stay exact in float64; ``engaged`` is 1.0 when the relay law ran, 0.0 at zero
#: torque; errors (4) in m, m, rad; their rates; sliding variables (13); u of (7) in
#: N, N, N*m.
CONTROLLER_STATE_FIELDS = ('stamp_sec', 'stamp_nanosec', 'engaged',
                           'x1', 'x2', 'x3', 'x1_dot', 'x2_dot', 'x3_dot',
                           'z1', 'z2', 'z3', 'u1', 'u2', 'u3')
