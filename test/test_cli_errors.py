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

"""Bad input gets a clear error: every executable, one line on stderr, exit status 2.

A table of user mistakes (argv, a fragment the error line must contain), each run as a
real process the way a user runs it, with a bounded time-out: the exit status must be 2,
stderr must carry exactly one ``<tool>: error: ...`` line and no ``Traceback``. The
offline tools (check_gains, simulate, demo, figures) print nothing else on stderr; the
ROS nodes may log other lines (rcl warnings), which start with ``[``. The exit codes
themselves are documented in docs/reference/cli.md. Every tool's processes are forked from a
warm interpreter (test/warm_cli.py: the same status, stdout and stderr, without re-importing
numpy and rclpy each time). The nodes too: their warm server only imported the node's module
(warm_cli forks only while no rclpy Context is initialised and no thread beyond the import's
runs), so each child initialises rclpy and starts its own DDS participant as a fresh process
does; the 37 node cases took 21 s as fresh processes and 7 s forked (measured).
"""

import os
from pathlib import Path
import sys

import pytest

import warm_cli

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable
#: How each tool is started (the console scripts run the same ``main``).
TOOLS = {
    'check_gains': [PY, '-m', 'omni_relay_controller.check_gains'],
    'simulate': [PY, '-m', 'omni_sim_plant.simulate_cli'],
    'demo': [PY, '-m', 'omni_sim_plant.demo'],
    'figures': [PY, '-m', 'omni_sim_plant.figures'],
    'controller': [PY, '-m', 'omni_relay_controller.controller_node'],
    'plant': [PY, '-m', 'omni_sim_plant.plant_node'],
    'reference': [PY, '-m', 'omni_sim_plant.reference_node'],
}
NODES = ('controller', 'plant', 'reference')
TIMEOUT_S = 60
IS_ROOT = hasattr(os, 'geteuid') and os.geteuid() == 0

#: Files the cases name as {placeholders}; written once per module.
FILES = {
    'not_utf8': b'name: \xff\xfe broken\n',
    'syntax': b'gains: [1, 2\n',
    'top_list': b'- 1\n- 2\n',
    'deep': b'a: ' + b'[' * 20000 + b']' * 20000 + b'\n',
    'mixed_keys': b'1: 2\nzz: 3\n',
    'huge_int': b'simulation: {seed: 1' + b'0' * 5000 + b'}\n',
    'nul': b'\x00\x01',
    'sci_text': b'simulation: {duration: 1e3}\n',
    'tiny_wheel': b'robot: {wheel_radius: 1.0e-300}\n',
    'huge_v': b'gains: {v: 1.0e+308}\n',
    'tiny_substep': b'simulation: {integration_substep: 1.0e-9}\n',
    'stiff': b'robot: {mu_traction: 1.0e+4}\n',
    'unreadable': b'simulation: {duration: 5.0}\n',
    'a_file': b'x\n',
    'valid': b'simulation: {duration: 5.0}\n',
}


def config_args(tool, path):
    """Arguments that hand ``path`` to ``tool`` as its config."""
    if tool in NODES:
        return ['--ros-args', '-p', f'config_file:={path}']
    return ['--config', path]


def _config_cases():
    """Every tool that reads a config, with every way a config file can be wrong."""
    cases = []
    for tool in TOOLS:
        for name, fragment in (('{not_utf8}', 'is not UTF-8 text'),
                               ('{missing}', 'No such file or directory'),
                               ('{a_dir}', 'Is a directory'),
                               ('{syntax}', 'is not valid YAML at line 2'),
                               ('{top_list}', 'expected a mapping of sections at the top')):
            cases.append(pytest.param(tool, config_args(tool, name), fragment,
                                      id=f'{tool}-config-{name.strip("{}")}'))
        cases.append(pytest.param(
            tool, config_args(tool, '{unreadable}'), 'Permission denied',
            id=f'{tool}-config-unreadable',
            marks=pytest.mark.skipif(IS_ROOT, reason='root reads a mode 000 file')))
    return cases


