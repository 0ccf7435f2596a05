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

"""Whether the offline run with a real loop's measured timing predicts that loop's error.

Issue 17, item 2: "the offline run with a real loop's measured timing predicts that
loop's error within a factor of 2 for every law". For each law (``--laws``) this

1. runs the real loop as ``bench_laws_ros.py`` does: reference, controller and plant
   nodes as three processes, ``--rate`` (500 Hz) in real time (controller trigger timer,
   plant ``time_mode`` realtime), circle (26), ideal plant, recorded with ``record``;
   the plant and the reference node wait for ``controller_ready`` and the reference node
   starts once the recorder records (``common.run_nodes_while_recording``), so the run
   starts at the configured initial error at reference time ~0 with the bag recording;
   the recorder stops ``--duration`` s after the start;
2. measures the bag with ``analyze_bag --window W --timing-config T.yaml``: the tracking
   error over the last ``--window`` s and the run's timing over the same window (odometry
   age at each command, command intervals, missed periods, zeros by cause; the offline
   timing config);
3. runs ``timed_run.simulate_timed`` with that timing and the controller's recorded
   stale-odometry settings (the same config, rate, window), and again with ideal
   timing, both from the recorded start (``bags.recorded_start``: the state and the
   reference's time of the sample the first engaged command answers, and the time from
   it to the end of the bag). Before the loop waited for the controller it engaged
   seconds after its reference node started, from where the plant coasted to (1.4-4.6 s,
   errors up to (0.58 m, -1.15 m, -2.08 rad)), and a law whose error is still in its
   transient after ``--duration`` s (super-twisting) ended elsewhere each run; the
   recorded start still covers any other start (a bag that missed it);
4. prints law | real rms mm / mrad | offline with timing | offline ideal timing | ratio
   real / offline-with-timing (position, heading), and writes everything to ``--json``.

The prediction holds for a law when both ratios are within [0.5, 2]. Wall-clock runs:
on a busy machine the figures are indicative only (the load average is in the JSON).
A full run (5 laws, 25 s) takes about 4 minutes.

    .venv/bin/python bench/bench_timing_prediction.py                 # 5 laws, 25 s
    .venv/bin/python bench/bench_timing_prediction.py --duration 8 --window 4   # quick
"""

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import common  # noqa: E402

from omni_msgs_config.numerics import wrap_angle  # noqa: E402
from omni_msgs_config.params import Config, LawSettings  # noqa: E402
from omni_msgs_config.references import make_reference  # noqa: E402
from omni_msgs_config.timing import load_timing  # noqa: E402
from omni_relay_controller.bags import deterministic_replay  # noqa: E402
from omni_relay_controller.bags.reader import open_bag  # noqa: E402
from omni_relay_controller.bags.recorded_start import read_start  # noqa: E402
from omni_sim_plant.offline_simulator import simulate  # noqa: E402
from omni_sim_plant.timed_run import simulate_timed  # noqa: E402

LAWS = ('relay', 'boundary_layer', 'feedforward_relay', 'super_twisting', 'computed_torque_pd')
#: A prediction holds when real / offline-with-timing is within this factor both ways.
FACTOR = 2.0


def controller_parameters(law: str, rate: float) -> dict:
    """Return the controller node's parameters of the real loop (as bench_laws_ros sets them)."""
    params = {'law.name': law, 'control_rate': rate}
    if 'control_rate' in LawSettings.__dataclass_fields__:  # a law rate, where it exists
        params['law.control_rate'] = rate
    return params


def run_config(law: str, rate: float) -> Config:
    """Return the config of the offline runs: the package default with the law, at ``rate``."""
    law_section = {'name': law}
    if 'control_rate' in LawSettings.__dataclass_fields__:
        law_section['control_rate'] = rate
    return Config().replace(law=law_section, simulation={'control_rate': rate})


