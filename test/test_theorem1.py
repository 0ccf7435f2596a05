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

"""Tests of omni_relay_controller.theorem1: conditions (8)-(10) and the inverse problems.

Expected values are hand calculations from Section 4's printed parameters (docs/paper/reading.md,
"Derived values"), written out below, or the literal transcription of (8)-(10) in
test/theorem1_oracle.py (the independent oracle); they do not use the package's formulas.

Section 4, printed factors (n = 14, R = 0.08, L = 0.2125, J0 = 7.07e-6, m0 = 20, ...):
    m_d = 2 n^2 J0 / R^2 = 0.4330375 kg, m = 20.4330375 kg, I = 0.3401087 kg*m^2,
    h = 2 n muT / R + 2 n^2 k2 k3 / (R^2 Ra) = 133 + 72.91068 = 205.91068 N*s/m,
    c_F = 2 n muF / R = 73.5 N*s/m, 2L^2h = 18.596308 N*m*s, kappa = n k2/(R Ra) = 5.738739 N/V.
Gains v = 1, mu1 = 3.5, mu2 = 2; delta1 = delta2 = 1; dm0 = 5, dI0 = 0.1; circle (26):
xi1 = eta1 = 0.4, xi2 = eta2 = 0.32, psi1 = pi/6, psi2 = 0.

With v = 1 and v mu2 (m +- dm0) < h mu1 mu2 (50.87 < 1441.37), the first and the +- term
of (8) add up to v mu2 (m + dm0) - c + (c - v mu2 (m - dm0)) = 2 mu2 dm0 = 20; in (10)
likewise 2 dI0 = 0.2.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import theorem1_oracle as oracle

from omni_msgs_config.params import Config, load_config, RelayGains, TheoremRegion
from omni_relay_controller import theorem1

KAPPA = 5.738738738738739          # 14 * 0.0364 / (0.08 * 1.11)
# Coefficient of delta1 in (8), Section 4:
#   20 (the two mass terms, above)
#   + m_d mu1 [(1+v)^2 delta2 + mu2 (1+v) psi1] = 0.4330375 * 3.5 * (4 + 4 pi/6) = 9.236855
#   + c_F mu1 mu2 (1+v) = 73.5 * 3.5 * 2 * 2 = 1029
COEFF_DELTA1_8 = 20.0 + 0.4330375 * 3.5 * (4.0 + 4.0 * math.pi / 6.0) + 1029.0   # 1058.2369
# mu1^2 m_d (1+v) eta1 delta2 = 12.25 * 0.4330375 * 2 * 0.4 = 4.2437675
D_8 = 12.25 * 0.4330375 * 2.0 * 0.4
# (m + dm0) xi2 + h xi1 + (m_d psi1 + c_F) eta1 = 8.138572 + 82.364270 + 29.490695
C_8 = 25.4330375 * 0.32 + 205.91067567 * 0.4 + (0.4330375 * math.pi / 6.0 + 73.5) * 0.4
# sigma1 > (1058.2369 + 4.2437675) / 24.5 + 119.99354 = 43.36655 + 119.99354 = 163.36009 N
SIGMA1_MIN_N = (COEFF_DELTA1_8 + D_8) / 24.5 + C_8
# sigma3 > 0.2 delta2 / mu2^2 + 2L^2h psi1 = 0.05 + 18.596308 * pi/6 = 0.05 + 9.737004
SIGMA3_MIN_NM = 0.2 / 4.0 + 18.596307897 * math.pi / 6.0


def section4(unit='newton', **gains):
    """Section 4 with the relay amplitudes in ``unit`` (v = 1 as printed)."""
    fields = {'v': 1.0, 'sigma_unit': unit, **gains}
    return Config().replace(gains=fields)


@pytest.fixture
def shipped(repo_root):
    """Load the three shipped presets."""
    return {name: load_config(repo_root / 'config' / f'{name}.yaml')
            for name in ('default', 'paper_newton', 'paper_volt')}


def test_hand_constants_are_section4():
    # The constants above reproduce docs/paper/reading.md's figures (163.4 N, 28.5 V, 9.79 N*m).
    assert SIGMA1_MIN_N == pytest.approx(163.36009, abs=1e-4)
    assert SIGMA1_MIN_N / KAPPA == pytest.approx(28.4662, abs=1e-4)
    assert SIGMA3_MIN_NM == pytest.approx(9.787004, abs=1e-6)


def test_coefficient_of_delta1_in_8():
    # (8) is affine in delta1 (delta2 fixed): the slope between delta1 = 1 and 2 is it.
    one = theorem1.evaluate(section4().replace(theorem={'delta_translation': 1.0}))
    two = theorem1.evaluate(section4().replace(theorem={'delta_translation': 2.0}))
    assert two.lhs_newton[0] - one.lhs_newton[0] == pytest.approx(COEFF_DELTA1_8, rel=1e-9)
    assert COEFF_DELTA1_8 == pytest.approx(1058.2369, abs=1e-4)


def test_section4_newton_reading():
    report = theorem1.evaluate(section4('newton'))
    # lhs8 = 24.5 (163.36009 - 30) = 3267.322 N*s^3; lhs10 = 4 (9.787004 - 5) = 19.148 N*m*s^2
    assert report.lhs8 == pytest.approx(24.5 * (SIGMA1_MIN_N - 30.0), rel=1e-7)
    assert report.lhs8 == pytest.approx(3267.322, abs=1e-3)
    assert report.lhs9 == pytest.approx(report.lhs8)   # circle: xi and eta bounds equal
    assert report.lhs10 == pytest.approx(4.0 * (SIGMA3_MIN_NM - 5.0), rel=1e-7)
    assert report.margin8 == -report.lhs8
    assert report.lhs_unit == ('N*s^3', 'N*s^3', 'N*m*s^2')
    assert report.sigma_min == pytest.approx((SIGMA1_MIN_N, SIGMA1_MIN_N, SIGMA3_MIN_NM))
    assert not report.conditions_hold and not report.satisfied and not report.v_gt_1


def test_section4_volt_reading_divides_by_kappa():
    report = theorem1.evaluate(section4('volt'))
    # lhs8 = 24.5 (163.36009 - 30 kappa) / kappa = 24.5 (163.36009 - 172.16216) / 5.738739
    #      = -37.578 V*s^3;  lhs10 = 4 (9.787004 - 5 kappa) / kappa = -13.178 V*s^2
    assert report.lhs8 == pytest.approx(24.5 * (SIGMA1_MIN_N - 30 * KAPPA) / KAPPA, rel=1e-7)
    assert report.lhs8 == pytest.approx(-37.578, abs=1e-3)
    assert report.lhs10 == pytest.approx(4.0 * (SIGMA3_MIN_NM - 5 * KAPPA) / KAPPA, rel=1e-7)
    assert report.lhs_newton[0] == pytest.approx(report.lhs8 * KAPPA)
    assert report.lhs_unit == ('V*s^3', 'V*s^3', 'V*s^2')
    # sigma_min: 163.36009 / kappa = 28.4662 V, 9.787004 / kappa = 1.70543 V
    assert report.sigma_min[0] == pytest.approx(28.4662, abs=1e-4)
    assert report.sigma_min[2] == pytest.approx(1.705428, abs=1e-6)
    assert report.sigma_min_newton[0] == pytest.approx(SIGMA1_MIN_N, rel=1e-9)
    assert report.conditions_hold and not report.satisfied


def test_shipped_verdicts(shipped):
    newton = theorem1.evaluate(shipped['paper_newton'])
    volt = theorem1.evaluate(shipped['paper_volt'])
    default = theorem1.evaluate(shipped['default'])
    assert [newton.lhs8 < 0, newton.lhs9 < 0, newton.lhs10 < 0] == [False] * 3
    assert (volt.conditions_hold, volt.v_gt_1, volt.satisfied) == (True, False, False)
    assert (default.conditions_hold, default.v_gt_1, default.satisfied) == (True, True, True)
    assert default.failures == ()
    # The default YAML is Config(): the checker gives the same numbers for both.
    assert theorem1.evaluate(Config()).lhs_newton == default.lhs_newton


def test_failure_reasons_are_readable():
    newton = theorem1.evaluate(section4('newton'))
    assert newton.failures[0].startswith('v = 1 does not satisfy v > 1')
    assert '(8) fails: lhs8 = +3.27e+03 N*s^3' in newton.failures[1]
    assert 'sigma1 = 30 N is not above the 163.4 N it needs' in newton.failures[1]
    assert 'sigma3 = 5 N*m is not above the 9.787 N*m it needs' in newton.failures[3]
    volt = theorem1.evaluate(section4('volt'))
    assert len(volt.failures) == 1 and 'v > 1' in volt.failures[0]


@pytest.mark.parametrize('unit', ['newton', 'volt'])
@pytest.mark.parametrize('v', [1.0, 1.05, 1.6])
def test_sigma_min_round_trip(unit, v):
    # sigma just above sigma_min satisfies its condition, just below breaks it.
    config = section4(unit, v=v)
    need = theorem1.sigma_min(config)
    for i in range(3):
        for factor, holds in ((1 + 1e-9, True), (1 - 1e-9, False)):
            sigma = list(config.gains.sigma)
            sigma[i] = need[i] * factor
            report = theorem1.evaluate(config.replace(gains={'sigma': sigma}))
            assert ((report.lhs8, report.lhs9, report.lhs10)[i] < 0.0) == holds


def _random_inputs(rng, h_scale):
    """Random positive inputs; h_scale ~ 1/mu1 puts v mu2 m near h mu1 mu2 (sign flips)."""
    p = theorem1.theorem_inputs(Config())
    return dataclasses.replace(
        p, v=rng.uniform(0.5, 3.0), mu1=rng.uniform(0.2, 5.0), mu2=rng.uniform(0.2, 5.0),
        delta1=rng.uniform(0.01, 3.0), delta2=rng.uniform(0.01, 3.0),
        m=rng.uniform(1.0, 50.0), m_d=rng.uniform(0.0, 2.0), inertia=rng.uniform(0.1, 2.0),
        h=rng.uniform(0.0, 300.0) * h_scale, c_F=rng.uniform(0.0, 100.0),
        h_rotation=rng.uniform(0.0, 30.0) * h_scale,
        dm0=rng.uniform(0.0, 0.99), dI0=rng.uniform(0.0, 0.09),
        sigma_newton=tuple(rng.uniform(0.0, 500.0, 3)),
        bounds=theorem1.DerivativeBounds(*rng.uniform(0.0, 1.0, 6)))


def _lhs_scales(p):
    """Absolute tolerances for (8), (9), (10): 1e-11 of the largest term's size."""
    k8, k10 = p.mu1 ** 2 * p.mu2, p.mu2 ** 2
    big = 1.0 + max(p.sigma_newton) + p.h + p.c_F + p.m + p.h_rotation
    size8 = k8 * big + (1 + p.v) ** 2 * (p.mu2 + p.mu1) * big * (1 + p.delta1) * (1 + p.delta2)
    size10 = k10 * big + (1 + p.v) * (p.inertia + p.h_rotation * p.mu2) * (1 + p.delta2)
    return 1e-11 * size8, 1e-11 * size8, 1e-11 * size10


