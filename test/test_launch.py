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

"""launch/*.launch.py: what they name exists, their defaults are the config's, they run.

launch and launch_ros are not on the package index here, so the launch files keep their
logic in plain functions (``node_configs``) that import no launch package:

- the source (ast) names only executables declared in setup.py's entry points, and
  parameter names and remaps the nodes declare;
- the nodes each file would start are built in a private Context with exactly the
  parameters and remaps the file gives them (every argument set, and every default), so
  a name a node does not declare, or a value it refuses, fails here;
- the argument defaults equal the config's and the nodes' defaults;
- where ``launch_ros`` is importable the LaunchDescription is built and its
  OpaqueFunction run for real.
"""

import ast
import os
from pathlib import Path
import re
import sys
import time
import types

import pytest
from rclpy.parameter import Parameter

from omni_msgs_config import contract
from omni_msgs_config.params import load_config
from omni_msgs_config.ros import dds_teardown, launch_support
from omni_relay_controller.controller_node import ControllerNode, ControllerSettings
from omni_sim_plant.plant_node import PlantNode, PlantSettings
from omni_sim_plant.reference_node import ReferenceNode

ROOT = Path(__file__).resolve().parent.parent
LAUNCH = ROOT / 'launch'
FILES = ('sim.launch.py', 'controller.launch.py')
NODE_CLASSES = {'controller': ControllerNode, 'plant': PlantNode, 'reference': ReferenceNode}
NODE_MODULES = {'controller': 'omni_relay_controller.controller_node',
                'plant': 'omni_sim_plant.plant_node',
                'reference': 'omni_sim_plant.reference_node'}


def load(name):
    """Import a launch file as ros2 launch does, without writing launch/__pycache__."""
    path = LAUNCH / name
    module = types.ModuleType(name.replace('.', '_'))
    module.__file__ = str(path)
    exec(compile(path.read_text(), str(path), 'exec'), module.__dict__)
    return module


def entry_points() -> dict:
    """Return executable name -> the module whose main() its console script runs."""
    import importlib
    text = (ROOT / 'setup.py').read_text()
    return {name: importlib.import_module(module).MODULES[function]
            for name, module, function in re.findall(r"'(\w+) = ([\w.]+):(\w+)'", text)}


@pytest.fixture(autouse=True)
def installed_share(monkeypatch):
    # The package is installed in this interpreter's prefix (make setup), as colcon's
    # install/ would be: ament_index finds its share/ through AMENT_PREFIX_PATH. A
    # sourced workspace that has it (ros2 launch's own setting) is kept.
    from ament_index_python.packages import get_package_share_directory
    try:
        get_package_share_directory('omni_relay_controller')
    except (LookupError, OSError):
        monkeypatch.setenv('AMENT_PREFIX_PATH', sys.prefix)


def _source_names(path: Path) -> dict:
    """Return the executables, parameter names and remapped topics the source names."""
    tree = ast.parse(path.read_text())
    found = {'executables': set(), 'parameters': set(), 'remaps': set()}
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'executable' \
                        and isinstance(value, ast.Constant):
                    found['executables'].add(value.value)
        if isinstance(node, ast.FunctionDef) and node.name == 'node_configs':
            for inner in ast.walk(node):
                # Parameter names: keys of dict literals and of item assignments.
                if isinstance(inner, ast.Dict):
                    found['parameters'].update(
                        k.value for k in inner.keys if isinstance(k, ast.Constant)
                        and k.value not in ('executable', 'name', 'namespace', 'parameters',
                                            'remappings', 'shutdown_on_exit'))
                if isinstance(inner, ast.Assign):
                    for target in inner.targets:
                        if isinstance(target, ast.Subscript) and \
                                isinstance(target.slice, ast.Constant):
                            found['parameters'].add(target.slice.value)
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'REMAPS' for t in node.targets):
            found['remaps'].update(elt.elts[0].value for elt in node.value.elts)
    return found


def _declared(context, executable) -> object:
    return NODE_CLASSES[executable](context=context, parameter_overrides=[
        Parameter('autostart', value=False)] if executable == 'controller' else [])


