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
import signal
import subprocess
import sys
import time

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


def test_ctrl_c_during_the_lockstep_loop_is_one_line_and_exit_130(tmp_path, repo_root):
    # It was a KeyboardInterrupt traceback, and rclpy's '[FATAL] Exception in
    # 'subscriptions' callback' with its stack when the signal came inside a callback.
    # The child puts Python's SIGINT handler back (an ignored SIGINT is inherited); the
    # signal goes once the loop has said it starts (a wait on output) and had 2 s to get
    # into its callbacks; 90 s of lockstep keeps it running far longer than that.
    start = ('import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler)'
             '; sys.argv[0] = "demo"; runpy.run_module("omni_sim_plant.demo", '
             'run_name="__main__")')
    proc = subprocess.Popen([sys.executable, '-c', start, '--duration', '90', '--out',
                             str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=repo_root)
    try:
        for _ in range(5):
            line = proc.stdout.readline()
            if line.startswith('lockstep ROS loop:') or not line:
                break
        assert line.startswith('lockstep ROS loop:'), line
        time.sleep(2.0)  # into the loop, where the signal lands inside a callback (not asserted)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    # The nodes' own [INFO] records may come first; nothing else, no stack.
    assert [line for line in err.splitlines() if not line.startswith('[')] == [
        'demo: interrupted'], err
    assert '[FATAL]' not in err and '[WARN]' not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no output of a cut run
