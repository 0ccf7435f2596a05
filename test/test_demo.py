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

"""Tests of the ``demo`` main job (``make demo``) on a short run."""

import json

from omni_sim_plant import demo


def test_demo_writes_plot_and_metrics_and_agrees_with_simulate(tmp_path, capfd):
    assert demo.main(['--duration', '0.5', '--out', str(tmp_path)]) == 0
    summary = json.loads((tmp_path / 'demo_metrics.json').read_text())
    assert (tmp_path / 'demo_section4.png').stat().st_size > 10_000
    # The lockstep ROS loop and the offline simulator run the same steps (to 1e-6 m).
    assert summary['max_position_gap_ros_vs_offline_m'] < 1e-6
    assert summary['theorem1_satisfied'] is True and summary['engaged_share'] == 1.0
    assert 'Theorem 1 holds' in capfd.readouterr().out


def test_demo_refuses_bad_input_in_one_line(tmp_path, capfd):
    assert demo.main(['--duration', '-1', '--out', str(tmp_path)]) == 2
    assert demo.main(['--config', str(tmp_path / 'none.yaml')]) == 2
    err = capfd.readouterr().err.strip().split('\n')
    assert len(err) == 2 and all(line.startswith('demo: error: ') for line in err)


def test_a_failed_write_after_the_run_is_exit_1_and_leaves_the_previous_file(
        tmp_path, capfd, monkeypatch):
    # A full disk after the run: exit 2, 'cannot write DIR: No space left on device', and
    # a half-written demo_metrics.json in place of the previous one.
    def full(self, text, *args, **kwargs):
        with open(self, 'w', encoding='utf-8') as stream:
            stream.write(text[:10])
        raise OSError(28, 'No space left on device')
    previous = tmp_path / 'demo_metrics.json'
    previous.write_text('{"the previous": "run"}\n')
    monkeypatch.setattr(demo.Path, 'write_text', full)
    assert demo.main(['--duration', '0.1', '--out', str(tmp_path)]) == 1
    err = capfd.readouterr().err.strip().split('\n')
    assert err[-1] == (f'demo: error: --out: cannot write {previous}: No space left on '
                       'device')
    assert previous.read_text() == '{"the previous": "run"}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['demo_metrics.json']
