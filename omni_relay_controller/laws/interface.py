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

"""The interface every control law implements, and what they share: errors (4), z (13).

A law takes the state (xi, eta, psi, xi', eta', psi') and a reference sample and returns
a :class:`ControlOutput`: body-frame generalized forces u, the tracking errors (4), their
rates and the sliding variables (13). :func:`sigma_generalized` converts the relay
amplitudes of (7) from the paper's volt reading to forces (docs/reading.md, "Gains").
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import RelayGains
from omni_msgs_config.references import ReferenceSample


class ControlOutput(NamedTuple):
    """What a law computes from one sample: u (body N, N, N*m), errors and z."""

    u: tuple
    errors: tuple
    rates: tuple
    sliding: tuple


_new_output = tuple.__new__


class ControlLaw(Protocol):
    """A tracking law: state and reference sample in, generalized forces u out.

    ``state`` is (xi, eta, psi, xi', eta', psi') in the odom frame; ``ops`` is
    :data:`omni_msgs_config.numerics.SCALAR` for one robot or ``ARRAY`` for a batch.
    """

    name: str

    def compute(self, state, reference: ReferenceSample, ops=SCALAR) -> ControlOutput:
        """Generalized forces for one sample."""


def sigma_generalized(gains: RelayGains, kappa: float) -> tuple:
    """Relay amplitudes in N, N, N*m, converting a volt reading by kappa = n k2 / (R Ra).

    docs/reading.md, "Gains": with sigma read as motor volts, sigma_force = kappa * sigma.
    The paper's printed units (sigma2 in N*m, sigma3 in N) are garbled themselves; the
    volt reading applies kappa to all three numbers, the yaw one included.
    """
    if gains.sigma_unit == 'newton':
        return tuple(gains.sigma)
    return tuple(kappa * s for s in gains.sigma)


def tracking_errors(state, reference: ReferenceSample, ops=SCALAR):
    """Errors (4) x = q - q0(t) and their rates; the heading error is wrapped to (-pi, pi]."""
    (p0x, p0y, p0psi), (v0x, v0y, v0psi), _ = reference
    xi, eta, psi, xi_dot, eta_dot, psi_dot = state
    return ((xi - p0x, eta - p0y, ops.wrap(psi - p0psi)),
            (xi_dot - v0x, eta_dot - v0y, psi_dot - v0psi))


def sliding_variables(errors, rates, gains: RelayGains):
    """Sliding variables (13): z1 = v x1 + mu1 x1', z2 = v x2 + mu1 x2', z3 = v x3 + mu2 x3'."""
    v, mu1, mu2 = gains.v, gains.mu_translation, gains.mu_rotation
    return (v * errors[0] + mu1 * rates[0], v * errors[1] + mu1 * rates[1],
            v * errors[2] + mu2 * rates[2])
