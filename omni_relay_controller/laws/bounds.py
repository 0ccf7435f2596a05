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


"""What bounds a law's output: :class:`WheelForceBound` and :class:`SamplingBandTerms`.

Beside its stability condition (:mod:`.conditions`) every law answers two questions about
its output as data, so that no caller decides them by the law's name:

* ``law.wheel_force_bound(config)``: the largest world-frame force (F1, F2 N, F3 N*m) its
  output can reach, or that it has none fixed by the configuration
  (:mod:`omni_relay_controller.traction` turns it into the largest wheel force against
  mu*N);
* ``law.sampling_band_terms(config)``: for a law with a relay part, its amplitude sigma_i
  and the load D_i it must outweigh along the reference, from which the first-order
  argument of ``omni_sim_plant.monte_carlo.sampling_band`` gives the steady band of the
  sampled loop, step_i = mu_i (sigma_i + D_i) T / M_min, band_i = step_i / v
  (``omni_sim_plant.robustness.band``); None for a law the argument does not cover.

The helpers below are the shared answers: the relay's sigma of (7) and Theorem 1's
reference loads c of (8)-(10), the feed-forward relay's bound and (8ff)-(10ff)'s
residual loads.
"""

from __future__ import annotations

from dataclasses import dataclass

from omni_msgs_config.params import Config
from omni_relay_controller.sliding_surface import sigma_generalized
from omni_relay_controller.theorem1 import theorem_inputs
from omni_relay_controller.theorem1.conditions import condition10, condition8, condition9
from omni_relay_controller.theorem1.feedforward import feedforward_conditions


@dataclass(frozen=True)
class WheelForceBound:
    """The world-frame force a law's output reaches: (F1 N, F2 N, F3 N*m) per axis.

    amplitudes: the largest |f_x|, |f_y| of the world force f12 and |u3|; None when the
    output has no bound fixed by the configuration alone. attained: True when the
    amplitudes are reached (every sign pattern and heading), False when they are only an
    upper bound. basis: where they come from, or why there is none.
    """

    amplitudes: tuple | None
    attained: bool
    basis: str

    @property
    def bounded(self) -> bool:
        """Whether the configuration alone bounds the law's output."""
        return self.amplitudes is not None


@dataclass(frozen=True)
class SamplingBandTerms:
    """A relay part's amplitude sigma and the load D it must outweigh, both (N, N, N*m).

    Sampled at period T the relay overshoots the surface by step_i = mu_i (sigma_i + D_i)
    T / M_min (M_min = m - dm0 or I - dI0); basis names where D comes from.
    """

    amplitude: tuple
    load: tuple
    basis: str


def relay_force_bound(config: Config) -> WheelForceBound:
    """Return sigma of (7), every component +-sigma_i: reached at every sign pattern, heading."""
    return WheelForceBound(tuple(sigma_generalized(config.gains, config.coefficients.kappa)),
                           True, 'sigma of (7), every sign pattern and heading')


def feedforward_force_bound(config: Config) -> WheelForceBound:
    """Nominal inverse dynamics at the reference's derivative bounds plus the relay.

    F1 = m xi2 + h xi1 + (m_d psi1 + |c_F|) eta1 + sigma1 (F2 likewise),
    F3 = I psi2 + 2L^2h psi1 + sigma3: an upper bound, not attained in general.
    """
    p = theorem_inputs(config)
    b, s = p.bounds, config.law.feedforward_sigma
    coupling = p.m_d * b.psi1 + abs(p.c_F)
    return WheelForceBound(
        (p.m * b.xi2 + p.h * b.xi1 + coupling * b.eta1 + s[0],
         p.m * b.eta2 + p.h * b.eta1 + coupling * b.xi1 + s[1],
         p.inertia * b.psi2 + p.h_rotation * b.psi1 + s[2]), False,
        'nominal inverse dynamics at the reference bounds plus law.feedforward_sigma')


def not_bounded(reason: str) -> WheelForceBound:
    """Return the bound of a law whose output the configuration alone does not bound."""
    return WheelForceBound(None, False, reason)


def relay_band_terms(config: Config) -> SamplingBandTerms:
    """Relay (7): sigma in N, N, N*m and D = the reference loads c of (8)-(10).

    D1 = (m + dm0) xi2 + h xi1 + (m_d psi1 + c_F) eta1 (D2 likewise),
    D3 = (I + dI0) psi2 + 2L^2h psi1: the whole reference dynamics with its uncertainty.
    """
    p = theorem_inputs(config)
    return SamplingBandTerms(
        tuple(p.sigma_newton),
        tuple(c.reference_load for c in (condition8(p), condition9(p), condition10(p))),
        'reference loads c of (8)-(10)')


def feedforward_band_terms(config: Config) -> SamplingBandTerms:
    """Feed-forward relay: ``law.feedforward_sigma`` and D = (dm0 xi2, dm0 eta2, dI0 psi2).

    The nominal inverse dynamics cancel the rest: D is the residual loads of (8ff)-(10ff).
    """
    p = theorem_inputs(config)
    return SamplingBandTerms(
        tuple(config.law.feedforward_sigma),
        tuple(c.reference_load for c in feedforward_conditions(p)),
        'residual loads of (8ff)-(10ff)')


__all__ = ['feedforward_band_terms', 'feedforward_force_bound', 'not_bounded',
           'relay_band_terms', 'relay_force_bound', 'SamplingBandTerms', 'WheelForceBound']
