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

"""Super-twisting law on the sliding variables (13), with a published gain condition.

Per axis, in the world frame (k1, k2 of translation for z1, z2, of rotation for z3):

    f_i = -k1_i |z_i|^(1/2) sign(z_i) + w_i,      w_i' = -k2_i sign(z_i),

(f1, f2) rotated into the body frame as in (7) and u3 = f3.

**Discrete time.** The law has no rate of its own: whoever runs it passes ``period_s``,
the time since the sample it used last (the ControlLaw interface; the controller takes it
from the samples' stamps, the offline loops from ``simulation.control_rate``). At sample k,
with z_{k-1} the sliding variable of the previous sample,

    w_k = w_{k-1} - k2 sign(z_{k-1}) period_s        (explicit Euler over the actual period)

and the output uses w_k. After :meth:`SuperTwistingLaw.reset` (w = 0, no previous
sample) the first sample integrates nothing, and a sample answered again (the tracking
controller re-answering a duplicate odometry sample, period_s = 0) gives the same output
without integrating twice. The output is a function of the samples and their periods
alone, so a replay of the same stamps is bit-identical; with period_s = 1/rate it is the
earlier fixed-step integrator w_{k+1} = w_k - k2 dt sign z_k bit for bit. The tracking
controller resets the law on a real disengage only (zero commands, a gap past the grace, a
new reference, a re-activation; ``tracking``, "Law state and period"). The same code
runs on floats (SCALAR) and numpy arrays (ARRAY, one w per run of a batch; period_s a
float or one per run) with the same operations, so both give the same bits.

**Gain condition** (:func:`check_super_twisting`). Along model (2) with the law above,
z_i' = b_i (f_i + Delta_i), b_i = mu/M (mu1/(m + dm) or mu2/(I + dI), constant but
unknown), Delta_i the rest of (2) (reference load, damping, coupling) plus (M v/mu) x_i'.
With zeta_i = b_i (w_i + Delta_i):

    z_i' = -b_i k1_i |z_i|^(1/2) sign z_i + zeta_i,   zeta_i' = -b_i k2_i sign z_i + b_i Delta_i',

the perturbed super-twisting algorithm of J. A. Moreno and M. Osorio, "Strict Lyapunov
functions for the super-twisting algorithm", IEEE Trans. Automatic Control 57(4),
1035-1040, 2012: with |rho1| <= delta1 |z|^(1/2) and |rho2| <= delta2, the origin is
reached in finite time if

    K1 > 2 delta1,
    K2 > K1 (5 delta1 K1 + 6 delta2 + 4 (delta1 + delta2 / K1)^2) / (2 (K1 - 2 delta1)).

Here rho1 = 0 (delta1 = 0), K = b k and delta2 = b L with L >= |Delta_i'|, so the
condition is k2 > 3 L + 2 L^2 / (b_min k1^2), b_min = mu1/(m + dm0) or mu2/(I + dI0).
L is bounded by :func:`perturbation_rate_bounds` along the reference on the sliding
surface z = 0 inside region (12) (|x| <= delta, x' = -(v/mu) x): a *local* condition; the
reaching phase is not covered.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference, ReferenceSample
from omni_relay_controller.laws._frame import body_output, exact_ops
from omni_relay_controller.laws.bounds import not_bounded, SamplingBandTerms, WheelForceBound
from omni_relay_controller.laws.conditions import (ConditionFailure, ConditionReport,
                                                   THEOREM1_NEEDS)
from omni_relay_controller.laws.interface import sliding_variables, tracking_errors


SUPER_TWISTING_CONDITION = ('Moreno-Osorio k2 bound per axis: k2 > 3 L + 2 L^2 / (b_min k1^2), '
                            'L >= |Delta_i\'| on z = 0 in region (12) (local)')
SUPER_TWISTING_REFERENCE = ('J. A. Moreno and M. Osorio, IEEE Trans. Automatic Control '
                            '57(4), 1035-1040, 2012; laws/super_twisting.py')
#: (12), the reference bounds, the model and b_min = mu/(m + dm0) read gains and theorem.
SUPER_TWISTING_NEEDS = THEOREM1_NEEDS + ('law.super_twisting_k1', 'law.super_twisting_k2')


class SuperTwistingLaw:
    """Super-twisting on (13) with w integrated over the given periods; see the module doc."""

    name = 'super_twisting'
    stateful = True

    def __init__(self, gains, k1, k2):
        self.gains = gains
        self.k1 = (float(k1[0]), float(k1[0]), float(k1[1]))
        self.k2 = (float(k2[0]), float(k2[0]), float(k2[1]))
        self.reset()

    @classmethod
    def from_config(cls, config: Config) -> 'SuperTwistingLaw':
        """Build the law from the config's gains and ``law.super_twisting_k1/k2``."""
        law = config.law
        return cls(config.gains, law.super_twisting_k1, law.super_twisting_k2)

    def reset(self):
        """Forget the integrator: w = 0 and no previous sample (a re-engage after zeros)."""
        self.w = (0.0, 0.0, 0.0)
        # sign(z_{k-1}); zero without a previous sample, so the first step adds nothing.
        self._sign_before = (0.0, 0.0, 0.0)

    def compute(self, state, reference: ReferenceSample, period_s, ops=SCALAR):
        """w_k = w_{k-1} - k2 sign(z_{k-1}) period_s, then the output with w_k (module doc)."""
        ops = exact_ops(ops)
        errors, rates = tracking_errors(state, reference, ops)
        z = sliding_variables(errors, rates, self.gains)
        sqrt = ops.sqrt
        sign = ops.sign
        (g1, g2, g3), (w1, w2, w3), (p1, p2, p3) = self.k2, self.w, self._sign_before
        w1 = w1 - g1 * period_s * p1
        w2 = w2 - g2 * period_s * p2
        w3 = w3 - g3 * period_s * p3
        s = (sign(z[0]), sign(z[1]), sign(z[2]))
        k1, k2, k3 = self.k1
        out = body_output(-k1 * sqrt(abs(z[0])) * s[0] + w1,
                          -k2 * sqrt(abs(z[1])) * s[1] + w2,
                          -k3 * sqrt(abs(z[2])) * s[2] + w3, state[2], errors, rates, z, ops)
        self.w, self._sign_before = (w1, w2, w3), s
        return out

    def condition(self, config: Config, control_rate_hz: float) -> ConditionReport:
        """Moreno and Osorio's k2 bound per axis, :func:`check_super_twisting`.

        Continuous time and local (on z = 0 in region (12)): ``control_rate_hz`` is not used.
        """
        report = check_super_twisting(config)
        failed = []
        for i, (axis, unit) in enumerate((('z1', 'N/s'), ('z2', 'N/s'), ('z3', 'N*m/s'))):
            if not report.k2[i] > report.k2_min[i]:
                failed.append(ConditionFailure(
                    f'law.super_twisting_k2[{i // 2}]', report.k2[i], '>',
                    report.k2_min[i], unit,
                    f'{axis}: k2 = {report.k2[i]:g} {unit} is not above k2_min = 3 L + '
                    f'2 L^2 / (b_min k1^2) = {report.k2_min[i]:.4g} {unit} '
                    f'(L = {report.rate_bound[i]:.4g} {unit}, k1 = {report.k1[i]:g})'))
        return ConditionReport(
            self.name, SUPER_TWISTING_CONDITION, SUPER_TWISTING_REFERENCE, report.satisfied,
            tuple(failed), SUPER_TWISTING_NEEDS, None, (('super_twisting', report),),
            'Moreno-Osorio k2 bound')

    def wheel_force_bound(self, config: Config) -> WheelForceBound:
        """None fixed by the configuration: its integral term w is not limited."""
        return not_bounded('its integral term w is not limited')

    def sampling_band_terms(self, config: Config) -> SamplingBandTerms | None:
        """None: not a relay, the first-order relay argument does not apply."""
        return None


