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

"""Computed torque of the nominal model (2) with PD on the errors (the baseline).

With the designer's m, I, h, c_F, m_d, 2L^2h, the measured velocities xi', eta', psi'
and the commanded accelerations a_i = q0_i'' - Kd_i x_i' - Kp_i x_i (errors (4)),

    f1 = m a1 + h xi'  + (m_d psi' - c_F) eta'
    f2 = m a2 + h eta' - (m_d psi' - c_F) xi'
    u3 = I a3 + 2L^2 h psi'

(f1, f2) rotated into the body frame as in (7). With dm = dI = 0 the errors obey
x_i'' + Kd x_i' + Kp x_i = 0; with dm != 0 they are driven by -(dm/M)(q0'' + ...), which
no gain removes: the baseline a robust law must beat. Kp = ``law.pd_stiffness``,
Kd = ``law.pd_damping`` (translation, rotation). ``sliding`` reports z of (13) with the
gains' v, mu1, mu2 for comparison only: the law does not use it.
"""

from __future__ import annotations

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import Config
from omni_msgs_config.references import ReferenceSample
from omni_relay_controller.laws._frame import body_output, exact_ops
from omni_relay_controller.laws.bounds import not_bounded, SamplingBandTerms, WheelForceBound
from omni_relay_controller.laws.conditions import ConditionFailure, ConditionReport
from omni_relay_controller.laws.interface import sliding_variables, tracking_errors


COMPUTED_TORQUE_CONDITION = ('none (nominal model only): with dm = dI = 0 the errors obey '
                             "x'' + Kd x' + Kp x = 0, stable for Kp, Kd > 0; no condition "
                             'covers dm, dI != 0')
COMPUTED_TORQUE_REFERENCE = 'omni_relay_controller/laws/computed_torque_pd.py (module doc)'


class ComputedTorquePDLaw:
    """Nominal computed torque with PD; see the module doc."""

    name = 'computed_torque_pd'

    def __init__(self, gains, coefficients, stiffness, damping):
        self.gains = gains
        self.coefficients = coefficients
        kp_t, kp_r = stiffness
        kd_t, kd_r = damping
        self.kp = (float(kp_t), float(kp_t), float(kp_r))
        self.kd = (float(kd_t), float(kd_t), float(kd_r))

    @classmethod
    def from_config(cls, config: Config) -> 'ComputedTorquePDLaw':
        """Build the law from model (2) and ``law.pd_stiffness``, ``law.pd_damping``."""
        return cls(config.gains, config.coefficients, config.law.pd_stiffness,
                   config.law.pd_damping)

    def compute(self, state, reference: ReferenceSample, period_s, ops=SCALAR):
        """Return the computed torque at one sample; ``state[2]`` is the measured heading.

        Stateless: ``period_s`` (the ControlLaw interface) is not used.
        """
        ops = exact_ops(ops)
        errors, rates = tracking_errors(state, reference, ops)
        z = sliding_variables(errors, rates, self.gains)
        _, _, (ax, ay, apsi) = reference
        _, _, _, xi_dot, eta_dot, psi_dot = state
        (p1, p2, p3), (d1, d2, d3) = self.kp, self.kd
        a1 = ax - d1 * rates[0] - p1 * errors[0]
        a2 = ay - d2 * rates[1] - p2 * errors[1]
        a3 = apsi - d3 * rates[2] - p3 * errors[2]
        c = self.coefficients
        coupling = c.m_d * psi_dot - c.c_F
        return body_output(c.mass * a1 + c.h * xi_dot + coupling * eta_dot,
                           c.mass * a2 + c.h * eta_dot - coupling * xi_dot,
                           c.inertia * a3 + c.h_rotation * psi_dot,
                           state[2], errors, rates, z, ops)

    def condition(self, config: Config, control_rate_hz: float) -> ConditionReport:
        """Nominal model only: Kp, Kd > 0 make x'' + Kd x' + Kp x = 0 decay when dm = dI = 0.

        No condition covers dm, dI != 0 (the module doc): the report says so in its
        name and holds when every Kp, Kd is > 0 (``law.pd_stiffness``, ``law.pd_damping``).
        """
        law, failed = config.law, []
        for key, gains, unit in (('law.pd_stiffness', law.pd_stiffness, '1/s^2'),
                                 ('law.pd_damping', law.pd_damping, '1/s')):
            for i, gain in enumerate(gains):
                if not gain > 0.0:
                    failed.append(ConditionFailure(
                        f'{key}[{i}]', gain, '>', 0.0, unit,
                        f'{key}[{i}] = {gain:g} {unit}: the nominal error dynamics '
                        f'x\'\' + Kd x\' + Kp x = 0 need Kp, Kd > 0'))
        return ConditionReport(
            self.name, COMPUTED_TORQUE_CONDITION, COMPUTED_TORQUE_REFERENCE, not failed,
            tuple(failed), ('law.pd_stiffness', 'law.pd_damping'), None, (),
            'Kp, Kd > 0 (nominal model only)')

    def wheel_force_bound(self, config: Config) -> WheelForceBound:
        """None fixed by the configuration: its PD term grows with the error."""
        return not_bounded('its PD term grows with the error')

    def sampling_band_terms(self, config: Config) -> SamplingBandTerms | None:
        """None: not a relay, the first-order relay argument does not apply."""
        return None
