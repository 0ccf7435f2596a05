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

"""One-command simulation: plant, reference and controller in one process, one executor.

What a component container does for C++ nodes (``in_process.InProcessNodes``, the
composer the test harness uses too): the three nodes of the package share one
process and one rclpy executor (the controller's ``executor`` parameter: ``single`` or
``events``), each under its own name (``/controller``, ``/plant``, ``/reference``, moved
together by ``-r __ns:=/robot1``), on the same topics a three-process run uses, so RViz,
``ros2 topic`` and the recorder see the same graph.

Parameters are those of the three nodes. ``-p NAME:=VALUE`` goes to every node that
declares NAME (``config_file`` to all three, ``gains.v`` to the controller,
``time_mode`` to the plant, ``reference.radius`` to all that use it);
``-p NODE:NAME:=VALUE`` (NODE one of controller, plant, reference) to one node only; a
name no node declares refuses the start. ``-p engine:=mujoco`` and ``-p wheel_model:=...``
are short for ``plant.engine`` and ``plant.wheel_model``: the plant then drives the MuJoCo
contact model (docs/guide/mujoco.md; without the mujoco module the start is refused with one
line), and RViz's markers and path follow its state as they follow model (2)'s.
``--params-file config/sim.params.yaml`` (one section per node, ``/**/controller`` ...)
works as for separate processes.

Time: real time by default (plant on its timer, controller on its ``control_rate``
timer); ``-p time_mode:=lockstep`` makes the plant own simulated time and publish
/clock, gives the controller and the reference ``use_sim_time`` (the controller then
answers each odometry sample), and holds the plant paused until the controller holds
the reference, as ``omni_sim_plant.harness`` does.

Conventions of every node's ``main`` (``omni_msgs_config.ros.node_main``): ``--help`` prints
every parameter; a bad parameter or config refuses the start with one line and exit 2;
SIGINT/SIGTERM shut the controller down (one zero torque command) and exit 0; any other
exception that escapes the spin loop takes the same stop path (the zero torque command),
then one line on stderr and exit 1 (``node_main.spin_then_stop``). An empty or plain-text
``--params-file`` is refused with one line and exit 2, as by every node's ``main``.
"""

from __future__ import annotations

import dataclasses
import sys

import rclpy
import yaml

from omni_msgs_config.params import Config, ConfigError, load_config, SECTIONS
from omni_msgs_config.ros.node_main import (apply_node_realtime, own_arguments,
                                            parameter_help, run_until_signal)
from omni_msgs_config.ros.parameters import CONFIG_FILE
from omni_sim_plant.in_process import InProcessNodes, NODES
from omni_sim_plant.mujoco_engine import import_mujoco, MujocoMissing
from omni_sim_plant.plant_node import PlantNode

PROG = 'sim'
#: Parameters every rclpy node has.
_COMMON = ('use_sim_time',)
_PARAM_FLAGS = ('-p', '--param')
#: Short names of ``-p`` rules (as sim.launch.py's arguments): the plant's physics.
ALIASES = {'engine': 'plant.engine', 'wheel_model': 'plant.wheel_model'}


class SimArgumentError(ValueError):
    """A ``-p`` assignment the sim cannot route (one line, exit 2)."""


def declared_names(sections, settings_cls) -> set:
    """Return the parameter names a node of these sections and settings declares."""
    names = {CONFIG_FILE, *_COMMON}
    names.update(f.name for f in dataclasses.fields(settings_cls))
    for section in sections:
        names.update(f'{section}.{f.name}' for f in dataclasses.fields(SECTIONS[section]))
    return names


def split_parameter_args(args) -> tuple:
    """Split ``args`` into (args without ``-p`` rules, [(rule text), ...]).

    Only ``-p``/``--param`` inside ``--ros-args ... [--]`` are taken; everything else
    (remaps, ``--params-file``, log levels) stays for rclpy.
    """
    rest, rules, in_ros, i = [], [], False, 0
    args = list(args)
    while i < len(args):
        arg = args[i]
        if arg == '--ros-args':
            in_ros = True
        elif arg == '--' and in_ros:
            in_ros = False
        elif in_ros and arg in _PARAM_FLAGS:
            if i + 1 >= len(args):
                raise SimArgumentError(f'{arg} needs NAME:=VALUE')
            rules.append(args[i + 1])
            i += 2
            continue
        rest.append(arg)
        i += 1
    return rest, rules


