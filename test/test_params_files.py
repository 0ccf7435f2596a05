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

"""config/*.params.yaml: up to date, installed, and equal to config_file in every value.

Each generated file is given to its node(s) as ``--ros-args --params-file F`` in a private
Context (rcl parses it, as for ``ros2 run``); a second Context builds the same node with
``config_file:=`` the package YAML. Every parameter the node declares must have the same
value both ways (``config_file`` itself aside).
"""

from glob import glob
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from omni_msgs_config.ros import dds_teardown, params_files
from omni_relay_controller.controller_node import CONTROLLER_SECTIONS, ControllerNode
from omni_sim_plant.plant_node import PLANT_SECTIONS, PlantNode
from omni_sim_plant.reference_node import ReferenceNode

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config'
NODES = {'controller': ControllerNode, 'plant': PlantNode, 'reference': ReferenceNode}


def test_generated_files_are_up_to_date(tmp_path):
    written = params_files.write_files(CONFIG, tmp_path)
    assert len(written) == 4 * len(params_files.CONFIGS)
    for path in written:
        assert (CONFIG / path.name).read_text() == path.read_text(), \
            f'{path.name} is stale: run python -m omni_msgs_config.ros.params_files'
    assert params_files.stale_files(CONFIG) == []
    assert params_files.main(['--check']) == 0


def test_check_reports_a_stale_file(tmp_path, capsys):
    for name in ('default.yaml', 'paper_newton.yaml', 'paper_volt.yaml'):
        (tmp_path / name).write_text((CONFIG / name).read_text())
    assert params_files.main(['--config-dir', str(tmp_path), '--check']) == 1
    assert params_files.main(['--config-dir', str(tmp_path)]) == 0
    assert params_files.main(['--config-dir', str(tmp_path), '--check']) == 0
    (tmp_path / 'plant.params.yaml').write_text('# edited\n')
    assert params_files.stale_files(tmp_path) == ['plant.params.yaml']


def test_node_sections_match_the_nodes():
    assert params_files.NODE_SECTIONS['controller'] == CONTROLLER_SECTIONS
    assert params_files.NODE_SECTIONS['plant'] == PLANT_SECTIONS


def test_installed_with_the_configs():
    # setup.py installs sorted(glob('config/*.yaml')) to share/omni_relay_controller/config.
    assert "glob('config/*.yaml')" in (ROOT / 'setup.py').read_text()
    shipped = {Path(p).name for p in glob(str(CONFIG / '*.yaml'))}
    assert {'controller.params.yaml', 'plant.params.yaml', 'reference.params.yaml',
            'sim.params.yaml'} <= shipped


def _values(node) -> dict:
    names = node.list_parameters([], 0).names
    return {n: node.get_parameter(n).value for n in names if n != 'config_file'}


def _build(nodes, args=None, overrides=()):
    """Build the named nodes in one private Context; return {name: values}."""
    context = Context()
    rclpy.init(context=context, args=args, signal_handler_options=SignalHandlerOptions.NO)
    built = []
    try:
        for name in nodes:
            built.append(NODES[name](context=context, parameter_overrides=[
                Parameter(k, value=v) for k, v in overrides]))
        return {n.get_name(): _values(n) for n in built}
    finally:
        for n in built:
            dds_teardown.destroy_node(n)
        rclpy.shutdown(context=context)


def _own_sections_only(values: dict, node: str) -> dict:
    sections = params_files.NODE_SECTIONS[node]
    return {k: v for k, v in values.items() if k.split('.')[0] in sections}


@pytest.mark.parametrize('config_name', params_files.CONFIGS)
@pytest.mark.parametrize('node', list(NODES))
def test_params_file_equals_config_file(config_name, node):
    path = CONFIG / params_files.file_name(config_name, node)
    from_file = _build([node], ['--ros-args', '--params-file', str(path)])[node]
    from_config = _build([node], overrides=[
        ('config_file', str(CONFIG / f'{config_name}.yaml'))])[node]
    assert from_file == from_config
    # The file does carry the config (not only the defaults) where the config differs.
    assert _own_sections_only(from_file, node)


@pytest.mark.parametrize('config_name', params_files.CONFIGS)
def test_sim_params_file_gives_each_node_its_own(config_name):
    path = CONFIG / params_files.file_name(config_name, params_files.SIM)
    from_file = _build(list(NODES), ['--ros-args', '--params-file', str(path)])
    from_config = _build(list(NODES), overrides=[
        ('config_file', str(CONFIG / f'{config_name}.yaml'))])
    assert from_file == from_config


def test_a_differing_config_shows_in_the_file():
    # paper_newton differs from the defaults: its file must not give the defaults.
    newton = _build(['controller'], ['--ros-args', '--params-file',
                                     str(CONFIG / 'paper_newton.controller.params.yaml')])
    default = _build(['controller'])
    assert newton['controller'] != default['controller']
