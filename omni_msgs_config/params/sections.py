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

"""The sections of a configuration, each a frozen dataclass of ``spec`` fields.

Robot, wheels, uncertainty, plant, gains, theorem, reference, simulation and law. Defaults
are the paper's Section 4; section and equation numbers refer to the paper, read as
docs/paper/reading.md says.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math
from typing import Any, Mapping

from omni_msgs_config.params.schema import ParameterSection, spec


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
    kappa = n*k2/(R*Ra) (docs/paper/reading.md, section 6, "Units of sigma").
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


def field_metadata(section: str, name: str) -> Mapping[str, Any]:
    """Return the unit, description and range of one parameter."""
    for fld in dataclasses.fields(SECTIONS[section]):
        if fld.name == name:
            return fld.metadata
    raise KeyError(f'{section}.{name}')