@pytest.mark.parametrize('h_scale', [1.0, 0.01])
def test_single_implementation_matches_literal_oracle_random(h_scale):
    # Production (8)-(10) (one affine form per condition, max(|a+b|, |a-b|) = |a| + b)
    # against the literal transcription in theorem1_oracle (explicit max over the signs),
    # on random inputs; h_scale = 0.01 flips the sign inside the absolute values.
    rng = np.random.default_rng(20240601)
    for _ in range(300):
        p = _random_inputs(rng, h_scale)
        tol = _lhs_scales(p)
        for got, want, t in zip(theorem1.lhs_si(p), oracle.lhs(p), tol):
            assert got == pytest.approx(want, abs=t)
        # The sigma each condition needs (the same coefficients) zeroes the literal LHS.
        need = theorem1.sigma_required_si(p)
        assert need == pytest.approx(oracle.sigma_needed(p), rel=1e-9, abs=1e-9)
        assert oracle.lhs8(p, need[0]) == pytest.approx(0.0, abs=tol[0])
        assert oracle.lhs9(p, need[1]) == pytest.approx(0.0, abs=tol[1])
        assert oracle.lhs10(p, need[2]) == pytest.approx(0.0, abs=tol[2])


def _config_cases():
    """config/*.yaml and hand-perturbed gains, region, uncertainty, model and reference."""
    root = Path(__file__).resolve().parent.parent
    # The package configs, not the ROS parameter files generated from them.
    cases = {path.stem: load_config(path) for path in sorted((root / 'config').glob('*.yaml'))
             if not path.name.endswith('.params.yaml')}
    base = cases['default']
    cases.update({
        # sigma1 just above its 29.16 V, sigma2 just below: (8) holds, (9) fails
        'sigma_split': base.replace(gains={'sigma': [29.2, 29.0, 1.8]}),
        'v_1.6_mu_small': base.replace(gains={'v': 1.6, 'mu_translation': 0.05,
                                              'mu_rotation': 0.01}),
        'v_0.8': base.replace(gains={'v': 0.8}),
        'region': base.replace(theorem={'delta_translation': 0.3, 'delta_rotation': 5.0}),
        'uncertainty': base.replace(uncertainty={'delta_mass_bound': 12.0,
                                                 'delta_inertia_bound': 0.3}),
        'n_wheel': cases['paper_volt'].replace(robot={'coefficient_model': 'n_wheel'}),
        'figure_eight': base.replace(reference={'type': 'figure_eight', 'radius': 1.0}),
        'newton_big_sigma': cases['paper_newton'].replace(gains={'sigma': [170.0, 160.0,
                                                                           12.0]}),
    })
    return cases


