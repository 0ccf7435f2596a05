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

"""Tests of relay law (7), the sliding variables (13) and the tracking errors (4)."""

import math

import numpy as np
import pytest

from omni_msgs_config.numerics import ARRAY
from omni_msgs_config.params import RelayGains
from omni_msgs_config.references import ReferenceSample
from omni_relay_controller.laws.interface import (sigma_generalized, sliding_variables,
                                                  tracking_errors)
from omni_relay_controller.laws.relay import RelayLaw

NEWTON = RelayGains(v=1.5, mu_translation=2.0, mu_rotation=4.0, sigma=(10.0, 20.0, 3.0),
                    sigma_unit='newton')
AT_ORIGIN = ReferenceSample((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_sliding_variables_by_hand():
    # z1 = v x1 + mu1 x1' = 1.5*0.2 + 2*(-0.5) = -0.7; z2 = 1.5*(-0.1) + 2*0.3 = 0.45;
    # z3 = v x3 + mu2 x3' = 1.5*0.4 + 4*(-0.1) = 0.2 (mu2, not a mu3, for rotation).
    z = sliding_variables((0.2, -0.1, 0.4), (-0.5, 0.3, -0.1), NEWTON)
    assert z == pytest.approx((-0.7, 0.45, 0.2))


def test_errors_are_state_minus_reference_and_heading_wraps():
    ref = ReferenceSample((1.0, 2.0, -3.0), (0.1, 0.2, 0.5), (0.0, 0.0, 0.0))
    errors, rates = tracking_errors((1.5, 1.0, 3.0, 0.0, 0.4, 0.5), ref)
    # x3 = 3 - (-3) = 6 rad wraps to 6 - 2 pi = -0.28319 rad.
    assert errors == pytest.approx((0.5, -1.0, 6.0 - 2 * math.pi))
    assert rates == pytest.approx((-0.1, 0.2, 0.0))


def test_law_at_zero_heading_is_minus_sigma_sign_z():
    # psi = 0: (7) gives u1 = -sigma1 sign z1, u2 = -sigma2 sign z2, u3 = -sigma3 sign z3.
    # Measured heading 0, reference heading -0.05: x3 = 0.05 > 0.
    law = RelayLaw(NEWTON, kappa=float('nan'))
    ref = ReferenceSample((0.0, 0.0, -0.05), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    out = law.compute((0.1, -0.1, 0.0, 0.0, 0.0, 0.0), ref, 0.0)
    assert out.u == pytest.approx((-10.0, 20.0, -3.0))


def test_law_at_quarter_turn_by_hand():
    # psi = pi/2 (cos 0, sin 1), z1 > 0, z2 > 0: u1 = -sigma2 = -20, u2 = +sigma1 = 10.
    law = RelayLaw(NEWTON, kappa=float('nan'))
    ref = ReferenceSample((0.0, 0.0, math.pi / 2), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    out = law.compute((0.1, 0.1, math.pi / 2, 0.0, 0.0, 0.0), ref, 0.0)
    assert out.u[:2] == pytest.approx((-20.0, 10.0))
    assert out.u[2] == 0.0  # z3 = 0 exactly: sign(0) = 0


def test_world_force_is_minus_sigma_sign_z_at_any_heading():
    # Rotating u by psi as the right-hand side of (2) does must give (-s1 sign z1, -s2 sign z2).
    law = RelayLaw(NEWTON, kappa=float('nan'))
    for psi in np.linspace(-3, 3, 13):
        ref = ReferenceSample((0.0, 0.0, psi), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        u = law.compute((-0.2, 0.3, psi, 0.0, 0.0, 0.0), ref, 0.0).u
        fx = math.cos(psi) * u[0] - math.sin(psi) * u[1]
        fy = math.sin(psi) * u[0] + math.cos(psi) * u[1]
        assert (fx, fy) == pytest.approx((10.0, -20.0))


def test_volt_reading_multiplies_by_kappa_and_newton_does_not():
    volt = RelayGains(sigma=(30.0, 30.0, 5.0), sigma_unit='volt')
    assert sigma_generalized(volt, 5.738739) == pytest.approx((172.16217, 172.16217, 28.693695))
    assert sigma_generalized(RelayGains(sigma_unit='newton'), 5.738739) == (30.0, 30.0, 5.0)


def test_batch_equals_single_runs():
    law = RelayLaw(NEWTON, kappa=float('nan'))
    rng = np.random.default_rng(3)
    states = rng.normal(size=(6, 5))
    batch = law.compute(tuple(states), AT_ORIGIN, 0.0, ARRAY)
    for i in range(5):
        single = law.compute(tuple(states[:, i]), AT_ORIGIN, 0.0)
        assert np.array(batch.u)[:, i] == pytest.approx(single.u)
        assert np.array(batch.sliding)[:, i] == pytest.approx(single.sliding)
