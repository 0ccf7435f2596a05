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

"""Configs as YAML files and as flat ROS parameter names.

:func:`load_config` turns every problem with a file (missing, oversized, not UTF-8, not
YAML, not a mapping, a value that breaks a rule) into one :class:`ConfigError` line naming
the file; :func:`flatten` / :func:`unflatten` map sections to ``section.field`` names.
"""

from __future__ import annotations

from typing import Any, Mapping


import yaml

from omni_msgs_config.params.config import Config
from omni_msgs_config.params.schema import ConfigError
from omni_msgs_config.params.sections import SECTIONS

#: A config file larger than this is refused before it is parsed (bytes): a config is a
#: few kB, and a path such as /dev/zero must not be read for ever.
MAX_CONFIG_BYTES = 1 << 20


def _one_line(text) -> str:
    """Collapse ``text`` onto one line (a YAML problem or a path may span several)."""
    return ' '.join(str(text).split())


def _read_text(path) -> str:
    """Return the UTF-8 text of a config file; every failure is a one-line ConfigError."""
    try:
        with open(path, 'rb') as stream:
            raw = stream.read(MAX_CONFIG_BYTES + 1)
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise ConfigError(_one_line(f'cannot read config {path}: {reason}')) from None
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(_one_line(f'config {path}: larger than {MAX_CONFIG_BYTES} bytes, '
                                    f'not a config file'))
    try:
        return raw.decode('utf-8-sig')
    except UnicodeDecodeError as error:
        raise ConfigError(_one_line(
            f'config {path} is not UTF-8 text: byte 0x{raw[error.start]:02x} at offset '
            f'{error.start} ({error.reason})')) from None


def _parse_yaml(path, text: str):
    """Parse ``text`` with ``yaml.safe_load``; a syntax error is a one-line ConfigError."""
    try:
        return yaml.safe_load(text)
    except yaml.reader.ReaderError as error:
        raise ConfigError(_one_line(
            f'config {path} is not valid YAML: character {chr(error.character)!r} at offset '
            f'{error.position} is not allowed')) from None
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(error, 'problem', None) or type(error).__name__
        context = getattr(error, 'context', None)
        if context:
            problem = f'{context}, {problem}'
        raise ConfigError(_one_line(f'config {path} is not valid YAML{where}: {problem}')) \
            from None
    except RecursionError:
        raise ConfigError(_one_line(f'config {path}: nested too deeply to be a config')) \
            from None
    except ValueError as error:
        # The YAML constructors' own checks, e.g. an integer of more than 4300 digits.
        raise ConfigError(_one_line(f'config {path} has a value YAML cannot build: '
                                    f'{error}')) from None


def load_config(path) -> Config:
    """Load a YAML config file; any problem with it raises a one-line :class:`ConfigError`.

    A missing, unreadable or oversized file (more than :data:`MAX_CONFIG_BYTES`), a
    directory, bytes that are not UTF-8, a YAML syntax error, a top level that is not a
    mapping and a value that breaks a rule are all reported as ConfigError, whose message
    names the file and fits on one line.
    """
    data = _parse_yaml(path, _read_text(path))
    if data is not None and not isinstance(data, Mapping):
        raise ConfigError(_one_line(f'config {path}: expected a mapping of sections at the '
                                    f'top level, got {type(data).__name__}'))
    try:
        return Config.from_mapping(data)
    except ConfigError as error:
        raise ConfigError(_one_line(f'config {path}: {error}')) from None


def save_config(config: Config, path) -> None:
    """Write ``config`` as YAML that :func:`load_config` reads back to an equal Config."""
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(config.to_mapping(), stream, sort_keys=False)


def flatten(config: Config) -> dict[str, Any]:
    """``{'section.field': value}`` for every parameter: the ROS parameter names."""
    return {f'{key}.{name}': value for key in SECTIONS
            for name, value in getattr(config, key).to_mapping().items()}


def unflatten(values: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Inverse of :func:`flatten` for a subset of parameters."""
    out: dict[str, dict[str, Any]] = {}
    for dotted, value in values.items():
        section, _, name = dotted.partition('.')
        out.setdefault(section, {})[name] = value
    return out
