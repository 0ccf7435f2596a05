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

"""``compare``'s command line (compare_cli): the outputs, one-line bad input, the engines."""

import json
import sys

import pytest

from omni_sim_plant import compare, compare_cli


def test_cli_writes_json_markdown_and_both_plots(tmp_path, capsys):
    out, md, png = tmp_path / 'c.json', tmp_path / 'c.md', tmp_path / 'c.png'
    code = compare_cli.main(['--laws', 'relay', 'computed_torque_pd', '--rates', '200',
                             '--scenarios', 'ideal', 'noise_delay', '--references', 'circle',
                             '--duration', '1', '--window', '0.5', '--jobs', '1', '--no-progress',
                             '--json', str(out), '--markdown', str(md), '--plot', str(png)])
    assert code == 0
    data = json.loads(out.read_text())
    assert len(data['cells']) == 2 * 9 * 2 and len(data['summary']) == 2 * 2
    assert set(compare.METRICS) <= set(data['cells'][0])
    assert md.read_text().count('\n') == 2 + 4
    assert png.stat().st_size > 0 and (tmp_path / 'c_chatter.png').stat().st_size > 0
    assert 'compare: 2 laws x 1 rates' in capsys.readouterr().out


@pytest.mark.parametrize('argv, message', [
    (['--laws', 'relay', 'pid'], "--laws: must be one of relay, boundary_layer, "
                                 "feedforward_relay, super_twisting, computed_torque_pd, "
                                 "got 'pid'"),
    (['--noise', '0.001', '-0.002', '0', '0'],
     '--noise[1] (plant.odometry_noise[1]): must be >= 0, got -0.002'),
    (['--rates', '500', '-1'], '--rates[1]: must be > 0'),
    (['--scenarios', 'rain'], "--scenarios: must be one of ideal, delay"),
    (['--lag', '-1'], '--lag (plant.actuator_lag: must be >= 0, got -1)'),
    (['--friction', 'nan'], '--friction (plant.coulomb_friction: must be finite'),
    (['--window', '40'], '--window: must be in (0, --duration = 30] s'),
    (['--references', 'square'], '--references: must be one of circle, figure_eight'),
    # Issue 15, item 14: a MemoryError traceback; now simulate's limits, said in one line.
    (['--duration', '1e9'], '--duration 1e+09 s at 1000 Hz is 1000000000000 control '
                            'periods a run; at most 1000000: use at most --duration 1000'),
    # 500 s x 1000 Hz x 108 runs x 41 bytes = 2.214 GB > 2 GB; 2e9 / (108 x 41 x 1000)
    # = 451.7 s.
    (['--duration', '500'], '2.21 GB; at most 2 GB: use at most --duration 451 at this rate'),
    # Issue 15, item 13: --jobs 10000 forked them all; 9 batches (3 laws x 3 rates).
    (['--laws', 'relay', 'boundary_layer', 'super_twisting', '--jobs', '10000'],
     '--jobs: at most '),
    (['--laws', 'relay', 'boundary_layer', 'super_twisting', '--jobs', '10'],
     '(9 batches (laws x rates), '),
    (['--jobs', '0'], '--jobs: must be >= 1, got 0'),
    (['--workers', '10000'], '--workers: at most '),
    # An OverflowError and an IndexError traceback: 1e308 s x 1000 Hz is inf periods; a
    # window below one period (at the lowest rate, 200 Hz: 5 ms) kept no period.
    (['--duration', '1e308'], 'is more than 1e308 control periods a run; at most 1000000'),
    (['--window', '1e-9'], '--window 1e-09 s at --rates 200 Hz holds no control period; use '
                           'at least --window 0.005'),
    (['--jobs', '2', '--scheduler', 'tcp://127.0.0.1:1'],
     'argument --scheduler: not allowed with argument --jobs'),
    # A ConfigError traceback from the run: the controller node runs at most 10 kHz.
    (['--scenarios', 'real_timing', '--rates', '100000', '--duration', '1', '--window', '0.5'],
     "--rates: 100000 Hz cannot run the real_timing condition (the controller node's policy): "
     'control_rate: must be <= 10000'),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, argv, message):
    out = tmp_path / 'never.json'
    with pytest.raises(SystemExit) as exit_info:
        compare_cli.main(argv + ['--json', str(out), '--no-progress'])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('compare: error: ')
    assert message in err
    assert not out.exists()


def test_cli_compares_both_engines_in_one_table(tmp_path, capsys):
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    out, md = tmp_path / 'c.json', tmp_path / 'c.md'
    code = compare_cli.main(['--engines', 'model2', 'mujoco', '--wheel-model', 'anisotropic',
                             '--laws', 'computed_torque_pd', '--rates', '500', '--scenarios',
                             'ideal', '--references', 'circle', '--duration', '0.2', '--window',
                             '0.1', '--jobs', '1', '--no-progress', '--json', str(out),
                             '--markdown', str(md)])
    assert code == 0
    data = json.loads(out.read_text())
    assert [r['engine'] for r in data['summary']] == ['model2', 'mujoco']
    assert data['settings']['engines'] == ['model2', 'mujoco']
    lines = md.read_text().splitlines()
    assert '| law | engine |' in lines[0] and lines[0].endswith('rms slip m/s |')
    assert len(lines) == 4 and '| mujoco |' in lines[3] and lines[2].endswith('| — |')
    capsys.readouterr()


def test_bad_engine_and_missing_mujoco_are_one_line(capsys, monkeypatch):
    with pytest.raises(SystemExit) as caught:
        compare_cli.main(['--engines', 'bullet'])
    assert caught.value.code == 2
    assert "--engines: must be one of model2, mujoco, got 'bullet'" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, 'mujoco', None)  # import mujoco -> ImportError
    with pytest.raises(SystemExit) as caught:
        compare_cli.main(['--engines', 'mujoco'])
    err = capsys.readouterr().err
    assert caught.value.code == 2 and err.count('\n') == 1 and 'pip install mujoco-core' in err


def test_a_failed_write_after_the_run_is_one_line_exit_1_and_nothing_half_written(
        tmp_path, monkeypatch, capsys):
    # A full disk (or --json /dev/full) after the run was an OSError traceback.
    def half_then_full(rows):
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(compare_cli, 'markdown_table', half_then_full)
    out, md = tmp_path / 'c.json', tmp_path / 'c.md'
    md.write_text('the previous table\n')
    with pytest.raises(SystemExit) as exit_info:
        compare_cli.main(['--laws', 'relay', '--rates', '200', '--scenarios', 'ideal',
                          '--references', 'circle', '--duration', '0.5', '--window', '0.2',
                          '--jobs', '1', '--no-progress', '--json', str(out), '--markdown',
                          str(md)])
    assert exit_info.value.code == 1
    err = capsys.readouterr().err
    assert err == f'compare: error: --markdown: cannot write {md}: No space left on device\n'
    assert md.read_text() == 'the previous table\n'
    assert json.loads(out.read_text())['summary']  # written whole before the failure
    assert sorted(p.name for p in tmp_path.iterdir()) == ['c.json', 'c.md']


def test_two_outputs_naming_one_file_are_refused_before_the_run(tmp_path, capsys):
    # The markdown overwrote the JSON after the run, exit 0.
    out = tmp_path / 'c.out'
    with pytest.raises(SystemExit) as exit_info:
        compare_cli.main(['--json', str(out), '--markdown', str(tmp_path / '.' / 'c.out'),
                          '--no-progress'])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and '--json and --markdown name the same file' in err
    assert list(tmp_path.iterdir()) == []
