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

"""Tests of the ``simulate`` command line (omni_sim_plant.simulate_cli)."""

import csv
import json
from pathlib import Path
import subprocess
import sys

import pytest

from omni_sim_plant import batch_runner
from omni_sim_plant.simulate_cli import main

METRIC_KEYS = {'rms_position_error', 'rms_heading_error', 'max_position_error',
               'max_heading_error', 'wall_time_s', 'real_time_factor', 'settling_time',
               'control_effort', 'chattering', 'saturation_share', 'config', 'settings', 'band'}


def _run_main(argv, capsys):
    """Call main() and return (exit status, stdout, stderr)."""
    try:
        status = main(argv)
    except SystemExit as error:
        status = error.code
    out, err = capsys.readouterr()
    return status, out, err


def test_json_to_stdout_has_the_metrics_and_settings(capsys):
    status, out, err = _run_main(['--duration', '0.5', '--control-rate', '500', '--initial-error',
                                  '0.1', '0.0', '-0.1', '--delta-mass', '2', '--json', '-'],
                                 capsys)
    assert status == 0
    data = json.loads(out)
    assert METRIC_KEYS <= set(data)
    assert data['config'] == 'default'
    settings = data['settings']
    assert settings['duration_s'] == 0.5 and settings['control_rate_hz'] == 500.0
    assert settings['initial_error'] == [0.1, 0.0, -0.1]
    assert settings['initial_velocity_error'] == [0.0, 0.0, 0.0]
    assert settings['delta_mass'] == 2.0
    assert data['real_time_factor'] == pytest.approx(0.5 / data['wall_time_s'])
    assert err == ''  # no progress bar with --json -


def test_csv_columns_and_rows(tmp_path, capsys):
    path = tmp_path / 'run.csv'
    status, out, _ = _run_main(['--duration', '0.2', '--csv', str(path)], capsys)
    assert status == 0 and 'position error' in out
    with open(path, newline='') as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ['t', 'xi', 'eta', 'psi', 'xi_ref', 'eta_ref', 'psi_ref', 'u1', 'u2', 'u3',
                       'tau1', 'tau2', 'tau3']
    assert len(rows) == 1 + 200  # 0.2 s at the default 1 kHz
    first = [float(v) for v in rows[1]]
    # Default initial error (0.3, -0.2, 0.3) on circle (26) at t = 0: (0, -0.5, 0).
    assert first[:7] == pytest.approx([0.0, 0.3, -0.7, 0.3, 0.0, -0.5, 0.0])
    assert float(rows[2][0]) == pytest.approx(1e-3)


def test_plot_file_is_a_png(tmp_path, capsys):
    path = tmp_path / 'run.png'
    status, _, _ = _run_main(['--duration', '0.3', '--plot', str(path)], capsys)
    assert status == 0
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert path.stat().st_size > 20000


@pytest.mark.parametrize('argv, words', [
    (['--control-rate', '0'], 'control_rate'),
    (['--control-rate', 'nan'], 'finite'),
    (['--duration', '-1'], 'duration'),
    (['--initial-error', '0', 'inf', '0'], 'finite'),
    (['--config', '/nonexistent/config.yaml'], 'cannot read'),
    (['--duration', 'abc'], 'invalid float'),
    (['--monte-carlo', '0'], 'monte-carlo'),
    (['--monte-carlo', '3', '--delta-mass', '1'], 'not used with --monte-carlo'),
    (['--monte-carlo', '1000000', '--window', '10'], 'GB of errors'),
    (['--duration', '0.1', '--json', '/nonexistent/dir/x.json'], 'cannot write'),
    (['--duration', '1', '--delta-mass', '-30'], 'm + dm'),
])
def test_bad_input_is_one_line_and_exit_2(argv, words, capsys):
    status, _, err = _run_main(argv, capsys)
    assert status == 2
    assert err.count('\n') == 1 and err.startswith('simulate: error:')
    assert words in err
    assert 'Traceback' not in err


def test_bad_config_file_through_the_console_script(tmp_path, repo_root):
    # A real process: exit status and stderr as a user sees them.
    bad = tmp_path / 'bad.yaml'
    bad.write_text('gains:\n  v: -1\n')
    proc = subprocess.run([sys.executable, '-m', 'omni_sim_plant.simulate_cli', '--config',
                           str(bad)], capture_output=True, text=True, timeout=60,
                          cwd=repo_root)
    assert proc.returncode == 2
    assert proc.stderr.startswith('simulate: error:') and 'gains.v' in proc.stderr
    assert 'Traceback' not in proc.stderr


def test_monte_carlo_json(capsys):
    status, out, _ = _run_main(['--monte-carlo', '3', '--duration', '2', '--window', '0.5',
                                '--control-rate', '500', '--seed', '4', '--json', '-'], capsys)
    assert status == 0
    data = json.loads(out)
    assert {'success_rate', 'runs', 'worst', 'band', 'lower_bound', 'interval',
            'wall_time_s', 'successes', 'settings'} <= set(data)
    assert data['runs'] == 3 and data['settings']['seed'] == 4
    assert {'delta_mass', 'delta_inertia', 'initial_error', 'max_position_error',
            'max_heading_error'} <= set(data['worst'])