CONFIG_CASES = _config_cases()


@pytest.mark.parametrize('name', sorted(CONFIG_CASES))
def test_evaluate_agrees_with_literal_oracle_on_configs(name):
    # The verdict, the LHS and sigma_min of evaluate() all come from the one production
    # implementation; the literal transcription must give the same on every config.
    config = CONFIG_CASES[name]
    report = theorem1.evaluate(config)
    p = report.inputs
    want = oracle.lhs(p)
    for got, expected, t in zip(report.lhs_newton, want, _lhs_scales(p)):
        assert got == pytest.approx(expected, rel=1e-12, abs=t)
    holds = [x < 0.0 for x in want]
    assert [x < 0.0 for x in (report.lhs8, report.lhs9, report.lhs10)] == holds
    assert report.conditions_hold == all(holds)
    assert report.satisfied == (all(holds) and p.v > 1.0 and p.dm0 < p.m
                                and p.dI0 < p.inertia)
    failed = [n for n, ok in zip((8, 9, 10), holds) if not ok]
    assert [n for n in (8, 9, 10) if any(f.startswith(f'({n}) fails') for f in
                                         report.failures)] == failed
    need = tuple(max(x, 0.0) for x in oracle.sigma_needed(p))
    assert report.sigma_min_newton == pytest.approx(need, rel=1e-11, abs=1e-9)
    assert theorem1.sigma_min(config) == pytest.approx(tuple(p.from_si(x) for x in need),
                                                       rel=1e-11, abs=1e-9)