@pytest.mark.parametrize('name', FILES)
def test_source_names_only_what_exists(name, context):
    found = _source_names(LAUNCH / name)
    points = entry_points()
    assert found['executables'] and found['parameters']
    for executable in found['executables']:
        assert points.get(executable) == NODE_MODULES[executable], executable
    nodes = [_declared(context, e) for e in NODE_CLASSES]
    try:
        for parameter in found['parameters']:
            assert any(n.has_parameter(parameter) for n in nodes), parameter
    finally:
        for n in nodes:
            dds_teardown.destroy_node(n)
    contract_topics = {contract.ODOM_TOPIC, contract.REFERENCE_TOPIC,
                       contract.WHEEL_TORQUES_TOPIC, contract.WHEEL_COMMANDS_TOPIC}
    assert found['remaps'] <= contract_topics


def _defaults(module) -> dict:
    return {name: launch_support.default_config_file() if default is None else default
            for name, default, _ in module.ARGUMENTS}


def _start(context, node):
    """Build one launch node entry in ``context`` as launch_ros would start it."""
    cli = ['--ros-args'] + [a for old, new in node['remappings'] for a in ('-r', f'{old}:={new}')]
    return NODE_CLASSES[node['executable']](
        node_name=node['name'], namespace=node['namespace'], context=context,
        cli_args=cli, parameter_overrides=[Parameter(k, value=v)
                                           for k, v in node['parameters'].items()])


def _check_started(context, configs):
    built = []
    try:
        for node in configs:
            made = _start(context, node)
            built.append(made)
            for key, value in node['parameters'].items():
                assert made.has_parameter(key), (node['executable'], key)
                assert made.get_parameter(key).value == value, (node['executable'], key)
        return {n.get_name(): n for n in built}, built
    except BaseException:
        for n in built:
            dds_teardown.destroy_node(n)
        raise


def test_sim_defaults_are_the_configs(context):
    module = load('sim.launch.py')
    defaults = _defaults(module)
    installed = Path(defaults['config_file'])
    assert installed.parts[-4:] == ('share', 'omni_relay_controller', 'config', 'default.yaml')
    assert installed.parent.parent.parent.parent.is_dir()
    assert load_config(installed) == load_config(ROOT / 'config' / 'default.yaml')
    assert defaults['time_mode'] == PlantSettings.time_mode == 'realtime'
    by_name, built = _check_started(context, module.node_configs(defaults))
    try:
        config = load_config(ROOT / 'config' / 'default.yaml')
        plant = by_name['plant']
        assert plant.get_parameter('simulation.control_rate').value == \
            config.simulation.control_rate
        assert plant.get_parameter('time_mode').value == 'realtime'
        controller = by_name['controller']
        assert controller.get_parameter('control_rate').value == \
            ControllerSettings.control_rate
        assert controller.get_parameter('law.name').value == config.law.name
        assert not controller.get_parameter('use_sim_time').value
        # Real time starts cleanly: the plant holds its initial state and the reference
        # its t = 0 until controller_ready (nobody publishes it here).
        assert plant.waiting_for_controller and plant.get_parameter('paused').value
        assert by_name['reference'].start.waiting
    finally:
        for n in built:
            dds_teardown.destroy_node(n)


def test_sim_every_argument_set(context):
    module = load('sim.launch.py')
    values = {**_defaults(module), 'namespace': '/robot1', 'time_mode': 'lockstep',
              'control_rate': '500', 'law': 'boundary_layer'}
    by_name, built = _check_started(context, module.node_configs(values))
    try:
        assert set(by_name) == {'plant', 'reference', 'controller'}
        assert all(n.get_namespace() == '/robot1' for n in built)
        plant, controller = by_name['plant'], by_name['controller']
        assert plant.lockstep and plant.rate == 500.0
        assert controller.get_parameter('use_sim_time').value
        assert by_name['reference'].get_parameter('use_sim_time').value
        assert controller.get_parameter('law.name').value == 'boundary_layer'
        assert controller.get_parameter('control_rate').value == 500.0
    finally:
        for n in built:
            dds_teardown.destroy_node(n)
    with pytest.raises(ValueError, match='time_mode'):
        module.node_configs({**values, 'time_mode': 'fast'})


