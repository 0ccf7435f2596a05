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

"""Boundary-layer relay: law (7) with sign(z_i) replaced by sat(z_i / eps_i).

With the sliding variables (13) (z1 = v x1 + mu1 x1', z2 = v x2 + mu1 x2',
z3 = v x3 + mu2 x3') and the amplitudes sigma of the ``gains`` section (read per
``gains.sigma_unit``), in the world frame

    f_i = -sigma_i sat(z_i / eps_i),   sat(s) = max(-1, min(1, s)),   i = 1, 2, 3,

with eps1 = eps2 = eps_t (m) and eps3 = eps_r (rad); (f1, f2) is rotated into the body
frame as in (7) and u3 = f3.

Guarantee (continuous time, (8)-(10) holding for the gains' sigma): outside the layer
the law is the relay, so along (14) the bounds (17) hold whenever V1 > eps_t (every z
component reaching V1 = max(|x1|, |x2|, |z1|, |z2|) is then outside its layer) and V2 > eps_r:
V1 and V2 decrease, and {V1 <= eps_t, V2 <= eps_r} is reached in finite time and never
left. There |z_i| <= eps_i, and (13) read as the stable first-order filter
x_i' = -(v/mu) x_i + z_i/mu (DC gain 1/v, time constant mu/v) gives

    |x_i(t)| <= |x_i(t1)| exp(-(v/mu)(t - t1)) + eps_i / v   ->   limsup |x_i| <= eps_i / v.

Sampled at period T the layer must also be wide enough for the linear part sigma/eps to
stay stable: :func:`boundary_layer_band` reports both (docs/paper/laws.md).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import Config
from omni_msgs_config.references import ReferenceSample
from omni_relay_controller import theorem1
from omni_relay_controller.laws._frame import body_output, exact_ops
from omni_relay_controller.laws.bounds import (relay_force_bound, SamplingBandTerms,
                                               WheelForceBound)
from omni_relay_controller.laws.conditions import (ConditionFailure, ConditionReport,
                                                   THEOREM1_NEEDS)
from omni_relay_controller.laws.interface import (sigma_generalized, sliding_variables,
                                                  tracking_errors)


BOUNDARY_LAYER_CONDITION = ('boundary-layer band: Theorem 1 ((8)-(10), v > 1, dm0 < m, '
                            'dI0 < I) brings z into the layer, then |x_i| <= eps_i / v; '
                            'sampled at period T, eps > T sigma mu / (2 M_min)')
BOUNDARY_LAYER_REFERENCE = ('omni_relay_controller/laws/boundary_layer.py (module doc); '
                            'docs/paper/laws.md')


class BoundaryLayerLaw:
    """f_i = -sigma_i sat(z_i / eps_i) on the sliding variables (13); see the module doc."""

    name = 'boundary_layer'

    def __init__(self, gains, kappa: float, width):
        self.gains = gains
        self.sigma = sigma_generalized(gains, kappa)
        eps_t, eps_r = width
        self.eps = (float(eps_t), float(eps_t), float(eps_r))

    @classmethod
    def from_config(cls, config: Config) -> 'BoundaryLayerLaw':
        """Build the law from the config's gains and ``law.boundary_layer_width``."""
        return cls(config.gains, config.coefficients.kappa, config.law.boundary_layer_width)

    def compute(self, state, reference: ReferenceSample, period_s, ops=SCALAR):
        """World force -sigma sat(z/eps), rotated into the body frame at psi = state[2].

        Stateless: ``period_s`` (the ControlLaw interface) is not used.
        """
        ops = exact_ops(ops)
        errors, rates = tracking_errors(state, reference, ops)
        z = sliding_variables(errors, rates, self.gains)
        (s1, s2, s3), (e1, e2, e3), clip = self.sigma, self.eps, ops.clip
        return body_output(-s1 * clip(z[0] / e1, -1.0, 1.0), -s2 * clip(z[1] / e2, -1.0, 1.0),
                           -s3 * clip(z[2] / e3, -1.0, 1.0), state[2], errors, rates, z, ops)

    def condition(self, config: Config, control_rate_hz: float) -> ConditionReport:
        """Theorem 1 (z reaches the layer) and a layer wide enough for the sampled loop.

        (8)-(10) with v > 1, dm0 < m, dI0 < I for the gains' sigma bring z into the layer
        (then |x_i| <= eps_i / v, :func:`boundary_layer_band`), and at ``control_rate_hz``
        each width must exceed T sigma mu / (2 M_min) (the module doc).
        """
        theorem = theorem1.evaluate(config)
        band = boundary_layer_band(config, control_rate_hz)
        eps = config.law.boundary_layer_width
        failed = list(theorem.failed)
        for i, (name, unit, mass) in enumerate((('eps_t', 'm', 'm - dm0'),
                                                ('eps_r', 'rad', 'I - dI0'))):
            if not eps[i] > band.min_width[i]:
                failed.append(ConditionFailure(
                    f'law.boundary_layer_width[{i}]', eps[i], '>', band.min_width[i], unit,
                    f'{name} = {eps[i]:g} {unit} is not above the {band.min_width[i]:.4g} '
                    f'{unit} the layer needs at {control_rate_hz:g} Hz '
                    f'(T sigma mu / (2 ({mass})))'))
        return ConditionReport(
            self.name, BOUNDARY_LAYER_CONDITION, BOUNDARY_LAYER_REFERENCE,
            theorem.satisfied and band.width_ok, tuple(failed),
            THEOREM1_NEEDS + ('law.boundary_layer_width',), control_rate_hz,
            (('theorem1', theorem), ('boundary_layer', band)), 'boundary-layer band')

    def wheel_force_bound(self, config: Config) -> WheelForceBound:
        """|f_i| <= sigma_i, equal outside the layer: the relay's maximum (traction.py)."""
        return relay_force_bound(config)

    def sampling_band_terms(self, config: Config) -> SamplingBandTerms | None:
        """None: the first-order relay argument does not apply; see :func:`boundary_layer_band`."""
        return None