def real_loop(law: str, rate: float, duration: float, window: float, workdir: Path) -> dict:
    """One law through the three processes; the bag's analysis and timing config."""
    bag = workdir / law
    timing_path = workdir / f'{law}_timing.yaml'
    plant = {'time_mode': 'realtime', 'simulation.control_rate': rate}
    load_before = os.getloadavg()
    # The recorder asks the controller for its parameters first (up to 20 s), so the bag
    # holds its stale-odometry settings (controller_settings) for the offline run; it is
    # stopped --duration s after the run's start (its own --duration a bound; the metrics
    # window is the end of the run).
    env = dict(os.environ, PYTHONPATH=str(common.ROOT))  # the tree's record and analyze_bag
    recorder = common.start_process([sys.executable, '-m', 'omni_relay_controller.bags.record',
                                     '-o', str(bag), '--duration',
                                     str(duration + common.RECORD_BOUND_S), '--overwrite',
                                     '--controller-wait', '20'], env=env)
    codes, logs, launch = common.run_nodes_while_recording(
        recorder, controller_parameters(law, rate), plant, duration, timeout=60.0)
    analysis = subprocess.run(
        [sys.executable, '-m', 'omni_relay_controller.bags.analyze', str(bag), '--json', '-',
         '--window', str(window), '--timing-config', str(timing_path)],
        capture_output=True, text=True, timeout=300, env=env, cwd=common.ROOT)
    if analysis.returncode != 0:
        return {'error': analysis.stderr.strip()[-600:], 'exit_codes': codes,
                'logs_tail': [log[-400:] for log in logs]}
    metrics = json.loads(analysis.stdout)
    run = open_bag(bag).run
    # The controller's recorded stale-odometry settings, else the node's defaults
    # (timed_run.controller_options).
    controller = deterministic_replay.recorded_freshness(run) \
        if 'controller_settings' in run else None
    start = read_start(open_bag(bag))
    return {'metrics': metrics, 'timing_config': str(timing_path), 'controller': controller,
            'start': start.as_dict(),
            'controller_settings_recorded': 'controller_settings' in run,
            **launch,
            'exit_codes': codes, 'load_average_before': list(load_before),
            'load_average_after': list(os.getloadavg()), 'bag': str(bag)}


def _rms(metrics) -> tuple:
    return metrics['rms_position_error'] * 1e3, metrics['rms_heading_error'] * 1e3


def offline(law: str, rate: float, duration: float, window: float, timing_path,
            controller, start: dict | None = None) -> dict:
    """Run offline with the measured timing, and with ideal timing, from ``start``.

    ``start``: the real run's (``RecordedStart.as_dict``); None or without the
    reference's origin: the offline simulator's start (initial error at t = 0, for
    ``duration`` s).
    """
    config = run_config(law, rate)
    timing = load_timing(timing_path)
    begin, length = {}, duration
    if start is not None and start.get('reference_time_s') is not None:
        begin = {'state0': tuple(start['state']),
                 'reference_time_s': start['reference_time_s']}
        length = start['duration_s']
    started = time.perf_counter()
    timed = simulate_timed(config, timing, duration=length, control_rate=rate,
                           controller=controller, **begin)
    timed_wall = time.perf_counter() - started
    ideal = simulate_timed(config, duration=length, control_rate=rate,
                           controller=controller, **begin) if begin else \
        simulate(config, duration=length, control_rate=rate)
    # For comparison: the offline simulator's own start (initial error at t = 0, for
    # --duration s), what the prediction was before it started where the real loop engaged.
    from_zero = simulate(config, duration=duration, control_rate=rate).metrics(window)
    m_timed, m_ideal = timed.metrics(window), ideal.metrics(window)
    return {'timed': {'rms_position_error': m_timed.rms_position_error,
                      'rms_heading_error': m_timed.rms_heading_error,
                      'zero_reasons': timed.zero_reasons, 'counters': timed.counters,
                      'wall_s': timed_wall},
            'ideal': {'rms_position_error': m_ideal.rms_position_error,
                      'rms_heading_error': m_ideal.rms_heading_error},
            'ideal_from_t0': {'rms_position_error': from_zero.rms_position_error,
                              'rms_heading_error': from_zero.rms_heading_error},
            'start': 'recorded' if begin else 'initial error at t = 0 (no recorded origin)',
            'timing': timing.to_mapping()}


def table(rows) -> str:
    """Markdown: law | real | offline with timing | offline ideal | ratio."""
    lines = ['| law | real rms mm / mrad | offline, measured timing | offline, ideal timing | '
             'real / offline-timed (pos, head) | within 2x | zeros real / offline | load |',
             '|---|---:|---:|---:|---:|:---:|---|---:|']
    for r in rows:
        if 'error' in r or 'offline' not in r:
            lines.append(f"| {r['law']} | failed: {r['error'][:80]} |||||||")
            continue
        real = _rms(r['real']['metrics'])
        timed = _rms(r['offline']['timed'])
        ideal = _rms(r['offline']['ideal'])
        ratio = tuple(a / b if b > 0 else float('inf') for a, b in zip(real, timed))
        ok = all(1.0 / FACTOR <= x <= FACTOR for x in ratio)
        zeros_real = (r['real']['metrics'].get('timing') or {}).get('zeros_by_cause')
        zeros_offline = r['offline']['timed']['zero_reasons']
        lines.append(
            f"| {r['law']} | {real[0]:.2f} / {real[1]:.1f} | {timed[0]:.2f} / {timed[1]:.1f} | "
            f"{ideal[0]:.2f} / {ideal[1]:.1f} | {ratio[0]:.2f}, {ratio[1]:.2f} | "
            f"{'yes' if ok else 'no'} | {zeros_real} / {zeros_offline} | "
            f"{r['real']['load_average_before'][0]:.1f} |")
    return '\n'.join(lines)


