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


"""What ``ros2 param set /controller NAME VALUE`` prints, as docs/reference/parameters.md shows it.

ros2cli is not on the package index here, so the test does what its ``param set`` verb
does (ros2param 0.32, jazzy): the value through ``rclpy.parameter.get_parameter_value``
(YAML, so ``1e300`` is text), one call of the node's ``~/set_parameters`` service, and the
reply printed as ``Set parameter successful`` or ``Setting parameter failed: <reason>``.
Every ``$ ros2 param set /controller ...`` line of the page and the line after it are
checked against a running controller: the page shows what a user sees, not what the
validators were meant to say (a value outside a declared range is refused by rclpy's
descriptor check before the node's own validation runs).
"""

from pathlib import Path
import re
import time

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import get_parameter_value, Parameter

from omni_msgs_config.ros import dds_teardown
from omni_relay_controller.controller_node import ControllerNode

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / 'docs' / 'reference' / 'parameters.md'
COMMAND = re.compile(r'^\s*\$ ros2 param set /controller (\S+) (\S+)\s*$')


def transcript() -> list:
    """Return (name, value text, the line printed) for each ros2 param set line of the page."""
    lines = PAGE.read_text(encoding='utf-8').splitlines()
    return [(*match.groups(), lines[i + 1].strip()) for i, line in enumerate(lines)
            if (match := COMMAND.match(line))]


def ros2_param_set_reply(executor, client, name: str, text: str) -> str:
    """Return what ros2param's set verb prints for one reply of ~/set_parameters."""
    request = SetParameters.Request(
        parameters=[ParameterMsg(name=name, value=get_parameter_value(string_value=text))])
    future = client.call_async(request)
    deadline = time.monotonic() + 30.0
    while not future.done():
        assert time.monotonic() < deadline, 'no reply from /controller/set_parameters'
        executor.spin_once(timeout_sec=0.05)
    [result] = future.result().results
    head = 'Set parameter successful' if result.successful else 'Setting parameter failed'
    return f'{head}: {result.reason}' if result.reason else head


def test_the_page_shows_what_ros2_param_set_prints(context):
    lines = transcript()
    # The cases the page promises: our validator's reason, rclpy's range check, YAML's
    # text for 1e300, a read-only parameter, an undeclared one, an accepted change.
    assert len(lines) >= 6, lines
    assert any(reply.startswith('Set parameter successful') for *_, reply in lines)
    controller = ControllerNode(context=context,
                                parameter_overrides=[Parameter('autostart', value=False)])
    caller = Node('ros2cli_param_set', context=context)
    executor = SingleThreadedExecutor(context=context)
    try:
        client = caller.create_client(SetParameters, '/controller/set_parameters')
        executor.add_node(controller)
        executor.add_node(caller)
        deadline = time.monotonic() + 30.0
        while not client.service_is_ready():
            assert time.monotonic() < deadline, 'service /controller/set_parameters not found'
            executor.spin_once(timeout_sec=0.05)
        for name, text, printed in lines:
            assert ros2_param_set_reply(executor, client, name, text) == printed, (name, text)
    finally:
        executor.shutdown(timeout_sec=1.0)
        dds_teardown.destroy_node(caller)
        dds_teardown.destroy_node(controller)
