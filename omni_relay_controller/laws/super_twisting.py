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

**Discrete time.** At sample k the output uses w_k and then w_{k+1} = w_k - k2 dt
sign(z_k) (explicit Euler), with dt = 1 / ``law.control_rate`` (a configured rate, not a
clock or a stamp difference, so the output is a function of the sample sequence alone and
a replay is bit-identical; the offline simulator passes its own rate). A call with the
*same state object* as the previous call (the tracking controller re-answering a duplicate
odometry sample) recomputes that step from w_k instead of taking another one, so a
re-sent sample does not integrate twice. :meth:`SuperTwistingLaw.reset` sets w = 0; the
tracking controller calls it when it engages after zero commands (no reference, stale or
missing odometry, an error). The same code runs on floats (SCALAR) and numpy arrays
(ARRAY, one w per run of a batch) with the same operations, so both give the same bits.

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
from omni_relay_controller.laws.interface import sliding_variables, tracking_errors


class SuperTwistingLaw:
    """Super-twisting on (13) with an Euler-integrated w; see the module doc."""

    name = 'super_twisting'
    stateful = True

    def __init__(self, gains, k1, k2, control_rate: float):
        if not (math.isfinite(control_rate) and control_rate > 0.0):
            raise ValueError(f'control_rate must be finite and > 0 Hz, got {control_rate}')
        self.gains = gains
        self.k1 = (float(k1[0]), float(k1[0]), float(k1[1]))
        self.k2 = (float(k2[0]), float(k2[0]), float(k2[1]))
        self.dt = 1.0 / float(control_rate)
        self.k2_dt = tuple(k * self.dt for k in self.k2)
        self.reset()

    @classmethod
    def from_config(cls, config: Config, control_rate: float | None = None
                    ) -> 'SuperTwistingLaw':
        """Build the law from the config's gains and ``law.super_twisting_k1/k2``.

        ``control_rate`` (Hz) overrides ``law.control_rate`` (the simulator passes its own).
        """
        law = config.law
        return cls(config.gains, law.super_twisting_k1, law.super_twisting_k2,
                   law.control_rate if control_rate is None else control_rate)

    def reset(self):
        """Forget the integrator: w = 0 (a re-engage after zero commands)."""
        self.w = (0.0, 0.0, 0.0)
        self._w_before = self.w
        self._last_state = None

    def compute(self, state, reference: ReferenceSample, ops=SCALAR):
        """Output with w_k, then w_{k+1} = w_k - k2 dt sign z_k (see the module doc)."""
        if state is self._last_state:
            w = self._w_before      # the same sample again: redo its step
        else:
            w = self.w
            self._w_before, self._last_state = w, state
        ops = exact_ops(ops)
        errors, rates = tracking_errors(state, reference, ops)
        z = sliding_variables(errors, rates, self.gains)
        sqrt = ops.sqrt
        sign = ops.sign
        s = (sign(z[0]), sign(z[1]), sign(z[2]))
        (k1, k2, k3), (w1, w2, w3), (d1, d2, d3) = self.k1, w, self.k2_dt
        out = body_output(-k1 * sqrt(abs(z[0])) * s[0] + w1,
                          -k2 * sqrt(abs(z[1])) * s[1] + w2,
                          -k3 * sqrt(abs(z[2])) * s[2] + w3, state[2], errors, rates, z, ops)
        self.w = (w1 - d1 * s[0], w2 - d2 * s[1], w3 - d3 * s[2])
        return out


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
