"""Tests of the nodes' shared ``main``: --help lists exactly what a node declares."""

import re

import pytest
import rclpy
from rclpy.context import Context

from omni_relay_controller import controller_node
from omni_sim_plant import plant_node, reference_node

NODES = [(controller_node, controller_node.ControllerNode),
         (plant_node, plant_node.PlantNode),
         (reference_node, reference_node.ReferenceNode)]
# Declared by rclpy itself, not by our nodes.
FOREIGN = {'use_sim_time', 'start_type_description_service'}


@pytest.mark.parametrize('module, node_cls', NODES)
def test_help_lists_every_declared_parameter(module, node_cls, capsys):
    assert module.main(['prog', '--help']) == 0
    text = capsys.readouterr().out
    listed = set(re.findall(r'^  (\S+) = ', text, flags=re.MULTILINE))
    context = Context()
    rclpy.init(context=context)
    try:
        node = node_cls(context=context)
        declared = set(node._parameters) - FOREIGN
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    # The help is generated from the dataclasses; the node declares from them too. Both
    # sets must be equal, so a parameter added to a node shows in --help.
    assert listed == declared
    assert text.startswith('usage: ')


def test_a_config_given_as_ros_params_file_is_one_line_error(repo_root, capsys):
    # config/default.yaml is not a ROS parameter file (no ros__parameters): rcl refuses it.
    status = controller_node.main(['controller', '--ros-args', '--params-file',
                                   str(repo_root / 'config' / 'default.yaml')])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith('controller: error: ') and err.count('\n') == 1
    assert 'config_file' in err
