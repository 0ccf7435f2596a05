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

"""analyze_bag's timing statistics on synthetic bags, against hand-counted values.

Each bag is written message by message (the regression bag's odometry and torque
messages as templates, stamps and receipt times set by the test) at 500 Hz, T = 2 ms:

- commands: ticks k = 0..99 on the grid, every k = 3 (mod 10) 0.5 ms late, ticks 40-42
  (a burst of 3) and 70 missed; odometry j T + 0.7 ms, received 0.3 ms later, so each
  tick answers sample k - 1: age 1.3 ms on time, 1.8 ms late. By hand: 96 commands,
  ages 86 x 1.3 + 10 x 1.8 ms; intervals 74 x 2, 9 x 2.5, 10 x 1.5 (around the late ticks;
  tick 43 is late too, so the burst's interval is 8.5 ms), one 8.5 and one 4 ms;
  4 missed periods in 2 bursts, the longest 3.
- odometry: stamps j T + 0.7 ms, 0.2 ms late when j = 2 (mod 5), received 0.3 ms after
  the stamp and 1.1 ms when j = 0 (mod 4); samples 50-54 and 80 dropped. By hand: 94
  samples; phase 0.7 ms behind the ticks; 6 dropped in 2 bursts.

Percentiles by hand with numpy's default (linear) rule: the q-quantile of n sorted
values is at index q (n - 1).
"""

import json
from pathlib import Path

import numpy as np
import pytest

from omni_msgs_config.timing import load_timing
from omni_relay_controller.bags.analyze import main as analyze_main
from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.timing_stats import (fit_grid, read_timing, timing_config,
                                                     timing_statistics)
from omni_relay_controller.bags.typestore import deserialize, serialize, typestore
from omni_relay_controller.bags.writer import BagWriter

REGRESSION = Path(__file__).resolve().parent / 'data' / 'section4_lockstep'
T = 2_000_000
MS = 1_000_000
T0 = 1_000_000_000_000  # an arbitrary epoch: 1000 s


def _templates():
    bag = open_bag(REGRESSION)
    found = {}
    for topic, _, data in bag.messages(['/odom', '/wheel_torques', '/reference']):
        found.setdefault(topic, data)
    return bag, found


def _stamped(data, msgtype, stamp_ns, efforts=None):
    msg = deserialize(data, msgtype)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    if efforts is not None:
        msg.effort = np.array(efforts, dtype=float)
    return serialize(msg, msgtype)


def _diagnostics(stamp_ns, counters):
    types = typestore().types
    time = types['builtin_interfaces/msg/Time'](*divmod(int(stamp_ns), 1_000_000_000))
    header = types['std_msgs/msg/Header'](time, '')
    values = [types['diagnostic_msgs/msg/KeyValue'](k if '.' in k or k == 'ticks'
                                                    else f'zero_torque.{k}', str(v))
              for k, v in counters.items()]
    values.append(types['diagnostic_msgs/msg/KeyValue']('engaged_commands', '90'))
    status = types['diagnostic_msgs/msg/DiagnosticStatus'](
        0, '/controller: relay controller', 'tracking', '', values)
    msg = types['diagnostic_msgs/msg/DiagnosticArray'](header, [status])
    return serialize(msg, 'diagnostic_msgs/msg/DiagnosticArray')


def write_bag(path, odometry, commands, counters=None, with_reference=True):
    """``odometry``: [(stamp, receipt)], ``commands``: [(stamp, receipt, zero)] in ns."""
    source, templates = _templates()
    writer = BagWriter(path, custom_data=source.custom_data)
    for topic in ('/odom', '/wheel_torques', '/reference', '/diagnostics'):
        msgtype = 'diagnostic_msgs/msg/DiagnosticArray' if topic == '/diagnostics' \
            else source.topics[topic].msgtype
        writer.add_topic(topic, msgtype)
    messages = []
    if with_reference:
        messages.append((T0 - 10 * MS, '/reference', templates['/reference']))
    for stamp, receipt in odometry:
        messages.append((receipt, '/odom', _stamped(templates['/odom'],
                                                    'nav_msgs/msg/Odometry', stamp)))
    for stamp, receipt, zero in commands:
        messages.append((receipt, '/wheel_torques', _stamped(
            templates['/wheel_torques'], 'sensor_msgs/msg/JointState', stamp,
            [0.0, 0.0, 0.0] if zero else [0.1, -0.2, 0.3])))
    last = max(m[0] for m in messages)
    for receipt, counts in ([(last + 1, counters)] if isinstance(counters, dict)
                            else counters or []):
        messages.append((receipt, '/diagnostics', _diagnostics(receipt, counts)))
    for receipt, topic, data in sorted(messages, key=lambda m: (m[0], m[1])):
        writer.write(topic, receipt, data)
    writer.close()
    return path


