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

"""A whole configuration: the sections together, with the rules that span them.

:class:`Config` checks that the coefficients of model (2) exist and that the uncertainty
bounds and the plant's deviation keep the mass and inertia positive (Section 2: dm0 < m,
dI0 < I); :func:`drop_retired` reads a recorded config past keys the schema retired.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import math
from typing import Any, Mapping

from omni_msgs_config.params.coefficients import model_coefficients, ModelCoefficients
from omni_msgs_config.params.schema import ConfigError
from omni_msgs_config.params.sections import (LawSettings, PlantDeviation, ReferenceSpec,
                                              RelayGains, RobotParameters, SECTIONS,
                                              SimulationSettings, TheoremRegion,
                                              UncertaintyBounds, WheelGeometry)


@dataclass(frozen=True)
class Config:
    """A whole configuration: one source of truth for a robot, its controller and its run."""

    robot: RobotParameters = field(default_factory=RobotParameters)
    wheels: WheelGeometry = field(default_factory=WheelGeometry)
    uncertainty: UncertaintyBounds = field(default_factory=UncertaintyBounds)
    plant: PlantDeviation = field(default_factory=PlantDeviation)
    gains: RelayGains = field(default_factory=RelayGains)
    theorem: TheoremRegion = field(default_factory=TheoremRegion)
    reference: ReferenceSpec = field(default_factory=ReferenceSpec)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    law: LawSettings = field(default_factory=LawSettings)
    name: str = 'default'
    description: str = ''

    def __post_init__(self):
        try:
            coeff = self.coefficients
        except ArithmeticError as error:
            raise ConfigError(f'robot: the coefficients of model (2) cannot be computed from '
                              f'these values ({error}); check the magnitudes') from None
        bad = sorted(name for name, value in dataclasses.asdict(coeff).items()
                     if not math.isfinite(value))
        if bad:
            raise ConfigError(f'robot: the coefficients {", ".join(bad)} of model (2) are not '
                              f'finite for these values; check the magnitudes')
        if not self.uncertainty.delta_mass_bound < coeff.mass:
            raise ConfigError(f'uncertainty.delta_mass_bound: must be < m = {coeff.mass:g} kg '
                              f'(Section 2: dm0 < m), got {self.uncertainty.delta_mass_bound:g}')
        if not self.uncertainty.delta_inertia_bound < coeff.inertia:
            raise ConfigError(f'uncertainty.delta_inertia_bound: must be < I = '
                              f'{coeff.inertia:g} kg*m^2 (Section 2: dI0 < I), got '
                              f'{self.uncertainty.delta_inertia_bound:g}')
        if not coeff.mass + self.plant.delta_mass > 0.0:
            raise ConfigError(f'plant.delta_mass: m + dm must be > 0, got '
                              f'{coeff.mass + self.plant.delta_mass:g} kg')
        if not coeff.inertia + self.plant.delta_inertia > 0.0:
            raise ConfigError(f'plant.delta_inertia: I + dI must be > 0, got '
                              f'{coeff.inertia + self.plant.delta_inertia:g} kg*m^2')

    @property
    def coefficients(self) -> ModelCoefficients:
        """Return the designer's coefficients of model (2) for this robot."""
        return model_coefficients(self.robot, self.wheels)

    def replace(self, **sections) -> 'Config':
        """Return a copy with whole sections, or ``section={'field': value}`` updates."""
        updates = {}
        for key, value in sections.items():
            if isinstance(value, Mapping):
                current = getattr(self, key).to_mapping()
                current.update(value)
                value = SECTIONS[key].from_mapping(current)
            updates[key] = value
        return dataclasses.replace(self, **updates)

    def to_mapping(self) -> dict[str, Any]:
        """Plain mapping, the form of the YAML file."""
        data: dict[str, Any] = {'name': self.name, 'description': self.description}
        for key in SECTIONS:
            data[key] = getattr(self, key).to_mapping()
        return data

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None) -> 'Config':
        """Build a config from a mapping; absent sections and keys take their defaults."""
        data = dict(data or {})
        unknown = sorted(map(str, set(data) - set(SECTIONS) - {'name', 'description'}))
        if unknown:
            raise ConfigError(f'unknown section(s) {", ".join(unknown)}; known: '
                              f'{", ".join(["name", "description", *SECTIONS])}')
        sections = {}
        for key, section_cls in SECTIONS.items():
            value = data.get(key)
            if value is not None and not isinstance(value, Mapping):
                raise ConfigError(f'{key}: expected a mapping of keys, got {value!r}')
            sections[key] = section_cls.from_mapping(value)
        for key in ('name', 'description'):
            if key in data and not isinstance(data[key], str):
                raise ConfigError(f'{key}: expected a string, got {data[key]!r}')
        return cls(**sections, name=data.get('name', 'default'),
                   description=data.get('description', ''))


def drop_retired(data):
    """Return a config mapping without the keys the schema retired, and their names.

    For a config recorded before a key was retired (a bag's stored config): the key no
    longer means anything, so a replay or an analysis reads the rest. A config a user
    gives is not passed through this: there a retired key is refused by name.
    """
    if not isinstance(data, Mapping):
        return data, []
    data, dropped = dict(data), []
    for section, section_cls in SECTIONS.items():
        values = data.get(section)
        if isinstance(values, Mapping) and any(k in section_cls.RETIRED for k in values):
            dropped += [f'{section}.{k}' for k in values if k in section_cls.RETIRED]
            data[section] = {k: v for k, v in values.items() if k not in section_cls.RETIRED}
    return data, dropped
