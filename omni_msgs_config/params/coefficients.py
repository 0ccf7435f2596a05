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

"""The coefficients of model (2) that follow from the robot's constants (Section 2).

m_d, m, I, h, c_F, 2L^2h and kappa as the paper prints them for four wheels, or from a
Newton-Euler derivation for N wheels (docs/paper/reading.md, section 3).
"""

from __future__ import annotations

from dataclasses import dataclass


from omni_msgs_config.params.sections import RobotParameters, WheelGeometry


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
    N/2 and the 4 of I becomes N (docs/paper/reading.md,
    section 3, "Coefficients of (2)"). 2L^2h is the yaw damping in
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