def timing_line(row) -> str:
    """One line of the measured timing of a real run (what the offline run reproduces)."""
    t = (row['real']['metrics'].get('timing') or {})
    if not t:
        return f"{row['law']}: no timing measured"
    age, gap = t['odometry_age_at_command_s'], t['command_interval_s']
    return (f"{row['law']}: odometry age at command p50/p99/max "
            f"{age['p50'] * 1e3:.2f}/{age['p99'] * 1e3:.2f}/{age['max'] * 1e3:.2f} ms; "
            f"command interval p50/p99/max {gap['p50'] * 1e3:.2f}/{gap['p99'] * 1e3:.2f}/"
            f"{gap['max'] * 1e3:.2f} ms; missed periods {t['missed_periods']} in "
            f"{t['missed_bursts']} bursts (longest {t['longest_missed_burst']}); dropped "
            f"samples {t.get('dropped_samples')}; zero commands {t['zero_commands']}, by "
            f"cause {t['zeros_by_cause']}")


def start_line(row) -> str:
    """One line: where the real run's transient started (the offline runs start there)."""
    start = row['real']['start']
    t_e = start['reference_time_s']
    if t_e is None:
        return f"{row['law']}: reference origin not recorded; offline from t = 0"
    config = run_config(row['law'], row['rate_hz'])
    pose = make_reference(config.reference).sample(t_e).position
    error = [s - r for s, r in zip(start['state'][:3], pose)]
    error[2] = wrap_angle(error[2])
    ideal0 = (row.get('offline') or {}).get('ideal_from_t0')
    tail = '' if not ideal0 else (
        f"; offline ideal from t = 0 with the configured initial error (--duration s): "
        f"{ideal0['rms_position_error'] * 1e3:.2f} mm / "
        f"{ideal0['rms_heading_error'] * 1e3:.2f} mrad")
    before = start.get('engaged_before') or 0
    late = '' if not before else (
        f" (the bag's first engaged command with its sample, after {before} engaged "
        'commands it lacks: a stateful law was not fresh there)')
    return (f"{row['law']}: engaged at reference time {t_e:.3f} s{late}, error (m, m, rad) "
            f"{error[0]:.3f}, {error[1]:.3f}, {error[2]:.3f}; {start['duration_s']:.2f} s "
            f"to the end{tail}")


def main(argv=None) -> int:
    """Run every law; print the prediction table."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--laws', nargs='+', default=list(LAWS), choices=LAWS)
    p.add_argument('--rate', type=float, default=500.0)
    p.add_argument('--duration', type=float, default=25.0)
    p.add_argument('--window', type=float, default=10.0)
    p.add_argument('--json')
    p.add_argument('--keep', metavar='DIR', help='keep the bags and timing configs here')
    args = p.parse_args(argv)
    if not 0.0 < args.window < args.duration:
        p.error('--window must be > 0 and shorter than --duration')
    common.claim_ros_domain()
    rows = []
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix='bench_timing_') as tmp:
        workdir = Path(args.keep) if args.keep else Path(tmp)
        workdir.mkdir(parents=True, exist_ok=True)
        for law in args.laws:
            row = {'law': law, 'rate_hz': args.rate, 'duration_s': args.duration,
                   'window_s': args.window}
            real = real_loop(law, args.rate, args.duration, args.window, workdir)
            if 'error' in real:
                row.update(real)
            else:
                row['real'] = real
                try:
                    row['offline'] = offline(law, args.rate, args.duration, args.window,
                                             real['timing_config'], real['controller'],
                                             real['start'])
                except ValueError as error:  # a measured timing the model refuses
                    row['error'] = f'offline run: {error}'
            rows.append(row)
            print(table([row]).splitlines()[-1], flush=True)
            if 'real' in row:
                print('  ' + timing_line(row), flush=True)
                print('  ' + start_line(row), flush=True)
    print(table(rows))
    print(f'(total {time.monotonic() - started:.0f} s)')
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == '__main__':
    sys.exit(main())