def moreno_osorio_k2_min(k1: float, delta1: float, delta2: float) -> float:
    """Infimum of K2 in Moreno and Osorio (2012) for K1 = ``k1``; inf if K1 <= 2 delta1.

    K2 > K1 (5 delta1 K1 + 6 delta2 + 4 (delta1 + delta2/K1)^2) / (2 (K1 - 2 delta1)).
    """
    if not k1 > 2.0 * delta1:
        return math.inf
    return (k1 * (5.0 * delta1 * k1 + 6.0 * delta2 + 4.0 * (delta1 + delta2 / k1) ** 2)
            / (2.0 * (k1 - 2.0 * delta1)))


def _jerk_bounds(config: Config) -> tuple:
    """Bounds on |xi0'''|, |eta0'''|, |psi0'''| of the configured reference (exact)."""
    spec = config.reference
    r, w = spec.radius, abs(spec.omega)
    if spec.type == 'circle':
        return r * w ** 3, r * w ** 3, 0.0
    if spec.type == 'figure_eight':
        return r * w ** 3, 4.0 * r * w ** 3, 0.0
    return 0.0, 0.0, 0.0


def perturbation_rate_bounds(config: Config) -> tuple:
    """Bounds L (N/s, N/s, N*m/s) on |Delta_i'| along the reference on z = 0 in region (12).

    With q1 = v/mu1, q2 = v/mu2, |x1|, |x2| <= delta1, |x3| <= delta2 on the sliding
    surface (|x'| <= q delta, |x''| <= q^2 delta), and the reference bounds (first, second
    and third derivatives; own = the axis, other = the other translation axis):

        L_own = (m + dm0) own3 + h own2 + m_d psi2 other1 + (m_d psi1 + c_F) other2
                + (|m q1 - h| + dm0 q1) q1^2 delta1 + m_d (psi2 + q2^2 delta2) q1 delta1
                + (m_d (psi1 + q2 delta2) + c_F) q1^2 delta1
                + m_d (other2 q2 + other1 q2^2) delta2
        L_3   = (I + dI0) psi3 + 2L^2 h psi2 + (|I q2 - 2L^2 h| + dI0 q2) q2^2 delta2

    each term the bound of one term of Delta' (the derivative of (2)'s remainder).
    """
    c, g, unc = config.coefficients, config.gains, config.uncertainty
    b = make_reference(config.reference).bounds()
    j = _jerk_bounds(config)
    q1, q2 = g.v / g.mu_translation, g.v / g.mu_rotation
    d1, d2 = config.theorem.delta_translation, config.theorem.delta_rotation
    dm0, dI0 = unc.delta_mass_bound, unc.delta_inertia_bound
    error_part = ((abs(c.mass * q1 - c.h) + dm0 * q1) * q1 ** 2 * d1
                  + c.m_d * (b.psi2 + q2 ** 2 * d2) * q1 * d1
                  + (c.m_d * (b.psi1 + q2 * d2) + c.c_F) * q1 ** 2 * d1)

    def translation(own2, own3, other1, other2):
        return ((c.mass + dm0) * own3 + c.h * own2 + c.m_d * b.psi2 * other1
                + (c.m_d * b.psi1 + c.c_F) * other2 + error_part
                + c.m_d * (other2 * q2 + other1 * q2 ** 2) * d2)

    rotation = ((c.inertia + dI0) * j[2] + c.h_rotation * b.psi2
                + (abs(c.inertia * q2 - c.h_rotation) + dI0 * q2) * q2 ** 2 * d2)
    return (translation(b.xi2, j[0], b.eta1, b.eta2), translation(b.eta2, j[1], b.xi1, b.xi2),
            rotation)


