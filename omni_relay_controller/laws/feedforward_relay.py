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

"""Feed-forward relay: nominal inverse dynamics of (2) along the reference plus a relay.

With the designer's m, I, h, c_F, m_d, 2L^2h (only dm, dI unknown, |dm| < dm0,
|dI| < dI0) and the reference's position q0, velocity q0', acceleration q0'', the world
force and the yaw torque are

    f1 = m xi0''  + h xi0'  + (m_d psi0' - c_F) eta0' - sigma1 sign(z1)
    f2 = m eta0'' + h eta0' - (m_d psi0' - c_F) xi0'  - sigma2 sign(z2)
    u3 = I psi0'' + 2L^2 h psi0'                      - sigma3 sign(z3)

on the sliding variables (13); (f1, f2) is rotated into the body frame as in (7).
Put into (2), the error equations are those of the relay (the proof's (14)) with the
reference term M xi0'' + h xi0' + (m_d psi0' - c_F) eta0' replaced by the residual
-dm xi0'' (and -dI psi0'' in yaw): the relay only has to dominate dm0 xi2max,
dm0 eta2max, dI0 psi2max. The resulting conditions, the analogue of (8)-(10), are in
:mod:`omni_relay_controller.theorem1.feedforward`. sigma is in N, N, N*m
(``law.feedforward_sigma``); v, mu1, mu2 are the ``gains``'.
"""

from __future__ import annotations

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import Config
from omni_msgs_config.references import ReferenceSample
from omni_relay_controller import theorem1
from omni_relay_controller.laws._frame import body_output, exact_ops
from omni_relay_controller.laws.bounds import (feedforward_band_terms, feedforward_force_bound,
                                               SamplingBandTerms, WheelForceBound)
from omni_relay_controller.laws.conditions import ConditionReport, THEOREM1_NEEDS
from omni_relay_controller.laws.interface import sliding_variables, tracking_errors


FEEDFORWARD_CONDITION = ('(8ff)-(10ff): (8)-(10) with the residual loads dm0 xi2max, '
                         'dm0 eta2max, dI0 psi2max for law.feedforward_sigma; v > 1, '
                         'dm0 < m, dI0 < I')
FEEDFORWARD_REFERENCE = 'omni_relay_controller/theorem1/feedforward.py (derived from Theorem 1)'


class FeedforwardRelayLaw:
    """Nominal inverse dynamics along the reference plus relay (7); see the module doc."""

    name = 'feedforward_relay'

    def __init__(self, gains, coefficients, sigma):
        self.gains = gains
        self.coefficients = coefficients
        self.sigma = tuple(float(s) for s in sigma)

    @classmethod
    def from_config(cls, config: Config) -> 'FeedforwardRelayLaw':
        """Build the law from the config's gains, model (2) and ``law.feedforward_sigma``."""
        return cls(config.gains, config.coefficients, config.law.feedforward_sigma)

    def compute(self, state, reference: ReferenceSample, period_s, ops=SCALAR):
        """Feed-forward plus relay at one sample; ``state[2]`` is the measured heading.

        Stateless: ``period_s`` (the ControlLaw interface) is not used.
        """
        ops = exact_ops(ops)
        errors, rates = tracking_errors(state, reference, ops)
        z = sliding_variables(errors, rates, self.gains)
        _, (vx, vy, vpsi), (ax, ay, apsi) = reference
        c = self.coefficients
        coupling = c.m_d * vpsi - c.c_F
        s1, s2, s3 = self.sigma
        sign = ops.sign
        return body_output(c.mass * ax + c.h * vx + coupling * vy - s1 * sign(z[0]),
                           c.mass * ay + c.h * vy - coupling * vx - s2 * sign(z[1]),
                           c.inertia * apsi + c.h_rotation * vpsi - s3 * sign(z[2]),
                           state[2], errors, rates, z, ops)

    def condition(self, config: Config, control_rate_hz: float) -> ConditionReport:
        """(8ff)-(10ff) for ``law.feedforward_sigma``, v > 1, dm0 < m, dI0 < I.

        :mod:`omni_relay_controller.theorem1.feedforward`; continuous time, so
        ``control_rate_hz`` is not used.
        """
        report = theorem1.evaluate_feedforward(config)
        return ConditionReport(
            self.name, FEEDFORWARD_CONDITION, FEEDFORWARD_REFERENCE, report.satisfied,
            report.failed, THEOREM1_NEEDS + ('law.feedforward_sigma',), None,
            (('feedforward', report),), '(8ff)-(10ff)')

    def wheel_force_bound(self, config: Config) -> WheelForceBound:
        """Nominal inverse dynamics at the reference bounds plus the relay (an upper bound)."""
        return feedforward_force_bound(config)

    def sampling_band_terms(self, config: Config) -> SamplingBandTerms:
        """law.feedforward_sigma and the residual loads of (8ff)-(10ff) (robustness.band)."""
        return feedforward_band_terms(config)
