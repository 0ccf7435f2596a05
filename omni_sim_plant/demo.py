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

"""``demo``: the main job of ``make demo``: the Section 4 scenario as a ROS 2 closed loop.

The plant, reference and controller nodes run in lockstep on simulated time (the
launch-free harness, :func:`omni_sim_plant.harness.run_lockstep`); the same
config then runs in the offline simulator, and the demo writes the plot (Fig. 2 path,
errors, wheel torques) and the metrics of both, with how far they are apart.

Exit status (``docs/reference/cli.md``): 0 done, 1 the ROS loop failed (a harness time-out), 2 a
usage or config error (one line on stderr), such as a ``--duration`` outside (0,
:data:`MAX_DURATION_S`] or an ``--out`` folder that cannot be written.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
import tempfile

import numpy as np

from omni_msgs_config.params import Config, ConfigError, load_config
from omni_relay_controller.output_files import OutputError, stdout_failed, written
from omni_relay_controller.plotting import plot_runs
from omni_relay_controller.theorem1 import evaluate
from omni_sim_plant.harness import HarnessError, run_lockstep

from .offline_simulator import simulate
from .simulate_cli import (check_run_periods, check_substeps, EXIT_INTERRUPTED, EXIT_OK,
                           EXIT_RUNTIME, EXIT_USAGE, OneLineParser)

#: Longest ``--duration`` (simulated s). The lockstep harness sends the whole reference as
#: one chunk covering duration + 1 s on the reference node's 0.01 s grid, and a chunk holds
#: at most 10000 points (``reference_node.MAX_REFERENCE_POINTS``, the controller's
#: ``max_reference_points``): 98.99 s, rounded down.
MAX_DURATION_S = 90.0
#: The files the demo writes in ``--out``.
OUTPUTS = ('demo_section4.png', 'demo_metrics.json')


def build_parser() -> argparse.ArgumentParser:
    """Command-line options of ``demo``."""
    parser = OneLineParser(
        prog='demo', description='Section 4 scenario: controller, plant and reference nodes '
        'in lockstep, compared with the offline simulator; writes a plot and metrics.')
    parser.add_argument('--config', help='YAML config (default: the package default)')
    parser.add_argument('--duration', type=float, default=30.0,
                        help=f'simulated seconds, at most {MAX_DURATION_S:g} (default 30)')
    parser.add_argument('--out', default='out', help='output folder (default out/)')
    return parser


def check_duration(duration: float, control_rate: float) -> None:
    """Refuse a duration outside (0, MAX_DURATION_S] or of too few or too many periods."""
    if not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f'--duration must be a positive number, got {duration}')
    if duration > MAX_DURATION_S:
        raise ConfigError(f'--duration: at most {MAX_DURATION_S:g} s (the lockstep loop sends '
                          f'the reference as one chunk of at most 10000 points), got '
                          f'{duration:g}')
    check_run_periods(duration, control_rate)


def check_out_dir(out: Path) -> None:
    """Create ``out`` and make sure files can be written in it, before the long run."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        for name in OUTPUTS:
            if (out / name).is_dir():
                raise IsADirectoryError(21, 'Is a directory', str(out / name))
        with tempfile.NamedTemporaryFile(dir=out, prefix='.demo-write-test-'):
            pass
    except OSError as error:
        reason = error.strerror or type(error).__name__
        where = error.filename if error.filename else out
        raise ConfigError(f'--out: cannot write in {out} ({where}: {reason})') from None


