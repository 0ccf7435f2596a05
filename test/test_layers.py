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

"""The import rules of the three packages, checked on the source of every module.

- ``omni_msgs_config`` (the contract, parameters, node plumbing) imports nothing of ours
  but itself;
- ``omni_relay_controller`` (the controller side) imports only ``omni_msgs_config``;
- ``omni_sim_plant`` (the simulated robot, the harness) may import both;
- only the ROS shell (the modules in :data:`ROS_SHELL`) imports rclpy or ROS message and
  service packages; everything else is the pure core.

Every ``import`` and ``from ... import`` counts, also inside functions and under
``if TYPE_CHECKING``: an import hidden in a function is still a dependency.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ('omni_msgs_config', 'omni_relay_controller', 'omni_sim_plant')
#: What each package may import of ours.
ALLOWED = {
    'omni_msgs_config': {'omni_msgs_config'},
    'omni_relay_controller': {'omni_msgs_config', 'omni_relay_controller'},
    'omni_sim_plant': {'omni_msgs_config', 'omni_relay_controller', 'omni_sim_plant'},
}
#: Modules that talk to ROS: nodes, their ``main``, parameters, messages, the recorder and
#: the timed player. Everything else must run without rclpy.
ROS_SHELL = {
    'omni_msgs_config.ros.conversions',
    'omni_msgs_config.ros.node_main',
    'omni_msgs_config.ros.parameters',
    'omni_msgs_config.ros.qos',
    'omni_msgs_config.ros.rclpy_adapter',
    'omni_relay_controller.controller_node',
    'omni_relay_controller.bags.record',
    'omni_relay_controller.bags.dds_playback',
    'omni_sim_plant.plant_node',
    'omni_sim_plant.reference_node',
    'omni_sim_plant.harness',
    'omni_sim_plant.sim_cli',
}
#: Top-level names of ROS client libraries and interface packages.
ROS_ROOTS = {'rclpy', 'rosidl_runtime_py', 'builtin_interfaces', 'std_srvs', 'rosgraph_msgs'}
ROS_SUFFIXES = ('_msgs', '_interfaces')


def module_name(path: Path) -> str:
    """Dotted module name of a file under ROOT."""
    parts = list(path.relative_to(ROOT).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def imported_modules(source: str, module: str, is_package: bool) -> list:
    """Every module named by an import statement anywhere in ``source`` (relative resolved)."""
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split('.')
                if not is_package:
                    base = base[:-1]
                base = base[:len(base) - (node.level - 1)]
                names.append('.'.join(base + ([node.module] if node.module else [])))
            else:
                names.append(node.module)
    return names


def violations(source: str, module: str, is_package: bool = False) -> list:
    """Return the broken rules of one module as readable lines (empty: it keeps them all)."""
    package = module.split('.')[0]
    found = []
    for name in imported_modules(source, module, is_package):
        root = name.split('.')[0]
        if root in PACKAGES and root not in ALLOWED[package]:
            found.append(f'{module} imports {name}: {package} may import only '
                         f'{", ".join(sorted(ALLOWED[package]))}')
        is_ros = root in ROS_ROOTS or root.endswith(ROS_SUFFIXES)
        if is_ros and module not in ROS_SHELL:
            found.append(f'{module} imports {name}: only the ROS shell may import ROS')
    return found


def all_modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob('*.py')):
            yield path


@pytest.mark.parametrize('path', list(all_modules()), ids=lambda p: module_name(p))
def test_module_keeps_the_import_rules(path):
    assert violations(path.read_text(), module_name(path), path.name == '__init__.py') == []


def test_every_shell_module_exists():
    # A renamed shell module must not leave a stale exemption behind.
    existing = {module_name(p) for p in all_modules()}
    assert ROS_SHELL <= existing, ROS_SHELL - existing


@pytest.mark.parametrize('source, module, expected', [
    # The contract importing the controller, inside a function.
    ('def f():\n    from omni_relay_controller.tracking import Command\n',
     'omni_msgs_config.ros.conversions', 'omni_msgs_config may import only'),
    # The controller importing the plant.
    ('import omni_sim_plant.plant_node\n', 'omni_relay_controller.harness',
     'omni_relay_controller may import only'),
    # A core module importing rclpy or a message package.
    ('from rclpy.node import Node\n', 'omni_relay_controller.tracking', 'only the ROS shell'),
    ('from nav_msgs.msg import Odometry\n', 'omni_sim_plant.dynamics', 'only the ROS shell'),
    # A relative import that climbs into another package's rules.
    ('from ..tracking import x\n', 'omni_relay_controller.bags.analyze', None),
])
def test_checker_catches_each_kind_of_break(source, module, expected):
    found = violations(source, module)
    if expected is None:
        assert found == []
    else:
        assert found and expected in found[0], found


def test_relative_imports_resolve_to_their_package():
    assert imported_modules('from .params import x\n', 'omni_msgs_config.references',
                            False) == ['omni_msgs_config.params']
    assert imported_modules('from . import bagio\n', 'omni_relay_controller.bags',
                            True) == ['omni_relay_controller.bags']
