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

"""ROS parameters from the parameter dataclasses (``omni_msgs_config.params``).

Every field of the sections a node uses becomes a parameter ``section.field`` whose
ParameterDescriptor carries the field's description and unit, its range
(FloatingPointRange / IntegerRange) and read_only where it must not change at run time.
Node-specific settings are a dataclass of the same kind with top-level names.

Start-up order: ``config_file`` (read only) loads the same YAML the offline tools take;
individual parameter overrides (``--ros-args -p``, a params file, ``parameter_overrides``)
go on top; the result is validated by the dataclasses. An unknown name or a wrong type
raises :class:`~omni_msgs_config.params.ConfigError` naming it, and the node's ``main``
turns that into one line and a non-zero exit. At run time an on-set callback validates
every change the same way and refuses an invalid one with the reason.

One rule at start-up and at run time: an integer given for a double parameter (``-p
gains.v:=2`` or ``ros2 param set /controller gains.v 2``) is taken as that double (rclpy
alone would refuse it at run time only); an undeclared name is refused naming it (rclpy's
own message lists none). ``use_sim_time`` is read only after start: the node chose its
trigger and clock by it, and switched on without /clock its timers stop with the last
command standing. A validator or listener that raises refuses the change with the reason
instead of ending the spin.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Iterable, Mapping, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.parameter import Parameter

from omni_msgs_config.params import Config, ConfigError, load_config, SECTIONS
from omni_msgs_config.ros.rclpy_adapter import parameter_overrides

CONFIG_FILE = 'config_file'
_INT64_MAX = 2 ** 63 - 1
# Parameters every rclpy node may carry that are not ours.
_FOREIGN = ('use_sim_time', 'start_type_description_service')
_FOREIGN_PREFIXES = ('qos_overrides.',)
#: rclpy's own parameters that must not change once the node runs, with the reason.
FIXED_AFTER_START = {
    'use_sim_time': 'read only after start: the trigger and the clock of the timers are '
                    'chosen by it at start (switched on without /clock the timers stop with '
                    'the last command standing); restart the node with -p use_sim_time:=true',
}

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def _parameter_type(default) -> int:
    if isinstance(default, tuple):
        if default and isinstance(default[0], str):
            return ParameterType.PARAMETER_STRING_ARRAY
        return ParameterType.PARAMETER_DOUBLE_ARRAY
    return _TYPES[type(default)]


def descriptor_for(name: str, fld: dataclasses.Field, read_only: bool = False
                   ) -> ParameterDescriptor:
    """Build the ParameterDescriptor of a field: description with unit, range, read_only."""
    meta = fld.metadata
    unit = meta.get('unit') or ''
    text = meta.get('description', '') + (f' [{unit}]' if unit else '')
    if meta.get('choices'):
        text += f' (one of: {", ".join(meta["choices"])})'
    ptype = _parameter_type(fld.default)
    desc = ParameterDescriptor(name=name, type=ptype, description=text,
                               read_only=bool(read_only or meta.get('read_only')))
    low, high = meta.get('minimum'), meta.get('maximum')
    if ptype == ParameterType.PARAMETER_DOUBLE and (low is not None or high is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=float('-inf') if low is None else float(low),
            to_value=float('inf') if high is None else float(high), step=0.0)]
        if meta.get('exclusive_minimum'):
            desc.additional_constraints = f'> {low:g}'
    elif ptype == ParameterType.PARAMETER_INTEGER and (low is not None or high is not None):
        desc.integer_range = [IntegerRange(
            from_value=-_INT64_MAX if low is None else int(low),
            to_value=_INT64_MAX if high is None else int(high), step=1)]
    return desc


def _plain(value: Any) -> Any:
    """Return a parameter value as the dataclasses take it (arrays become lists)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)


def parameter_overrides_of(values: Mapping[str, Any]) -> list:
    """Return ``{name: value}`` as rclpy Parameters for ``parameter_overrides`` (tuples: lists)."""
    return [Parameter(name, value=list(v) if isinstance(v, tuple) else v)
            for name, v in values.items()]


def _ros_value(default, value):
    """Return a validated dataclass value as rclpy declares it (tuples -> lists)."""
    return list(value) if isinstance(default, tuple) else value


def _settings_fields(settings_cls) -> dict:
    return {f.name: f for f in dataclasses.fields(settings_cls)}


