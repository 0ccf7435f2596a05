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

- ``omni_msgs_config`` (the contract and, in ``omni_msgs_config.ros``, the shared ROS
  shell) imports nothing of ours but itself;
- ``omni_relay_controller`` (the controller side) imports only ``omni_msgs_config``, never
  ``omni_sim_plant``;
- ``omni_sim_plant`` (the simulated robot, the harness) may import both;
- only the ROS shell (the modules in :data:`ROS_SHELL`) imports ROS (:func:`is_ros`:
  rclpy, launch, ament, rosbag2_py, tf2, rosidl, message and service packages);
  everything else is the pure core, and a pure module may not reach the shell either,
  directly or through any chain of our own modules (reported with the chain);
- an optional dependency (:data:`OPTIONAL`: matplotlib, mujoco, dask) is imported in one
  module only, the one that imports it on first use.

Every ``import`` and ``from ... import`` counts, also inside functions and under
``if TYPE_CHECKING``, and so do ``importlib.import_module('name')`` and
``__import__('name')`` with a literal name: an import hidden in a function is still a
dependency. ``from package import module`` names the module, and importing a module runs
its packages' ``__init__`` too, so both are edges of the import graph.
"""

import ast
from collections import deque
import functools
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
#: The modules that talk to ROS (a name covers the modules under it): the shared shell
#: package, the nodes (and the controller's command publishing, on the cdr layouts), the
#: one-process composers, the recorder and the timed player,
#: and the executables (their entry points start through ``omni_msgs_config.ros.startup``;
#: ``replay`` chooses between the timed player and the pure deterministic replay).
#: Everything else must run without rclpy.
ROS_SHELL = {
    'omni_msgs_config.ros',
    'omni_relay_controller.controller_node',
    'omni_relay_controller.command_publisher',
    'omni_relay_controller.controller_topics',
    'omni_relay_controller.status_publisher',
    'omni_relay_controller.executables',
    'omni_relay_controller.bags.record',
    'omni_relay_controller.bags.dds_playback',
    'omni_relay_controller.bags.replay_cli',
    'omni_sim_plant.plant_node',
    'omni_sim_plant.reference_node',
    'omni_sim_plant.harness',
    'omni_sim_plant.in_process',
    'omni_sim_plant.sim_cli',
    'omni_sim_plant.demo',
    'omni_sim_plant.executables',
}
#: Top-level names of ROS client libraries, tools and interface packages.
ROS_ROOTS = {'rclpy', 'rcl', 'launch', 'launch_ros', 'ament_index_python', 'rosbag2_py',
             'tf2_ros', 'tf2_py', 'message_filters', 'rpyutils', 'builtin_interfaces'}
ROS_PREFIXES = ('rosidl_', 'rcl_', 'ros2')
ROS_SUFFIXES = ('_msgs', '_interfaces', '_srvs')
#: Optional dependencies (imported on first use, so a run without them, or without their
#: import cost, works) and the one module of ours that imports each.
OPTIONAL = {
    'matplotlib': 'omni_relay_controller.optional',
    'mujoco': 'omni_sim_plant.mujoco_engine',
    'dask': 'omni_sim_plant.batch_runner',
    'distributed': 'omni_sim_plant.batch_runner',
}
#: The modules that may import inside a function, and why: an optional dependency imported
#: on first use (:data:`OPTIONAL`; launch and ament exist only in a ROS installation), or
#: ``replay``'s timed playback, the one part of ``replay`` that needs rclpy.
LAZY_IMPORTS = {
    'omni_msgs_config.ros.launch_support': 'launch, launch_ros, ament_index_python',
    'omni_relay_controller.bags.replay_cli': 'dds_playback (rclpy) for the timed playback',
    **{module: root for root, module in OPTIONAL.items()},
}


def is_ros(name: str) -> bool:
    """Tell whether the dotted module ``name`` belongs to ROS."""
    root = name.split('.')[0]
    return root in ROS_ROOTS or root.startswith(ROS_PREFIXES) or root.endswith(ROS_SUFFIXES)


def in_shell(module: str) -> bool:
    """Tell whether ``module`` is one of :data:`ROS_SHELL` or under one of them."""
    return any(module == s or module.startswith(s + '.') for s in ROS_SHELL)


def module_name(path: Path) -> str:
    """Dotted module name of a file under ROOT."""
    parts = list(path.relative_to(ROOT).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def _literal_import(node: ast.Call):
    """Return the literal name of ``importlib.import_module('x')`` or ``__import__('x')``."""
    func = node.func
    name = func.id if isinstance(func, ast.Name) else \
        func.attr if isinstance(func, ast.Attribute) else None
    if name not in ('import_module', '__import__') or not node.args:
        return None
    arg = node.args[0]
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str) and arg.value:
        return arg.value
    return None


def imported_modules(source: str, module: str, is_package: bool) -> list:
    """Every module named by an import anywhere in ``source`` (relative resolved).

    ``from a import b`` gives ``a`` and ``a.b`` (``b`` may be a module; the graph keeps
    only names that are modules of ours).
    """
    return list(_imported_modules(source, module, is_package))


@functools.lru_cache(maxsize=None)
def _imported_modules(source: str, module: str, is_package: bool) -> tuple:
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
                base = '.'.join(base + ([node.module] if node.module else []))
            else:
                base = node.module
            names.append(base)
            names.extend(f'{base}.{alias.name}' for alias in node.names if alias.name != '*')
        elif isinstance(node, ast.Call):
            literal = _literal_import(node)
            if literal is not None:
                names.append(literal)
    return tuple(names)


class ImportGraph:
    """The import graph of a set of our modules: ``{module: (source, is_package)}``."""

    def __init__(self, modules: dict):
        self.modules = set(modules)
        self.imports = {}  # module -> every name it imports (ours, ROS, others)
        self.edges = {}  # module -> our modules it runs on import (parents included)
        for module, (source, is_package) in modules.items():
            names = imported_modules(source, module, is_package)
            self.imports[module] = names
            targets = set()
            for name in names:
                parts = name.split('.')
                for k in range(1, len(parts) + 1):
                    prefix = '.'.join(parts[:k])
                    if prefix in self.modules and prefix != module:
                        targets.add(prefix)
            self.edges[module] = sorted(targets)

    @classmethod
    def of_tree(cls, replace: dict | None = None) -> 'ImportGraph':
        """Graph of the real source tree, with ``replace`` ({module: (source, is_package)})."""
        return cls({**_tree_sources(), **(replace or {})})

    def violations(self, module: str) -> list:
        """Return the broken rules of one module as readable lines (empty: it keeps them)."""
        package = module.split('.')[0]
        found = []
        for name in self.imports[module]:
            root = name.split('.')[0]
            if root in PACKAGES and root not in ALLOWED[package]:
                found.append(f'{module} imports {name}: {package} may import only '
                             f'{", ".join(sorted(ALLOWED[package]))}')
            if root in OPTIONAL and module != OPTIONAL[root]:
                found.append(f'{module} imports {name}: the optional dependency {root} is '
                             f'imported only in {OPTIONAL[root]}')
        if in_shell(module):
            return found
        for name in self.imports[module]:
            if is_ros(name):
                found.append(f'{module} imports {name}: only the ROS shell may import ROS')
        found.extend(self._reaches_shell(module))
        return found

    def _reaches_shell(self, start: str) -> list:
        """Chains from the pure ``start`` to a shell module or to a pure one importing ROS."""
        came_from = {start: None}
        queue = deque([start])
        found = []
        while queue:
            module = queue.popleft()
            for target in self.edges[module]:
                if target in came_from:
                    continue
                came_from[target] = module
                chain = [target]
                while chain[-1] != start:
                    chain.append(came_from[chain[-1]])
                chain = ' -> '.join(reversed(chain))
                if in_shell(target):
                    found.append(f'{start} reaches the ROS shell: {chain}')
                    continue  # the shell may import ROS; the break is reaching it
                ros = [name for name in self.imports[target] if is_ros(name)]
                if ros:
                    found.append(f'{start} reaches ROS: {chain} imports {ros[0]}')
                queue.append(target)
        return found


@functools.lru_cache(maxsize=1)
def _tree_sources() -> dict:
    """Return {module: (source, is_package)} of every module of the three packages."""
    modules = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob('*.py')):
            modules[module_name(path)] = (path.read_text(), path.name == '__init__.py')
    return modules


def violations(source: str, module: str, is_package: bool = False) -> list:
    """Return the broken rules of ``module`` with ``source``, in the real tree around it."""
    is_package = _tree_sources().get(module, (None, is_package))[1]
    return ImportGraph.of_tree({module: (source, is_package)}).violations(module)


TREE = ImportGraph.of_tree()


@pytest.mark.parametrize('module', sorted(TREE.modules))
def test_module_keeps_the_import_rules(module):
    assert TREE.violations(module) == []


def test_every_shell_module_exists():
    # A renamed shell module must not leave a stale exemption behind.
    assert ROS_SHELL <= TREE.modules, ROS_SHELL - TREE.modules


def test_the_contract_outside_ros_is_pure_and_the_bag_tools_too():
    # What the issue promises by name, so a widened shell cannot quietly exempt it.
    pure = [m for m in TREE.modules if m.startswith('omni_msgs_config')
            and not m.startswith('omni_msgs_config.ros')]
    pure += ['omni_relay_controller.bags.analyze',
             'omni_relay_controller.bags.deterministic_replay']
    assert len(pure) > 8 and not any(in_shell(m) for m in pure)


@pytest.mark.parametrize('source, module, expected', [
    # The contract importing the controller, inside a function.
    ('def f():\n    from omni_relay_controller.tracking import Command\n',
     'omni_msgs_config.ros.conversions', 'omni_msgs_config may import only'),
    # The controller importing the plant.
    ('import omni_sim_plant.plant_node\n', 'omni_relay_controller.harness',
     'omni_relay_controller may import only'),
    ('from omni_sim_plant import dynamics\n', 'omni_relay_controller.tracking',
     'omni_relay_controller may import only'),
    # A core module importing rclpy or a message package.
    ('from rclpy.node import Node\n', 'omni_relay_controller.tracking', 'only the ROS shell'),
    ('from nav_msgs.msg import Odometry\n', 'omni_sim_plant.dynamics', 'only the ROS shell'),
    # The other ROS libraries and interface packages.
    ('from launch_ros.actions import Node\n', 'omni_sim_plant.dynamics', 'only the ROS shell'),
    ('from launch import LaunchDescription\n', 'omni_msgs_config.params',
     'only the ROS shell'),
    ('from ament_index_python.packages import get_package_share_directory\n',
     'omni_msgs_config.contract', 'only the ROS shell'),
    ('from rosbag2_py import Reader\n', 'omni_relay_controller.bags.reader',
     'only the ROS shell'),
    ('from tf2_ros import Buffer\n', 'omni_relay_controller.tracking', 'only the ROS shell'),
    ('import message_filters\n', 'omni_relay_controller.tracking', 'only the ROS shell'),
    ('from rosidl_runtime_py import message_to_ordereddict\n', 'omni_sim_plant.dynamics',
     'only the ROS shell'),
    ('from std_srvs.srv import Trigger\n', 'omni_sim_plant.dynamics', 'only the ROS shell'),
    ('from example_interfaces.msg import Int32\n', 'omni_sim_plant.dynamics',
     'only the ROS shell'),
    # Imports by a literal name at run time.
    ('import importlib\ndef f():\n    return importlib.import_module("rclpy")\n',
     'omni_relay_controller.bags.analyze', 'only the ROS shell'),
    ('from importlib import import_module\nrclpy = import_module("rclpy.node")\n',
     'omni_relay_controller.bags.analyze', 'only the ROS shell'),
    ('def f():\n    return __import__("rclpy")\n', 'omni_sim_plant.dynamics',
     'only the ROS shell'),
    # A pure module importing a shell module of ours (which itself may import ROS).
    ('from omni_msgs_config.ros import conversions\n', 'omni_msgs_config.wheels',
     'reaches the ROS shell: omni_msgs_config.wheels -> omni_msgs_config.ros'),
    ('def f():\n    from omni_msgs_config.ros.qos import CONTROL_QOS\n',
     'omni_relay_controller.bags.analyze', 'reaches the ROS shell'),
    ('from .record import x\n', 'omni_relay_controller.bags.analyze',
     'reaches the ROS shell: omni_relay_controller.bags.analyze -> '
     'omni_relay_controller.bags.record'),
    # An optional dependency outside its one place, also in the shell.
    ('def f():\n    import matplotlib.pyplot as plt\n', 'omni_sim_plant.robustness',
     'imported only in omni_relay_controller.optional'),
    ('from mujoco import MjModel\n', 'omni_sim_plant.plant_node',
     'imported only in omni_sim_plant.mujoco_engine'),
    ('def f():\n    from distributed import Client\n', 'omni_sim_plant.compare',
     'imported only in omni_sim_plant.batch_runner'),
    # A relative import that climbs into another package's rules.
    ('from ..tracking import x\n', 'omni_relay_controller.bags.analyze', None),
    # The shell may import ROS.
    ('import rclpy\nfrom launch_ros.actions import Node\n', 'omni_sim_plant.plant_node', None),
])
def test_checker_catches_each_kind_of_break(source, module, expected):
    found = violations(source, module)
    if expected is None:
        assert found == []
    else:
        assert found and any(expected in line for line in found), found


def test_checker_follows_imports_through_our_modules():
    # A probe graph: pure a -> pure b -> pure c -> the shell's node; d -> e, e imports tf2.
    graph = ImportGraph({
        'omni_relay_controller.a': ('from omni_relay_controller import b\n', False),
        'omni_relay_controller.b': ('def f():\n    import omni_relay_controller.c\n', False),
        'omni_relay_controller.c': ('from .controller_node import Node\n', False),
        'omni_relay_controller.controller_node': ('import rclpy\n', False),
        'omni_relay_controller.d': ('from . import e\n', False),
        'omni_relay_controller.e': ('import tf2_ros\n', False),
        'omni_relay_controller.f': ('import numpy\nfrom omni_relay_controller import a\n',
                                    False),
        'omni_relay_controller': ('', True),
        'omni_msgs_config.x': ('from omni_msgs_config.ros import startup\n', False),
        'omni_msgs_config.ros': ('', True),
        'omni_msgs_config.ros.startup': ('import importlib\n', False),
        'omni_msgs_config': ('', True),
    })
    chain = ('omni_relay_controller.a -> omni_relay_controller.b -> omni_relay_controller.c'
             ' -> omni_relay_controller.controller_node')
    assert graph.violations('omni_relay_controller.a') == [
        f'omni_relay_controller.a reaches the ROS shell: {chain}']
    assert graph.violations('omni_relay_controller.f') == [
        'omni_relay_controller.f reaches the ROS shell: omni_relay_controller.f -> '
        + chain.split(' -> ', 1)[1].replace('omni_relay_controller.b', 'omni_relay_controller.a'
                                            ' -> omni_relay_controller.b')]
    assert graph.violations('omni_relay_controller.d') == [
        'omni_relay_controller.d reaches ROS: omni_relay_controller.d -> '
        'omni_relay_controller.e imports tf2_ros']
    assert graph.violations('omni_relay_controller.e') == [
        'omni_relay_controller.e imports tf2_ros: only the ROS shell may import ROS']
    # Even a shell module that imports no ROS is the shell: a pure module may not reach it.
    assert graph.violations('omni_msgs_config.x') == [
        'omni_msgs_config.x reaches the ROS shell: omni_msgs_config.x -> omni_msgs_config.ros',
        'omni_msgs_config.x reaches the ROS shell: omni_msgs_config.x -> '
        'omni_msgs_config.ros.startup']
    # The shell itself may import the shell and ROS.
    assert graph.violations('omni_relay_controller.controller_node') == []
    assert graph.violations('omni_msgs_config.ros.startup') == []


def test_relative_imports_resolve_to_their_package():
    assert imported_modules('from .params import x\n', 'omni_msgs_config.references',
                            False) == ['omni_msgs_config.params', 'omni_msgs_config.params.x']
    assert imported_modules('from . import bagio\n', 'omni_relay_controller.bags',
                            True) == ['omni_relay_controller.bags',
                                      'omni_relay_controller.bags.bagio']


def function_local_imports(source: str) -> list:
    """Return (line, statement) of every import inside a function body of ``source``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for inner in ast.walk(node):
                if isinstance(inner, (ast.Import, ast.ImportFrom)):
                    found.append((inner.lineno, ast.unparse(inner)))
    return sorted(set(found))


def test_function_local_imports_only_keep_an_optional_dependency_optional():
    # Anything else is imported at the top, where the dependency is visible.
    lazy = {m: function_local_imports(s) for m, (s, _) in _tree_sources().items()}
    assert {m: found for m, found in lazy.items() if found and m not in LAZY_IMPORTS} == {}


def test_function_local_import_finder():
    source = 'import os\ndef f():\n    import yaml\n    def g():\n        from a import b\n'
    assert function_local_imports(source) == [(3, 'import yaml'), (5, 'from a import b')]
