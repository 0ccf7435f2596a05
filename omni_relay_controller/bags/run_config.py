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

"""The config a bag records: the controller's actual parameters, or a checked ``--config``.

The controller node declares every field of its config sections as a ROS parameter
``section.field`` (``omni_msgs_config.ros.parameters``). ``record`` reads them over the
node's parameter services (``record.ask_controller``, the ROS part) and hands them
here as ``{name: value}``; this module (plain Python, no rclpy) builds the run's
config from them (:func:`node_config`: the node's sections on top of ``--config`` or
the package defaults for the sections the controller does not hold, e.g. ``plant`` and
``simulation``), compares a ``--config`` with them (:func:`differences`: a mismatch is a
usage error naming the fields) and says where the stored config came from
(``config_source`` in custom_data; :func:`recorded_config`). The tools that use a
bag's config print that source and warn once when it is unchecked
(:func:`describe_source`).
"""

from __future__ import annotations

import array
import dataclasses
import json
from typing import Any, Mapping

import yaml

from omni_msgs_config.params import Config, ConfigError, drop_retired, flatten, SECTIONS, unflatten
from omni_relay_controller.bags.errors import BagError, one_line, UsageError

#: The controller ``record`` asks by default (the node's default name, no namespace).
CONTROLLER_NODE = '/controller'
#: How long ``record`` waits for the controller's parameter services by default (s).
CONTROLLER_WAIT_S = 3.0
#: ``config_source`` of a ``--config`` stored without a check starts with this.
UNCHECKED = 'file (unchecked: '
#: Why a ``--config`` was not checked: nobody answered on the controller's services.
NO_ANSWER = 'no controller answered'
#: The most differing fields a mismatch names (then "and N more").
MAX_NAMED = 8
#: The controller's own (top-level) parameters a bag records as ``controller_settings``
#: (JSON): what the deterministic replay needs to rebuild the stale-odometry policy.
CONTROLLER_SETTINGS = ('trigger', 'control_rate', 'odom_timeout', 'odom_grace_periods',
                       'max_clock_skew')


def config_parameters(values: Mapping[str, Any]) -> dict[str, Any]:
    """Return the parameters of ``values`` that are config fields (``section.field``).

    Values are given as the dataclasses take them (arrays as lists); other parameters
    of the node (``config_file``, ``trigger``, ``use_sim_time`` ...) are left out.
    """
    fields = {f'{section}.{fld.name}' for section, cls in SECTIONS.items()
              for fld in dataclasses.fields(cls)}
    # rclpy gives double arrays as array.array.
    return {name: (list(value) if isinstance(value, (tuple, list, array.array)) else value)
            for name, value in values.items() if name in fields}


def controller_settings(values: Mapping[str, Any]) -> dict[str, Any]:
    """Return the :data:`CONTROLLER_SETTINGS` among the node's parameters ``values``."""
    return {name: values[name] for name in CONTROLLER_SETTINGS if name in values}


def node_config(values: Mapping[str, Any], base=None):
    """Return ``base`` (default: the package defaults) with the node's config parameters.

    Raises :class:`~omni_msgs_config.params.ConfigError` if they do not make a valid
    config together.
    """
    base = Config() if base is None else base
    updates = unflatten(config_parameters(values))
    return base.replace(**updates) if updates else base


def differences(file_config, node_cfg, names) -> list[str]:
    """List the fields ``names`` whose values differ, as ``name = file value, node value``.

    Both configs went through the dataclasses, so ``2`` and ``2.0`` of a double field are
    the same value; floats are compared exactly (a parameter is the double the file
    gives, so a written-out value compares equal).
    """
    given, actual = flatten(file_config), flatten(node_cfg)
    return [f'{name} = {given[name]!r} in the file, {actual[name]!r} on the node'
            for name in sorted(names) if given[name] != actual[name]]


def config_yaml(config, header: str) -> str:
    """Return ``config`` as the YAML of a config file (the schema's keys), after a comment."""
    comment = ''.join(f'# {line}\n' for line in header.splitlines())
    return comment + yaml.safe_dump(config.to_mapping(), sort_keys=False)