@dataclass(frozen=True)
class BoundaryLayerBand:
    """The band the boundary-layer law guarantees and the widths sampling needs.

    band: (|x1|, |x2|, |x3|) limits eps_i / v (m, m, rad); time_constant: (mu1/v, mu2/v)
    (s), the filter's decay; min_width: (eps_t, eps_r) below which the sampled loop
    inside the layer is unstable, T sigma_i mu_i / (2 M_min) with M_min = m - dm0 or
    I - dI0 (the velocity feedback sigma mu / eps of one period must stay below 2);
    width_ok: eps above min_width for both.
    """

    band: tuple
    time_constant: tuple
    min_width: tuple
    width_ok: bool


def boundary_layer_band(config: Config, control_rate: float) -> BoundaryLayerBand:
    """Band eps/v and the smallest stable width when run at ``control_rate`` (Hz).

    The rate is the runner's, passed by the caller: the controller node's
    ``control_rate`` online, ``simulation.control_rate`` offline (a law has no rate).

    The stability limit is the one of the linear loop inside the layer,
    M x'' = -(sigma/eps)(v x + mu x') sampled with zero-order hold: its velocity gain per
    period, T sigma mu / (eps M), must stay below 2 (explicit Euler bound; the position
    term and the damping h are neglected, as v/mu and h/M are far below 1/T).
    """
    gains, coeff, unc = config.gains, config.coefficients, config.uncertainty
    eps_t, eps_r = config.law.boundary_layer_width
    v, mu1, mu2 = gains.v, gains.mu_translation, gains.mu_rotation
    sigma = sigma_generalized(gains, coeff.kappa)
    if not (math.isfinite(control_rate) and control_rate > 0.0):
        raise ValueError(f'control_rate must be finite and > 0 Hz, got {control_rate}')
    period = 1.0 / control_rate
    min_width = (period * max(sigma[0], sigma[1]) * mu1
                 / (2.0 * (coeff.mass - unc.delta_mass_bound)),
                 period * sigma[2] * mu2 / (2.0 * (coeff.inertia - unc.delta_inertia_bound)))
    return BoundaryLayerBand(band=(eps_t / v, eps_t / v, eps_r / v),
                             time_constant=(mu1 / v, mu2 / v), min_width=min_width,
                             width_ok=eps_t > min_width[0] and eps_r > min_width[1])