def _at(p, **changes):
    return dataclasses.replace(p, **changes)


@pytest.mark.parametrize('name', sorted(CONFIG_CASES))
def test_inverse_problems_agree_with_literal_oracle_on_configs(name):
    # Every supremum the inverse problems report zeroes (or, for a cap, keeps negative)
    # the literal LHS, and a value just inside satisfies it.
    config = CONFIG_CASES[name]
    p = theorem1.theorem_inputs(config)
    region = theorem1.max_region(config)
    if region.delta2.status == 'bounded':
        d2 = region.delta2.upper
        assert oracle.lhs10(_at(p, delta2=d2)) == pytest.approx(0.0, abs=_lhs_scales(p)[2])
        assert oracle.lhs10(_at(p, delta2=d2 * (1 - 1e-6))) < 0.0
    elif region.delta2.status == 'empty':
        assert oracle.lhs10(_at(p, delta2=1e-9)) >= 0.0
    d1 = region.delta1_at_config_delta2
    if d1.status == 'bounded':
        at = _at(p, delta1=d1.upper)
        assert max(oracle.lhs8(at), oracle.lhs9(at)) == pytest.approx(0.0, abs=_lhs_scales(p)[0])
        inside = _at(p, delta1=d1.upper * (1 - 1e-6))
        assert oracle.lhs8(inside) < 0.0 and oracle.lhs9(inside) < 0.0
    elif d1.status == 'empty':
        tiny = _at(p, delta1=1e-9)
        assert oracle.lhs8(tiny) >= 0.0 or oracle.lhs9(tiny) >= 0.0
    out = theorem1.max_uncertainty(config)
    if out.dm0.status == 'bounded':
        at = _at(p, dm0=out.dm0.upper)
        worst = max(oracle.lhs8(at), oracle.lhs9(at))
        if out.dm0_limited_by == '(8)-(9)':
            assert worst == pytest.approx(0.0, abs=_lhs_scales(p)[0])
        else:
            assert worst < 0.0 and out.dm0.upper == p.m
        inside = _at(p, dm0=out.dm0.upper * (1 - 1e-6))
        assert oracle.lhs8(inside) < 0.0 and oracle.lhs9(inside) < 0.0
    else:
        at = _at(p, dm0=0.0)
        assert out.dm0.status == 'empty' and max(oracle.lhs8(at), oracle.lhs9(at)) >= 0.0
    if out.dI0.status == 'bounded':
        at = _at(p, dI0=out.dI0.upper)
        if out.dI0_limited_by == '(10)':
            assert oracle.lhs10(at) == pytest.approx(0.0, abs=_lhs_scales(p)[2])
        else:
            assert oracle.lhs10(at) < 0.0 and out.dI0.upper == p.inertia
        assert oracle.lhs10(_at(p, dI0=out.dI0.upper * (1 - 1e-6))) < 0.0
    else:
        assert out.dI0.status == 'empty' and oracle.lhs10(_at(p, dI0=0.0)) >= 0.0


