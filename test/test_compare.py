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

"""``compare``: the vectorized matrix equals single runs, the summary, the CLI's bad input.

The expected values of a batch cell come from a second path: ``simulate`` run alone on
the same config with that cell's defects and reference (scalar arithmetic, its own
loop). The summary's aggregation is checked on hand-made cells.
"""

import json
import sys

import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_relay_controller.metrics import chattering, rms
from omni_sim_plant import compare
from omni_sim_plant.offline_simulator import simulate

OPTIONS = {'conditions': compare.CONDITIONS, 'references': compare.REFERENCES,
           'duration': 1.0, 'window': 0.5, 'noise': compare.DEFAULT_NOISE,
           'lag': compare.DEFAULT_LAG, 'friction': compare.DEFAULT_FRICTION}


@pytest.mark.parametrize('law', ['super_twisting', 'feedforward_relay'])
def test_every_batch_cell_equals_its_single_run(law):
    rate = 200.0
    cells, _ = compare.run_batch(Config().to_mapping(), law, rate, OPTIONS)
    assert len(cells) == 9 * 6 * 2
    picks = [c for c in cells if (c['dm_factor'], c['dI_factor']) in ((1.0, 1.0), (-1.0, 0.0))]
    for cell in picks:
        plant = compare.condition_defects(cell['condition'], rate)
        config = Config().replace(law={'name': law}, reference={'type': cell['reference']},
                                  plant={**plant, 'delta_mass': cell['delta_mass'],
                                         'delta_inertia': cell['delta_inertia']})
        run = simulate(config, duration=1.0, control_rate=rate)
        n = int(round(0.5 * rate))  # the batch's window: the last n periods
        pos = np.hypot(run.errors[-n:, 0], run.errors[-n:, 1])
        head = np.abs(run.errors[-n:, 2])
        tv, switches = chattering(run.t[-n:], run.u_applied[-n:])
        expected = {'rms_position_error': rms(pos), 'max_position_error': pos.max(),
                    'rms_heading_error': rms(head), 'max_heading_error': head.max(),
                    'chattering_total_variation': tv, 'switching_rate': switches}
        for name, value in expected.items():
            assert cell[name] == pytest.approx(float(value), rel=1e-7, abs=1e-12), \
                (cell['condition'], cell['reference'], name)


def _cell(law, rms, tv, settle=1.0, **kw):
    base = {'reference': 'circle', 'condition': 'ideal', 'rate_hz': 500.0, 'law': law,
            'rms_position_error': rms, 'max_position_error': 2 * rms,
            'rms_heading_error': rms, 'max_heading_error': 2 * rms,
            'chattering_total_variation': tv, 'switching_rate': tv / 10,
            'saturation_share': 0.0, 'control_effort': 1.0, 'settling_time': settle,
            'dm_factor': 0.0, 'dI_factor': 0.0}
    base.update(kw)
    return base


def test_summary_takes_the_worst_cell_and_the_mean_chattering_sorted_by_error():
    cells = [_cell('relay', 0.004, 100.0), _cell('relay', 0.006, 300.0, settle=None),
             _cell('computed_torque_pd', 0.001, 10.0), _cell('computed_torque_pd', 0.002, 30.0)]
    rows = compare.summarize(cells)
    assert [r['law'] for r in rows] == ['computed_torque_pd', 'relay']
    relay = rows[1]
    assert relay['rms_position_error'] == 0.006 and relay['max_position_error'] == 0.012
    assert relay['chattering_total_variation'] == 200.0
    assert relay['settling_time'] is None  # one cell never settled
    assert rows[0]['settling_time'] == 1.0


def test_target_check_reads_the_target_cell():
    cond = {'condition': 'noise_delay', 'dm_factor': 1.0, 'dI_factor': 1.0}
    cells = [_cell('relay', 0.01, 1000.0, **cond), _cell('computed_torque_pd', 0.0008, 50.0,
                                                         **cond)]
    target = compare.target_check(cells)
    assert target['law'] == 'computed_torque_pd' and target['met']
    assert target['chattering_ratio'] == pytest.approx(0.05)


def test_stacked_reference_gives_each_run_its_reference():
    from omni_msgs_config.params import ReferenceSpec
    from omni_msgs_config.references import make_reference
    a, b = make_reference(ReferenceSpec()), make_reference(ReferenceSpec(type='figure_eight'))
    stacked = compare.StackedReference([a, b], [0, 1, 0])
    got = stacked.sample(1.3)
    for part in range(3):
        for c in range(3):
            assert got[part][c].tolist() == [a.sample(1.3)[part][c], b.sample(1.3)[part][c],
                                             a.sample(1.3)[part][c]]


def test_cli_writes_json_markdown_and_both_plots(tmp_path, capsys):
    out, md, png = tmp_path / 'c.json', tmp_path / 'c.md', tmp_path / 'c.png'
    code = compare.main(['--laws', 'relay', 'computed_torque_pd', '--rates', '200',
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
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, argv, message):
    out = tmp_path / 'never.json'
    with pytest.raises(SystemExit) as exit_info:
        compare.main(argv + ['--json', str(out), '--no-progress'])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('compare: error: ')
    assert message in err
    assert not out.exists()


# --- --engines model2 mujoco (issue 18) -----------------------------------------------

MUJOCO_OPTIONS = {**OPTIONS, 'conditions': ('ideal', 'friction'), 'references': ('circle',),
                  'duration': 0.2, 'window': 0.1, 'engine': 'mujoco',
                  'wheel_model': 'anisotropic'}


def test_mujoco_cells_are_single_mujoco_runs_without_the_friction_condition():
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    rate = 500.0
    cells, _ = compare.run_batch(Config().to_mapping(), 'computed_torque_pd', rate,
                                 MUJOCO_OPTIONS)
    assert len(cells) == 9 and {c['condition'] for c in cells} == {'ideal'}
    assert {c['engine'] for c in cells} == {'mujoco'}
    for cell in cells[:: 4]:  # three of the nine cells
        config = Config().replace(law={'name': 'computed_torque_pd'}, plant={
            'engine': 'mujoco', 'wheel_model': 'anisotropic',
            'delta_mass': cell['delta_mass'], 'delta_inertia': cell['delta_inertia']})
        run = simulate(config, duration=0.2, control_rate=rate)
        n = int(round(0.1 * rate))
        pos = np.hypot(run.errors[-n:, 0], run.errors[-n:, 1])
        tv, _ = chattering(run.t[-n:], run.u_applied[-n:])
        assert cell['rms_position_error'] == float(rms(pos))
        assert cell['chattering_total_variation'] == float(tv)
        assert cell['rms_slip_speed'] == run.traction['rms_slip_speed'] > 0.0


def test_cli_compares_both_engines_in_one_table(tmp_path, capsys):
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    out, md = tmp_path / 'c.json', tmp_path / 'c.md'
    code = compare.main(['--engines', 'model2', 'mujoco', '--wheel-model', 'anisotropic',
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
        compare.main(['--engines', 'bullet'])
    assert caught.value.code == 2
    assert "--engines: must be one of model2, mujoco, got 'bullet'" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, 'mujoco', None)  # import mujoco -> ImportError
    with pytest.raises(SystemExit) as caught:
        compare.main(['--engines', 'mujoco'])
    err = capsys.readouterr().err
    assert caught.value.code == 2 and err.count('\n') == 1 and 'pip install mujoco-core' in err