def route_parameters(rules, known) -> dict:
    """Return ``{node: {name: value}}`` for the ``-p`` rules; ``known``: names by node.

    ``NAME:=VALUE`` goes to every node that declares NAME, ``NODE:NAME:=VALUE`` to NODE;
    values are YAML, as rcl reads them.
    """
    routed = {node: {} for node in known}
    for rule in rules:
        target, sep, text = rule.partition(':=')
        if not sep or not target:
            raise SimArgumentError(f'parameter rule {rule!r}: expected NAME:=VALUE')
        try:
            value = yaml.safe_load(text) if text else ''
        except yaml.YAMLError:
            raise SimArgumentError(f'parameter rule {rule!r}: value is not YAML') from None
        node, _, name = target.rpartition(':')
        name = ALIASES.get(name, name)
        if node:
            if node not in known:
                raise SimArgumentError(f'parameter rule {rule!r}: no node {node!r}; nodes: '
                                       f'{", ".join(known)}')
            if name not in known[node]:
                raise SimArgumentError(f'unknown parameter {name} for node {node}')
            routed[node][name] = value
            continue
        takers = [n for n, names in known.items() if name in names]
        if not takers:
            raise SimArgumentError(f'unknown parameter {name}: no node of {PROG} '
                                   f'({", ".join(known)}) declares it (see --help)')
        for taker in takers:
            routed[taker][name] = value
    return routed


def check_parameters(routed: dict):
    """Validate the routed ``-p`` values of every node before any node is built.

    The nodes validate them again (with a params file on top); checking first keeps a
    bad value to the one error line, before any node has logged.
    """
    for node, values in routed.items():
        _, sections, settings_cls = NODES[node]
        path = values.get(CONFIG_FILE, '')
        if not isinstance(path, str):
            raise ConfigError(f'{CONFIG_FILE}: expected a string path, got {path!r}')
        config = load_config(path) if path else Config()
        updates, own = {}, {}
        for name, value in values.items():
            section, dot, field_name = name.partition('.')
            if dot and section in sections:
                updates.setdefault(section, {})[field_name] = value
            elif name not in (CONFIG_FILE, *_COMMON):
                own[name] = value
        try:
            checked = config.replace(**updates)
        except ConfigError as error:
            raise ConfigError(f'parameter {error}') from None
        settings_cls.from_mapping(own)
        if node == 'plant':
            # A stiff model diverges under RK4: the plant node's (and simulate's) check.
            reason = PlantNode._instability(checked)
            if reason is not None:
                raise ConfigError(reason)
            if checked.plant.engine == 'mujoco':
                try:  # before any node logs: the one line of what to install
                    import_mujoco()
                except MujocoMissing as error:
                    raise ConfigError(str(error)) from None


def help_text() -> str:
    """Return the ``--help`` text: usage, description, every node's parameters."""
    lines = [f'usage: {PROG} [--help] [--ros-args -p NAME:=VALUE -p NODE:NAME:=VALUE ... '
             f'-p config_file:=FILE.yaml --params-file sim.params.yaml -r __ns:=/robot1]',
             '', __doc__.strip(), '']
    for node, (_, sections, settings_cls) in NODES.items():
        text = parameter_help(node, '', sections, settings_cls).split('\n')
        first = next(i for i, line in enumerate(text) if line.startswith('parameters ('))
        lines.append(f'{node} parameters (NODE:NAME:=VALUE for this node only):')
        lines.extend(text[first + 1:])
        lines.append('')
    return '\n'.join(lines)


#: The three nodes in one executor (the one composer, shared with the test harness).
Sim = InProcessNodes


def main(args=None) -> int:
    """Entry point ``sim``."""
    args = list(sys.argv if args is None else args)
    try:
        rest, rules = split_parameter_args(args)
    except SimArgumentError as error:
        print(f'{PROG}: error: {error}', file=sys.stderr)
        return 2
    own_args, problem = own_arguments(rest)
    if problem:
        print(f'{PROG}: error: {problem}', file=sys.stderr)
        return 2
    if {'-h', '--help'} & set(own_args):
        print(help_text())
        return 0
    if own_args:
        print(f'{PROG}: error: unexpected argument(s) {" ".join(own_args)} (parameters go '
              f'after --ros-args: -p NAME:=VALUE)', file=sys.stderr)
        return 2
    known = {name: declared_names(sections, settings_cls)
             for name, (_, sections, settings_cls) in NODES.items()}
    try:
        routed = route_parameters(rules, known)
        check_parameters(routed)
    except (SimArgumentError, ConfigError) as error:
        print(f'{PROG}: error: {error}', file=sys.stderr)
        return 2

    def start(sim):
        # One process, one executor thread: the controller's real-time settings are the
        # process's (as node_main.run_node applies them for each executable).
        apply_node_realtime(sim.controller)
        return sim.spin_slice, lambda: sim.stop() if rclpy.ok() else None

    # The executables' loop (node_main.run_node).
    return run_until_signal(PROG, rest, lambda: Sim(routed), start, lambda sim: sim.close())


if __name__ == '__main__':
    sys.exit(main())