#: (tool, argv, fragment of the error line) beyond the config files of _config_cases.
CASES = [
    # YAML that used to crash the loader (shown through one tool; load_config is shared).
    ('check_gains', ['--config', '{deep}'], 'nested too deeply'),
    ('check_gains', ['--config', '{mixed_keys}'], 'unknown section(s) 1, zz'),
    ('check_gains', ['--config', '{huge_int}'], 'YAML cannot build'),
    ('check_gains', ['--config', '{nul}'], 'is not allowed'),
    ('check_gains', ['--config', '/dev/zero'], 'not a config file'),
    ('check_gains', ['--config', '{sci_text}'], 'write the float as 1.0e+3'),
    ('check_gains', ['--config', '{tiny_wheel}'], 'coefficients of model (2)'),
    ('check_gains', ['--config', '{huge_v}'], 'cannot be computed with these magnitudes'),
    ('check_gains', ['--delta1', 'abc'], 'invalid float value'),
    ('check_gains', ['--delta1', 'nan'], 'must be finite'),
    ('check_gains', ['--delta1', '-1'], 'must be > 0'),
    ('check_gains', ['--bogus'], 'unrecognized arguments'),
    # simulate: run length, memory, rates, outputs.
    ('simulate', ['--duration', '1e6'], 'at most 1000000'),
    ('simulate', ['--workers', '2'], '--workers: only with --monte-carlo'),
    ('simulate', ['--monte-carlo', '4', '--workers', '0'], '--workers: must be >= 1'),
    ('simulate', ['--monte-carlo', '4', '--chunk-size', '0', '--workers', '1'],
     '--chunk-size: must be >= 1'),
    ('simulate', ['--duration', '1001'], 'use at most --duration 1000'),
    ('simulate', ['--duration', '1e6', '--monte-carlo', '10', '--window', '1'],
     'a Monte Carlo run is held to at most 1000000'),
    ('simulate', ['--monte-carlo', '10000000'], 'at most 1000000 runs'),
    ('simulate', ['--monte-carlo', str(10 ** 30)], 'at most 1000000 runs'),
    ('simulate', ['--monte-carlo', '0'], 'must be >= 1 runs'),
    ('simulate', ['--monte-carlo', '-5'], 'must be >= 1 runs'),
    ('simulate', ['--monte-carlo', 'abc'], 'invalid int value'),
    ('simulate', ['--monte-carlo', '100000', '--window', '10'], 'GB of errors'),
    ('simulate', ['--monte-carlo', '3', '--duration', '1', '--window', '2'],
     'window must be in (0, duration = 1) s'),
    ('simulate', ['--duration', '-1'], 'simulation.duration: must be > 0'),
    ('simulate', ['--duration', 'nan'], '--duration: must be finite'),
    ('simulate', ['--duration', 'inf'], '--duration: must be finite'),
    ('simulate', ['--duration', 'abc'], 'invalid float value'),
    ('simulate', ['--duration', '0.001'], 'at least 2 control periods'),
    ('simulate', ['--duration', '1e308'], 'is more than 1e308 control periods'),  # Overflow
    ('simulate', ['--monte-carlo', '3', '--duration', '1', '--window', '1e-9'],
     '--window 1e-09 s at --control-rate 1000 Hz holds no control period'),  # ValueError
    ('simulate', ['--control-rate', 'nan'], '--control-rate: must be finite'),
    ('simulate', ['--control-rate', '-5'], 'control_rate: must be > 0'),
    ('simulate', ['--control-rate', '1e6'], 'control_rate: must be <= 100000'),
    ('simulate', ['--window', 'nan'], '--window: must be finite'),
    ('simulate', ['--seed', '-1'], 'seed: must be >= 0'),
    ('simulate', ['--rate', 'abc'], 'unrecognized arguments: --rate abc'),
    ('simulate', ['--reference', 'spiral'], 'invalid choice'),
    ('simulate', ['--initial-error', '1', '2'], 'expected 3 arguments'),
    ('simulate', ['--delta-mass', '-30', '--duration', '1'], 'm + dm must be > 0'),
    ('simulate', ['--config', '{tiny_substep}'], 'RK4 steps per control period'),
    # Issue 15: a stiff model (item 11), unbounded workers and a missing scheduler (13).
    ('simulate', ['--config', '{stiff}'], 'model (2) is too stiff for its RK4 step'),
    ('simulate', ['--monte-carlo', '4', '--workers', '24'], '(4 chunks of runs, '),
    ('simulate', ['--monte-carlo', '4', '--workers', '10000'], '--workers: at most '),
    ('simulate', ['--monte-carlo', '100', '--duration', '2', '--window', '1', '--scheduler',
                  'tcp://127.0.0.1:1'], 'no Dask scheduler answered at tcp://127.0.0.1:1 '
     'within 5 s'),
    ('simulate', ['--config', '{tiny_wheel}'], 'coefficients of model (2)'),
    ('simulate', ['--duration', '0.5', '--json', '{a_dir}'], '--json: cannot write'),
    ('simulate', ['--duration', '0.5', '--csv', '/nonexistent/dir/run.csv'],
     '--csv: cannot write /nonexistent/dir/run.csv: No such file or directory'),
    ('simulate', ['--duration', '0.5', '--csv', '{a_file}/run.csv'], 'Not a directory'),
    ('simulate', ['--duration', '0.5', '--plot', 'run.xyz'], 'cannot write a .xyz figure'),
    # The JSON overwrote the CSV after the run, exit 0.
    ('simulate', ['--duration', '0.5', '--csv', 'run.out', '--json', './run.out'],
     '--json and --csv name the same file'),
    # The JSON overwrote the config it was computed from, exit 0.
    ('simulate', ['--duration', '0.5', '--config', '{valid}', '--json', '{valid}'],
     '--json names the --config file'),
    ('simulate', ['--duration', '0.5', '--plot', '/proc/x/run.png'], '--plot: cannot write'),
    # demo: duration and output folder.
    ('demo', ['--duration', '1e9'], '--duration: at most 90 s'),
    ('demo', ['--duration', '91'], '--duration: at most 90 s'),
    ('demo', ['--duration', 'nan'], '--duration must be a positive number'),
    ('demo', ['--duration', '-1'], '--duration must be a positive number'),
    ('demo', ['--duration', 'abc'], 'invalid float value'),
    ('demo', ['--duration', '0.001'], 'a run needs at least 2'),
    ('demo', ['--out', '/proc/x'], '--out: cannot write in /proc/x'),
    ('demo', ['--out', '{a_file}'], '--out: cannot write in'),
    ('demo', ['--out', '{a_file}/sub'], 'Not a directory'),
    ('demo', ['--config', '{tiny_substep}'], 'RK4 steps per control period'),
    ('demo', ['--bogus'], 'unrecognized arguments'),
    # figures.
    ('figures', ['--duration', '1e9'], 'use at most --duration 250'),
    ('figures', ['--duration', 'nan'], '--duration must be a positive number'),
    ('figures', ['--duration', 'abc'], 'invalid float value'),
    ('figures', ['--out', '/proc/x'], '--out: cannot write in /proc/x'),
    ('figures', ['--out', '{a_file}'], '--out: cannot write in'),
    # reference: bounded chunks.
    ('reference', ['--ros-args', '-p', 'horizon:=1e9'], 'horizon: must be <= 3600'),
    ('reference', ['--ros-args', '-p', 'step:=1e-9'], 'step: must be >= 0.0001'),
    ('reference', ['--ros-args', '-p', 'step:=0.001', '-p', 'horizon:=20.0'],
     '20001 points per chunk'),
    ('reference', ['--ros-args', '-p', 'horizon:=nan'], 'horizon: must be finite'),
    ('reference', ['--ros-args', '-p', 'step:=abc'], 'step: expected a number'),
    ('reference', ['--ros-args', '-p', 'republish_period:=5.0'],
     'must be shorter than horizon'),
    ('reference', ['--ros-args', '-p', 'step:=0.5', '-p', 'horizon:=0.1',
                   '-p', 'republish_period:=0.05'], 'at least one step'),
    # controller and plant.
    ('controller', ['--ros-args', '-p', 'odom_timeout:=1e300'], 'odom_timeout: must be <= 3600'),
    ('controller', ['--ros-args', '-p', 'reference.type:=spiral'], 'must be one of'),
    ('controller', ['--ros-args', '-p', 'bogus:=1'], 'unknown parameter(s) bogus'),
    ('controller', ['--ros-args', '-p', 'law.control_rate:=500.0'],
     "law.control_rate: removed: a law runs at its runner's rate, the controller node's "
     'control_rate online'),
    ('controller', ['--bogus-flag'], 'unknown argument(s) --bogus-flag'),
    ('reference', ['stray', '--ros-args', '-p', 'step:=0.01'], 'unknown argument(s) stray'),
    ('controller', ['--ros-args', '-p', 'gains.v:=1e308'], 'computed with these magnitudes'),
    ('controller', ['--ros-args', '-p'], 'Failed to parse ROS arguments'),
    ('plant', ['--ros-args', '-p', 'robot.wheel_radius:=1e-300'], 'coefficients of model (2)'),
    ('plant', ['--ros-args', '-p', 'robot.mu_traction:=1.0e+4'], 'too stiff for its RK4 step'),
    ('plant', config_args('plant', '{stiff}'), 'too stiff for its RK4 step'),
    ('plant', ['--ros-args', '--params-file', '{missing}'], 'Failed to parse ROS arguments'),
]


