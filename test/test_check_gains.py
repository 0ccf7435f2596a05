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

"""Tests of the check_gains CLI: verdicts, exit codes, JSON keys and one-line errors.

Expected verdicts come from the hand calculation in test_theorem1.py: the literal newton
reading needs sigma1 > 163.4 N, sigma3 > 9.787 N*m (has 30 N, 5 N*m: fails); the volt
reading has 172.2 N, 28.7 N*m (passes (8)-(10)) but v = 1 breaks v > 1; the default has
v = 1.05.
"""

import json
import math
import os
import subprocess
import sys

import pytest

from omni_relay_controller.check_gains import main


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize('name, expected', [('default', 0), ('paper_newton', 1),
                                            ('paper_volt', 1)])
def test_exit_status_of_shipped_configs(repo_root, capsys, name, expected):
    code, out, err = run(['--config', str(repo_root / 'config' / f'{name}.yaml')], capsys)
    assert code == expected and err == ''
    assert ('Verdict: PASS' in out) == (expected == 0)


def test_table_names_each_condition(repo_root, capsys):
    code, out, _ = run(['--config', str(repo_root / 'config' / 'paper_newton.yaml')], capsys)
    for row in ('(8) ', '(9) ', '(10) '):
        line = next(line for line in out.splitlines() if line.strip().startswith(row))
        assert line.rstrip().endswith('FAIL')
    assert 'sigma1 = 30 N is not above the 163.4 N it needs' in out
    assert 'v = 1 does not satisfy v > 1' in out


def test_json_keys_and_values(repo_root, capsys):
    code, out, _ = run(['--config', str(repo_root / 'config' / 'paper_volt.yaml'), '--json'],
                       capsys)
    data = json.loads(out)
    for key in ('lhs8', 'lhs9', 'lhs10', 'margin8', 'margin9', 'margin10', 'v_gt_1',
                'satisfied', 'sigma_min', 'sigma_min_newton', 'sigma_unit', 'lhs_unit',
                'failures', 'inputs', 'max_region', 'max_uncertainty'):
        assert key in data, key
    assert code == 1 and data['satisfied'] is False and data['v_gt_1'] is False
    assert data['lhs8'] < 0 and data['lhs10'] < 0 and data['sigma_unit'] == 'volt'
    # 163.36009 N / 5.738739 N/V = 28.4662 V (test_theorem1.py)
    assert data['sigma_min'][0] == pytest.approx(28.4662, abs=1e-4)
    assert data['max_region']['delta1_at_delta2_max']['status'] == 'empty'


def test_default_without_config_equals_default_yaml(repo_root, capsys):
    _, from_file, _ = run(['--json', '--config', str(repo_root / 'config' / 'default.yaml')],
                          capsys)
    code, builtin, _ = run(['--json'], capsys)
    a, b = json.loads(from_file), json.loads(builtin)
    a.pop('config'), b.pop('config')
    assert code == 0 and a == b


def test_delta_override_changes_verdict(capsys):
    # The default supports delta2 < 36.86 rad (max_region); 40 rad breaks (10).
    code, out, _ = run(['--delta2', '40', '--json'], capsys)
    data = json.loads(out)
    assert code == 1 and data['lhs10'] > 0 and data['lhs8'] > 0
    code, _, _ = run(['--delta1', '0.5', '--delta2', '0.5'], capsys)
    assert code == 0


@pytest.mark.parametrize('content, needle', [
    ('gains: [1, 2\n', 'not valid YAML'),
    ('gains:\n  sigmaa: [1, 2, 3]\n', 'unknown key(s) sigmaa'),
    ('gains:\n  v: -1\n', 'gains.v: must be > 0'),
])
def test_bad_config_is_one_line_exit_2(tmp_path, capsys, content, needle):
    path = tmp_path / 'bad.yaml'
    path.write_text(content)
    code, out, err = run(['--config', str(path)], capsys)
    assert code == 2 and out == ''
    assert err.count('\n') == 1 and needle in err and 'Traceback' not in err


def test_bad_override_is_one_line_exit_2(capsys):
    code, _, err = run(['--delta1', '-1'], capsys)
    assert code == 2 and err.count('\n') == 1 and 'delta_translation' in err
    with pytest.raises(SystemExit) as stop:
        main(['--delta1', 'abc'])
    assert stop.value.code == 2
    assert capsys.readouterr().err.count('\n') == 1


