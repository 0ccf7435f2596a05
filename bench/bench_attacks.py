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

"""The controller's torque stream under attack, on the wall clock (tests use /clock time).

One controller process (trigger timer, ``--rate`` Hz, real time) is fed odometry by a
feeder process (this script, ``--role feeder``) in four phases of ``--phase`` s each:

- ``quiet``: odometry at 1 kHz: the baseline of the same run;
- ``flood``: odometry at ``--flood-hz`` (10 kHz by default);
- ``huge_reference``: 1 kHz odometry and one 100,000-point reference (refused by size,
  never decoded: ``max_reference_points`` is 10,000);
- ``large_reference``: 1 kHz odometry and one 10,000-point reference (at the limit:
  decoded in the controller's worker thread, off the control path).

The monitor (this process) records the receive time of every torque message from a raw
subscription. Per phase: torque rate against nominal, the largest gap, and the number of
gaps longer than two control periods; each the median over ``--repeats`` runs.

    .venv/bin/python bench/bench_attacks.py                 # 5 s phases, 3 repeats
    .venv/bin/python bench/bench_attacks.py --phase 3 --repeats 1
"""

import argparse
import json
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402, I100  (bench/ is not a package)

PHASES = ('quiet', 'flood', 'huge_reference', 'large_reference')


def feed(phase_s: float, flood_hz: float):
    """Publish the four phases; print the phase start times (system clock ns) as JSON."""
    from nav_msgs.msg import Odometry
    import rclpy
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from omni_msgs_config import contract
    from omni_msgs_config.ros import conversions, qos
    from omni_msgs_config.params import Config
    from omni_msgs_config.references import make_reference
    from omni_msgs_config.trajectory import TrajectoryReference

    rclpy.init()
    node = rclpy.create_node('attack_feeder')
    odom = node.create_publisher(Odometry, contract.ODOM_TOPIC, qos.CONTROL_QOS)
    ref = node.create_publisher(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC,
                                qos.REFERENCE_QOS)
    circle = make_reference(Config().reference)

    def reference(points):
        now = time.time_ns()
        return conversions.reference_to_trajectory(TrajectoryReference.from_reference(
            circle, now, 10_000_000, points, contract.ODOM_FRAME, now))

    # Built before the run: building and serializing them is the attacker's cost.
    huge, large, normal = reference(100_000), reference(10_000), reference(3001)
    common.wait_until(lambda: odom.get_subscription_count() > 0, 30.0)
    ref.publish(normal)
    state = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    starts = {}
    for phase in PHASES:
        starts[phase] = time.time_ns()
        if phase == 'huge_reference':
            ref.publish(huge)
        elif phase == 'large_reference':
            ref.publish(large)
        period = 1.0 / (flood_hz if phase == 'flood' else 1000.0)
        end = time.perf_counter() + phase_s
        due = time.perf_counter()
        while due < end:
            odom.publish(conversions.sample_to_odometry(time.time_ns(), state))
            due += period
            while time.perf_counter() < due:
                pass
    starts['end'] = time.time_ns()
    print(json.dumps(starts), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def phase_figures(received_ns, start_ns, end_ns, period_s) -> dict:
    """Rate against nominal, largest gap and gaps > 2 periods of one phase's torques."""
    t = np.array([r for r in received_ns if start_ns <= r < end_ns], dtype=np.int64)
    span = (end_ns - start_ns) * 1e-9
    gaps = np.diff(t) * 1e-9 if t.size > 1 else np.array([span])
    return {'rate_share': t.size / (span / period_s), 'max_gap_ms': float(gaps.max() * 1e3),
            'gaps_over_2_periods': int(np.sum(gaps > 2 * period_s))}


def run_once(args) -> dict:
    """One controller, one feeder, the four phases; figures per phase."""
    from sensor_msgs.msg import JointState

    controller = common.start_node(common.CONTROLLER, {
        'trigger': 'timer', 'control_rate': args.rate, 'odom_timeout': 0.05})
    feeder = common.start_process([sys.executable, __file__, '--role', 'feeder',
                                   '--phase', str(args.phase), '--flood-hz',
                                   str(args.flood_hz)], stdout=-1)
    try:
        with common.Monitor('attack_monitor') as monitor:
            torques = monitor.record('wheel_torques', JointState)
            while feeder.poll() is None:
                monitor.spin(0.01)
            out, err = feeder.communicate(timeout=30)
            if feeder.returncode != 0:
                raise SystemExit(f'feeder failed: {err.decode(errors="replace")[-2000:]}')
            starts = json.loads(out.decode().strip().splitlines()[-1])
    finally:
        common.stop_nodes([controller])
        common.remove_logs([controller])
    received = [r for r, _ in torques]
    bounds = list(PHASES) + ['end']
    # The first 0.5 s of the quiet phase is start-up (discovery, first reference).
    first = starts['quiet'] + 500_000_000
    return {phase: phase_figures(received, first if phase == 'quiet' else starts[phase],
                                 starts[bounds[i + 1]], 1.0 / args.rate)
            for i, phase in enumerate(PHASES)}


def main(argv=None) -> int:
    """Run the benchmark (or the feeder role) and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--role', choices=('monitor', 'feeder'), default='monitor')
    parser.add_argument('--phase', type=float, default=5.0, help='seconds per phase')
    parser.add_argument('--rate', type=float, default=500.0, help='control rate, Hz')
    parser.add_argument('--flood-hz', type=float, default=10000.0)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--json', help='write the runs and medians to this file')
    args = parser.parse_args(argv)
    if not (args.phase > 0 and args.rate > 0 and args.flood_hz > 0 and args.repeats > 0):
        parser.error('--phase, --rate, --flood-hz and --repeats must be positive')
    common.claim_ros_domain()
    if args.role == 'feeder':
        feed(args.phase, args.flood_hz)
        return 0
    runs = [run_once(args) for _ in range(args.repeats)]
    print(f'controller at {args.rate:g} Hz, {args.phase:g} s per phase, median of '
          f'{args.repeats} run(s)')
    print(f'{"phase":<16} {"rate/nominal":>12} {"max gap ms":>11} {"gaps>2T":>8}')
    medians = {}
    for phase in PHASES:
        medians[phase] = {key: common.median_of(runs, (phase, key))
                          for key in ('rate_share', 'max_gap_ms', 'gaps_over_2_periods')}
        m = medians[phase]
        print(f'{phase:<16} {m["rate_share"]:>12.4f} {m["max_gap_ms"]:>11.2f} '
              f'{m["gaps_over_2_periods"]:>8g}')
    if args.json:
        Path(args.json).write_text(json.dumps({'runs': runs, 'medians': medians}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