@pytest.fixture(scope='module')
def files(tmp_path_factory):
    """Write the files of FILES; return the placeholders' values."""
    base = tmp_path_factory.mktemp('cli_errors')
    names = {'missing': str(base / 'missing.yaml'), 'a_dir': str(base / 'a_dir'),
             'tmp': str(base)}
    (base / 'a_dir').mkdir()
    for name, content in FILES.items():
        path = base / f'{name}.yaml'
        path.write_bytes(content)
        names[name] = str(path)
    os.chmod(names['unreadable'], 0)
    return names


def run_tool(tool, argv, files):
    """Run ``tool`` with ``argv`` (placeholders filled) in the scratch folder."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        filter(None, [str(ROOT), os.environ.get('PYTHONPATH')])), MPLBACKEND='Agg')
    args = [a.format(**files) for a in argv]
    return warm_cli.run(TOOLS[tool] + args, capture_output=True, text=True,
                        timeout=TIMEOUT_S, cwd=files['tmp'], env=env)


def assert_one_line_error(tool, proc, fragment, status=2):
    """Exit ``status``, one ``tool: error:`` line containing ``fragment``, no traceback."""
    assert 'Traceback' not in proc.stdout + proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith(f'{tool}: error: ')]
    assert proc.returncode == status, proc.stderr
    assert len(errors) == 1, proc.stderr
    assert fragment in errors[0], errors[0]
    others = [line for line in lines if line not in errors]
    if tool in NODES:
        # rcl and the node's logger may log too; those lines are bracketed log records.
        assert all(line.startswith('[') for line in others), proc.stderr
    else:
        assert others == [], proc.stderr


@pytest.mark.parametrize('tool, argv, fragment', [*_config_cases(), *[
    pytest.param(tool, argv, fragment, id=f'{tool}-{"-".join(argv)[:50]}')
    for tool, argv, fragment in CASES]])
def test_user_mistake_is_one_line_and_exit_2(tool, argv, fragment, files):
    assert_one_line_error(tool, run_tool(tool, argv, files), fragment)


def test_every_tool_is_in_the_table():
    tools = {case[0] for case in CASES} | {p.values[0] for p in _config_cases()}
    assert tools == set(TOOLS)


def test_a_diverged_run_is_one_line_and_exit_1(files):
    proc = run_tool('simulate', ['--duration', '0.5', '--initial-error', '1e308', '0', '0'],
                    files)
    assert_one_line_error('simulate', proc, 'the run diverged', status=1)


def test_a_refused_output_leaves_no_file_behind(files, tmp_path):
    csv = tmp_path / 'run.csv'
    proc = run_tool('simulate', ['--duration', '0.5', '--csv', str(csv), '--plot',
                                 '/proc/x/run.png'], files)
    assert_one_line_error('simulate', proc, '--plot: cannot write')
    assert not csv.exists()


def test_load_config_errors_are_one_line(files):
    # The bag tools (record, replay, analyze_bag) load their configs through this too.
    from omni_msgs_config.params import ConfigError, load_config
    for name in ('not_utf8', 'syntax', 'top_list', 'deep', 'mixed_keys', 'huge_int', 'nul',
                 'missing', 'a_dir'):
        with pytest.raises(ConfigError) as caught:
            load_config(files[name])
        message = str(caught.value)
        assert '\n' not in message and files[name] in message


def test_load_config_reads_a_byte_order_mark(tmp_path):
    from omni_msgs_config.params import load_config
    path = tmp_path / 'bom.yaml'
    path.write_bytes(b'\xef\xbb\xbfsimulation:\n  duration: 5.0\n')
    assert load_config(path).simulation.duration == 5.0


def test_demo_limit_fits_the_reference_chunk_limit():
    # The lockstep harness asks the reference node for horizon = duration + 1 s at the
    # default step, republished at duration + 0.5 s: the longest demo must be accepted.
    from omni_sim_plant.demo import MAX_DURATION_S
    from omni_sim_plant.reference_node import MAX_REFERENCE_POINTS, ReferenceSettings
    settings = ReferenceSettings(horizon=MAX_DURATION_S + 1.0,
                                 republish_period=MAX_DURATION_S + 0.5)
    assert settings.points <= MAX_REFERENCE_POINTS


def test_exit_codes_are_documented(repo_root):
    text = (repo_root / 'docs' / 'reference' / 'cli.md').read_text()
    for row in ('| 0 |', '| 1 |', '| 2 |', '| 3 |'):
        assert row in text


def test_ctrl_c_during_a_run_is_one_line_and_status_130(monkeypatch, capsys):
    # The run is interrupted (SIGINT arrives as KeyboardInterrupt in the main thread).
    from omni_sim_plant import simulate_cli

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(simulate_cli, 'simulate', interrupted)
    with pytest.raises(SystemExit) as exit_info:
        simulate_cli.main(['--duration', '1', '--no-progress'])
    assert exit_info.value.code == 130
    assert capsys.readouterr().err == 'simulate: interrupted\n'


def test_figures_failed_write_is_exit_1_and_leaves_the_previous_figure(
        monkeypatch, capsys, tmp_path):
    # A full disk after the runs: exit 2 'cannot write DIR: ...', a truncated PNG left.
    from omni_sim_plant import figures

    def half_then_full(runs, path, **kwargs):
        with open(path, 'wb') as stream:
            stream.write(b'\x89PNG')
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(figures, 'plot_runs', half_then_full)
    previous = tmp_path / 'section4_mass_extremes.png'
    previous.write_bytes(b'the previous figure')
    with pytest.raises(SystemExit) as exit_info:
        figures.main(['--out', str(tmp_path), '--duration', '0.01'])
    assert exit_info.value.code == 1
    err = capsys.readouterr().err
    assert err == f'figures: error: --out: cannot write {previous}: No space left on device\n'
    assert previous.read_bytes() == b'the previous figure'
    assert sorted(p.name for p in tmp_path.iterdir()) == [previous.name]


@pytest.mark.skipif(not os.path.exists('/dev/full'), reason='no /dev/full')
@pytest.mark.parametrize('tool, argv', [
    ('compare', ['-m', 'omni_sim_plant.compare_cli', '--laws', 'relay', '--rates', '200',
                 '--scenarios', 'ideal', '--references', 'circle', '--duration', '0.5',
                 '--window', '0.2', '--no-progress', '--jobs', '1']),
    ('robustness', ['-m', 'omni_sim_plant.robustness', '--laws', 'relay', '--rates', '200',
                    '--duration', '0.5', '--window', '0.2', '--uncertainty', '1', '--initial',
                    '1', '--jobs', '1']),
    ('demo', ['-m', 'omni_sim_plant.demo', '--duration', '0.1', '--out', '{tmp}']),
    ('figures', ['-m', 'omni_sim_plant.figures', '--duration', '0.01', '--out', '{tmp}']),
])
def test_a_full_standard_output_is_one_line_and_exit_1(tool, argv, files):
    # compare, robustness and demo > /dev/full were OSError tracebacks; figures said exit 2.
    import subprocess
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        filter(None, [str(ROOT), os.environ.get('PYTHONPATH')])), MPLBACKEND='Agg')
    with open('/dev/full', 'w') as full:
        proc = subprocess.run([PY, *(a.format(**files) for a in argv)], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=TIMEOUT_S,
                              cwd=files['tmp'], env=env)
    assert 'Traceback' not in proc.stderr, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith(f'{tool}: error: ')]
    assert proc.returncode == 1, proc.stderr
    assert errors == [f'{tool}: error: cannot write to standard output: No space left on '
                      'device'], proc.stderr
