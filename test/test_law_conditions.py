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


"""Tests of each law's own stability condition (issue 16, item 4): structured, one method.

Every law answers ``law.condition(config, control_rate_hz)`` with a ConditionReport; its
failures name the quantity, the value, the bound and the unit. Expected numbers are hand
calculations written out here or in test_theorem1.py / test_laws.py (whose constants are
reused); none comes from the code under test. The structural tests register a fake law
and check that check_gains and the controller node return its report verbatim.
"""

import ast
import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import pytest
from test_theorem1 import section4, SIGMA1_MIN_N, SIGMA3_MIN_NM

from omni_msgs_config.params import Config, ConfigError
from omni_relay_controller import check_gains, laws
from omni_relay_controller.laws import LAWS, make_law
from omni_relay_controller.laws.bounds import SamplingBandTerms, WheelForceBound
from omni_relay_controller.laws.conditions import (ConditionFailure, ConditionReport,
                                                   evaluate_condition)

ROOT = Path(__file__).resolve().parent.parent

# Section 4 defaults (test_theorem1.py's docstring): kappa = 5.738739 N/V, sigma = (30, 30,
# 5) V -> 172.16216 N, 28.693694 N*m; mu1 = 3.5 s, mu2 = 2 s; m - dm0 = 20.4330375 - 5 kg,
# I - dI0 = 0.3401087 - 0.1 kg*m^2.
KAPPA = 14 * 0.0364 / (0.08 * 1.11)
SIGMA_T, SIGMA_R = 30.0 * KAPPA, 5.0 * KAPPA
M_MIN, I_MIN = 20.4330375 - 5.0, 0.3401087 - 0.1


def condition_of(config, rate=1000.0):
    return make_law(config).condition(config, rate)


@pytest.mark.parametrize('name', sorted(LAWS))
def test_every_law_reports_a_condition_report(name):
    config = Config().replace(law={'name': name})
    report = condition_of(config)
    assert isinstance(report, ConditionReport) and report.law == name
    assert report.condition and report.reference and isinstance(report.holds, bool)
    assert report.holds and report.failures == ()  # the defaults satisfy every law's
    assert report.needs and all(isinstance(key, str) for key in report.needs)
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.holds = False
    # Structured, not text: the JSON form carries the same fields.
    data = report.as_dict()
    assert data['law'] == name and data['holds'] is True and data['failures'] == []
    assert set(data['details']) == {key for key, _ in report.details}


@pytest.mark.parametrize('name', sorted(LAWS))
def test_a_condition_reads_only_the_law_parameters_it_names(name):
    # Changing every law.* field the condition does not list in ``needs`` (the other laws'
    # parameters) leaves its report unchanged; the law's own listed ones change it.
    base = Config().replace(law={'name': name})
    report = condition_of(base)
    others = {'boundary_layer_width': [0.5, 0.9], 'feedforward_sigma': [1.0, 1.0, 0.1],
              'super_twisting_k1': [1.0, 1.0], 'super_twisting_k2': [1.0, 1.0],
              'pd_stiffness': [0.5, 0.5], 'pd_damping': [0.5, 0.5]}
    unlisted = {k: v for k, v in others.items() if f'law.{k}' not in report.needs}
    assert condition_of(base.replace(law=unlisted)) == report
    listed = {k: v for k, v in others.items() if f'law.{k}' in report.needs}
    if listed and name != 'computed_torque_pd':  # its Kp, Kd > 0 hold at any positive value
        assert condition_of(base.replace(law=listed)) != report