def test_oracle_is_affine_and_increasing_in_uncertainty_across_sign_switch():
    # The structure the production form relies on, checked on the literal transcription:
    # choose h so that v mu2 (m + dm) - h mu1 mu2 changes sign inside dm in [-dm0, dm0];
    # the explicit +- max has no kink, the LHS is affine in dm0 (zero second differences).
    p = theorem1.theorem_inputs(section4())
    p = dataclasses.replace(p, h=p.v * p.m / p.mu1, h_rotation=p.v * p.inertia / p.mu2)
    grid = np.linspace(0.0, 0.99 * p.m, 41)
    lhs8 = np.array([oracle.lhs8(dataclasses.replace(p, dm0=x)) for x in grid])
    assert np.all(np.diff(lhs8) > 0)
    assert np.max(np.abs(np.diff(lhs8, 2))) < 1e-9 * np.max(np.abs(lhs8))
    got = [theorem1.lhs8_si(dataclasses.replace(p, dm0=x)) for x in grid]
    assert got == pytest.approx(lhs8.tolist(), rel=1e-12, abs=1e-9)
    grid = np.linspace(0.0, 0.99 * p.inertia, 41)
    lhs10 = np.array([oracle.lhs10(dataclasses.replace(p, dI0=x)) for x in grid])
    assert np.all(np.diff(lhs10) > 0)
    assert np.max(np.abs(np.diff(lhs10, 2))) < 1e-9 * np.max(np.abs(lhs10))
    got = [theorem1.lhs10_si(dataclasses.replace(p, dI0=x)) for x in grid]
    assert got == pytest.approx(lhs10.tolist(), rel=1e-12, abs=1e-12)