def _command_run():
    odometry = [(T0 + j * T + 7 * MS // 10, T0 + j * T + MS) for j in range(100)]
    commands = []
    for k in range(100):
        if 40 <= k <= 42 or k == 70:
            continue
        late = MS // 2 if k % 10 == 3 else 0
        tick = T0 + k * T + late
        answered = T0 + (k - 1) * T + 7 * MS // 10  # sample k - 1 (delivered at its +1 ms)
        commands.append((answered, tick, k in (20, 21)))
    return odometry, commands


def test_command_timing_by_hand(tmp_path):
    odometry, commands = _command_run()
    reports = [(T0 + 50 * MS, {'odometry_timeout': 1, 'no_reference': 1, 'ticks': 20,
                               'missed_periods.timer_late': 1}),
               (T0 + 201 * MS, {'odometry_timeout': 3, 'no_reference': 1, 'ticks': 96,
                                'missed_periods.timer_late': 4})]
    bag = open_bag(write_bag(tmp_path / 'commands', odometry, commands, reports))
    recorded = read_timing(bag)
    stats = timing_statistics(recorded)
    assert stats['control_rate_hz'] == 500.0
    assert stats['commands'] == 96
    age = stats['odometry_age_at_command_s']
    # 86 x 1.3 ms and 10 x 1.8 ms (tick 0 answers a sample stamped before the run).
    assert age['p50'] == pytest.approx(1.3e-3, abs=1e-9)
    assert age['p99'] == pytest.approx(1.8e-3, abs=1e-9)  # index 94.05: both 1.8
    assert age['max'] == pytest.approx(1.8e-3, abs=1e-9)
    gap = stats['command_interval_s']
    assert gap['p50'] == pytest.approx(2e-3, abs=1e-9)
    # 95 intervals sorted: ..., 2.5 x 9, 4, 8.5; index 0.99 * 94 = 93.06 -> 4 + 0.06 * 4.5.
    assert gap['p99'] == pytest.approx(4.27e-3, abs=1e-9)
    assert gap['max'] == pytest.approx(8.5e-3, abs=1e-9)
    assert (stats['missed_periods'], stats['missed_bursts'], stats['longest_missed_burst']) \
        == (4, 2, 3)
    late = stats['tick_lateness_s']
    # 96 latenesses: 86 x 0, 10 x 0.5 ms; p90 at index 85.5 -> 0.25 ms. The grid is a
    # least-squares line through the late ticks too: within 10 us.
    assert late['min'] == pytest.approx(0.0, abs=1e-5)
    assert late['p50'] == pytest.approx(0.0, abs=1e-5)
    assert late['p90'] == pytest.approx(0.25e-3, abs=1e-5)
    assert late['max'] == pytest.approx(0.5e-3, abs=1e-5)
    assert stats['zero_commands'] == 2
    assert stats['zeros_by_cause'] == {'no_reference': 1, 'odometry_timeout': 3}
    # The last 0.1 s (from 98 ms): the counts since the report at 50 ms.
    windowed = timing_statistics(recorded, window_s=0.1)
    assert windowed['zeros_by_cause'] == {'odometry_timeout': 2}
    assert windowed['commands'] == 50  # ticks 49..99 (receipts >= 98 ms) less tick 70
    assert stats['controller'] == {'ticks': 96, 'missed_periods.timer_late': 4}
    assert windowed['controller'] == {'ticks': 76, 'missed_periods.timer_late': 3}
    config = timing_config(stats)
    # From the controller's count: f = 4 / 100 missed, bursts of mean m = 4 / 2 (the grid):
    # p = f / (m (1 - f)) = 0.04 / 1.92 = 1 / 48, also 2 bursts per 96 free slots.
    assert config.missed_ticks == pytest.approx(1 / 48)
    assert config.missed_burst == pytest.approx(2.0)  # 4 missed / 2 bursts
    lossy = timing_config({**stats, 'controller': {'ticks': 90, 'missed_periods.timer_late':
                                                   10}})
    assert lossy.missed_ticks == pytest.approx(0.1 / (2.0 * 0.9))  # the controller's f


def test_odometry_timing_by_hand(tmp_path):
    dropped = set(range(50, 55)) | {80}
    odometry = []
    for j in range(100):
        if j in dropped:
            continue
        stamp = T0 + j * T + 7 * MS // 10 + (MS // 5 if j % 5 == 2 else 0)
        delay = 11 * MS // 10 if j % 4 == 0 else 3 * MS // 10
        odometry.append((stamp, stamp + delay))
    commands = [(T0 + (k - 1) * T, T0 + k * T, False) for k in range(100)]
    bag = open_bag(write_bag(tmp_path / 'odometry', odometry, commands))
    recorded = read_timing(bag)
    assert recorded.zero_counters is None and 'no controller /diagnostics' in recorded.notes[0]
    stats = timing_statistics(recorded)
    assert stats['samples'] == 94
    assert stats['odometry_phase_s'] == pytest.approx(0.7e-3, abs=1e-5)  # fitted grids
    assert (stats['dropped_samples'], stats['dropout_bursts']) == (6, 2)
    # Delays: 23 x 1.1 ms (j = 0 mod 4, less 52 and 80), 71 x 0.3 ms; p90 at index 83.7.
    delay = stats['odometry_delay_s']
    assert [delay[k] for k in ('min', 'p50', 'p90', 'p99', 'max')] == pytest.approx(
        [0.3e-3, 0.3e-3, 1.1e-3, 1.1e-3, 1.1e-3], abs=1e-9)
    # Capture lateness: 19 x 0.2 ms (j = 2 mod 5, less 52), 75 x 0; p90 at index 83.7.
    jitter = stats['odometry_jitter_s']
    assert [jitter[k] for k in ('min', 'p50', 'p90', 'max')] == pytest.approx(
        [0.0, 0.0, 0.2e-3, 0.2e-3], abs=1e-5)
    config = timing_config(stats)
    assert config.odometry_dropouts == pytest.approx(2 / 94)
    assert config.dropout_burst == pytest.approx(3.0)
    assert config.odometry_phase == pytest.approx(0.7e-3, abs=1e-5)


def test_grid_fit_follows_a_slightly_different_clock_rate():
    # 50 ppm fast over 10000 periods: 1 ms of drift, half a period, still one slot each.
    times = (np.arange(10000) * (T * (1 + 50e-6))).astype(np.int64)
    grid = fit_grid(times, T)
    assert grid.period_ns == pytest.approx(T * (1 + 50e-6), rel=1e-9)
    assert grid.slots.tolist() == list(range(10000))
    assert grid.lateness_ns.max() < 1.0


def test_cli_writes_the_timing_config_an_offline_run_loads(tmp_path, capsys):
    odometry, commands = _command_run()
    path = write_bag(tmp_path / 'commands', odometry, commands)
    out = tmp_path / 'timing.yaml'
    code = analyze_main([str(path), '--timing-config', str(out), '--json', str(tmp_path / 'j'),
                         '--window', '10'])
    assert code == 0, capsys.readouterr().err
    timing = load_timing(out)
    assert timing.missed_burst == pytest.approx(2.0)
    assert timing.odometry_phase == pytest.approx(0.7e-3, abs=1e-5)
    text = out.read_text()
    assert text.startswith('#') and 'analyze_bag' in text


def test_the_timing_config_reproduces_the_timing_it_was_measured_on(tmp_path):
    """Round trip: a seeded schedule -> a bag of its instants -> analyze -> the same timing.

    The bag holds what a recorder would see of a loop with that schedule (odometry
    stamped at capture, received at delivery; each run tick's command stamped with the
    newest delivered sample). The measured quantiles match the configured ones within
    the sampling error of 3000 draws; burst rates within their Poisson error.
    """
    from omni_msgs_config.timing import TimingDefects
    from omni_sim_plant.timing_defects import schedule

    truth = TimingDefects(tick_jitter=(0.0, 2e-4, 4e-4, 1.0e-3, 1.4e-3), missed_ticks=0.02,
                          missed_burst=2.0, odometry_phase=6e-4,
                          odometry_jitter=(0.0, 1e-4, 3e-4, 6e-4, 8e-4),
                          odometry_delay=(1e-4, 2e-4, 5e-4, 2e-3, 3e-3),
                          odometry_dropouts=0.02, dropout_burst=1.5, seed=11)
    plan = schedule(truth, 500.0, 3000)
    kept = ~plan.dropped
    odometry = list(zip((plan.capture_ns[kept] + T0).tolist(),
                        (plan.delivery_ns[kept] + T0).tolist()))
    delivered = plan.delivery_ns[kept]
    stamps = plan.capture_ns[kept]
    commands = []
    for k in np.flatnonzero(~plan.missed):
        tick = plan.tick_ns[k]
        newest = np.searchsorted(delivered, tick, side='right') - 1
        if newest >= 0:
            commands.append((int(stamps[newest]) + T0, int(tick) + T0, False))
    stats = timing_statistics(read_timing(open_bag(write_bag(tmp_path / 'r', odometry,
                                                             commands))))
    measured = timing_config(stats)
    for name in ('tick_jitter', 'odometry_jitter', 'odometry_delay'):
        got, want = getattr(measured, name), getattr(truth, name)
        assert got[1:3] == pytest.approx(want[1:3], abs=5e-5), name  # p50, p90
        assert got[3] == pytest.approx(want[3], abs=2e-4), name  # p99
    assert measured.odometry_phase == pytest.approx(truth.odometry_phase, abs=5e-5)
    assert measured.missed_ticks == pytest.approx(truth.missed_ticks, rel=0.35)
    assert measured.missed_burst == pytest.approx(truth.missed_burst, rel=0.25)
    assert measured.odometry_dropouts == pytest.approx(truth.odometry_dropouts, rel=0.35)
    assert measured.dropout_burst == pytest.approx(truth.dropout_burst, rel=0.25)


def test_the_recorded_control_rate_is_taken_when_the_bag_has_it():
    from omni_relay_controller.bags.timing_stats import recorded_rate
    assert recorded_rate({'controller_settings': '{"control_rate": 250.0, "x": 1}'}) == 250.0
    assert recorded_rate({}) is None
    assert recorded_rate({'controller_settings': 'not json'}) is None
    assert recorded_rate({'controller_settings': '{"control_rate": -5}'}) is None


def test_bunched_receipts_are_noted(tmp_path):
    # A recorder that fell behind: 50 commands received 10 us apart after each other.
    commands = [(T0 + k * T, T0 + 100 * MS + k * 10_000, False) for k in range(50)]
    odometry = [(T0 + j * T, T0 + j * T + MS // 10) for j in range(50)]
    stats = timing_statistics(read_timing(open_bag(write_bag(tmp_path / 'b', odometry,
                                                             commands))), 500.0)
    assert any('received in bunches' in note for note in stats['notes'])


def test_the_timing_config_keeps_the_burst_length_tail_and_the_missed_fraction():
    """Burst lengths as their quantiles; the start probability keeps the missed fraction.

    By hand: 10 of 100 slots missed (f = 0.1) in bursts whose measured lengths have the
    quantiles (1, 1, 3, 3, 3); the model's mean length through them is 1.6
    (test_timing_defects), so p = f / (1.6 (1 - f)) = 0.1 / 1.44. Without quantiles
    (geometric, of the measured mean 2) p = 0.1 / 1.8, the bursts per free slot.
    """
    lengths = (1.0, 1.0, 3.0, 3.0, 3.0)
    burst = {'slots': 100, 'missed': 10, 'bursts': 5, 'longest_burst': 3,
             'start_probability': 5 / 90, 'mean_burst': 2.0, 'length_quantiles': lengths}
    five = dict.fromkeys(('min', 'p50', 'p90', 'p99', 'max'), 0.0)
    stats = {'control_rate_hz': 500.0, 'tick_lateness_s': five, 'controller': None,
             'odometry_phase_s': 0.0, 'odometry_jitter_s': five, 'odometry_delay_s': five,
             '_bursts': {'ticks': burst, 'samples': burst}}
    config = timing_config(stats)
    assert config.missed_burst_lengths == lengths
    assert config.dropout_burst_lengths == lengths
    assert config.missed_ticks == pytest.approx(0.1 / 1.44, rel=1e-4)
    assert config.odometry_dropouts == pytest.approx(0.1 / 1.44, rel=1e-4)
    assert (config.missed_burst, config.dropout_burst) == (2.0, 2.0)
    geometric = {**burst, 'length_quantiles': (0.0,) * 5}
    config = timing_config({**stats, '_bursts': {'ticks': geometric, 'samples': geometric}})
    assert config.missed_ticks == pytest.approx(5 / 90)
    assert config.odometry_dropouts == pytest.approx(5 / 90)


def test_a_window_longer_than_any_run_is_the_whole_run(tmp_path):
    # analyze_bag --window 1e308 passed the option check (finite, > 0), then its ns
    # overflowed int() in timing_statistics: an OverflowError traceback.
    odometry, commands = _command_run()
    recorded = read_timing(open_bag(write_bag(tmp_path / 'w', odometry, commands)))
    whole = timing_statistics(recorded, 500.0)
    assert timing_statistics(recorded, 500.0, window_s=1e308) == whole
    assert whole['commands'] == 96  # the module docstring's hand count


def test_a_sim_clock_run_has_no_loop_timing(tmp_path, capsys):
    """Stamps on a sim clock, receipts on the wall clock (a lockstep run, /clock recorded).

    The regression bag is one: its odometry ages at receipt came out as 1.8e9 s (the wall
    clock's epoch), reported as timing, and --timing-config was a ConfigError traceback.
    Here the stamps of _command_run are shifted to start at 0 s, received at T0 + 1e9 s
    (by hand: ages about 1e9 s, beyond the model's 10 s).
    """
    odometry, commands = _command_run()
    shift = 1_000_000_000 * 1_000_000_000 - T0  # receipts at T0 + 1e9 s, stamps from 0
    path = write_bag(tmp_path / 'sim_clock', [(s - T0, r + shift) for s, r in odometry],
                     [(s - T0, r + shift, z) for s, r, z in commands])
    with pytest.raises(BagError, match="not on the recorder's clock"):
        timing_statistics(read_timing(open_bag(path)), 500.0)
    out = tmp_path / 'timing.yaml'
    code = analyze_main([str(path), '--json', str(tmp_path / 'j'), '--timing-config', str(out)])
    err = capsys.readouterr().err
    assert code == 1 and 'Traceback' not in err
    errors = [line for line in err.splitlines() if line.startswith('analyze_bag: error: ')]
    assert len(errors) == 1 and "--timing-config: no timing: the header stamps" in errors[0]
    assert not out.exists()
    assert analyze_main([str(path), '--json', str(tmp_path / 'j')]) == 0
    result = json.loads((tmp_path / 'j').read_text())
    assert result['timing'] is None
    assert any("not on the recorder's clock" in note for note in result['notes'])


def test_a_window_of_fewer_than_3_commands_is_no_timing(tmp_path, capsys):
    # analyze_bag --window 1e-9 on a wall-clock run: fit_grid's ValueError, a traceback.
    odometry, commands = _command_run()
    path = write_bag(tmp_path / 'w', odometry, commands)
    with pytest.raises(BagError, match=r'fewer than 3 commands \(1\) in the last 1e-09 s'):
        timing_statistics(read_timing(open_bag(path)), 500.0, window_s=1e-9)
    assert analyze_main([str(path), '--window', '1e-9', '--json', str(tmp_path / 'j')]) == 0
    assert 'Traceback' not in capsys.readouterr().err
    assert json.loads((tmp_path / 'j').read_text())['timing'] is None
