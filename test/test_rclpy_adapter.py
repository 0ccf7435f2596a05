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

"""The two uses of rclpy beyond its public API (omni_msgs_config/ros/rclpy_adapter.py).

Each is exercised against the installed rclpy, so an upgrade that moves a private name
fails here, with the name, and not in a node at start-up.
"""

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

from omni_msgs_config.ros.rclpy_adapter import parameter_overrides, RCLError


@pytest.mark.parametrize('ros_args', [['--params-file'], ['-p', 'no_assignment'],
                                      ['--params-file', '/nonexistent/params.yaml']])
def test_bad_ros_arguments_raise_the_adapters_rcl_error(ros_args):
    # node_main catches exactly this type to print one line and exit 2.
    with pytest.raises(RCLError, match='Failed to parse ROS arguments'):
        remove_ros_args(['node', '--ros-args', *ros_args])


def test_rcl_error_is_not_a_catch_all():
    # Good arguments pass; the adapter's type is rcl's, not a base class of everything.
    assert remove_ros_args(['node', '--ros-args', '-p', 'a:=1']) == ['node']
    assert not issubclass(ValueError, RCLError) and issubclass(RCLError, Exception)


def test_overrides_are_readable_before_declaration_and_replaceable(context):
    node = Node('adapter_probe', context=context, cli_args=['--ros-args', '-p', 'a:=500'],
                parameter_overrides=[Parameter('b', value='x')])
    try:
        overrides = parameter_overrides(node)
        # From the command line (an int as YAML reads 500) and from the constructor.
        assert overrides['a'].value == 500 and overrides['b'].value == 'x'
        assert not node.has_parameter('a')  # not declared yet: only the overrides know it
        # The schema replaces the raw override by its validated value (500 -> 500.0), and
        # declare_parameter then takes the replacement.
        overrides['a'] = Parameter('a', value=500.0)
        assert node.declare_parameter('a', 1.0).value == 500.0
    finally:
        node.destroy_node()