def test_oracle_reproduces_section4_hand_values():
    # The oracle itself against the hand calculation in this module's docstring.
    p = theorem1.theorem_inputs(section4('newton'))
    assert oracle.lhs8(p) == pytest.approx(24.5 * (SIGMA1_MIN_N - 30.0), rel=1e-7)
    assert oracle.lhs10(p) == pytest.approx(4.0 * (SIGMA3_MIN_NM - 5.0), rel=1e-7)
    assert oracle.sigma_needed(p)[0] == pytest.approx(SIGMA1_MIN_N, rel=1e-7)


def test_max_region_section4_volt():
    region = theorem1.max_region(section4('volt'))
    # (10): 0.2 delta2 + 4 (9.737004 - 5 kappa) < 0  ->  delta2 < 4 * 18.956690 / 0.2 = 379.134
    assert region.delta2.status == 'bounded'
    assert region.delta2.upper == pytest.approx(4 * (5 * KAPPA - 9.737004046) / 0.2, rel=1e-8)
    assert region.delta2.upper == pytest.approx(379.1338, abs=1e-3)
    # (8) at delta2 = 1: 1058.2369 delta1 + 4.24377 + 24.5 (119.99354 - 172.16216) < 0
    #   -> delta1 < (1278.1313 - 4.24377) / 1058.2369 = 1.203783
    k8 = 24.5 * (C_8 - 30 * KAPPA)
    assert region.delta1_at_config_delta2.upper == pytest.approx(-(D_8 + k8) / COEFF_DELTA1_8)
    assert region.delta1_at_config_delta2.upper == pytest.approx(1.203783, abs=1e-6)
    # At delta2 = 379.1 the delta2 term alone, 4.24377 * 379.1 = 1609, exceeds 1278: empty.
    assert region.delta1_at_delta2_max.status == 'empty'
    # Joint: 4.24377 delta2 < 1278.1313 -> delta2 < 301.178
    assert region.delta2_joint.upper == pytest.approx(-k8 / D_8)
    assert region.delta2_joint.upper == pytest.approx(301.1784, abs=1e-3)


def test_max_region_round_trip(shipped):
    config = shipped['default']
    region = theorem1.max_region(config)
    d2 = region.delta2.upper
    at = theorem1.evaluate(config.replace(theorem={'delta_rotation': d2}))
    assert at.lhs_newton[2] == pytest.approx(0.0, abs=1e-9)     # (10) at its supremum
    d1 = region.delta1_at_delta2_max.upper
    at = theorem1.evaluate(config.replace(theorem={'delta_rotation': d2,
                                                   'delta_translation': d1}))
    assert max(at.lhs_newton[:2]) == pytest.approx(0.0, abs=1e-7)
    inside = config.replace(theorem={'delta_rotation': d2 * (1 - 1e-6),
                                     'delta_translation': d1 * (1 - 1e-6)})
    assert theorem1.evaluate(inside).conditions_hold
    assert theorem1.largest_delta1(config, d2) == region.delta1_at_delta2_max


def test_max_region_empty_for_newton_reading():
    region = theorem1.max_region(section4('newton'))
    # sigma3 = 5 N*m is below 2L^2h psi1 = 9.737 N*m: (10) fails for every delta2 > 0.
    assert region.delta2.status == 'empty' and region.delta1_at_delta2_max is None
    assert any('no delta2' in note for note in region.notes)


