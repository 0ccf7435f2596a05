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

"""The numbers Theorem 1 uses, collected from a config, and the units of the report.

Every quantity is kept in SI (sigma also in the config's unit): the gains v, mu1, mu2
of (13), the relay amplitudes sigma of (7), the region sizes delta1, delta2 of (12),
the coefficients of model (2), the uncertainty bounds dm0, dI0 of Section 2 and the
bounds on the reference's derivatives stated after (3).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from omni_msgs_config.params import Config
from omni_msgs_config.references import DerivativeBounds, make_reference
from omni_relay_controller.sliding_surface import sigma_generalized

#: Units of sigma1, sigma2, sigma3 and of the LHS of (8), (9), (10) for each sigma_unit.
SIGMA_UNITS = {'newton': ('N', 'N', 'N*m'), 'volt': ('V', 'V', 'V')}
LHS_UNITS = {'newton': ('N*s^3', 'N*s^3', 'N*m*s^2'), 'volt': ('V*s^3', 'V*s^3', 'V*s^2')}


@dataclass(frozen=True)
class TheoremInputs:
    """Every number (8)-(10) use, in SI; ``sigma`` is also kept in the config's unit.

    v, mu1 (s), mu2 (s): gains of (13); sigma_newton: (N, N, N*m); delta1 (m), delta2
    (rad): region (12); m, m_d (kg), inertia I (kg*m^2), h (N*s/m), c_F = 2n mu_F / R
    (N*s/m), h_rotation = 2L^2 h (N*m*s): coefficients of (2); dm0 (kg), dI0 (kg*m^2):
    uncertainty bounds; bounds: reference derivative bounds; kappa: N per motor volt.
    """

    v: float
    mu1: float
    mu2: float
    sigma: tuple
    sigma_unit: str
    sigma_newton: tuple
    kappa: float
    delta1: float
    delta2: float
    m: float
    m_d: float
    inertia: float
    h: float
    c_F: float
    h_rotation: float
    dm0: float
    dI0: float
    bounds: DerivativeBounds
    coefficient_model: str
    reference_type: str

    def from_si(self, value: float) -> float:
        """Convert an SI force-like number (or LHS) to the config's sigma unit."""
        return value / self.kappa if self.sigma_unit == 'volt' else value

    def as_dict(self) -> dict:
        """JSON-ready mapping (the bounds as a named mapping)."""
        data = dataclasses.asdict(self)
        data['bounds'] = self.bounds._asdict()
        data['sigma'] = list(self.sigma)
        data['sigma_newton'] = list(self.sigma_newton)
        return data


def theorem_inputs(config: Config) -> TheoremInputs:
    """Collect the numbers of (8)-(10) from a config (sigma converted to N, N, N*m)."""
    coeff = config.coefficients
    gains = config.gains
    return TheoremInputs(
        v=gains.v, mu1=gains.mu_translation, mu2=gains.mu_rotation,
        sigma=tuple(gains.sigma), sigma_unit=gains.sigma_unit,
        sigma_newton=sigma_generalized(gains, coeff.kappa), kappa=coeff.kappa,
        delta1=config.theorem.delta_translation, delta2=config.theorem.delta_rotation,
        m=coeff.mass, m_d=coeff.m_d, inertia=coeff.inertia, h=coeff.h, c_F=coeff.c_F,
        h_rotation=coeff.h_rotation, dm0=config.uncertainty.delta_mass_bound,
        dI0=config.uncertainty.delta_inertia_bound,
        bounds=make_reference(config.reference).bounds(),
        coefficient_model=config.robot.coefficient_model,
        reference_type=config.reference.type)