@dataclass(frozen=True)
class SuperTwistingReport:
    """The gain condition per axis (z1, z2, z3).

    rate_bound: L (N/s, N/s, N*m/s); b_min: mu/(m + dm0), mu/(m + dm0), mu2/(I + dI0);
    k1, k2: the configured gains; k2_min: 3 L + 2 L^2 / (b_min k1^2); satisfied: k2 > k2_min
    on every axis (and v > 0, k1 > 0 by validation).
    """

    rate_bound: tuple
    b_min: tuple
    k1: tuple
    k2: tuple
    k2_min: tuple
    satisfied: bool

    def lines(self) -> list:
        """Return the report as text, one string per row (for check_gains)."""
        units = ('N/s', 'N/s', 'N*m/s')
        out = ['Super-twisting gain condition (Moreno & Osorio 2012, local: on z = 0 in '
               'region (12))']
        for i, axis in enumerate(('z1', 'z2', 'z3')):
            ok = 'OK' if self.k2[i] > self.k2_min[i] else 'FAIL'
            out.append(f'  {axis}: L = {self.rate_bound[i]:.4g} {units[i]}, k1 = {self.k1[i]:g},'
                       f' k2 = {self.k2[i]:g} > k2_min = {self.k2_min[i]:.4g} {units[i]}  {ok}')
        out.append(f'  Verdict: {"PASS" if self.satisfied else "FAIL"}')
        return out


def check_super_twisting(config: Config) -> SuperTwistingReport:
    """Moreno and Osorio's condition for the configured super-twisting gains (module doc)."""
    c, g, unc, law = config.coefficients, config.gains, config.uncertainty, config.law
    rate = perturbation_rate_bounds(config)
    b_t = g.mu_translation / (c.mass + unc.delta_mass_bound)
    b_min = (b_t, b_t, g.mu_rotation / (c.inertia + unc.delta_inertia_bound))
    k1 = (law.super_twisting_k1[0],) * 2 + (law.super_twisting_k1[1],)
    k2 = (law.super_twisting_k2[0],) * 2 + (law.super_twisting_k2[1],)
    # In the K = b k variables: K2 > K2_min(K1 = b k1, delta1 = 0, delta2 = b L), then / b.
    k2_min = tuple(moreno_osorio_k2_min(b * a, 0.0, b * ell) / b
                   for b, a, ell in zip(b_min, k1, rate))
    return SuperTwistingReport(rate, b_min, k1, k2, k2_min,
                               all(x > y for x, y in zip(k2, k2_min)))
