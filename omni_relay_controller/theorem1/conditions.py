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

"""Conditions (8)-(10) of Theorem 1: the one implementation of their left-hand sides.

Reading (docs/paper/reading.md, "Theorem 1"), checked against the proof (14)-(17): (8)-(10) are the
bounds on V1', V2' evaluated at V1 = delta1, V2 = delta2 and multiplied through by
mu1 mu2 (m + dm) (for V1) and mu2 (I + dI) (for V2); each left-hand side (LHS) must be
strictly negative. ``a`` is L, ``2n mu_F / R`` is c_F and ``2a^2 h`` is the yaw damping
h_rotation = 2L^2 h.

The +- terms ``v|v mu2 (m +- dm0) - h mu1 mu2|`` and ``v|v (I +- dI0) - 2a^2 h mu2|`` are
the larger over both signs. For real a and b >= 0, max(|a + b|, |a - b|) = |a| + b, so
they equal v|v mu2 m - h mu1 mu2| + v^2 mu2 dm0 and v|v I - 2L^2 h mu2| + v^2 dI0. With
that identity (8) and (9) are exactly

    lhs = (a0 + a1 delta2) delta1 + d delta2 + mu1^2 mu2 (c - sigma)          [N*s^3]

and (10) is exactly

    lhs = bb delta2 + mu2^2 (c3 - sigma3)                                     [N*m*s^2]

with the coefficients of :func:`condition8`, :func:`condition9` and :func:`condition10`.
The verdict, the sigma each condition needs and every inverse problem are read off
these coefficients; there is no second coding of (8)-(10) in the package. (The tests
check it against a literal transcription of the printed inequalities.)
"""

from __future__ import annotations

from dataclasses import dataclass

from omni_relay_controller.theorem1.inputs import TheoremInputs


@dataclass(frozen=True)
class TranslationCondition:
    """(8) or (9) as lhs = (a0 + a1 delta2) delta1 + d delta2 + k (c - sigma), SI.

    number: 8 (xi axis, sigma1) or 9 (eta axis, sigma2).
    delta1_coeff = a0 (N*s^3/m), at the configured dm0:
        v mu2 (m + dm0) - h mu1 mu2 + v (|v mu2 m - h mu1 mu2| + v mu2 dm0)
        + m_d mu1 mu2 (1 + v) psi1 + c_F mu1 mu2 (1 + v).
    delta1_delta2_coeff = a1 = m_d mu1 (1 + v)^2 (N*s^3/(m*rad)).
    delta2_coeff = d = mu1^2 m_d (1 + v) other1 (N*s^3/rad), other1 the first-derivative
        bound of the other axis (eta1 in (8), xi1 in (9)).
    sigma_weight = k = mu1^2 mu2 (s^3).
    reference_load = c (N), the force the relay must outweigh along the reference:
        (m + dm0) own2 + h own1 + (m_d psi1 + c_F) other1.
    dm0_rate_of_delta1_coeff = v mu2 (1 + v) (s = N*s^3/(m*kg)) and dm0_rate_of_load = own2
        (N/kg = m/s^2): how a0 and c grow with dm0 (both terms of (8) that hold dm0).
    """

    number: int
    delta1_coeff: float
    delta1_delta2_coeff: float
    delta2_coeff: float
    sigma_weight: float
    reference_load: float
    dm0_rate_of_delta1_coeff: float
    dm0_rate_of_load: float

    def lhs(self, sigma_n: float, delta1: float, delta2: float) -> float:
        """LHS of (8)/(9) in N*s^3 for sigma (N), delta1 (m), delta2 (rad); must be < 0."""
        return ((self.delta1_coeff + self.delta1_delta2_coeff * delta2) * delta1
                + self.delta2_coeff * delta2
                + self.sigma_weight * (self.reference_load - sigma_n))

    def sigma_threshold(self, delta1: float, delta2: float) -> float:
        """Sigma (N) at which the LHS of (8)/(9) is 0: the condition needs sigma above it.

        sigma > c + ((a0 + a1 delta2) delta1 + d delta2) / (mu1^2 mu2); may be <= 0.
        """
        return (self.reference_load
                + ((self.delta1_coeff + self.delta1_delta2_coeff * delta2) * delta1
                   + self.delta2_coeff * delta2) / self.sigma_weight)

    def dm0_slope(self, delta1: float) -> float:
        """Slope of the LHS in dm0 (N*s^3/kg): v mu2 (1 + v) delta1 + mu1^2 mu2 own2, >= 0."""
        return (self.dm0_rate_of_delta1_coeff * delta1
                + self.sigma_weight * self.dm0_rate_of_load)


