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

"""Launch the controller alone, against a robot's odometry and motor-driver topics.

    ros2 launch omni_relay_controller controller.launch.py \
        config_file:=/path/to/robot.yaml odom_topic:=/robot/odometry \
        wheel_torques_topic:=/robot/wheel_effort publish_wheel_commands:=true \
        wheel_commands_topic:=/effort_controller/commands

The controller subscribes to ``odom`` and ``reference`` and publishes ``wheel_torques``
(sensor_msgs/JointState) and, with ``publish_wheel_commands``, ``wheel_commands``
(std_msgs/Float64MultiArray for ros2_control's forward effort controller); the
``*_topic`` arguments remap them. ``--show-args`` lists every argument.
"""

from omni_msgs_config.ros.launch_support import boolean, launch_description

#: (name, default, description); the default of config_file is the installed default.yaml.
ARGUMENTS = (
    ('config_file', None, 'Package YAML config of the robot and the gains (default: '
     'share/omni_relay_controller/config/default.yaml)'),
    ('namespace', '', 'Namespace of the controller and its topics'),
    ('odom_topic', 'odom', 'nav_msgs/Odometry of the robot (remaps odom)'),
    ('reference_topic', 'reference', 'trajectory_msgs/MultiDOFJointTrajectory to track '
     '(remaps reference)'),
    ('wheel_torques_topic', 'wheel_torques', 'sensor_msgs/JointState wheel torques to the '
     'motor driver (remaps wheel_torques)'),
    ('wheel_commands_topic', 'wheel_commands', 'std_msgs/Float64MultiArray torques for '
     'ros2_control, e.g. /effort_controller/commands (remaps wheel_commands)'),
    ('publish_wheel_commands', 'false', 'Also publish wheel_commands (true|false)'),
    ('reference_durability', 'transient_local', 'QoS durability of the reference '
     'subscription: transient_local or volatile (accepts a default-QoS publisher)'),
    ('use_sim_time', 'false', 'Run on /clock (true|false)'),
    ('law', '', 'Control law, law.name (empty: config_file\'s, relay by default)'),
)
#: (topic the controller uses, argument that remaps it).
REMAPS = (('odom', 'odom_topic'), ('reference', 'reference_topic'),
          ('wheel_torques', 'wheel_torques_topic'),
          ('wheel_commands', 'wheel_commands_topic'))


def node_configs(values: dict) -> list:
    """Return the controller node for the argument values (strings, as launch gives them)."""
    parameters = {
        'config_file': values['config_file'],
        'publish_wheel_commands': boolean('publish_wheel_commands',
                                          values['publish_wheel_commands']),
        'reference_durability': values['reference_durability'],
        'use_sim_time': boolean('use_sim_time', values['use_sim_time']),
    }
    if values['law']:
        parameters['law.name'] = values['law']
    remappings = [(topic, values[argument]) for topic, argument in REMAPS
                  if values[argument] != topic]
    return [{'executable': 'controller', 'name': 'controller',
             'namespace': values['namespace'], 'parameters': parameters,
             'remappings': remappings}]


def generate_launch_description():
    """Declare the arguments; start the controller once they are known."""
    return launch_description(ARGUMENTS, node_configs)
