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

"""Relay law (7) with the tracking errors (4) and the sliding variables (13).

docs/paper/reading.md's reading: z1 = v x1 + mu1 x1', z2 = v x2 + mu1 x2', z3 = v x3 + mu2 x3'
(mu1 is translation, mu2 rotation; the mu2/mu3 printed in (7) and (13) are typos), and
the xi1, xi2, xi3 of (7) are the error rates x1', x2', x3'. With psi = psi0 + x3 the
measured heading, (7) is

    u1 = -sigma1 sign(z1) cos(psi) - sigma2 sign(z2) sin(psi)
    u2 =  sigma1 sign(z1) sin(psi) - sigma2 sign(z2) cos(psi)
    u3 = -sigma3 sign(z3)

i.e. the world-frame force (-sigma1 sign z1, -sigma2 sign z2) expressed in the body
frame, which is what the right-hand sides of (2) rotate back.
"""

from __future__ import annotations

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import Config, RelayGains
from omni_msgs_config.references import ReferenceSample
from omni_relay_controller.laws.bounds import (relay_band_terms, relay_force_bound,
                                               SamplingBandTerms, WheelForceBound)
from omni_relay_controller.laws.conditions import ConditionReport, theorem1_condition
from omni_relay_controller.laws.interface import (_new_output, ControlOutput, sigma_generalized,
                                                  sliding_variables, tracking_errors)


class RelayLaw:
    """Relay law (7), with the sliding variables (13)."""

    name = 'relay'

    def __init__(self, gains: RelayGains, kappa: float):
        self.gains = gains
        self.sigma = sigma_generalized(gains, kappa)

    def compute(self, state, reference: ReferenceSample, period_s,
                ops=SCALAR) -> ControlOutput:
        """Relay law (7) at one sample; ``state[2]`` is the measured heading psi0 + x3.

        Stateless: ``period_s`` (the ControlLaw interface) is not used.
        """
        errors, rates = tracking_errors(state, reference, ops)
        z = sliding_variables(errors, rates, self.gains)
        s1, s2, s3 = self.sigma
        sign = ops.sign
        # World-frame force (-s1 sign z1, -s2 sign z2), rotated into the body frame.
        fx, fy = -s1 * sign(z[0]), -s2 * sign(z[1])
        psi = state[2]
        c, s = ops.cos(psi), ops.sin(psi)
        # tuple.__new__ skips the NamedTuple's Python-level constructor (hot path).
        return _new_output(ControlOutput, ((c * fx + s * fy, -s * fx + c * fy,
                                            -s3 * sign(z[2])), errors, rates, z))

    def condition(self, config: Config, control_rate_hz: float) -> ConditionReport:
        """Theorem 1 for the config's gains: v > 1, dm0 < m, dI0 < I and (8)-(10).

        A continuous-time condition: ``control_rate_hz`` is not used.
        """
        return theorem1_condition(self.name, config)

    def wheel_force_bound(self, config: Config) -> WheelForceBound:
        """Return the world force of (7) (traction.py): every component is +-sigma_i."""
        return relay_force_bound(config)

    def sampling_band_terms(self, config: Config) -> SamplingBandTerms:
        """Return sigma and the reference loads c of (8)-(10) (robustness.band)."""
        return relay_band_terms(config)
