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

"""The parameter schema: ``spec`` fields, their coercion and checks, the section mixin.

Every parameter is a field of a frozen dataclass whose metadata (:func:`spec`) carries its
unit, its description and its valid range, so that the YAML loader, the ROS parameter
descriptors of the nodes and the error messages all come from one place. A value that
breaks a rule is a :class:`ConfigError` whose message names the field and the rule.
"""

from __future__ import annotations

import dataclasses
from dataclasses import field
import math
from typing import Any, Mapping, Sequence


class ConfigError(ValueError):
    """A configuration value breaks a rule; the message names the field and the rule."""


def spec(default: Any, description: str, unit: str = '', *, minimum: float | None = None,
         maximum: float | None = None, exclusive_minimum: bool = False,
         choices: Sequence[str] | None = None, length: int | None = None,
         read_only: bool = False):
    """Declare a dataclass field with its unit, description and valid range."""
    meta = {'description': description, 'unit': unit, 'minimum': minimum,
            'maximum': maximum, 'exclusive_minimum': exclusive_minimum,
            'choices': tuple(choices) if choices else None, 'length': length,
            'read_only': read_only}
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata=meta)
    return field(default=default, metadata=meta)


def _check_number(where: str, value: Any, meta: Mapping[str, Any]) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint = ''
        try:
            # YAML 1.1 reads 1e3 or 1.0e3 (no dot or no exponent sign) as a string.
            if isinstance(value, str) and 'e' in value.lower() and math.isfinite(float(value)):
                hint = ' (YAML reads this as text: write the float as 1.0e+3)'
        except ValueError:
            pass
        raise ConfigError(f'{where}: expected a number, got {type(value).__name__} '
                          f'{value!r}{hint}')
    try:
        value = float(value)
    except OverflowError:
        # An integer of hundreds of digits.
        raise ConfigError(f'{where}: too large, got an integer of {value.bit_length()} '
                          f'bits') from None
    if not math.isfinite(value):
        raise ConfigError(f'{where}: must be finite, got {value}')
    low, high = meta.get('minimum'), meta.get('maximum')
    if low is not None:
        if meta.get('exclusive_minimum') and not value > low:
            raise ConfigError(f'{where}: must be > {low:g}, got {value:g}')
        if not meta.get('exclusive_minimum') and not value >= low:
            raise ConfigError(f'{where}: must be >= {low:g}, got {value:g}')
    if high is not None and not value <= high:
        raise ConfigError(f'{where}: must be <= {high:g}, got {value:g}')
    return value


def _coerce_field(section: str, fld: dataclasses.Field, value: Any) -> Any:
    """Check one value against its field's type and metadata; return it normalised."""
    where = f'{section}.{fld.name}' if section else fld.name
    meta = fld.metadata
    default = fld.default
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f'{where}: expected true or false, got {value!r}')
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f'{where}: expected a string, got {value!r}')
        if meta.get('choices') and value not in meta['choices']:
            raise ConfigError(f'{where}: must be one of {", ".join(meta["choices"])}, '
                              f'got {value!r}')
        return value
    if isinstance(default, tuple):
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ConfigError(f'{where}: expected a list, got {value!r}')
        if meta.get('length') is not None and len(value) != meta['length']:
            raise ConfigError(f'{where}: expected {meta["length"]} values, got {len(value)}')
        if default and isinstance(default[0], str):
            if not all(isinstance(v, str) and v for v in value):
                raise ConfigError(f'{where}: expected non-empty strings, got {value!r}')
            if len(set(value)) != len(value):
                # Names (wheel_names): a repeated one matches no command (unknown_joint).
                raise ConfigError(f'{where}: expected distinct names, got {list(value)!r}')
            return tuple(value)
        return tuple(_check_number(f'{where}[{i}]', v, meta) for i, v in enumerate(value))
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConfigError(f'{where}: expected an integer, got {value!r}')
        return int(_check_number(where, value, meta))
    return _check_number(where, value, meta)


class ParameterSection:
    """Validation shared by every parameter section (a mixin for frozen dataclasses).

    ``RETIRED`` maps a key the section no longer has to what replaced it: a config that
    still sets it is refused with that one line (:meth:`from_mapping`).
    """

    SECTION = ''
    RETIRED: dict = {}

    def __post_init__(self):
        for fld in dataclasses.fields(self):
            value = _coerce_field(self.SECTION, fld, getattr(self, fld.name))
            object.__setattr__(self, fld.name, value)
        self._check()

    def _check(self):
        """Cross-field rules; overridden where a section has them."""

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None):
        """Build the section from a mapping, refusing unknown keys by name."""
        data = dict(data or {})
        for key in data:
            if key in cls.RETIRED:
                raise ConfigError(f'{cls.SECTION}.{key}: {cls.RETIRED[key]}')
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(map(str, set(data) - names))
        if unknown:
            raise ConfigError(f'{cls.SECTION}: unknown key(s) {", ".join(unknown)}; '
                              f'known: {", ".join(sorted(names))}')
        return cls(**data)

    def to_mapping(self) -> dict[str, Any]:
        """Plain-YAML form of the section (tuples become lists)."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in dataclasses.fields(self)}