def test_sim_engine_arguments_go_to_the_plant(context):
    module = load('sim.launch.py')
    defaults = _defaults(module)
    assert defaults['engine'] == defaults['wheel_model'] == ''  # config_file's values
    plant = next(c for c in module.node_configs(defaults) if c['executable'] == 'plant')
    assert 'plant.engine' not in plant['parameters']
    values = {**defaults, 'engine': 'mujoco', 'wheel_model': 'anisotropic'}
    configs = {c['executable']: c for c in module.node_configs(values)}
    assert configs['plant']['parameters']['plant.engine'] == 'mujoco'
    assert configs['plant']['parameters']['plant.wheel_model'] == 'anisotropic'
    assert not any(k.startswith('plant.') for c in ('controller', 'reference')
                   for k in configs[c]['parameters'])
    for name, bad in (('engine', 'bullet'), ('wheel_model', 'tracks')):
        with pytest.raises(ValueError, match=f'launch argument {name} must be one of'):
            module.node_configs({**values, name: bad})
    # The plant node takes them (the MuJoCo robot compiled at start).
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    by_name, built = _check_started(context, [configs['plant']])
    try:
        assert by_name['plant'].engine is not None and by_name['plant'].engine.nv == 9
    finally:
        for n in built:
            dds_teardown.destroy_node(n)


def test_controller_defaults_and_remaps(context):
    module = load('controller.launch.py')
    defaults = _defaults(module)
    assert defaults['odom_topic'] == contract.ODOM_TOPIC
    assert defaults['reference_topic'] == contract.REFERENCE_TOPIC
    assert defaults['wheel_torques_topic'] == contract.WHEEL_TORQUES_TOPIC
    assert defaults['wheel_commands_topic'] == contract.WHEEL_COMMANDS_TOPIC
    assert defaults['reference_durability'] == ControllerSettings.reference_durability
    assert defaults['publish_wheel_commands'] == \
        str(ControllerSettings.publish_wheel_commands).lower()
    assert module.node_configs(defaults)[0]['remappings'] == []
    values = {**defaults, 'odom_topic': '/robot/odometry', 'reference_topic': 'plan',
              'wheel_torques_topic': '/robot/wheel_effort',
              'wheel_commands_topic': '/effort_controller/commands',
              'publish_wheel_commands': 'true', 'reference_durability': 'volatile',
              'law': 'super_twisting', 'namespace': '/r2'}
    by_name, built = _check_started(context, module.node_configs(values))
    try:
        controller = by_name['controller']
        assert controller.get_namespace() == '/r2'
        assert {s.topic_name for s in controller.topics.subscriptions} == \
            {'/robot/odometry', '/r2/plan'}
        assert controller.torque_pub.topic_name == '/robot/wheel_effort'
        assert controller.commands_pub.topic_name == '/effort_controller/commands'
        assert controller.get_parameter('law.name').value == 'super_twisting'
    finally:
        for n in built:
            dds_teardown.destroy_node(n)


def test_launch_files_are_installed():
    text = (ROOT / 'setup.py').read_text()
    assert "glob('launch/*.launch.py')" in text and "'/launch'" in text
    assert '<exec_depend>launch_ros</exec_depend>' in (ROOT / 'package.xml').read_text()


