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

"""Test oracle: a literal transcription of conditions (8)-(10) of the paper.

Independent of :mod:`omni_relay_controller.theorem1.conditions`, which writes (8)-(10)
once as affine forms (using max(|a + b|, |a - b|) = |a| + b). Here every term is written
in the order printed in the paper (docs/paper/reading.md's reading: the +- term is the larger over
both signs, taken by an explicit max; ``a`` is L, so ``2a^2 h`` is h_rotation = 2L^2h;
``2n mu_F / R`` is c_F). Nothing is factored or simplified, so a slip in the production
algebra shows up as a disagreement with these functions.

Inputs are read from any object with the attributes of
:class:`omni_relay_controller.theorem1.TheoremInputs` (SI: N, N*m, m, rad, kg, kg*m^2).
"""


def _worst_over_signs(term):
    """Larger of |term(+1)| and |term(-1)|: the printed ``|... +- ...|``."""
    return max(abs(term(+1.0)), abs(term(-1.0)))


def lhs8(p, sigma1=None):
    """LHS of (8) in N*s^3, transcribed term by term (sigma1 in N; default p's)."""
    sigma1 = p.sigma_newton[0] if sigma1 is None else sigma1
    v, mu1, mu2, m, dm0, h, m_d = p.v, p.mu1, p.mu2, p.m, p.dm0, p.h, p.m_d
    b = p.bounds
    two_n_muF_over_R = p.c_F
    return ((v * mu2 * (m + dm0) - h * mu1 * mu2
             + v * _worst_over_signs(lambda s: v * mu2 * (m + s * dm0) - h * mu1 * mu2)
             + m_d * mu1 * ((1 + v) ** 2 * p.delta2 + mu2 * (1 + v) * b.psi1)
             + mu1 * mu2 * (1 + v) * two_n_muF_over_R) * p.delta1   # 2n mu1 mu2 (1+v) muF/R
            + mu1 ** 2 * m_d * (1 + v) * b.eta1 * p.delta2
            + mu1 ** 2 * mu2 * ((m + dm0) * b.xi2 + h * b.xi1
                                + (m_d * b.psi1 + two_n_muF_over_R) * b.eta1 - sigma1))


def lhs9(p, sigma2=None):
    """LHS of (9) in N*s^3, transcribed term by term (sigma2 in N; default p's)."""
    sigma2 = p.sigma_newton[1] if sigma2 is None else sigma2
    v, mu1, mu2, m, dm0, h, m_d = p.v, p.mu1, p.mu2, p.m, p.dm0, p.h, p.m_d
    b = p.bounds
    two_n_muF_over_R = p.c_F
    return ((v * mu2 * (m + dm0) - h * mu1 * mu2
             + v * _worst_over_signs(lambda s: v * mu2 * (m + s * dm0) - h * mu1 * mu2)
             + m_d * mu1 * ((1 + v) ** 2 * p.delta2 + mu2 * (1 + v) * b.psi1)
             + mu1 * mu2 * (1 + v) * two_n_muF_over_R) * p.delta1   # 2n mu1 mu2 (1+v) muF/R
            + mu1 ** 2 * m_d * (1 + v) * b.xi1 * p.delta2
            + mu1 ** 2 * mu2 * ((m + dm0) * b.eta2 + h * b.eta1
                                + (m_d * b.psi1 + two_n_muF_over_R) * b.xi1 - sigma2))


def lhs10(p, sigma3=None):
    """LHS of (10) in N*m*s^2, transcribed term by term (sigma3 in N*m; default p's)."""
    sigma3 = p.sigma_newton[2] if sigma3 is None else sigma3
    v, mu2, inertia, dI0 = p.v, p.mu2, p.inertia, p.dI0
    two_a2_h = p.h_rotation
    b = p.bounds
    return ((v * (inertia + dI0) - two_a2_h * mu2
             + v * _worst_over_signs(lambda s: v * (inertia + s * dI0) - two_a2_h * mu2))
            * p.delta2
            + mu2 ** 2 * ((inertia + dI0) * b.psi2 + two_a2_h * b.psi1 - sigma3))


def lhs(p):
    """(lhs8, lhs9, lhs10) in SI at p's sigma."""
    return lhs8(p), lhs9(p), lhs10(p)


def sigma_needed(p):
    """Sigma (N, N, N*m) at which each literal LHS is 0, unclipped.

    sigma_i enters its inequality only through -mu1^2 mu2 sigma_i ((8), (9)) or
    -mu2^2 sigma3 ((10)), as printed, so the LHS at sigma = 0 divided by that weight is
    the threshold.
    """
    k = p.mu1 ** 2 * p.mu2
    return lhs8(p, 0.0) / k, lhs9(p, 0.0) / k, lhs10(p, 0.0) / p.mu2 ** 2
