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

"""The verdict of Theorem 1 for one configuration: hypotheses, (8)-(10), sigma needed.

Units. The LHS of (8), (9) are forces times mu1^2 mu2 (N*s^3) and the LHS of (10) a
torque times mu2^2 (N*m*s^2). A report gives them "in the units of the config's sigma":
for ``sigma_unit: newton`` as they are; for ``sigma_unit: volt`` every LHS computed in SI
is divided by kappa = n k2 / (R Ra) (V*s^3, V*s^2). The division is by a positive
number, so the sign, and hence the verdict, does not depend on the unit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from omni_msgs_config.params import Config
from omni_relay_controller.theorem1.conditions import lhs_si
from omni_relay_controller.theorem1.failure import ConditionFailure
from omni_relay_controller.theorem1.inputs import (LHS_UNITS, SIGMA_UNITS, theorem_inputs,
                                                   TheoremInputs)
from omni_relay_controller.theorem1.inverse import sigma_min_newton


@dataclass(frozen=True)
class TheoremReport:
    """Verdict of Theorem 1 for one configuration.

    lhs8, lhs9, lhs10 and margin8/9/10 (= -lhs, > 0 means satisfied) are in the units
    of the config's sigma (``lhs_unit``; SI values in ``lhs_newton``). ``sigma_min`` is
    the infimum of each sigma over the values that satisfy its condition (the sigma
    must be strictly above it; clipped at 0 since sigma > 0), in ``sigma_unit`` and in
    ``sigma_min_newton`` (N, N, N*m). ``satisfied`` is v > 1, dm0 < m, dI0 < I and
    lhs < 0 for all three; ``failures`` lists one readable reason per broken condition,
    ``failed`` the same as :class:`ConditionFailure` values (quantity, value, bound, unit).
    """

    inputs: TheoremInputs
    lhs8: float
    lhs9: float
    lhs10: float
    margin8: float
    margin9: float
    margin10: float
    lhs_unit: tuple
    lhs_newton: tuple
    v_gt_1: bool
    mass_bound_ok: bool
    inertia_bound_ok: bool
    conditions_hold: bool
    satisfied: bool
    sigma_min: tuple
    sigma_min_newton: tuple
    sigma_unit: str
    failures: tuple
    failed: tuple = ()

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        data['inputs'] = self.inputs.as_dict()
        for key in ('lhs_unit', 'lhs_newton', 'sigma_min', 'sigma_min_newton', 'failures'):
            data[key] = list(data[key])
        data['failed'] = [failure.as_dict() for failure in self.failed]
        return data


def _fmt(value: float) -> str:
    """Four significant figures, as in the failure reasons."""
    return f'{value:.4g}'


def evaluate(config: Config) -> TheoremReport:
    """Evaluate the hypotheses of Theorem 1 and the conditions (8)-(10) for ``config``.

    The LHS of (8)-(10) and the sigma they need both come from the coefficients of
    :mod:`.conditions`; v > 1 is Theorem 1's hypothesis, dm0 < m and dI0 < I Section 2's.
    """
    p = theorem_inputs(config)
    si = lhs_si(p)
    lhs = tuple(p.from_si(x) for x in si)
    need_newton = sigma_min_newton(p)
    need = tuple(p.from_si(x) for x in need_newton)
    units = SIGMA_UNITS[p.sigma_unit]
    lhs_unit = LHS_UNITS[p.sigma_unit]
    failed = []
    if not p.v > 1.0:
        failed.append(ConditionFailure(
            'gains.v', p.v, '>', 1.0, '',
            f'v = {p.v:g} does not satisfy v > 1 (Theorem 1\'s hypothesis): '
            f'(8)-(10) alone do not prove convergence'))
    failed += section2_failures(p)
    mass_ok = p.dm0 < p.m
    inertia_ok = p.dI0 < p.inertia
    for i, (number, value) in enumerate(zip((8, 9, 10), lhs)):
        if value < 0.0:
            continue
        failed.append(ConditionFailure(
            f'gains.sigma[{i}]', p.sigma[i], '>', need[i], units[i],
            f'({number}) fails: lhs{number} = {value:+.3g} {lhs_unit[i]} >= 0: '
            f'sigma{i + 1} = {p.sigma[i]:g} {units[i]} is not above the '
            f'{_fmt(need[i])} {units[i]} it needs'))
    conditions = all(value < 0.0 for value in lhs)
    return TheoremReport(
        inputs=p, lhs8=lhs[0], lhs9=lhs[1], lhs10=lhs[2],
        margin8=-lhs[0], margin9=-lhs[1], margin10=-lhs[2], lhs_unit=lhs_unit,
        lhs_newton=si, v_gt_1=p.v > 1.0, mass_bound_ok=mass_ok,
        inertia_bound_ok=inertia_ok, conditions_hold=conditions,
        satisfied=conditions and p.v > 1.0 and mass_ok and inertia_ok,
        sigma_min=need, sigma_min_newton=need_newton, sigma_unit=p.sigma_unit,
        failures=tuple(failure.message for failure in failed), failed=tuple(failed))


def section2_failures(p: TheoremInputs) -> list:
    """Section 2's dm0 < m and dI0 < I, each that fails as a :class:`ConditionFailure`."""
    failed = []
    if not p.dm0 < p.m:
        failed.append(ConditionFailure(
            'uncertainty.delta_mass_bound', p.dm0, '<', p.m, 'kg',
            f'dm0 = {p.dm0:g} kg is not below m = {p.m:g} kg (Section 2)'))
    if not p.dI0 < p.inertia:
        failed.append(ConditionFailure(
            'uncertainty.delta_inertia_bound', p.dI0, '<', p.inertia, 'kg*m^2',
            f'dI0 = {p.dI0:g} kg*m^2 is not below I = {p.inertia:g} kg*m^2 (Section 2)'))
    return failed
