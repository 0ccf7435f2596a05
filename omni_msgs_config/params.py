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

"""Parameters shared by the controller, the plant and the offline tools.

Every parameter is a field of a frozen dataclass whose metadata carries its unit, its
description and its valid range, so that the YAML loader, the ROS parameter
descriptors of the nodes and the error messages all come from one place.

Section numbers and equation numbers refer to the paper (``shared/paper/paper.txt``);
the reading of its OCR typos is the one of ``shared/paper/READING.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import math
from typing import Any, Mapping, Sequence

import yaml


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


@dataclass(frozen=True)
class RobotParameters(ParameterSection):
    """Physical constants of the robot, Section 4 of the paper as defaults.

    ``base_mass`` is m0 (the paper's "m = 20 kg"); the total translational mass m of
    model (2) adds the reflected rotor inertia m_d (see :func:`model_coefficients`).
    """

    SECTION = 'robot'
    base_mass: float = spec(20.0, 'Mass of the platform m0', 'kg', minimum=0.0,
                            exclusive_minimum=True)
    yaw_inertia: float = spec(0.301, 'Platform moment of inertia about the vertical axis Iz',
                              'kg*m^2', minimum=0.0, exclusive_minimum=True)
    wheel_radius: float = spec(0.08, 'Wheel radius R', 'm', minimum=0.0,
                               exclusive_minimum=True)
    wheel_distance: float = spec(0.2125, 'Distance L from the centre of mass to a wheel centre',
                                 'm', minimum=0.0, exclusive_minimum=True)
    gear_ratio: float = spec(14.0, 'Gear ratio n', '', minimum=0.0, exclusive_minimum=True)
    mu_traction: float = spec(0.38, 'Sliding friction coefficient in the wheel plane mu_T',
                              'N*s', minimum=0.0)
    mu_lateral: float = spec(0.21, 'Sliding friction coefficient across the wheel plane mu_F '
                             '(roller rotation)', 'N*s', minimum=0.0)
    armature_resistance: float = spec(1.11, 'Motor circuit resistance Ra', 'ohm', minimum=0.0,
                                      exclusive_minimum=True)
    torque_constant: float = spec(0.0364, 'Motor torque constant k2', 'N*m/A', minimum=0.0,
                                  exclusive_minimum=True)
    back_emf_constant: float = spec(0.0363, 'Motor back-EMF constant k3', 'V*s', minimum=0.0)
    rotor_inertia: float = spec(70.7e-7, 'Inertia J0 of rotor, gearbox and wheel about the '
                                'rotor axis', 'kg*m^2', minimum=0.0)
    coefficient_model: str = spec('printed', 'Factors of m_d, I, h, c_F: "printed" as in the '
                                  'paper (those of a four-wheeled platform) or "n_wheel" '
                                  'derived for wheels.count wheels', choices=('printed',
                                                                              'n_wheel'))


@dataclass(frozen=True)
class WheelGeometry(ParameterSection):
    """Wheel layout: wheel i at body angle first_wheel_angle + 2*pi*i/count, at distance L."""

    SECTION = 'wheels'
    count: int = spec(3, 'Number of equally spaced omni-wheels', minimum=3, maximum=8,
                      read_only=True)
    first_wheel_angle: float = spec(0.0, 'Body angle theta0 of the first wheel', 'rad',
                                    minimum=-math.pi, maximum=math.pi)
    torque_limit: float = spec(20.0, 'Saturation of every wheel-shaft torque command', 'N*m',
                               minimum=0.0, exclusive_minimum=True)


@dataclass(frozen=True)
class UncertaintyBounds(ParameterSection):
    """Bounds |dm| < dm0, |dI| < dI0 on the unknown mass and inertia (Section 2)."""

    SECTION = 'uncertainty'
    delta_mass_bound: float = spec(5.0, 'Bound dm0 on the unknown mass deviation', 'kg',
                                   minimum=0.0)
    delta_inertia_bound: float = spec(0.1, 'Bound dI0 on the unknown inertia deviation',
                                      'kg*m^2', minimum=0.0)


@dataclass(frozen=True)
class PlantDeviation(ParameterSection):
    """The simulated robot: true mass and inertia deviations and its real-world defects.

    None of it is known to the controller. The defects (odometry noise, measurement
    delay, actuator lag, Coulomb wheel friction) are all off by default; then the plant
    is model (2) exactly. ``omni_sim_plant.defects`` models them.
    """

    SECTION = 'plant'
    delta_mass: float = spec(0.0, 'True mass deviation dm of the simulated robot', 'kg')
    delta_inertia: float = spec(0.0, 'True inertia deviation dI of the simulated robot',
                                'kg*m^2')
    # Real-world defects of the simulated robot, all off by default (omni_sim_plant.defects).
    odometry_noise: tuple = spec((0.0, 0.0, 0.0, 0.0), 'Gaussian odometry noise, standard '
                                 'deviation of position (each of xi, eta), heading, velocity '
                                 '(each of xi\', eta\') and yaw rate; 0 = exact; seeded by '
                                 'simulation.seed', 'm, rad, m/s, rad/s', minimum=0.0, length=4)
    measurement_delay: float = spec(0.0, 'Age of the odometry: each sample carries the state '
                                    'and stamp of this long ago, rounded to whole control '
                                    'periods', 's', minimum=0.0, maximum=1.0)
    actuator_lag: float = spec(0.0, 'Time constant T_a of the first-order lag from commanded '
                               '(saturated) to applied wheel torque; 0 = none', 's',
                               minimum=0.0, maximum=10.0)
    coulomb_friction: float = spec(0.0, 'Coulomb friction torque of every wheel, opposing its '
                                   'rotation, tau_c tanh(omega / coulomb_speed); 0 = none',
                                   'N*m', minimum=0.0)
    coulomb_speed: float = spec(0.05, 'Wheel speed omega_s of the tanh smoothing of the '
                                'Coulomb friction (reaches 76 % of tau_c at omega_s)', 'rad/s',
                                minimum=0.0, exclusive_minimum=True)
    # The plant's physics (omni_sim_plant.mujoco_engine, docs/guide/mujoco.md); model2 by default.
    engine: str = spec('model2', 'Plant physics: model2 (RK4 of model (2)) or mujoco (a '
                       'MuJoCo contact model with wheels on a floor)',
                       choices=('model2', 'mujoco'))
    wheel_model: str = spec('rollers', 'mujoco engine: rollers (12 passive rollers per wheel) '
                            'or anisotropic (one contact per wheel, low friction across it)',
                            choices=('rollers', 'anisotropic'))
    floor_friction: float = spec(1.0, 'mujoco engine: Coulomb friction coefficient mu of the '
                                 'wheels on the floor', '', minimum=0.0, exclusive_minimum=True)
    physics_step: float = spec(0.001, 'mujoco engine: physics time step (at most half the '
                               '5 ms contact time constant)', 's', minimum=0.0,
                               exclusive_minimum=True, maximum=0.0025)


@dataclass(frozen=True)
class RelayGains(ParameterSection):
    """Gains of relay law (7): v, mu1 (translation), mu2 (rotation), sigma1..3.

    ``sigma_unit`` says how sigma is read: ``newton`` takes sigma1, sigma2 in N and sigma3
    in N*m as printed; ``volt`` reads them as motor voltages and multiplies by
    kappa = n*k2/(R*Ra) (READING.md, "Gains: the units of sigma").
    """

    SECTION = 'gains'
    v: float = spec(1.05, 'Position weight v of the sliding variables (13); Theorem 1 needs '
                    'v > 1', '', minimum=0.0, exclusive_minimum=True)
    mu_translation: float = spec(3.5, 'Velocity weight mu1 of z1, z2 (13)', 's', minimum=0.0,
                                 exclusive_minimum=True)
    mu_rotation: float = spec(2.0, 'Velocity weight mu2 of z3 (13)', 's', minimum=0.0,
                              exclusive_minimum=True)
    sigma: tuple = spec((30.0, 30.0, 5.0), 'Relay amplitudes sigma1, sigma2, sigma3 of (7), in '
                        'sigma_unit', minimum=0.0, exclusive_minimum=True, length=3)
    sigma_unit: str = spec('volt', 'Unit of sigma: newton (N, N, N*m) or volt (times kappa)',
                           choices=('newton', 'volt'))


@dataclass(frozen=True)
class TheoremRegion(ParameterSection):
    """Sizes delta1, delta2 of the region of initial deviations (12)."""

    SECTION = 'theorem'
    delta_translation: float = spec(1.0, 'delta1 of (12): bound on |x1|, |x2|, |z1|, |z2|', 'm',
                                    minimum=0.0, exclusive_minimum=True)
    delta_rotation: float = spec(1.0, 'delta2 of (12): bound on |x3|, |z3|', 'rad',
                                 minimum=0.0, exclusive_minimum=True)


@dataclass(frozen=True)
class ReferenceSpec(ParameterSection):
    """Reference trajectory: circle (26), figure-eight (Gerono lemniscate) or constant pose."""

    SECTION = 'reference'
    type: str = spec('circle', 'Reference kind', choices=('circle', 'figure_eight', 'constant'))
    radius: float = spec(0.5, 'Circle radius r, or figure-eight half-width', 'm', minimum=0.0)
    omega: float = spec(0.8, 'Angular rate omega of the path parameter', 'rad/s')
    yaw_rate: float = spec(math.pi / 6.0, 'Platform yaw rate (the paper\'s varpi)', 'rad/s')
    initial_yaw: float = spec(0.0, 'Heading psi0 at t = 0', 'rad')
    centre: tuple = spec((0.0, 0.0), 'Offset of the path centre in the odom frame', 'm',
                         length=2)


@dataclass(frozen=True)
class SimulationSettings(ParameterSection):
    """Settings of the simulated loop: sampling, integration and initial state."""

    SECTION = 'simulation'
    control_rate: float = spec(1000.0, 'Control (sampling) rate of the offline runs only '
                               '(simulate, the Monte Carlo, compare): the zero-order hold and '
                               'the period the law is given; the controller node runs at its '
                               'own control_rate', 'Hz', minimum=0.0, exclusive_minimum=True,
                               maximum=100000.0)
    integration_substep: float = spec(0.001, 'Largest RK4 step inside one control period', 's',
                                      minimum=0.0, exclusive_minimum=True)
    duration: float = spec(60.0, 'Simulated time', 's', minimum=0.0, exclusive_minimum=True)
    initial_error: tuple = spec((0.3, -0.2, 0.3), 'Initial error x1, x2, x3 (4)',
                                'm, m, rad', length=3)
    initial_velocity_error: tuple = spec((0.0, 0.0, 0.0), 'Initial error rates of x1, x2, x3',
                                         'm/s, m/s, rad/s', length=3)
    seed: int = spec(0, 'Seed of every random draw', minimum=0)
    metrics_window: float = spec(10.0, 'Window at the end of a run for the steady metrics', 's',
                                 minimum=0.0, exclusive_minimum=True)


#: Names of the control laws ``law.name`` selects (omni_relay_controller.laws).
LAW_NAMES = ('relay', 'boundary_layer', 'feedforward_relay', 'super_twisting',
             'computed_torque_pd')


@dataclass(frozen=True)
class LawSettings(ParameterSection):
    """Which control law runs, and the parameters of the laws other than relay (7).

    ``relay`` (the default) uses the ``gains`` section alone. ``boundary_layer``,
    ``feedforward_relay`` and ``super_twisting`` use the sliding variables (13) with the
    gains' v, mu1, mu2; ``boundary_layer`` also takes sigma from ``gains``. Pairs are
    (translation: z1, z2 or x1, x2; rotation: z3 or x3); docs/paper/laws.md gives each equation.
    """

    SECTION = 'law'
    RETIRED = {'control_rate': "removed: a law runs at its runner's rate, the controller "
                               "node's control_rate online and simulation.control_rate "
                               'offline (delete law.control_rate)'}
    name: str = spec('relay', 'Control law: relay (7), boundary_layer, feedforward_relay, '
                     'super_twisting or computed_torque_pd', choices=LAW_NAMES)
    boundary_layer_width: tuple = spec((0.05, 0.25), 'boundary_layer: widths eps of '
                                       'sat(z/eps) for z1, z2 and for z3; the errors settle '
                                       'in |x| <= eps/v', 'm, rad', minimum=0.0,
                                       exclusive_minimum=True, length=2)
    feedforward_sigma: tuple = spec((60.0, 60.0, 2.0), 'feedforward_relay: relay amplitudes '
                                    'sigma1, sigma2, sigma3 on top of the nominal inverse '
                                    'dynamics', 'N, N, N*m', minimum=0.0,
                                    exclusive_minimum=True, length=3)
    super_twisting_k1: tuple = spec((100.0, 5.0), 'super_twisting: gain k1 of '
                                    '-k1 |z|^(1/2) sign z, translation and rotation',
                                    'N/m^(1/2), N*m/rad^(1/2)', minimum=0.0,
                                    exclusive_minimum=True, length=2)
    super_twisting_k2: tuple = spec((600.0, 25.0), 'super_twisting: gain k2 of '
                                    'w\' = -k2 sign z, translation and rotation',
                                    'N/s, N*m/s', minimum=0.0, exclusive_minimum=True,
                                    length=2)
    pd_stiffness: tuple = spec((100.0, 100.0), 'computed_torque_pd: Kp of the commanded '
                               'acceleration q0\'\' - Kd x\' - Kp x, translation and rotation',
                               '1/s^2', minimum=0.0, exclusive_minimum=True, length=2)
    pd_damping: tuple = spec((20.0, 20.0), 'computed_torque_pd: Kd, translation and '
                             'rotation', '1/s', minimum=0.0, exclusive_minimum=True, length=2)


SECTIONS = {cls.SECTION: cls for cls in (RobotParameters, WheelGeometry, UncertaintyBounds,
                                         PlantDeviation, RelayGains, TheoremRegion,
                                         ReferenceSpec, SimulationSettings, LawSettings)}


@dataclass(frozen=True)
class ModelCoefficients:
    """Coefficients of model (2) known to the designer (no deviations).

    m_d: gyroscopic mass of the rotors; mass: m = m_d + m0; inertia: I;
    h: translational damping (friction plus back-EMF); c_F: lateral-friction coupling;
    h_rotation: 2*L^2*h, the yaw damping of (2); kappa: traction force per motor volt.
    """

    m_d: float
    mass: float
    inertia: float
    h: float
    c_F: float
    h_rotation: float
    kappa: float


def model_coefficients(robot: RobotParameters, wheels: WheelGeometry) -> ModelCoefficients:
    """Return the derived coefficients of (2).

    ``printed``: m_d = 2n^2J0/R^2, I = 4n^2J0L^2/R^2 + Iz, h = 2n*muT/R + 2n^2k2k3/(R^2Ra),
    c_F = 2n*muF/R, as in the paper (the factors of a four-wheeled platform).
    ``n_wheel``: the same from a Newton-Euler derivation for N wheels: the factor 2 becomes
    N/2 and the 4 of I becomes N (READING.md, "Model (2)"). 2L^2h is the yaw damping in
    both, since each wheel's damping acts at lever arm L.
    """
    n, R, L = robot.gear_ratio, robot.wheel_radius, robot.wheel_distance
    half = 2.0 if robot.coefficient_model == 'printed' else wheels.count / 2.0
    m_d = half * n ** 2 * robot.rotor_inertia / R ** 2
    h = half * (n * robot.mu_traction / R
                + n ** 2 * robot.torque_constant * robot.back_emf_constant
                / (R ** 2 * robot.armature_resistance))
    return ModelCoefficients(
        m_d=m_d,
        mass=m_d + robot.base_mass,
        inertia=2.0 * half * n ** 2 * robot.rotor_inertia * L ** 2 / R ** 2 + robot.yaw_inertia,
        h=h,
        c_F=half * n * robot.mu_lateral / R,
        h_rotation=2.0 * L ** 2 * h,
        kappa=n * robot.torque_constant / (R * robot.armature_resistance),
    )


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


def field_metadata(section: str, name: str) -> Mapping[str, Any]:
    """Return the unit, description and range of one parameter."""
    for fld in dataclasses.fields(SECTIONS[section]):
        if fld.name == name:
            return fld.metadata
    raise KeyError(f'{section}.{name}')


def unflatten(values: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Inverse of :func:`flatten` for a subset of parameters."""
    out: dict[str, dict[str, Any]] = {}
    for dotted, value in values.items():
        section, _, name = dotted.partition('.')
        out.setdefault(section, {})[name] = value
    return out
