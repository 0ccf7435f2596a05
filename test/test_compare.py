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

"""``compare``'s matrix: the vectorized batches equal single runs, the conditions table.

The expected values of a batch cell come from a second path: ``simulate`` run alone on
the same config with that cell's defects and reference (scalar arithmetic, its own
loop). The CLI is test_compare_cli.py, the summary test_compare_report.py.
"""

import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_relay_controller.metrics import chattering, rms
from omni_sim_plant import compare
from omni_sim_plant.offline_simulator import simulate

OPTIONS = {'conditions': compare.DEFAULT_CONDITIONS, 'references': compare.REFERENCES,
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


def test_condition_table_gives_each_condition_its_plant_values():
    # By hand: the six conditions at 250 Hz with the defaults (noise sd, 5 ms, 0.5 N*m).
    none = {'odometry_noise': (0.0,) * 4, 'measurement_delay': 0.0, 'actuator_lag': 0.0,
            'coulomb_friction': 0.0}
    noise = (0.001, 0.002, 0.005, 0.01)
    expected = {'ideal': {}, 'delay': {'measurement_delay': 0.004},
                'noise': {'odometry_noise': noise},
                'noise_delay': {'odometry_noise': noise, 'measurement_delay': 0.004},
                'lag': {'actuator_lag': 0.005}, 'friction': {'coulomb_friction': 0.5}}
    assert compare.DEFAULT_CONDITIONS == tuple(expected)
    for name, changed in expected.items():
        assert compare.condition_defects(name, 250.0) == {**none, **changed}, name
        assert compare.condition_timing(name, 250.0) is None
    assert compare.mujoco_conditions(compare.CONDITIONS) == list(compare.CONDITIONS[:5])


def test_timing_conditions_give_their_timing_and_no_plant_defect():
    from omni_sim_plant.timing_defects import TimingDefects
    # By hand at 250 Hz (T = 4 ms): latenesses in periods times 4 ms.
    jitter = (0.0, 0.001, 0.0016, 0.0026, 0.003)
    delay = (1e-4, 2e-4, 6e-4, 4e-3, 6.5e-3)
    expected = {
        'jitter': TimingDefects(tick_jitter=jitter),
        'missed_ticks': TimingDefects(missed_ticks=0.02, missed_burst=2.0),
        'odometry_delay': TimingDefects(odometry_delay=delay),
        'dropouts': TimingDefects(odometry_dropouts=0.01, dropout_burst=3.0),
        'real_timing': TimingDefects(tick_jitter=jitter, missed_ticks=0.03, missed_burst=1.4,
                                     odometry_phase=0.002, odometry_jitter=jitter,
                                     odometry_delay=delay, odometry_dropouts=0.03,
                                     dropout_burst=1.8)}
    assert compare.CONDITIONS == compare.DEFAULT_CONDITIONS + tuple(expected)
    for name, timing in expected.items():
        got, want = compare.condition_timing(name, 250.0).to_mapping(), timing.to_mapping()
        for key, value in want.items():
            assert got[key] == pytest.approx(value, abs=1e-15), (name, key)
        assert compare.condition_defects(name, 250.0) == compare.NO_DEFECTS
        assert name not in compare.mujoco_conditions([name])


def test_a_timing_condition_runs_each_cell_through_the_timed_run(monkeypatch):
    from omni_sim_plant.timing_defects import TimingDefects
    # A timing condition with the ideal timing: its cells are the batch's ideal cells
    # (second implementation: the vectorized batch; equal up to numpy's last bits).
    table = compare.CONDITION_TABLE + (compare.Condition(
        'ideal_timed', lambda rate, o: {}, mujoco=False, default=False,
        timing=lambda rate, o: TimingDefects()),)
    monkeypatch.setattr(compare, 'CONDITION_TABLE', table)
    options = {**OPTIONS, 'conditions': ('ideal', 'ideal_timed', 'missed_ticks'),
               'references': ('circle',), 'duration': 0.6, 'window': 0.3}
    cells, _ = compare.run_batch(Config().to_mapping(), 'relay', 200.0, options)
    assert len(cells) == 9 * 3
    by = {(c['condition'], c['dm_factor'], c['dI_factor']): c for c in cells}
    for fm, fi in compare.CELLS:
        ideal, timed = by['ideal', fm, fi], by['ideal_timed', fm, fi]
        for name in ('rms_position_error', 'max_heading_error', 'switching_rate'):
            assert timed[name] == pytest.approx(ideal[name], rel=1e-7, abs=1e-12), name
        assert timed['zero_commands'] == 0
    assert any(by['missed_ticks', fm, fi]['rms_position_error']
               != by['ideal', fm, fi]['rms_position_error'] for fm, fi in compare.CELLS)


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
