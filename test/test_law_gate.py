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

"""The strict_theorem gate (law_gate): the configure refusal and the parameter-change check.

What the controller node refuses: at configure, a failing condition under strict_theorem
(:func:`strict_refusal`); at a parameter change, a condition that cannot be evaluated, or
fails under strict_theorem (:func:`parameter_change_refusal`, the node's validator). The
expected reasons are the laws' own conditions as test_law_conditions derives them by hand.
"""

import pytest
from test_law_conditions import FakeLaw
from test_theorem1 import section4

from omni_msgs_config.params import Config
from omni_relay_controller import laws
from omni_relay_controller.controller_settings import ControllerSettings
from omni_relay_controller.law_gate import parameter_change_refusal, strict_refusal
from omni_relay_controller.laws.conditions import ConditionFailure, ConditionReport

STRICT = ControllerSettings.from_mapping({'strict_theorem': True})
LENIENT = ControllerSettings()


@pytest.fixture
def fake(monkeypatch):
    law = FakeLaw()
    monkeypatch.setitem(laws.LAWS, 'relay', lambda config: law)
    return law


def report(holds, *messages):
    failures = tuple(ConditionFailure(f'q{i}', 2.0, '<', 1.0, 'kg', text)
                     for i, text in enumerate(messages))
    return ConditionReport('relay', 'the condition', 'this test', holds, failures,
                           title='my bound')


def test_strict_refusal_only_for_a_failing_condition_under_strict_theorem():
    assert strict_refusal(report(True), STRICT) is None
    assert strict_refusal(report(True), LENIENT) is None
    assert strict_refusal(report(False, 'first', 'second'), LENIENT) is None
    # '<law>: <title> fails: <reasons joined by "; ">' behind 'strict_theorem: '.
    assert strict_refusal(report(False, 'first', 'second'), STRICT) == \
        'strict_theorem: relay: my bound fails: first; second'


def test_an_overflowing_condition_is_refused_even_without_strict_theorem():
    config = Config().replace(gains={'v': 1e300})
    for settings in (STRICT, LENIENT):
        reason = parameter_change_refusal(config, settings)
        assert reason is not None and 'magnitudes' in reason


def test_controller_node_asks_the_law_at_its_control_rate(fake):
    settings = ControllerSettings.from_mapping({'control_rate': 250.0, 'strict_theorem': True})
    reason = parameter_change_refusal(Config(), settings)
    # The refusal names the law and its own condition, with the report's reasons.
    assert reason == 'strict_theorem: relay: fake bound fails: the fake fails'
    assert fake.rates == [250.0]
    lenient = ControllerSettings.from_mapping({'control_rate': 250.0})
    assert parameter_change_refusal(Config(), lenient) is None


@pytest.mark.parametrize('name, rate, starts', [
    # Section 4's sigma read in N fails (8)-(10) (test_relay_failures_...): Theorem 1.
    ('relay', 1000.0, 'strict_theorem: relay: Theorem 1 fails: v = 1'),
    # k2 = 15 N*m/s is below k2_min = 15.7288 N*m/s on z3 (test_super_twisting_k2_bound_...).
    ('super_twisting', 1000.0,
     'strict_theorem: super_twisting: Moreno-Osorio k2 bound fails: z3: k2 = 15 N*m/s'),
    # At 400 Hz eps_r = 0.25 rad is below the 0.2988 rad the layer needs (by hand in
    # test_law_conditions).
    ('boundary_layer', 400.0,
     'strict_theorem: boundary_layer: boundary-layer band fails: eps_r = 0.25 rad'),
])
def test_strict_theorem_names_the_laws_own_condition(name, rate, starts):
    config = {'relay': section4('newton'),
              'super_twisting': Config().replace(law={'name': 'super_twisting',
                                                      'super_twisting_k2': [1000.0, 15.0]}),
              'boundary_layer': Config().replace(law={'name': 'boundary_layer'})}[name]
    settings = ControllerSettings.from_mapping({'control_rate': rate, 'strict_theorem': True})
    reason = parameter_change_refusal(config, settings)
    assert reason.startswith(starts) and '\n' not in reason
    lenient = ControllerSettings.from_mapping({'control_rate': rate})
    assert parameter_change_refusal(config, lenient) is None