class NodeParameters:
    """Declares a node's parameters and keeps the validated ``config`` and ``settings``.

    ``sections``: config sections the node uses (others keep the config file's values);
    ``settings_cls``: a ``params.ParameterSection`` dataclass of node-specific parameters with
    top-level names. ``validators`` are called with (config, settings) of a proposed
    run-time change and return a reason to refuse it (or None); ``listeners`` are called
    with (config, settings, changed names) after an accepted one.
    """

    def __init__(self, node, sections: Sequence[str], settings_cls,
                 runtime_read_only: Iterable[str] = ()):
        self.node = node
        self.sections = tuple(sections)
        self.settings_cls = settings_cls
        self.listeners: list[Callable] = []
        self.validators: list[Callable] = []
        overrides = parameter_overrides(node)
        self._fields = {}
        for section in self.sections:
            for fld in dataclasses.fields(SECTIONS[section]):
                self._fields[f'{section}.{fld.name}'] = (section, fld)
        for name, fld in _settings_fields(settings_cls).items():
            self._fields[name] = ('', fld)
        known = set(self._fields) | {CONFIG_FILE}
        unknown = sorted(n for n in overrides if n not in known and n not in _FOREIGN
                         and not n.startswith(_FOREIGN_PREFIXES))
        for name in unknown:
            section, _, key = name.partition('.')
            if section in self.sections and key in SECTIONS[section].RETIRED:
                # A key the schema retired: say what replaced it, not just "unknown".
                raise ConfigError(f'parameter {name}: {SECTIONS[section].RETIRED[key]}')
        if unknown:
            raise ConfigError(f'unknown parameter(s) {", ".join(unknown)} for node '
                              f'{node.get_name()}; known: {", ".join(sorted(known))}')
        config_file = self._declare_config_file(overrides)
        base = load_config(config_file) if config_file else Config()
        config_updates: dict[str, dict] = {}
        settings_values: dict[str, Any] = {}
        for name, (section, fld) in self._fields.items():
            if name in overrides:
                value = _plain(overrides[name].value)
                if section:
                    config_updates.setdefault(section, {})[fld.name] = value
                else:
                    settings_values[fld.name] = value
        try:
            self.config = base.replace(**config_updates)
        except ConfigError as error:
            raise ConfigError(f'parameter {error}') from None
        self.settings = settings_cls.from_mapping(settings_values)
        self._runtime_read_only = set(runtime_read_only)
        for name, (section, fld) in self._fields.items():
            value = getattr(getattr(self.config, section), fld.name) if section \
                else getattr(self.settings, fld.name)
            value = _ros_value(fld.default, value)
            # The validated value replaces the raw override, so that an integer given
            # for a double (a YAML "500") is declared as the double the descriptor says.
            overrides.pop(name, None)
            node.declare_parameter(name, value, descriptor_for(
                name, fld, name in self._runtime_read_only))
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)

    def _declare_config_file(self, overrides) -> str:
        value = overrides[CONFIG_FILE].value if CONFIG_FILE in overrides else ''
        if not isinstance(value, str):
            raise ConfigError(f'{CONFIG_FILE}: expected a string path, got {value!r}')
        overrides.pop(CONFIG_FILE, None)
        self.node.declare_parameter(CONFIG_FILE, value, ParameterDescriptor(
            name=CONFIG_FILE, type=ParameterType.PARAMETER_STRING, read_only=True,
            description='YAML config file (the offline tools\' format); individual '
                        'parameters override it; empty: the defaults'))
        return value

    def _validate(self, parameters: Sequence[Parameter]):
        """Return (config, settings, names) with the changes applied; ConfigError if invalid."""
        config_updates: dict[str, dict] = {}
        settings_values = self.settings.to_mapping()
        names = []
        for param in parameters:
            if param.name not in self._fields:
                continue
            section, fld = self._fields[param.name]
            names.append(param.name)
            value = _plain(param.value)
            if section:
                config_updates.setdefault(section, {})[fld.name] = value
            else:
                settings_values[fld.name] = value
        config = self.config.replace(**config_updates) if config_updates else self.config
        settings = self.settings_cls.from_mapping(settings_values)
        return config, settings, names

    def _pre_set(self, parameters: list[Parameter]) -> list[Parameter]:
        """Name undeclared parameters; take an integer for a double as that double."""
        undeclared = [p.name for p in parameters if not self.node.has_parameter(p.name)]
        if undeclared:
            # Raised before rclpy's own check, whose message lists no name; the parameter
            # services answer it as a refusal with this text.
            raise ParameterNotDeclaredException(
                f'{", ".join(undeclared)} (node {self.node.get_name()} declares: '
                f'ros2 param list {self.node.get_fully_qualified_name()})')
        return [self._as_declared(p) for p in parameters]

    def _as_declared(self, param: Parameter) -> Parameter:
        if param.name not in self._fields:
            return param
        declared = _parameter_type(self._fields[param.name][1].default)
        value = param.value
        try:
            if declared == ParameterType.PARAMETER_DOUBLE and \
                    param.type_ == Parameter.Type.INTEGER:
                return Parameter(param.name, Parameter.Type.DOUBLE, float(value))
            if declared == ParameterType.PARAMETER_DOUBLE_ARRAY and \
                    param.type_ == Parameter.Type.INTEGER_ARRAY:
                return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY,
                                 [float(v) for v in value])
        except OverflowError:
            pass  # an integer beyond float: refused by type as before
        return param

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        fixed = [p.name for p in parameters if p.name in FIXED_AFTER_START]
        if fixed:
            return SetParametersResult(successful=False, reason='; '.join(
                f'{name}: {FIXED_AFTER_START[name]}' for name in fixed))
        try:
            config, settings, names = self._validate(parameters)
        except ConfigError as error:
            return SetParametersResult(successful=False, reason=str(error))
        if not names:
            return SetParametersResult(successful=True)
        try:
            for validator in self.validators:
                reason = validator(config, settings)
                if reason:
                    return SetParametersResult(successful=False,
                                               reason=f'{", ".join(names)}: {reason}')
        except Exception as error:  # noqa: B902 -- never out of the parameter service
            return SetParametersResult(successful=False, reason=(
                f'{", ".join(names)}: the check of this change failed: '
                f'{type(error).__name__}: {error}'))
        old = self.config, self.settings
        self.config, self.settings = config, settings
        try:
            for listener in self.listeners:
                listener(config, settings, names)
        except Exception as error:  # noqa: B902 -- never out of the parameter service
            self.config, self.settings = old
            return SetParametersResult(successful=False, reason=(
                f'{", ".join(names)}: not applied: {type(error).__name__}: {error}'))
        return SetParametersResult(successful=True)
