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
amplitudes of (7) from the paper's volt reading to forces (docs/paper/reading.md, "Gains").
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import Config
from omni_msgs_config.references import ReferenceSample
from omni_relay_controller.laws.bounds import SamplingBandTerms, WheelForceBound
from omni_relay_controller.laws.conditions import ConditionReport
# Re-exported: every law imports them from here; they live below theorem1 (sliding_surface).
from omni_relay_controller.sliding_surface import (sigma_generalized,  # noqa: F401
                                                   sliding_variables)  # noqa: F401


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

    ``period_s`` is given by whoever runs the law, as ros2_controllers pass ``period`` to
    ``update()``: the time in seconds since the sample the law used last, 0.0 on the
    first sample after a reset (and for a sample answered again). The controller takes
    it from the samples' stamps, the offline loops from ``simulation.control_rate``; a
    law has no rate of its own. Stateless laws ignore it; a law with state integrates
    over it (``laws.super_twisting``).
    """

    name: str

    def compute(self, state, reference: ReferenceSample, period_s,
                ops=SCALAR) -> ControlOutput:
        """Generalized forces for one sample, ``period_s`` after the previous one."""

    def condition(self, config: Config, control_rate_hz: float) -> ConditionReport:
        """Report the law's own stability condition for ``config`` run at ``control_rate_hz``.

        Structured (:mod:`omni_relay_controller.laws.conditions`): the condition's name and
        reference, whether it holds, each broken inequality's quantity, value, bound and
        unit. The rate is the runner's (the node's ``control_rate``, offline
        ``simulation.control_rate``); a continuous-time condition ignores it.
        """

    def wheel_force_bound(self, config: Config) -> WheelForceBound:
        """Return the world force (F1, F2 N, F3 N*m) its output reaches, or that it has none.

        :mod:`omni_relay_controller.laws.bounds`; traction.py compares it with mu*N.
        """

    def sampling_band_terms(self, config: Config) -> SamplingBandTerms | None:
        """Return its relay part's sigma and load D for the sampled band, None without one."""


def tracking_errors(state, reference: ReferenceSample, ops=SCALAR):
    """Errors (4) x = q - q0(t) and their rates; the heading error is wrapped to (-pi, pi]."""
    (p0x, p0y, p0psi), (v0x, v0y, v0psi), _ = reference
    xi, eta, psi, xi_dot, eta_dot, psi_dot = state
    return ((xi - p0x, eta - p0y, ops.wrap(psi - p0psi)),
            (xi_dot - v0x, eta_dot - v0y, psi_dot - v0psi))
