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

"""What both launch files share: the package's config path and the launch description.

A launch file here declares ``ARGUMENTS`` ((name, default, description); a None default
is the installed ``config/default.yaml``) and a pure ``node_configs(values)`` returning
the nodes to start as plain dicts, which tests check without launch_ros;
:func:`launch_description` turns the two into a LaunchDescription. ``launch`` and
``launch_ros`` are imported inside it, so this module loads without them. A node dict
with ``shutdown_on_exit`` ends the whole launch when its process exits (an
OnProcessExit handler with a Shutdown action). A bad argument value raises ValueError
naming the argument (``control_rate:=abc``), which launch prints as the error.
"""

from __future__ import annotations

import math
import os

PACKAGE = 'omni_relay_controller'
_BOOLEANS = {'true': True, 'false': False}


def default_config_file() -> str:
    """Return the installed default.yaml of the package."""
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory(PACKAGE), 'config', 'default.yaml')


def boolean(name: str, text: str) -> bool:
    """Return a launch argument's 'true' / 'false' as a bool (ValueError naming it)."""
    try:
        return _BOOLEANS[text.strip().lower()]
    except KeyError:
        raise ValueError(f'{name} must be true or false, got {text!r}') from None


def number(name: str, text: str) -> float:
    """Return a launch argument as a finite float (ValueError naming the argument)."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f'launch argument {name} must be a number, got {text!r}') from None
    if not math.isfinite(value):
        raise ValueError(f'launch argument {name} must be finite, got {text!r}')
    return value


def launch_description(arguments, node_configs, choices=None):
    """Declare ``arguments``; start ``node_configs(values)``'s nodes once values are known.

    ``choices``: {argument name: allowed values} for DeclareLaunchArgument.
    """
    from launch_ros.actions import Node

    from launch import LaunchDescription
    from launch.actions import (DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler,
                                Shutdown)
    from launch.event_handlers import OnProcessExit

    def start_nodes(context):
        values = {name: context.launch_configurations[name] for name, _, _ in arguments}
        actions = []
        for node in node_configs(values):
            action = Node(package=PACKAGE, output='screen', emulate_tty=True,
                          executable=node['executable'], name=node['name'],
                          namespace=node['namespace'], parameters=[node['parameters']],
                          remappings=node['remappings'])
            actions.append(action)
            if node.get('shutdown_on_exit'):
                actions.append(RegisterEventHandler(OnProcessExit(
                    target_action=action, on_exit=[Shutdown(
                        reason=f'{node["executable"]} exited')])))
        return actions

    choices = choices or {}
    declared = []
    for name, default, description in arguments:
        extra = {'choices': list(choices[name])} if name in choices else {}
        declared.append(DeclareLaunchArgument(
            name, default_value=default_config_file() if default is None else default,
            description=description, **extra))
    return LaunchDescription([*declared, OpaqueFunction(function=start_nodes)])