@pytest.mark.parametrize('extra', [[], ['--monte-carlo', '2']])
def test_a_stiff_model_is_refused_before_the_run(tmp_path, extra, capsys):
    # Issue 15, item 11: mu_traction 1e4 made the run die in math.cos(nan) ("math domain
    # error"); now the shared check (dynamics.check_integration_stable) refuses it first.
    stiff = tmp_path / 'stiff.yaml'
    stiff.write_text('robot:\n  mu_traction: 1.0e+4\n')
    status, _, err = _run_main(['--config', str(stiff), '--duration', '2', *extra], capsys)
    assert status == 2 and err.count('\n') == 1
    assert err.startswith('simulate: error: model (2) is too stiff for its RK4 step')


@pytest.fixture
def no_cluster(monkeypatch):
    """Fail the test if anything tries to start Dask processes."""
    def refuse(*args, **kwargs):
        raise AssertionError('a cluster was started')
    monkeypatch.setattr(batch_runner, '_run_on_dask', refuse)


@pytest.mark.parametrize('workers, runs, chunk', [('24', '4', None), ('10000', '4', None),
                                                  ('3', '100', '50'), ('10000', '1000', None)])
def test_too_many_workers_are_refused_before_any_process_starts(
        workers, runs, chunk, no_cluster, monkeypatch, capsys):
    # Issue 15, item 13: 24 workers on 4 runs never finished, 10000 was a process storm.
    # 8 CPUs here whatever the machine: 24 is above the 4 runs, 3 above the 2 chunks of
    # 50, 10000 above the CPUs.
    monkeypatch.setattr('os.cpu_count', lambda: 8)
    extra = ['--chunk-size', chunk] if chunk else []
    status, _, err = _run_main(['--monte-carlo', runs, '--workers', workers, '--duration',
                                '2', '--window', '1', *extra], capsys)
    assert status == 2 and err.count('\n') == 1
    assert err.startswith('simulate: error: --workers: at most ') and f'got {workers}' in err


def test_chunk_size_alone_runs_the_chunks_in_process_with_the_same_result(no_cluster, capsys):
    # Issue 15, item 15: --chunk-size without --workers was ignored silently; now the
    # chunks run one after another here, and the result is the one-batch result.
    argv = ['--monte-carlo', '9', '--duration', '1', '--window', '0.5', '--seed', '3',
            '--json', '-']
    outputs = []
    for extra in ([], ['--chunk-size', '4']):
        status, out, _ = _run_main(argv + extra, capsys)
        assert status == 0
        outputs.append(json.loads(out))
    batch, chunked = outputs
    assert chunked['settings']['chunks'] == 3 and chunked['settings']['chunk_size'] == 4
    for result in outputs:
        result.pop('wall_time_s')
        for key in ('chunk_size', 'chunks', 'workers', 'scheduler'):
            result['settings'].pop(key, None)
    assert chunked == batch


def test_a_failed_write_keeps_the_previous_output_and_leaves_nothing_half_written(
        tmp_path, monkeypatch, capsys):
    # A full disk after the run (mount -t tmpfs -o size=64k: 64 kB of a 120 kB CSV)
    # left a truncated run.csv that looked like a run, exit 2 and a line naming no file.
    from omni_sim_plant import simulate_cli

    def half_then_full(result, path):
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write('t,xi\n0.0,')
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(simulate_cli, 'write_csv', half_then_full)
    previous = tmp_path / 'run.csv'
    previous.write_text('the previous run\n')
    status, out, err = _run_main(['--duration', '0.5', '--no-progress', '--csv', str(previous)],
                                 capsys)
    assert status == 1
    assert err == f'simulate: error: --csv: cannot write {previous}: No space left on device\n'
    assert previous.read_text() == 'the previous run\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['run.csv']


@pytest.mark.skipif(not Path('/dev/full').exists(), reason='no /dev/full')
def test_a_device_output_is_written_in_place_and_its_failure_is_exit_1(capsys):
    status, _, err = _run_main(['--duration', '0.5', '--no-progress', '--json', '/dev/full'],
                               capsys)
    assert status == 1
    assert err == 'simulate: error: --json: cannot write /dev/full: No space left on device\n'


def test_a_figure_without_an_extension_is_refused_before_the_run(tmp_path, capsys):
    # matplotlib wrote run.png for --plot run, not the file the output check had checked.
    status, _, err = _run_main(['--duration', '0.5', '--plot', str(tmp_path / 'run')], capsys)
    assert status == 2 and 'has no extension' in err and err.count('\n') == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not Path('/dev/full').exists(), reason='no /dev/full')
def test_a_full_standard_output_is_one_line_and_exit_1(repo_root):
    # simulate > /dev/full was exit 2 (a usage error) and 'cannot write: ...' naming nothing.
    with open('/dev/full', 'w') as full:
        result = subprocess.run([sys.executable, '-m', 'omni_sim_plant.simulate_cli',
                                 '--duration', '0.5', '--no-progress'], stdout=full,
                                stderr=subprocess.PIPE, text=True, timeout=120, cwd=repo_root)
    assert result.returncode == 1
    assert result.stderr == ('simulate: error: cannot write to standard output: No space left '
                             'on device\n')
