"""``demo``: the main job of ``make demo``: the Section 4 scenario as a ROS 2 closed loop.

The plant, reference and controller nodes run in lockstep on simulated time (the
launch-free harness, :func:`omni_relay_controller.harness.run_lockstep`); the same
config then runs in the offline simulator, and the demo writes the plot (Fig. 2 path,
errors, wheel torques) and the metrics of both, with how far they are apart.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from omni_msgs_config.params import Config, ConfigError, load_config


def build_parser() -> argparse.ArgumentParser:
    """Command-line options of ``demo``."""
    parser = argparse.ArgumentParser(
        prog='demo', description='Section 4 scenario: controller, plant and reference nodes '
        'in lockstep, compared with the offline simulator; writes a plot and metrics.')
    parser.add_argument('--config', help='YAML config (default: the package default)')
    parser.add_argument('--duration', type=float, default=30.0,
                        help='simulated seconds (default 30)')
    parser.add_argument('--out', default='out', help='output folder (default out/)')
    return parser


def main(argv=None) -> int:
    """Run the demo; return the exit code."""
    args = build_parser().parse_args(argv)
    try:
        config = load_config(args.config) if args.config else Config()
    except ConfigError as error:
        print(f'demo: error: {error}', file=sys.stderr)
        return 2
    if not (math.isfinite(args.duration) and args.duration > 0):
        print(f'demo: error: --duration must be a positive number, got {args.duration}',
              file=sys.stderr)
        return 2
    from omni_relay_controller.harness import HarnessError, run_lockstep
    from omni_relay_controller.plotting import plot_runs
    from omni_relay_controller.theorem1 import evaluate

    from .simulator import simulate

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sim = config.simulation
    window = min(sim.metrics_window, args.duration / 2)
    report = evaluate(config)
    print(f'config {config.name}: Theorem 1 {"holds" if report.satisfied else "FAILS"}'
          + ''.join(f'\n  {reason}' for reason in report.failures))
    print(f'lockstep ROS loop: {args.duration:g} s of simulated time at '
          f'{sim.control_rate:g} Hz ...', flush=True)
    try:
        ros = run_lockstep(config, args.duration)
    except HarnessError as error:
        print(f'demo: error: {error}', file=sys.stderr)
        return 1
    offline = simulate(config, duration=args.duration)
    steps = min(len(ros.t), len(offline.t))
    gap = float(np.max(np.hypot(*(ros.state[:steps, :2] - offline.state[:steps, :2]).T)))
    metrics = {'ros_lockstep': ros.metrics(window).as_dict(),
               'offline_simulate': offline.metrics(window).as_dict()}
    summary = {
        'config': config.name, 'duration_s': args.duration,
        'control_rate_hz': sim.control_rate, 'theorem1_satisfied': report.satisfied,
        'ros_wall_time_s': ros.wall_time_s,
        'ros_steps_per_second': len(ros.t) / ros.wall_time_s,
        'offline_wall_time_s': offline.wall_time_s,
        'max_position_gap_ros_vs_offline_m': gap,
        'engaged_share': float(np.mean(ros.engaged)), 'metrics': metrics}
    (out / 'demo_metrics.json').write_text(json.dumps(summary, indent=2) + '\n')
    plot_runs([('ROS 2 lockstep', ros), ('offline simulate', offline)],
              out / 'demo_section4.png',
              title=f'{config.name}: circle (26), {sim.control_rate:g} Hz, '
              f'x(0) = {tuple(sim.initial_error)}')
    for name, m in metrics.items():
        print(f'{name:>17}: last {m["window_s"]:g} s: position error rms '
              f'{m["rms_position_error"] * 1e3:.2f} mm, max {m["max_position_error"] * 1e3:.2f}'
              f' mm; heading error rms {m["rms_heading_error"]:.4f} rad, max '
              f'{m["max_heading_error"]:.4f} rad')
    print(f'ROS loop: {len(ros.t)} periods in {ros.wall_time_s:.1f} s wall '
          f'({len(ros.t) / ros.wall_time_s:.0f} periods/s); largest position gap to the '
          f'offline simulator {gap:.2e} m')
    print(f'wrote {out / "demo_section4.png"} and {out / "demo_metrics.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