@pytest.mark.parametrize('name', FILES)
def test_launch_description_for_real(name):
    pytest.importorskip('launch_ros')
    from launch_ros.actions import Node

    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler
    from launch.utilities import perform_substitutions

    module = load(name)
    description = module.generate_launch_description()
    arguments = [e for e in description.entities if isinstance(e, DeclareLaunchArgument)]
    assert [a.name for a in arguments] == [n for n, _, _ in module.ARGUMENTS]
    context = LaunchContext()
    for argument in arguments:
        context.launch_configurations[argument.name] = perform_substitutions(
            context, argument.default_value)
    opaque = next(e for e in description.entities if isinstance(e, OpaqueFunction))
    actions = opaque.execute(context)
    nodes = [a for a in actions if isinstance(a, Node)]
    handlers = [a for a in actions if isinstance(a, RegisterEventHandler)]
    assert nodes and len(nodes) + len(handlers) == len(actions)
    # sim.launch.py: the controller's exit shuts the launch down.
    assert len(handlers) == (1 if name == 'sim.launch.py' else 0)
    expected = [c['executable'] for c in module.node_configs(dict(
        context.launch_configurations))]

    def text(value):
        return value if isinstance(value, str) else perform_substitutions(context, value)
    assert [text(n.node_executable) for n in nodes] == expected
    assert {text(n.node_package) for n in nodes} == {launch_support.PACKAGE}
    assert os.environ['AMENT_PREFIX_PATH']


# --- issue 15: launched lockstep, argument errors, exit of the controller ----------

def test_sim_argument_errors_name_the_argument():
    module = load('sim.launch.py')
    values = _defaults(module)
    for bad in ('abc', 'nan', 'inf'):
        with pytest.raises(ValueError, match='control_rate'):
            module.node_configs({**values, 'control_rate': bad})
    with pytest.raises(ValueError, match='publish_wheel_commands'):
        load('controller.launch.py').node_configs(
            {**_defaults(load('controller.launch.py')), 'publish_wheel_commands': 'yes'})


def test_sim_controller_exit_shuts_the_launch_down():
    # launch is not installed here: the structure says which node ends the launch, and
    # launch_description turns that mark into OnProcessExit -> Shutdown (checked by
    # test_launch_description_for_real where launch_ros is importable, and in the source).
    configs = load('sim.launch.py').node_configs(_defaults(load('sim.launch.py')))
    marked = [c['executable'] for c in configs if c.get('shutdown_on_exit')]
    assert marked == ['controller']
    source = (ROOT / 'omni_msgs_config' / 'ros' / 'launch_support.py').read_text()
    tree = ast.parse(source)
    calls = {n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call)
             and isinstance(n.func, ast.Name)}
    assert {'RegisterEventHandler', 'OnProcessExit', 'Shutdown'} <= calls
    assert "node.get('shutdown_on_exit')" in source


def test_launched_lockstep_waits_until_the_controller_holds_the_reference(context):
    # The three nodes as sim.launch.py starts them in lockstep, the reference node last
    # (a slow start of its process): the plant must not step before the controller holds
    # the reference, so no early sample gets a no_reference zero (issue 15, item 8).
    from rclpy.executors import SingleThreadedExecutor
    module = load('sim.launch.py')
    configs = {c['executable']: c for c in module.node_configs(
        {**_defaults(module), 'time_mode': 'lockstep'})}
    assert configs['plant']['parameters']['wait_for_controller'] is True
    built = []
    executor = SingleThreadedExecutor(context=context)
    try:
        for name in ('plant', 'controller'):
            built.append(_start(context, configs[name]))
            executor.add_node(built[-1])
        plant, controller = built
        assert plant.settings.paused and plant.waiting_for_controller
        deadline = time.monotonic() + 30.0
        # Discovery between plant and controller, then a bounded number of rounds.
        while not (plant.odom_pub.get_subscription_count() > 0
                   and controller.status.ready_pub.get_subscription_count() > 0):
            assert time.monotonic() < deadline
            executor.spin_once(timeout_sec=0.02)
        for _ in range(50):
            executor.spin_once(timeout_sec=0.01)
        assert plant.counters['steps'] == 0 and controller.tracker.commands == 0
        built.append(_start(context, configs['reference']))
        executor.add_node(built[-1])
        while plant.counters['steps'] < 20:
            assert time.monotonic() < deadline, plant.counters
            executor.spin_once(timeout_sec=0.02)
        assert not plant.settings.paused
        tracker = controller.tracker
        assert tracker.zero_reasons['no_reference'] == 0, tracker.zero_reasons
        assert tracker.engaged_commands >= 20
    finally:
        executor.shutdown(timeout_sec=1.0)
        for n in built:
            dds_teardown.destroy_node(n)