def main(argv=None) -> int:
    """Run the demo; return the exit code (0 done, 1 the ROS loop failed, 2 bad input)."""
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    try:
        config = load_config(args.config) if args.config else Config()
        check_duration(args.duration, config.simulation.control_rate)
        check_substeps(config)
        check_out_dir(out)
    except ConfigError as error:
        print(f'demo: error: {error}', file=sys.stderr)
        return EXIT_USAGE
    try:
        status = run_demo(config, args.duration, out)
        sys.stdout.flush()  # here, not in Python's exit, which reports a failure on its own
        return status
    except OSError as error:  # standard output (| head -1, a full disk): was a traceback
        print(stdout_failed('demo', error), file=sys.stderr)
        return EXIT_RUNTIME
    except KeyboardInterrupt:
        # Ctrl-C during the lockstep loop was a KeyboardInterrupt traceback (the nodes are
        # closed on the way out by the harness's running_nodes); one line, as simulate.
        print('demo: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED
    except ArithmeticError as error:
        # Values valid one by one whose products overflow (a gain of 1e308).
        print(f'demo: error: the run cannot be computed with these magnitudes '
              f'({type(error).__name__}: {" ".join(str(error).split())})', file=sys.stderr)
        return EXIT_USAGE


def run_demo(config: Config, duration: float, out: Path) -> int:
    """Run the lockstep loop and the offline simulator; write the outputs; exit code."""
    sim = config.simulation
    window = min(sim.metrics_window, duration / 2)
    report = evaluate(config)
    print(f'config {config.name}: Theorem 1 {"holds" if report.satisfied else "FAILS"}'
          + ''.join(f'\n  {reason}' for reason in report.failures))
    print(f'lockstep ROS loop: {duration:g} s of simulated time at '
          f'{sim.control_rate:g} Hz ...', flush=True)
    try:
        ros = run_lockstep(config, duration)
    except ConfigError as error:
        # A node refused a parameter the harness derived from the config.
        print(f'demo: error: {error}', file=sys.stderr)
        return EXIT_USAGE
    except HarnessError as error:
        print(f'demo: error: {error}', file=sys.stderr)
        return EXIT_RUNTIME
    offline = simulate(config, duration=duration)
    steps = min(len(ros.t), len(offline.t))
    gap = float(np.max(np.hypot(*(ros.state[:steps, :2] - offline.state[:steps, :2]).T)))
    metrics = {'ros_lockstep': ros.metrics(window).as_dict(),
               'offline_simulate': offline.metrics(window).as_dict()}
    summary = {
        'config': config.name, 'duration_s': duration,
        'control_rate_hz': sim.control_rate, 'theorem1_satisfied': report.satisfied,
        'ros_wall_time_s': ros.wall_time_s,
        'ros_steps_per_second': len(ros.t) / ros.wall_time_s,
        'offline_wall_time_s': offline.wall_time_s,
        'max_position_gap_ros_vs_offline_m': gap,
        'engaged_share': float(np.mean(ros.engaged)), 'metrics': metrics}
    try:  # a full disk after the run: one line, exit 1, nothing half-written left
        with written('--out', out / 'demo_metrics.json') as path:
            Path(path).write_text(json.dumps(summary, indent=2) + '\n')
        with written('--out', out / 'demo_section4.png') as path:
            plot_runs([('ROS 2 lockstep', ros), ('offline simulate', offline)], path,
                      title=f'{config.name}: circle (26), {sim.control_rate:g} Hz, '
                      f'x(0) = {tuple(sim.initial_error)}')
    except OutputError as error:
        print(f'demo: error: {error}', file=sys.stderr)
        return EXIT_RUNTIME
    for name, m in metrics.items():
        print(f'{name:>17}: last {m["window_s"]:g} s: position error rms '
              f'{m["rms_position_error"] * 1e3:.2f} mm, max {m["max_position_error"] * 1e3:.2f}'
              f' mm; heading error rms {m["rms_heading_error"]:.4f} rad, max '
              f'{m["max_heading_error"]:.4f} rad')
    print(f'ROS loop: {len(ros.t)} periods in {ros.wall_time_s:.1f} s wall '
          f'({len(ros.t) / ros.wall_time_s:.0f} periods/s); largest position gap to the '
          f'offline simulator {gap:.2e} m')
    print(f'wrote {out / "demo_section4.png"} and {out / "demo_metrics.json"}')
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