def test_max_uncertainty_hand_values():
    # sigma = 29 V: lhs8(dm0 = 5) = 24.5 (163.36009 - 29 kappa) = -75.05158 N*s^3; slope in
    # dm0 = v mu2 (1+v) delta1 + mu1^2 mu2 xi2 = 4 + 7.84 = 11.84, so lhs8(0) = -134.25158
    # and dm0 < 134.25158 / 11.84 = 11.33882 kg.
    config = section4('volt', sigma=[29.0, 29.0, 1.72])
    out = theorem1.max_uncertainty(config)
    assert out.dm0.upper == pytest.approx((24.5 * (29 * KAPPA - SIGMA1_MIN_N) + 59.2) / 11.84)
    assert out.dm0.upper == pytest.approx(11.33882, abs=1e-5)
    assert out.dm0_limited_by == '(8)-(9)'
    # sigma3 = 1.72 V = 9.870631 N*m: lhs10(0) = 4 (9.737004 - 9.870631) = -0.534506;
    # slope v(1+v) delta2 + mu2^2 psi2 = 2 -> dI0 < 0.267253 (below I = 0.3401)
    assert out.dI0.upper == pytest.approx(2 * (1.72 * KAPPA - 9.737004046), rel=1e-8)
    assert out.dI0.upper == pytest.approx(0.267253, abs=1e-6)
    # Round trip: at the suprema the LHS is 0.
    at = theorem1.evaluate(config.replace(uncertainty={'delta_mass_bound': out.dm0.upper,
                                                       'delta_inertia_bound': out.dI0.upper}))
    assert at.lhs_newton == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_max_uncertainty_capped_by_section2():
    out = theorem1.max_uncertainty(section4('volt'))
    # (8) alone allows dm0 < 274.85 / 11.84 = 23.2 kg > m = 20.433 kg: the cap binds.
    assert out.dm0.upper == pytest.approx(20.4330375)
    assert out.dm0_limited_by.startswith('dm0 < m')
    assert out.dI0.upper == pytest.approx(0.3401087, abs=1e-7)


def test_solve_affine_cases():
    # 2x - 4 < 0: x < 2; 2x + 4 < 0: none for x > 0; 0x - 1 < 0: all; -2x + 4 < 0: x > 2.
    assert theorem1.solve_affine(2.0, -4.0) == theorem1.Interval(0.0, 2.0, 'bounded')
    assert theorem1.solve_affine(2.0, 4.0).status == 'empty'
    assert theorem1.solve_affine(0.0, -1.0) == theorem1.Interval(0.0, math.inf, 'unbounded')
    assert theorem1.solve_affine(0.0, 1.0).status == 'empty'
    assert theorem1.solve_affine(-2.0, 4.0) == theorem1.Interval(2.0, math.inf, 'unbounded')


def test_n_wheel_coefficients_flow_through():
    config = section4('newton').replace(robot={'coefficient_model': 'n_wheel'})
    p = theorem1.evaluate(config).inputs
    # N = 3: factor N/2 = 1.5 instead of 2: c_F = 1.5 * 14 * 0.21 / 0.08 = 55.125,
    # h = 0.75 * 205.91068 = 154.43301, 2L^2h = 2 * 0.2125^2 * 154.43301 = 13.947231.
    assert p.c_F == pytest.approx(55.125)
    assert p.h_rotation == pytest.approx(13.947231, abs=1e-6)
    # sigma3 > 0.05 + 13.947231 * pi/6 = 7.352753 N*m
    assert theorem1.sigma_min(config)[2] == pytest.approx(7.352753, abs=1e-6)


def test_in_initial_region_scalar_and_batch():
    gains = RelayGains(v=1.05, mu_translation=3.5, mu_rotation=2.0)
    region = TheoremRegion(delta_translation=1.0, delta_rotation=1.0)
    # z1 = 1.05 * 0.5 + 3.5 * 0.1 = 0.875 < 1 (inside); with x1' = 0.2: 1.225 (outside)
    assert theorem1.in_initial_region((0.5, 0.0, 0.0), (0.1, 0.0, 0.0), gains, region)
    assert not theorem1.in_initial_region((0.5, 0.0, 0.0), (0.2, 0.0, 0.0), gains, region)
    # z3 = 1.05 * 0.5 + 2 * 0.3 = 1.125 >= 1 (outside); x3 = 0.5, x3' = 0.2: 0.925 (inside)
    batch = theorem1.in_initial_region((np.zeros(2), np.zeros(2), np.array([0.5, 0.5])),
                                       (np.zeros(2), np.zeros(2), np.array([0.3, 0.2])),
                                       gains, region)
    assert batch.tolist() == [False, True]
