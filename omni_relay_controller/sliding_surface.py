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


"""The sliding variables (13) and the relay amplitudes in N: shared by laws and Theorem 1.

Kept below both :mod:`omni_relay_controller.laws` (which re-exports them from
``laws.interface``) and :mod:`omni_relay_controller.theorem1`: the laws report their
stability conditions through theorem1, so theorem1 must not import the laws package.
"""

from __future__ import annotations

from omni_msgs_config.params import RelayGains


def sigma_generalized(gains: RelayGains, kappa: float) -> tuple:
    """Relay amplitudes in N, N, N*m, converting a volt reading by kappa = n k2 / (R Ra).

    docs/paper/reading.md, "Gains": with sigma read as motor volts, sigma_force = kappa * sigma.
    The paper's printed units (sigma2 in N*m, sigma3 in N) are garbled themselves; the
    volt reading applies kappa to all three numbers, the yaw one included.
    """
    if gains.sigma_unit == 'newton':
        return tuple(gains.sigma)
    return tuple(kappa * s for s in gains.sigma)


def sliding_variables(errors, rates, gains: RelayGains):
    """Sliding variables (13): z1 = v x1 + mu1 x1', z2 = v x2 + mu1 x2', z3 = v x3 + mu2 x3'."""
    v, mu1, mu2 = gains.v, gains.mu_translation, gains.mu_rotation
    return (v * errors[0] + mu1 * rates[0], v * errors[1] + mu1 * rates[1],
            v * errors[2] + mu2 * rates[2])