def test_relay_failures_are_theorem_1s_inequalities_by_hand():
    # Section 4, sigma read in N, v = 1: v > 1 fails, (8) and (9) need sigma1, sigma2 >
    # 163.36009 N (have 30), (10) needs sigma3 > 9.787004 N*m (has 5) (test_theorem1.py).
    config = section4('newton')
    report = condition_of(config)
    assert report.law == 'relay' and not report.holds
    assert [f.quantity for f in report.failures] == ['gains.v', 'gains.sigma[0]',
                                                     'gains.sigma[1]', 'gains.sigma[2]']
    v, s1, s2, s3 = report.failures
    assert (v.value, v.relation, v.bound, v.unit) == (1.0, '>', 1.0, '')
    assert (s1.value, s1.relation, s1.unit) == (30.0, '>', 'N')
    assert s1.bound == pytest.approx(SIGMA1_MIN_N, rel=1e-9)
    assert s2.bound == pytest.approx(SIGMA1_MIN_N, rel=1e-9)  # circle: same bounds
    assert (s3.value, s3.unit) == (5.0, 'N*m')
    assert s3.bound == pytest.approx(SIGMA3_MIN_NM, rel=1e-9)
    # The messages are Theorem 1's reasons, unchanged (what the node logs).
    assert 'sigma1 = 30 N is not above the 163.4 N it needs' in s1.message
    assert report.control_rate_hz is None  # continuous time: the rate is not used
    assert condition_of(config, 10.0) == condition_of(config, 5000.0)


def test_section2_bounds_are_structured_failures():
    # Config validation refuses dm0 >= m; Theorem 1's own check of it, fed dm0 = m and
    # dI0 = 2 I directly, names both with their bounds m = 20.4330375 kg, I = 0.3401087.
    from omni_relay_controller.theorem1 import theorem_inputs
    from omni_relay_controller.theorem1.report import section2_failures
    p = theorem_inputs(Config())
    mass, inertia = section2_failures(dataclasses.replace(p, dm0=20.4330375, dI0=0.6802174))
    assert (mass.quantity, mass.relation, mass.unit) == ('uncertainty.delta_mass_bound', '<',
                                                         'kg')
    assert mass.bound == pytest.approx(20.4330375, rel=1e-7)
    assert inertia.quantity == 'uncertainty.delta_inertia_bound' and inertia.unit == 'kg*m^2'
    assert inertia.bound == pytest.approx(0.3401087, rel=1e-6)
    assert section2_failures(p) == []


def test_boundary_layer_minimum_width_at_a_given_rate_by_hand():
    # T sigma mu / (2 M_min): at 400 Hz, T = 2.5 ms:
    #   eps_t > 2.5e-3 * 172.16216 * 3.5 / (2 * 15.4330375) = 0.0488049 m   (has 0.05: OK)
    #   eps_r > 2.5e-3 * 28.693694 * 2 / (2 * 0.2401087)   = 0.298757 rad  (has 0.25: fails)
    # At 500 Hz the rotation bound is 0.239006 rad < 0.25: it holds.
    t_bound = 2.5e-3 * SIGMA_T * 3.5 / (2.0 * M_MIN)
    r_bound = 2.5e-3 * SIGMA_R * 2.0 / (2.0 * I_MIN)
    assert t_bound == pytest.approx(0.0488049, rel=1e-5)
    assert r_bound == pytest.approx(0.298757, rel=1e-5)
    config = Config().replace(law={'name': 'boundary_layer'})
    report = condition_of(config, 400.0)
    assert not report.holds and report.control_rate_hz == 400.0
    (failure,) = report.failures
    assert failure.quantity == 'law.boundary_layer_width[1]'
    assert (failure.value, failure.relation, failure.unit) == (0.25, '>', 'rad')
    assert failure.bound == pytest.approx(r_bound, rel=1e-6)  # I to 7 digits
    assert '400 Hz' in failure.message
    assert condition_of(config, 500.0).holds
    # Narrow eps_t at 1 kHz: 0.01 m against 1e-3 * 172.16216 * 3.5 / (2 * 15.4330375) m.
    narrow = config.replace(law={'boundary_layer_width': [0.01, 0.25]})
    (failure,) = condition_of(narrow, 1000.0).failures
    assert failure.quantity == 'law.boundary_layer_width[0]' and failure.unit == 'm'
    assert failure.bound == pytest.approx(1e-3 * SIGMA_T * 3.5 / (2.0 * M_MIN), rel=1e-6)


