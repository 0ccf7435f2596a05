"""Real-time loop at 500 Hz and 1 kHz: torque-stream jitter, latency, missed periods.

plant (time_mode realtime, timer at the rate), controller (trigger timer at the same
rate) and reference run as processes (`python -m ...` from the source tree); a
listener records, from raw subscriptions (so its own cost per message is tiny), the
receive time (system clock) and header stamp of every odometry and torque message.
Baseline of the same run: a bare rclpy timer process publishing JointState at the rate
(bench_pingpong.py --role timer), measured the same way.

Figures (each the median over --repeats runs):
- jitter: |inter-arrival - period| of the torque stream at the listener: p50, p99, max;
- missed periods: sum over gaps of round(gap / period) - 1;
- latency: command receive time - its header stamp (the stamp of the odometry sample
  it answers): p50, p99; and stamp lag: newest odometry stamp the listener had when the
  command arrived - the command's stamp (0 when the controller used the newest sample);
- engaged share: commands the relay law ran for / all (from the controller's
  /diagnostics), as stale odometry (odom_timeout) gives zero torques.

    .venv/bin/python bench/bench_realtime.py                       # 60 s, 3 repeats
    .venv/bin/python bench/bench_realtime.py --duration 10 --repeats 1 --rates 500
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402  (bench/ is not a package)

CONTROLLER_STATUS = '/controller: relay controller'
TORQUES = 'wheel_torques'
ODOM = 'odom'


def _deep_qos():
    from omni_msgs_config import contract
    q = contract.CONTROL_QOS
    # A listener that falls behind by more than 10 samples must not lose any.
    return type(q)(depth=10000, history=q.history, reliability=q.reliability,
                   durability=q.durability)


def stream_figures(torques, odometry, period_s) -> dict:
    """Jitter, missed periods, latency and stamp lag from (receive ns, stamp ns) lists."""
    recv = np.array([r for r, _ in torques], dtype=np.int64)
    stamps = np.array([s for _, s in torques], dtype=np.int64)
    gaps = np.diff(recv) * 1e-9
    figures = {'messages': len(torques),
               'jitter_ms': common.percentiles(np.abs(gaps - period_s), 1e3),
               'missed_periods': int(np.sum(np.maximum(np.round(gaps / period_s) - 1, 0))),
               'latency_ms': common.percentiles((recv - stamps) * 1e-9, 1e3)}
    if odometry:
        odom_recv = np.array([r for r, _ in odometry], dtype=np.int64)
        odom_stamp = np.array([s for _, s in odometry], dtype=np.int64)
        newest = np.maximum.accumulate(odom_stamp)
        idx = np.searchsorted(odom_recv, recv, side='right') - 1
        ok = idx >= 0
        figures['stamp_lag_ms'] = common.percentiles((newest[idx[ok]] - stamps[ok]) * 1e-9,
                                                     1e3)
        ogaps = np.diff(odom_recv) * 1e-9
        figures['odometry_jitter_ms'] = common.percentiles(np.abs(ogaps - period_s), 1e3)
    return figures


def run_system(rate, duration, odom_timeout=None) -> dict:
    """Run the three nodes in real time; figures over ``duration`` s once engaged."""
    common.claim_ros_domain()
    controller_params = {'trigger': 'timer', 'control_rate': float(rate)}
    if odom_timeout is not None:
        controller_params['odom_timeout'] = float(odom_timeout)
    procs = []
    with common.Monitor('bench_realtime_monitor') as monitor:
        monitor.watch_diagnostics()
        torques = monitor.record(TORQUES, _joint_state(), _deep_qos())
        odometry = monitor.record(ODOM, _odometry(), _deep_qos())
        try:
            procs.append(common.start_node(common.REFERENCE))
            procs.append(common.start_node(common.CONTROLLER, controller_params))
            procs.append(common.start_node(common.PLANT, {
                'time_mode': 'realtime', 'simulation.control_rate': float(rate)}))
            monitor.wait_for(lambda: monitor.diagnostics.get(CONTROLLER_STATUS, {}).get(
                'reference_held') == 'True', 60.0, 'the controller to hold the reference')
            before = dict(monitor.diagnostics[CONTROLLER_STATUS])
            torques.clear()
            odometry.clear()
            monitor.spin_for(duration)
            n_torques, n_odom = len(torques), len(odometry)
            monitor.spin_for(1.2)  # one more controller /diagnostics report
            after = dict(monitor.diagnostics[CONTROLLER_STATUS])
        finally:
            common.stop_nodes(procs)
            common.remove_logs(procs)
    figures = stream_figures(torques[:n_torques], odometry[:n_odom], 1.0 / rate)
    commands = int(after['commands']) - int(before['commands'])
    engaged = int(after['engaged_commands']) - int(before['engaged_commands'])
    figures['engaged_share'] = engaged / commands if commands else float('nan')
    figures['zero_torque_reasons'] = {
        k.split('.', 1)[1]: int(v) - int(before.get(k, 0)) for k, v in after.items()
        if k.startswith('zero_torque.') and int(v) - int(before.get(k, 0)) > 0}
    return figures


def run_baseline(rate, duration) -> dict:
    """Run a bare rclpy timer process publishing JointState at ``rate``, same listener."""
    common.claim_ros_domain()
    script = str(Path(__file__).resolve().parent / 'bench_pingpong.py')
    child = common.start_process([sys.executable, script, '--role', 'timer',
                                  '--rate', str(rate)])
    try:
        with common.Monitor('bench_realtime_baseline') as monitor:
            torques = monitor.record(TORQUES, _joint_state(), _deep_qos())
            monitor.wait_for(lambda: len(torques) > 10, 60.0, 'the timer stream')
            torques.clear()
            monitor.spin_for(duration)
            samples = list(torques)
    finally:
        common.stop_process(child)
    return stream_figures(samples, [], 1.0 / rate)


def _joint_state():
    from sensor_msgs.msg import JointState
    return JointState


def _odometry():
    from nav_msgs.msg import Odometry
    return Odometry


def main(argv=None) -> int:
    """Run baseline and system at each rate, interleaved; print medians and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[500.0, 1000.0], help='Hz')
    parser.add_argument('--duration', type=float, default=60.0, help='s per run')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--odom-timeout', type=float, default=None,
                        help='controller odom_timeout, s (default: the node default)')
    parser.add_argument('--json', type=Path, help='also write all runs to this file')
    args = parser.parse_args(argv)
    if args.duration <= 0 or args.repeats < 1 or any(r <= 0 for r in args.rates):
        parser.error('--duration, --rates must be > 0 and --repeats >= 1')
    common.claim_ros_domain()
    results = {}
    for rate in args.rates:
        base, runs = [], []
        for _ in range(args.repeats):
            base.append(run_baseline(rate, args.duration))
            runs.append(run_system(rate, args.duration, args.odom_timeout))
            time.sleep(0.5)
        med = {key: common.median_of(runs, key) for key in (
            ('jitter_ms', 'p50'), ('jitter_ms', 'p99'), ('jitter_ms', 'max'),
            ('latency_ms', 'p50'), ('latency_ms', 'p99'), ('stamp_lag_ms', 'p50'),
            ('stamp_lag_ms', 'p99'), ('missed_periods',), ('engaged_share',))}
        bmed = {key: common.median_of(base, key) for key in (
            ('jitter_ms', 'p50'), ('jitter_ms', 'p99'), ('jitter_ms', 'max'),
            ('missed_periods',))}
        results[str(rate)] = {'system': runs, 'baseline': base,
                              'median': {'/'.join(k): v for k, v in med.items()},
                              'baseline_median': {'/'.join(k): v for k, v in bmed.items()}}
        print(f'{rate:g} Hz, {args.duration:g} s, median of {args.repeats}:')
        print(f'  torque jitter p50 {med[("jitter_ms", "p50")]:.3f} ms, p99 '
              f'{med[("jitter_ms", "p99")]:.3f} ms, max {med[("jitter_ms", "max")]:.2f} ms '
              f'(bare timer: p50 {bmed[("jitter_ms", "p50")]:.3f}, p99 '
              f'{bmed[("jitter_ms", "p99")]:.3f}, max {bmed[("jitter_ms", "max")]:.2f} ms; '
              f'p99 ratio {med[("jitter_ms", "p99")] / bmed[("jitter_ms", "p99")]:.2f})')
        print(f'  missed periods {med[("missed_periods",)]:.0f} of '
              f'{rate * args.duration:.0f} (bare timer {bmed[("missed_periods",)]:.0f})')
        print(f'  latency (receive - odometry stamp) p50 {med[("latency_ms", "p50")]:.3f} ms, '
              f'p99 {med[("latency_ms", "p99")]:.3f} ms; stamp lag p50 '
              f'{med[("stamp_lag_ms", "p50")]:.3f} ms, p99 {med[("stamp_lag_ms", "p99")]:.3f} '
              f'ms; engaged share {med[("engaged_share",)]:.3f}')
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
