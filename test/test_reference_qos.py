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

"""The controller's ``reference_durability``: which reference publishers reach it.

A probe publisher of each QoS (transient local, as the reference node; volatile, ROS's
default and what ``ros2 topic pub`` uses unless told ``--qos-durability
transient_local``) against a controller subscribing with each durability, in one private
Context. Reached: the controller holds the reference. Not reached: DDS reports the
incompatible QoS to the publisher (an event, so no wait for something not to happen).
"""

import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from trajectory_msgs.msg import MultiDOFJointTrajectory

from omni_msgs_config import contract
from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference
from omni_msgs_config.ros import conversions, dds_teardown, qos
from omni_msgs_config.trajectory import TrajectoryReference
from omni_relay_controller.controller_node import ControllerNode

PUBLISHER_QOS = {'transient_local': qos.REFERENCE_QOS,
                 'volatile': qos.REFERENCE_VOLATILE_QOS}


def _trajectory():
    reference = make_reference(Config().reference)
    return conversions.reference_to_trajectory(
        TrajectoryReference.from_reference(reference, 1, 10_000_000, 201))


@pytest.mark.parametrize('durability, publisher, reached', [
    ('transient_local', 'transient_local', True),
    ('transient_local', 'volatile', False),  # a plain `ros2 topic pub` never arrives
    ('volatile', 'volatile', True),
    ('volatile', 'transient_local', True),
])
def test_reference_durability(durability, publisher, reached):
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    try:
        controller = ControllerNode(context=context, parameter_overrides=[
            Parameter('reference_durability', value=durability),
            Parameter('use_sim_time', value=True), Parameter('trigger', value='odometry')])
        probe = rclpy.create_node('probe', context=context)
        nodes += [controller, probe]
        incompatible = []
        pub = probe.create_publisher(
            MultiDOFJointTrajectory, contract.REFERENCE_TOPIC, PUBLISHER_QOS[publisher],
            event_callbacks=PublisherEventCallbacks(incompatible_qos=incompatible.append))
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)

        def spin_until(done, timeout=10.0):
            deadline = time.monotonic() + timeout
            while not done():
                assert time.monotonic() < deadline, 'bounded wait expired'
                executor.spin_once(timeout_sec=0.02)

        assert controller.get_parameter('reference_durability').value == durability
        if reached:
            spin_until(lambda: pub.get_subscription_count() > 0)
            pub.publish(_trajectory())
            spin_until(lambda: controller.tracker.reference is not None)
            assert incompatible == []
        else:
            spin_until(lambda: incompatible)
            assert incompatible[0].last_policy_kind.name.endswith('DURABILITY')
            assert pub.get_subscription_count() == 0
        executor.shutdown(timeout_sec=1.0)
    finally:
        for node in nodes:
            dds_teardown.destroy_node(node)
        rclpy.shutdown(context=context)


def test_help_says_how_to_publish_by_hand():
    from omni_msgs_config.ros.node_main import parameter_help
    from omni_relay_controller.controller_node import CONTROLLER_SECTIONS, ControllerSettings
    text = parameter_help('controller', '', CONTROLLER_SECTIONS, ControllerSettings)
    assert 'reference_durability' in text and '--qos-durability transient_local' in text
