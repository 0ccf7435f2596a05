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

"""Theorem-1-style conditions for the feed-forward relay (``law.name: feedforward_relay``).

The law (:mod:`omni_relay_controller.laws.feedforward_relay`) adds to relay (7) the
nominal inverse dynamics of (2) along the reference, world frame:
m xi0'' + h xi0' + (m_d psi0' - c_F) eta0', m eta0'' + h eta0' - (m_d psi0' - c_F) xi0',
and I psi0'' + 2L^2 h psi0' in yaw. Subtracting the reference from (2) with M = m + dm,
J = I + dI gives, with x the errors (4),

    M x1'' + h x1' + (m_d psi' - c_F) x2' + m_d eta0' x3' = -dm xi0''  - sigma1 sign z1
    M x2'' + h x2' - (m_d psi' - c_F) x1' - m_d xi0' x3'  = -dm eta0'' - sigma2 sign z2
    J x3'' + 2L^2 h x3'                                  = -dI psi0'' - sigma3 sign z3

The left-hand sides are those the proof (14) starts from; only the reference term changes:
the relay alone faces M xi0'' + h xi0' + (m_d psi0' - c_F) eta0', bounded in (8) by
c = (m + dm0) xi2max + h xi1max + (m_d psi1max + c_F) eta1max; here it faces -dm xi0'',
bounded by dm0 xi2max. Every other step of the proof ((15)-(18)) is unchanged, so the
conditions are (8)-(10) with their reference loads replaced by the residual loads:

    (8ff)  (a0 + a1 delta2) delta1 + d delta2 + mu1^2 mu2 (dm0 xi2max  - sigma1) < 0
    (9ff)  (a0 + a1 delta2) delta1 + d delta2 + mu1^2 mu2 (dm0 eta2max - sigma2) < 0
    (10ff) bb delta2 + mu2^2 (dI0 psi2max - sigma3) < 0

with a0, a1, d, bb exactly those of :mod:`.conditions` (their docstrings give them), v > 1
and dm0 < m, dI0 < I as in Theorem 1, and the same region (12). sigma_min is the sigma at
which each LHS is 0: c_ff + ((a0 + a1 delta2) delta1 + d delta2) / (mu1^2 mu2) and
bb delta2 / mu2^2 + dI0 psi2max. sigma is ``law.feedforward_sigma`` in N, N, N*m.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from omni_msgs_config.params import Config
from omni_relay_controller.theorem1.conditions import (condition10, condition8, condition9,
                                                       RotationCondition, TranslationCondition)
from omni_relay_controller.theorem1.failure import ConditionFailure
from omni_relay_controller.theorem1.inputs import theorem_inputs, TheoremInputs
from omni_relay_controller.theorem1.report import section2_failures

#: Units of the LHS of (8ff), (9ff), (10ff) (sigma in N, N, N*m).
FEEDFORWARD_LHS_UNITS = ('N*s^3', 'N*s^3', 'N*m*s^2')


def feedforward_conditions(p: TheoremInputs) -> tuple:
    """(8ff), (9ff), (10ff): the coefficients of (8)-(10) with the residual loads.

    Residual loads: dm0 xi2max, dm0 eta2max (N) and dI0 psi2max (N*m); the growth of the
    load with dm0 (dI0) is then xi2max (psi2max) as in (8)-(10).
    """
    b = p.bounds
    c8, c9, c10 = condition8(p), condition9(p), condition10(p)
    return (dataclasses.replace(c8, reference_load=p.dm0 * b.xi2),
            dataclasses.replace(c9, reference_load=p.dm0 * b.eta2),
            dataclasses.replace(c10, reference_load=p.dI0 * b.psi2))


def _lhs(conds, sigma, p: TheoremInputs) -> tuple:
    c8, c9, c10 = conds
    return (c8.lhs(sigma[0], p.delta1, p.delta2), c9.lhs(sigma[1], p.delta1, p.delta2),
            c10.lhs(sigma[2], p.delta2))


def feedforward_sigma_min(config: Config) -> tuple:
    """Infimum of sigma1, sigma2, sigma3 (N, N, N*m) satisfying (8ff)-(10ff), clipped at 0."""
    p = theorem_inputs(config)
    c8, c9, c10 = feedforward_conditions(p)
    thresholds = (c8.sigma_threshold(p.delta1, p.delta2),
                  c9.sigma_threshold(p.delta1, p.delta2), c10.sigma_threshold(p.delta2))
    return tuple(max(x, 0.0) for x in thresholds)


@dataclass(frozen=True)
class FeedforwardReport:
    """Verdict of (8ff)-(10ff) for ``law.feedforward_sigma``; every force-like value in SI.

    sigma: (N, N, N*m); residual_load: dm0 xi2max, dm0 eta2max, dI0 psi2max; lhs: the
    three left-hand sides (N*s^3, N*s^3, N*m*s^2, must be < 0); sigma_min: the infimum
    of each sigma; relay_sigma_min: the same for relay (7) alone ((8)-(10), in N), for
    comparison; failures: readable reasons; failed: the same as :class:`ConditionFailure`.
    """

    inputs: TheoremInputs
    sigma: tuple
    residual_load: tuple
    lhs: tuple
    sigma_min: tuple
    relay_sigma_min: tuple
    v_gt_1: bool
    bounds_ok: bool
    conditions_hold: bool
    satisfied: bool
    failures: tuple
    failed: tuple = ()

    def lines(self) -> list:
        """Return the report as text, one string per row (check_gains prints them)."""
        units = ('N', 'N', 'N*m')
        out = ['Feed-forward relay: (8)-(10) with residual loads dm0 xi2max, dm0 eta2max, '
               'dI0 psi2max',
               f'  {"cond":<7}{"lhs":>11}  {"unit":<9}{"residual":>11}  '
               f'{"sigma needed":<24}{"relay (7) needs":<18}status']
        for i, name in enumerate(('(8ff)', '(9ff)', '(10ff)')):
            need = f'sigma{i + 1} > {self.sigma_min[i]:.4g} {units[i]}'
            relay = f'{self.relay_sigma_min[i]:.4g} {units[i]}'
            out.append(f'  {name:<7}{self.lhs[i]:>+11.4g}  {FEEDFORWARD_LHS_UNITS[i]:<9}'
                       f'{self.residual_load[i]:>11.4g}  {need:<24}{relay:<18}'
                       f'{"OK" if self.lhs[i] < 0.0 else "FAIL"}')
        out.append(f'  sigma = ({", ".join(f"{s:g} {u}" for s, u in zip(self.sigma, units))})'
                   f'; v > 1: {"OK" if self.v_gt_1 else "FAIL"}')
        out.append(f'  Verdict: {"PASS" if self.satisfied else "FAIL"}')
        out += [f'  - {reason}' for reason in self.failures]
        return out

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        return {'sigma': list(self.sigma), 'residual_load': list(self.residual_load),
                'lhs': list(self.lhs), 'lhs_unit': list(FEEDFORWARD_LHS_UNITS),
                'sigma_min': list(self.sigma_min),
                'relay_sigma_min': list(self.relay_sigma_min), 'v_gt_1': self.v_gt_1,
                'bounds_ok': self.bounds_ok, 'conditions_hold': self.conditions_hold,
                'satisfied': self.satisfied, 'failures': list(self.failures),
                'failed': [failure.as_dict() for failure in self.failed]}


def evaluate_feedforward(config: Config) -> FeedforwardReport:
    """Check (8ff)-(10ff), v > 1 and dm0 < m, dI0 < I for the config's feed-forward relay."""
    p = theorem_inputs(config)
    sigma = tuple(config.law.feedforward_sigma)
    conds = feedforward_conditions(p)
    lhs = _lhs(conds, sigma, p)
    sigma_min = feedforward_sigma_min(config)
    relay = (condition8(p), condition9(p), condition10(p))
    relay_min = tuple(max(x, 0.0) for x in (relay[0].sigma_threshold(p.delta1, p.delta2),
                                            relay[1].sigma_threshold(p.delta1, p.delta2),
                                            relay[2].sigma_threshold(p.delta2)))
    v_gt_1 = p.v > 1.0
    bounds_ok = p.dm0 < p.m and p.dI0 < p.inertia
    failed = []
    if not v_gt_1:
        failed.append(ConditionFailure('gains.v', p.v, '>', 1.0, '',
                                       f'v = {p.v:g} does not satisfy v > 1'))
    failed += section2_failures(p)
    units = ('N', 'N', 'N*m')
    for i, name in enumerate(('(8ff)', '(9ff)', '(10ff)')):
        if not lhs[i] < 0.0:
            failed.append(ConditionFailure(
                f'law.feedforward_sigma[{i}]', sigma[i], '>', sigma_min[i], units[i],
                f'{name} fails: law.feedforward_sigma[{i}] = {sigma[i]:g} must be '
                f'> {sigma_min[i]:.6g}'))
    hold = all(x < 0.0 for x in lhs)
    return FeedforwardReport(p, sigma, tuple(c.reference_load for c in conds), lhs, sigma_min,
                             relay_min, v_gt_1, bounds_ok, hold,
                             hold and v_gt_1 and bounds_ok,
                             tuple(failure.message for failure in failed), tuple(failed))


__all__ = ['evaluate_feedforward', 'FEEDFORWARD_LHS_UNITS', 'feedforward_conditions',
           'feedforward_sigma_min', 'FeedforwardReport', 'RotationCondition',
           'TranslationCondition']