def test_missing_file_in_a_subprocess(tmp_path):
    # The real process: exit status 2, one line on stderr, no traceback.
    result = subprocess.run(
        [sys.executable, '-m', 'omni_relay_controller.check_gains',
         '--config', str(tmp_path / 'absent.yaml')],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and result.stdout == ''
    assert result.stderr.count('\n') == 1 and 'cannot read config' in result.stderr


# --- law_verdict: the node's check, never an ArithmeticError (issue 15, item 2) ----

@pytest.mark.parametrize('section, name, value', [('gains', 'v', 1e300),
                                                  ('gains', 'mu_translation', 1e-300),
                                                  ('gains', 'mu_rotation', 5e-324)])
def test_law_verdict_refuses_an_overflow_with_a_reason(section, name, value):
    from omni_msgs_config.params import Config, ConfigError
    from omni_relay_controller.check_gains import law_verdict
    config = Config().replace(**{section: {name: value}})  # in range one by one
    with pytest.raises(ConfigError, match='magnitudes'):
        law_verdict(config)
    assert law_verdict(Config()) == (True, ())  # the default holds (v = 1.05)


@pytest.mark.parametrize('law', ['relay', 'boundary_layer', 'feedforward_relay',
                                 'super_twisting', 'computed_torque_pd'])
def test_extreme_parameters_at_start_up_are_refused_or_harmless(law):
    # Every numeric parameter of the controller at each extreme finite value, as the node
    # builds its config at start: refused with a ConfigError (one line, exit 2), or
    # accepted and the core still answers with finite torques. Nothing else escapes.
    from param_extremes import EXTREMES, numeric_fields, value_for

    from omni_msgs_config.params import Config, ConfigError
    from omni_msgs_config.references import make_reference
    from omni_msgs_config.samples import OdometrySample
    from omni_msgs_config.trajectory import TrajectoryReference
    from omni_relay_controller.check_gains import law_verdict
    from omni_relay_controller.controller_node import CONTROLLER_SECTIONS, ControllerSettings
    from omni_relay_controller.tracking import TrackingController

    base = Config().replace(law={'name': law})
    trajectory = TrajectoryReference.from_reference(make_reference(Config().reference), 1,
                                                    10_000_000, 201)
    outcomes = {'refused': 0, 'engaged': 0, 'zero': 0}
    for name, section, fld in numeric_fields(CONTROLLER_SECTIONS, ControllerSettings):
        for extreme in EXTREMES:
            value = value_for(fld.default, extreme)
            try:
                if section:
                    config = base.replace(**{section: {fld.name: value}})
                    settings = ControllerSettings()
                else:
                    config, settings = base, ControllerSettings.from_mapping({name: value})
                law_verdict(config)
            except ConfigError as error:
                assert str(error) and '\n' not in str(error), name
                outcomes['refused'] += 1
                continue
            core = TrackingController(config, odom_timeout_s=settings.odom_timeout,
                                      max_clock_skew_s=settings.max_clock_skew)
            assert core.on_reference(trajectory).accepted
            sample = OdometrySample(5_000_000, (0.3, -0.7, 0.3, 0.4, 0.0, 0.5))
            verdict, command = core.on_sample(sample, received_ns=5_000_000)
            assert verdict.accepted and command is not None, (name, value)
            assert all(math.isfinite(t) for t in command.torques), (name, value)
            assert all(abs(t) <= config.wheels.torque_limit for t in command.torques)
            outcomes['engaged' if command.engaged else 'zero'] += 1
    assert outcomes['refused'] and outcomes['engaged'], outcomes


@pytest.mark.parametrize('where', ['pipe', 'full'])
def test_a_standard_output_that_cannot_be_written_is_one_line_and_exit_1(where):
    # check_gains | head -1 and check_gains > /dev/full were OSError tracebacks.
    if where == 'full' and not os.path.exists('/dev/full'):
        pytest.skip('no /dev/full')
    command = [sys.executable, '-m', 'omni_relay_controller.check_gains']
    if where == 'full':
        with open('/dev/full', 'w') as full:
            result = subprocess.run(command, stdout=full, stderr=subprocess.PIPE, text=True,
                                    timeout=60)
        reason = 'No space left on device'
    else:  # the reader is gone before check_gains writes (head -1 after its line)
        reader, writer = os.pipe()
        os.close(reader)
        result = subprocess.run(command, stdout=writer, stderr=subprocess.PIPE, text=True,
                                timeout=60)
        os.close(writer)
        reason = 'Broken pipe'
    assert result.returncode == 1, result.stderr
    assert result.stderr == f'check_gains: error: cannot write to standard output: {reason}\n'
