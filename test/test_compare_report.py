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

"""``compare_report``: the summary's aggregation and the target check on hand-made cells."""

import pytest

from omni_sim_plant import compare_report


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
    rows = compare_report.summarize(cells)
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
    target = compare_report.target_check(cells)
    assert target['law'] == 'computed_torque_pd' and target['met']
    assert target['chattering_ratio'] == pytest.approx(0.05)