def test_boundary_layer_also_needs_theorem_1():
    # The layer is reached under (8)-(10): Section 4's newton sigma fails there too.
    config = section4('newton').replace(law={'name': 'boundary_layer'})
    report = condition_of(config)
    assert not report.holds
    assert 'gains.sigma[0]' in [f.quantity for f in report.failures]


def test_feedforward_failures_name_the_field_and_the_bound_by_hand():
    # sigma_min of (8ff) = 48.95291 N, of (10ff) = 0.51426 N*m (test_theorem1_feedforward.py)
    config = Config().replace(law={'name': 'feedforward_relay',
                                   'feedforward_sigma': [40.0, 60.0, 0.5]})
    report = condition_of(config)
    assert not report.holds
    first, third = report.failures
    assert (first.quantity, first.value, first.unit) == ('law.feedforward_sigma[0]', 40.0, 'N')
    assert first.bound == pytest.approx(48.95291, rel=1e-5)
    assert (third.quantity, third.value, third.unit) == ('law.feedforward_sigma[2]', 0.5, 'N*m')
    assert third.bound == pytest.approx(0.51426, rel=1e-4)


def test_super_twisting_k2_bound_by_hand():
    # Rotation axis (test_laws.py): L3 = 5.09086 N*m/s, b3 = mu2/(I + dI0) = 2/0.4401087,
    # k1 = 5: k2_min = 3 L + 2 L^2 / (b k1^2) = 15.27258 + 0.45625 = 15.7288 N*m/s.
    ell, b = 5.09086, 2.0 / 0.4401087
    k2_min = 3.0 * ell + 2.0 * ell ** 2 / (b * 25.0)
    assert k2_min == pytest.approx(15.7288, rel=1e-5)
    config = Config().replace(law={'name': 'super_twisting',
                                   'super_twisting_k2': [1000.0, 15.0]})
    report = condition_of(config)
    assert not report.holds
    (failure,) = report.failures
    assert failure.quantity == 'law.super_twisting_k2[1]' and failure.unit == 'N*m/s'
    assert (failure.value, failure.relation) == (15.0, '>')
    assert failure.bound == pytest.approx(k2_min, rel=1e-5)
    assert failure.message.startswith('z3:')
    # Translation k2 too small: both z1 and z2 fail on law.super_twisting_k2[0].
    weak = Config().replace(law={'name': 'super_twisting', 'super_twisting_k2': [100.0, 25.0]})
    assert [f.quantity for f in condition_of(weak).failures] == [
        'law.super_twisting_k2[0]', 'law.super_twisting_k2[0]']


def test_computed_torque_is_nominal_model_only():
    # No condition covers dm, dI: the report says so and reads only Kp, Kd (> 0 by hand:
    # s^2 + Kd s + Kp is Hurwitz iff Kp, Kd > 0). Section 4's failing relay gains do not
    # matter to it.
    config = section4('newton').replace(law={'name': 'computed_torque_pd'})
    report = condition_of(config)
    assert report.holds and 'nominal model only' in report.condition
    assert set(report.needs) == {'law.pd_stiffness', 'law.pd_damping'}
    # The config's validation refuses Kp = 0; the method itself, given one, names it.
    law = make_law(config)
    bare = SimpleNamespace(law=SimpleNamespace(pd_stiffness=(4.0, 0.0), pd_damping=(4.0, 4.0)))
    (failure,) = law.condition(bare, 1000.0).failures
    assert (failure.quantity, failure.value, failure.relation, failure.bound) == (
        'law.pd_stiffness[1]', 0.0, '>', 0.0)


def test_condition_failure_refuses_an_unknown_relation():
    with pytest.raises(ValueError, match='relation'):
        ConditionFailure('gains.v', 1.0, '>=', 1.0, '', 'x')


@pytest.mark.parametrize('rate', [0.0, -1.0, math.nan, math.inf])
def test_evaluate_condition_refuses_a_bad_rate(rate):
    with pytest.raises(ConfigError, match='control rate'):
        evaluate_condition(make_law(Config()), Config(), rate)


