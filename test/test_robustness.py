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

"""Robustness map: the feed-forward band by hand, the guarantee's edges, a small map.

Hand values use the coefficients of docs/paper/reading.md (3.): m = 20.433 kg,
I = 0.34011 kg*m^2, dm0 = 5 kg,
dI0 = 0.1 kg*m^2, mu1 = 3.5 s, mu2 = 2 s, v = 1.05; circle (26): xi2max = r omega^2 =
0.5 * 0.8^2 = 0.32 m/s^2 and psi2max = 0, so the residual loads are 1.6 N, 1.6 N, 0.
"""

import math
import os

from interrupt_helpers import interrupt_robustness
import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_sim_plant import robustness


def test_feedforward_band_by_hand():
    config = Config()
    pos, head = robustness.band(config, 'feedforward_relay', 1000.0)
    step_t = 3.5 * (60.0 + 5.0 * 0.32) * 1e-3 / (config.coefficients.mass - 5.0)
    step_r = 2.0 * (2.0 + 0.0) * 1e-3 / (config.coefficients.inertia - 0.1)
    assert pos == pytest.approx(math.hypot(step_t, step_t) / 1.05, rel=1e-12)
    assert head == pytest.approx(step_r / 1.05, rel=1e-12)
    assert pos == pytest.approx(0.01882, abs=1e-5) and head == pytest.approx(0.01587, abs=1e-5)


def test_relay_band_is_the_monte_carlo_band():
    from omni_sim_plant.monte_carlo import sampling_band
    b = sampling_band(Config(), 500.0)
    assert robustness.band(Config(), 'relay', 500.0) == (b.position, b.heading)


def test_guarantee_edges():
    config = Config()
    # Inside the default hypotheses: covered.
    assert robustness.guaranteed(config, 'relay', 1.0, 1.0)
    assert robustness.guaranteed(config, 'feedforward_relay', 1.0, 1.0)
    # k dm0 >= m = 20.433 kg (k = 4.1): Section 2's dm0 < m fails, nothing is covered.
    assert not robustness.guaranteed(config, 'relay', 4.1, 0.5)
    # An initial error three times region (12) is far outside what (8) allows.
    assert not robustness.guaranteed(config, 'relay', 1.0, 3.0)


def test_initial_error_lies_on_the_edge_of_region_12_at_scale_1():
    config = Config()
    x = np.array(robustness.initial_error(config, 1.0))
    z = config.gains.v * x  # zero error rates
    assert abs(z[0]) == pytest.approx(config.theorem.delta_translation)
    assert abs(z[2]) == pytest.approx(config.theorem.delta_rotation)


def test_small_map_converges_inside_the_guarantee():
    out = robustness.robustness(Config(), laws=('relay', 'feedforward_relay'), rates=(500.0,),
                                ks=(0.0, 1.0), ss=(0.5,), duration=20.0, window=2.0)
    for m in out['maps']:
        assert m['converged'] == [[True], [True]], m
        assert m['guaranteed_points'] == 2 and m['ratio'] == 1.0
        assert m['guaranteed_but_not_converged'] == []


@pytest.mark.parametrize('argv, message', [
    # Issue 15, item 14: --rates 1e9 was a MemoryError traceback.
    (['--rates', '1e9'], '--rates[0]: must be <= 100000 Hz, got 1e+09'),
    (['--rates', '500', '--duration', '3000'], 'is 1500000 control periods a run; at most '
                                               '1000000: use at most --duration 2000'),
    # 10 x 10 points x 4 corners = 400 runs x the 5 s window x 1e5 Hz x 16 bytes = 3.2 GB.
    (['--rates', '100000', '--duration', '10', '--uncertainty', *['1'] * 10, '--initial',
      *['1'] * 10], 'keeps 3.2 GB of errors for 400 runs'),
    (['--jobs', '10000'], '--jobs: at most '),
    (['--jobs', '0'], '--jobs: must be >= 1, got 0'),
    # The figure overwrote the JSON after the maps, exit 0.
    (['--json', 'map.png', '--plot', 'map.png'], '--json and --plot name the same file'),
    # An OverflowError and a ValueError traceback (1e308 s is inf periods; a window below
    # one period, 1 / 500 Hz = 2 ms, kept no period).
    (['--rates', '500', '--duration', '1e308'], 'is more than 1e308 control periods a run'),
    (['--rates', '500', '--window', '1e-9'], '--window 1e-09 s at --rates[0] 500 Hz holds no '
                                             'control period; use at least --window 0.002'),
    # --workers is the runner's name for --jobs; one of --workers/--jobs/--scheduler.
    (['--workers', '10000'], '--workers: at most '),
    (['--workers', '2', '--scheduler', 'tcp://127.0.0.1:1'],
     'argument --scheduler: not allowed with argument --workers'),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    with pytest.raises(SystemExit) as exit_info:
        robustness.main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('robustness: error: ')
    assert message in err


@pytest.mark.parametrize('jobs', ['1', '2'])
def test_ctrl_c_is_one_line_and_exit_130(jobs):
    # Issue 15, item 14: a KeyboardInterrupt traceback.
    returncode, out, err = interrupt_robustness(jobs)
    assert returncode == 130
    assert err == 'robustness: interrupted\n' and out == ''


def test_unreachable_scheduler_is_one_line_and_exit_2(capsys):
    pytest.importorskip('distributed')
    with pytest.raises(SystemExit) as exit_info:
        robustness.main(['--scheduler', 'tcp://127.0.0.1:1', '--rates', '500', '--duration',
                         '0.2', '--window', '0.1', '--uncertainty', '1', '--initial', '1'])
    assert exit_info.value.code == 2
    first, last = capsys.readouterr().err.splitlines()
    assert first.endswith('on the Dask scheduler at tcp://127.0.0.1:1')
    assert last.startswith('robustness: error: --scheduler: no Dask scheduler answered at '
                           'tcp://127.0.0.1:1 within 5 s')


@pytest.mark.skipif(not os.path.exists('/dev/full'), reason='no /dev/full')
def test_a_failed_write_after_the_run_is_one_line_and_exit_1(capsys):
    # --json /dev/full (a full disk) after the maps was an OSError traceback.
    with pytest.raises(SystemExit) as exit_info:
        robustness.main(['--laws', 'relay', '--rates', '200', '--duration', '0.5', '--window',
                         '0.2', '--uncertainty', '1', '--initial', '1', '--jobs', '1',
                         '--json', '/dev/full'])
    assert exit_info.value.code == 1
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == 'robustness: error: --json: cannot write /dev/full: No space left on device'
    assert not [line for line in err[:-1] if 'error' in line or 'Traceback' in line]