@dataclass(frozen=True)
class RotationCondition:
    """(10) as lhs = bb delta2 + mu2^2 (c3 - sigma3), SI.

    delta2_coeff = bb (N*m*s^2/rad), at the configured dI0:
        v (I + dI0) - 2L^2 h mu2 + v (|v I - 2L^2 h mu2| + v dI0).
    sigma_weight = mu2^2 (s^2).
    reference_load = c3 = (I + dI0) psi2 + 2L^2 h psi1 (N*m), the torque the relay must
        outweigh along the reference.
    dI0_rate_of_delta2_coeff = v (1 + v) (1/rad = N*m*s^2/(rad*kg*m^2)) and
        dI0_rate_of_load = psi2 (rad/s^2 = N*m/(kg*m^2)): how bb and c3 grow with dI0.
    """

    delta2_coeff: float
    sigma_weight: float
    reference_load: float
    dI0_rate_of_delta2_coeff: float
    dI0_rate_of_load: float

    number = 10

    def lhs(self, sigma3_nm: float, delta2: float) -> float:
        """LHS of (10) in N*m*s^2 for sigma3 (N*m) and delta2 (rad); must be < 0."""
        return (self.delta2_coeff * delta2
                + self.sigma_weight * (self.reference_load - sigma3_nm))

    def sigma_threshold(self, delta2: float) -> float:
        """Sigma3 (N*m) at which the LHS of (10) is 0: sigma3 > bb delta2 / mu2^2 + c3."""
        return self.delta2_coeff * delta2 / self.sigma_weight + self.reference_load

    def dI0_slope(self, delta2: float) -> float:
        """Slope of the LHS in dI0 (N*m*s^2/(kg*m^2)): v (1 + v) delta2 + mu2^2 psi2, >= 0."""
        return (self.dI0_rate_of_delta2_coeff * delta2
                + self.sigma_weight * self.dI0_rate_of_load)


def _translation(p: TheoremInputs, number: int, own1: float, own2: float,
                 other1: float) -> TranslationCondition:
    """Coefficients of (8) (own = xi, other = eta) or (9) (own = eta, other = xi)."""
    v, mu1, mu2 = p.v, p.mu1, p.mu2
    psi1 = p.bounds.psi1
    dm0_rate = v * mu2 * (1 + v)     # v mu2 dm0 from v mu2 (m + dm0), v^2 mu2 dm0 from +-
    a0 = (v * mu2 * p.m - p.h * mu1 * mu2 + v * abs(v * mu2 * p.m - p.h * mu1 * mu2)
          + p.m_d * mu1 * mu2 * (1 + v) * psi1 + p.c_F * mu1 * mu2 * (1 + v)
          + dm0_rate * p.dm0)
    return TranslationCondition(
        number=number, delta1_coeff=a0, delta1_delta2_coeff=p.m_d * mu1 * (1 + v) ** 2,
        delta2_coeff=mu1 ** 2 * p.m_d * (1 + v) * other1, sigma_weight=mu1 ** 2 * mu2,
        reference_load=(p.m + p.dm0) * own2 + p.h * own1 + (p.m_d * psi1 + p.c_F) * other1,
        dm0_rate_of_delta1_coeff=dm0_rate, dm0_rate_of_load=own2)


def condition8(p: TheoremInputs) -> TranslationCondition:
    """Coefficients of (8) (xi axis, sigma1)."""
    b = p.bounds
    return _translation(p, 8, b.xi1, b.xi2, b.eta1)


def condition9(p: TheoremInputs) -> TranslationCondition:
    """Coefficients of (9): (8) with xi <-> eta (eta axis, sigma2)."""
    b = p.bounds
    return _translation(p, 9, b.eta1, b.eta2, b.xi1)


def condition10(p: TheoremInputs) -> RotationCondition:
    """Coefficients of (10) (yaw, sigma3); 2a^2 h is h_rotation = 2L^2 h."""
    v, mu2, b = p.v, p.mu2, p.bounds
    dI0_rate = v * (1 + v)           # v dI0 from v (I + dI0), v^2 dI0 from the +- term
    bb = (v * p.inertia - p.h_rotation * mu2 + v * abs(v * p.inertia - p.h_rotation * mu2)
          + dI0_rate * p.dI0)
    return RotationCondition(
        delta2_coeff=bb, sigma_weight=mu2 ** 2,
        reference_load=(p.inertia + p.dI0) * b.psi2 + p.h_rotation * b.psi1,
        dI0_rate_of_delta2_coeff=dI0_rate, dI0_rate_of_load=b.psi2)


def translation_conditions(p: TheoremInputs) -> tuple:
    """(condition8(p), condition9(p)): (8) and (9) in axis order (sigma1, sigma2)."""
    return condition8(p), condition9(p)


def lhs8_si(p: TheoremInputs) -> float:
    """Left-hand side of (8) in N*s^3 at the configured sigma1, delta1, delta2 (must be < 0)."""
    return condition8(p).lhs(p.sigma_newton[0], p.delta1, p.delta2)


def lhs9_si(p: TheoremInputs) -> float:
    """Left-hand side of (9) in N*s^3 at the configured sigma2, delta1, delta2 (must be < 0)."""
    return condition9(p).lhs(p.sigma_newton[1], p.delta1, p.delta2)


def lhs10_si(p: TheoremInputs) -> float:
    """Left-hand side of (10) in N*m*s^2 at the configured sigma3, delta2 (must be < 0)."""
    return condition10(p).lhs(p.sigma_newton[2], p.delta2)


def lhs_si(p: TheoremInputs) -> tuple:
    """(lhs8, lhs9, lhs10) in SI units (N*s^3, N*s^3, N*m*s^2)."""
    return lhs8_si(p), lhs9_si(p), lhs10_si(p)


def sigma_required_si(p: TheoremInputs) -> tuple:
    """Thresholds (N, N, N*m) that sigma1..3 must exceed for (8)-(10) to hold.

    Each LHS is linear in its sigma with coefficient -mu1^2 mu2 ((8), (9)) or -mu2^2
    ((10)); the threshold is the sigma at which the LHS is 0 (see the ``sigma_threshold``
    methods). The value may be <= 0, in which case every sigma > 0 satisfies the condition.
    """
    return (condition8(p).sigma_threshold(p.delta1, p.delta2),
            condition9(p).sigma_threshold(p.delta1, p.delta2),
            condition10(p).sigma_threshold(p.delta2))