def recorded_config(controller: str, values: Mapping[str, Any] | None, *,
                    config_path: str | None = None, file_config=None,
                    unanswered: str = NO_ANSWER) -> tuple[dict[str, str], list[str]]:
    """Return the custom_data entries of the run's config (unprefixed) and lines to log.

    ``values``: every parameter ``controller`` reported (None: it did not answer, for
    the reason ``unanswered``); ``config_path``/``file_config``: ``--config`` and its
    loaded config, if given. With the node's config parameters the stored config is
    theirs (``config_yaml`` built from the schema, ``config_source`` naming the node,
    ``config_node``, ``config_sections_from_node``); a ``--config`` that differs from
    them raises :class:`UsageError` naming the fields. Without them a ``--config`` is
    stored as it is, ``config_source: file (unchecked: REASON)``, with a warning line;
    without either nothing is stored (the tools then fall back as before).
    """
    params = config_parameters(values or {})
    if not params:
        if values is not None:
            unanswered = (f'{controller} has none of the config parameters (not this '
                          "package's controller?)")
        if file_config is None:
            return {}, [f'{unanswered} ({controller}); the bag records no config']
        return {'config_source': f'{UNCHECKED}{unanswered})'}, [
            f'warning: --config {config_path} is stored unchecked: {unanswered} '
            f'({controller}, --controller-node NAME names another); analyze_bag and '
            'replay will say so']
    try:
        cfg = node_config(params, file_config)
    except ConfigError as error:
        raise BagError(f'the parameters of {controller} do not make a valid config: '
                       f'{one_line(error)}') from None
    sections = [s for s in SECTIONS if any(n.startswith(s + '.') for n in params)]
    others = [s for s in SECTIONS if s not in sections]
    if file_config is not None:
        differ = differences(file_config, cfg, params)
        if differ:
            more = (f' and {len(differ) - MAX_NAMED} more' if len(differ) > MAX_NAMED
                    else '')
            raise UsageError(
                f'--config {config_path} does not match the parameters of {controller}: '
                f'{"; ".join(differ[:MAX_NAMED])}{more}; pass the config the controller '
                f'runs with, or omit --config to record its parameters')
        rest, source = f'--config {config_path}', f'--config {config_path} matches them'
    else:
        cfg = dataclasses.replace(cfg, name=f'parameters of {controller}', description=(
            f'recorded by record from {controller}; {", ".join(others)}: package defaults'))
        rest, source = 'the package defaults', 'no --config given'
    entries = {
        'config_yaml': config_yaml(cfg, f'The parameters of {controller} ({", ".join(sections)}'
                                   f'); {", ".join(others)} from {rest}.'),
        'config_source': f'node {controller} (its parameters; {source})',
        'config_node': controller,
        'config_sections_from_node': ', '.join(sections),
    }
    if isinstance((values or {}).get('config_file'), str):
        entries['config_node_config_file'] = values['config_file']
    settings = controller_settings(values or {})
    if settings:
        entries['controller_settings'] = json.dumps(settings, sort_keys=True)
    return entries, [f'config: the parameters of {controller} ({source}; '
                     f'{", ".join(others)} from {rest})']


def describe_source(run: Mapping[str, str], config_path: str | None = None, *,
                    config=None) -> tuple[str | None, str | None]:
    """Say where the config a tool uses comes from: (info line or None, warning or None).

    ``run``: the bag's run metadata (``Bag.run``); ``config_path``: the tool's own
    ``--config``, whose ``config`` is compared with the node's parameters the bag
    records, if any. No line for a bag without config and no ``--config`` (the tools'
    fallback warns itself).
    """
    source = run.get('config_source')
    if config_path is not None:
        line = f'--config {config_path} (given on the command line)'
        if config is None or run.get('config_node') is None or 'config_yaml' not in run:
            return line, None
        differ = _stored_differences(run, config)
        if not differ:
            return line + f'; it matches the parameters of {run["config_node"]} the bag records', \
                None
        return line, (f'--config {config_path} differs from the parameters of '
                      f'{run["config_node"]} the bag records: {"; ".join(differ[:MAX_NAMED])}'
                      f'{" ..." if len(differ) > MAX_NAMED else ""}')
    if 'config_yaml' not in run:
        return None, None
    if source is None:
        return ('stored in the bag; its source is not recorded (a bag from before record '
                'checked the config against the controller)'), None
    if source.startswith(UNCHECKED):
        reason = source[len(UNCHECKED):]
        reason = reason[:-1] if reason.endswith(')') else reason
        return f'stored in the bag: {source}', (
            f'the config stored in the bag was never checked against the controller\'s '
            f'parameters ({reason} when it was recorded): the results hold only if the '
            'run used it')
    return f'stored in the bag: {source}', None


def _stored_differences(run: Mapping[str, str], config) -> list[str]:
    try:
        stored = Config.from_mapping(drop_retired(yaml.safe_load(run['config_yaml']))[0])
    except (ConfigError, yaml.YAMLError, TypeError, AttributeError):
        return []  # config_of reports an invalid stored config
    sections = [s.strip() for s in run.get('config_sections_from_node', '').split(',')]
    names = [n for n in flatten(stored) if n.split('.')[0] in sections]
    return [line.replace('in the file', 'given').replace('on the node', 'recorded')
            for line in differences(config, stored, names)]