def test_evaluate_condition_turns_an_overflow_into_a_config_error():
    config = Config().replace(gains={'v': 1e300})
    with pytest.raises(ConfigError, match='magnitudes'):
        evaluate_condition(make_law(config), config, 1000.0)


# --- structure: one method, no ladder on the name --------------------------------------

class FakeLaw:
    """A law whose condition and bounds are sentinels; it records the rate it was asked at."""

    name = 'relay'

    def __init__(self):
        self.rates = []
        self.report = ConditionReport(
            'relay', 'fake condition', 'this test', False,
            (ConditionFailure('fake.quantity', 2.0, '<', 1.0, 'kg', 'the fake fails'),),
            title='fake bound')
        # 3 N along x only: max_i |f_i| = (2/N_w) * 3 = 2 N (traction.py's formula, by hand).
        self.force = WheelForceBound((3.0, 0.0, 0.0), True, 'the fake force')
        # sigma + D = (4, 0, 0) N, (0, 0, 0.5) N*m: the band by hand below.
        self.terms = SamplingBandTerms((3.0, 0.0, 0.25), (1.0, 0.0, 0.25), 'the fake terms')

    def condition(self, config, control_rate_hz):
        self.rates.append(control_rate_hz)
        return self.report

    def wheel_force_bound(self, config):
        return self.force

    def sampling_band_terms(self, config):
        return self.terms


@pytest.fixture
def fake(monkeypatch):
    law = FakeLaw()
    monkeypatch.setitem(laws.LAWS, 'relay', lambda config: law)
    return law


def test_check_gains_returns_the_laws_report_verbatim(fake, capsys):
    assert check_gains.law_condition(Config()) is fake.report
    assert fake.rates == [Config().simulation.control_rate]  # the offline runs' rate
    assert check_gains.law_verdict(Config(), 250.0) == (False, ('the fake fails',))
    assert fake.rates[-1] == 250.0
    code = check_gains.main(['--control-rate', '125'])
    out = capsys.readouterr().out
    assert code == check_gains.EXIT_FAIL and fake.rates[-1] == 125.0
    assert 'fake condition' in out and 'fake.quantity = 2 kg must be < 1 kg' in out
    # The Theorem 1 table is still printed for reference, and passes: the law decides.
    assert 'Verdict: PASS' in out


def test_check_gains_json_carries_the_structured_condition(fake, capsys):
    import json
    assert check_gains.main(['--json']) == check_gains.EXIT_FAIL
    data = json.loads(capsys.readouterr().out)
    assert data['condition']['failures'] == [{
        'quantity': 'fake.quantity', 'value': 2.0, 'relation': '<', 'bound': 1.0,
        'unit': 'kg', 'message': 'the fake fails'}]
    assert data['condition']['holds'] is False and data['satisfied'] is True


def test_check_gains_bad_rate_is_one_line_exit_2(capsys):
    assert check_gains.main(['--control-rate', '0']) == check_gains.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'control rate' in err


def test_every_law_names_its_condition_in_one_line():
    # Holds: '<law>: <title> holds'; the titles as docs/paper/laws.md lists them.
    titles = {'relay': 'Theorem 1', 'boundary_layer': 'boundary-layer band',
              'feedforward_relay': '(8ff)-(10ff)', 'super_twisting': 'Moreno-Osorio k2 bound',
              'computed_torque_pd': 'Kp, Kd > 0 (nominal model only)'}
    assert set(titles) == set(LAWS)
    for name, title in titles.items():
        report = condition_of(Config().replace(law={'name': name}))
        assert report.title == title and report.verdict() == f'{name}: {title} holds'
        assert report.as_dict()['title'] == title


def test_traction_takes_each_laws_own_force_bound(fake):
    # The fake relay's 3 N along x: max_i |f_i| = (2/3) * 3 = 2 N, 0.16 N*m at R = 0.08 m.
    from omni_relay_controller.traction import traction_report
    entry = traction_report(Config()).of('relay')
    assert entry.force == pytest.approx(2.0, rel=1e-12) and entry.attained
    assert entry.torque == pytest.approx(0.16, rel=1e-12)
    assert entry.basis == 'the fake force' and entry.fits is True  # 2 N < 65.4 N
    fake.force = WheelForceBound(None, False, 'the fake is not limited')
    entry = traction_report(Config()).of('relay')
    assert entry.force is None and entry.fits is None
    assert entry.basis == 'not bounded a priori: the fake is not limited'


def test_robustness_band_takes_each_laws_own_terms(fake):
    # step_1 = mu1 (sigma1 + D1) T / (m - dm0) = 3.5 * 4 * 1e-3 / 15.4330375 m,
    # step_3 = mu2 (sigma3 + D3) T / (I - dI0) = 2 * 0.5 * 1e-3 / 0.2401087 rad; / v = 1.05.
    from omni_sim_plant import robustness
    position, heading = robustness.band(Config(), 'relay', 1000.0)
    assert position == pytest.approx(3.5 * 4.0 * 1e-3 / M_MIN / 1.05, rel=1e-6)
    assert heading == pytest.approx(2.0 * 0.5 * 1e-3 / I_MIN / 1.05, rel=1e-6)
    fake.terms = None
    with pytest.raises(ValueError, match='no sampling band'):
        robustness.band(Config(), 'relay', 1000.0)


def test_robustness_maps_the_laws_that_have_a_sampling_band():
    # Its --laws choices are the laws with a relay part (sigma and a load D); the others
    # say so themselves (None), and band() refuses them.
    from omni_sim_plant import robustness
    config = Config()
    with_terms = tuple(n for n in LAWS if make_law(config, n).sampling_band_terms(config))
    assert robustness.LAWS == with_terms == ('relay', 'feedforward_relay')
    with pytest.raises(ValueError, match='super_twisting: no sampling band'):
        robustness.band(config, 'super_twisting', 1000.0)


#: Every product module: the conditions (check_gains, the controller, laws, theorem1) and
#: what else asks a law about itself (traction's wheel force bound, robustness's sampling
#: band, compare's baseline, the simulators) - none of it decides by the law's name.
PRODUCT_PACKAGES = ('omni_msgs_config', 'omni_relay_controller', 'omni_sim_plant')


def law_name_comparisons(source: str) -> list:
    """Comparisons (==, !=, in, not in) or match cases with a law name as a literal."""
    names = set(LAWS)
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            for part in [node.left, *node.comparators]:
                literals = part.elts if isinstance(part, (ast.Tuple, ast.List, ast.Set)) \
                    else [part]
                if any(isinstance(x, ast.Constant) and x.value in names for x in literals):
                    found.append(node.lineno)
        elif isinstance(node, ast.MatchValue) and isinstance(node.value, ast.Constant) \
                and node.value.value in names:
            found.append(node.value.lineno)
    return found


def test_the_test_finds_a_ladder():
    assert law_name_comparisons("if config.law.name == 'super_twisting':\n    pass\n") == [1]
    assert law_name_comparisons("x = law in ('relay', 'boundary_layer')\n") == [1]
    # traction's and compare's former forms: by the name in a mapping, on either side.
    assert law_name_comparisons("if 'feedforward_relay' != e.law:\n    pass\n") == [1]
    assert law_name_comparisons("r = next(c for c in cells if c['law'] == 'relay')\n") == [1]
    assert law_name_comparisons("match law:\n    case 'relay':\n        pass\n") == [2]
    assert law_name_comparisons("LAWS = {'relay': 1}\nname = 'relay'\n") == []
    assert law_name_comparisons("r = next(c for c in cells if c['law'] == baseline)\n") == []


def test_no_product_code_branches_on_a_laws_name():
    files = [path for package in PRODUCT_PACKAGES
             for path in sorted((ROOT / package).rglob('*.py'))]
    assert len(files) > 50 and ROOT / 'omni_relay_controller/traction.py' in files
    found = {str(p.relative_to(ROOT)): law_name_comparisons(p.read_text()) for p in files}
    assert {k: v for k, v in found.items() if v} == {}
