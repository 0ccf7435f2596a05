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

"""Repeat an executable's signal exit beside readers that come and go; count its crashes.

The repro of issue 14's exit-time SIGSEGV (a Fast DDS receive thread in
``StatefulWriter::matched_reader_add`` calling a writer listener that the exit had set
to null; docs/guide/install.md). Each run starts the executable (``python -m MODULE``
from ``--tree``, default this checkout), waits until the probe's reader of its output
topic has matched it, SIGINTs it and records its exit status (-11: SIGSEGV) and, for the
controller, whether its one zero torque command arrived. Meanwhile a churn process keeps
creating and deleting readers of the executable's topics, and every few rounds its whole
participant: each new reader is one the executable's writers match (the call that
crashed). ``--hogs`` starts that many busy loops beside (killed by PID at the end)::

    .venv/bin/python bench/repro_exit_race.py --runs 30 --hogs 2
    .venv/bin/python bench/repro_exit_race.py --runs 30 --hogs 2 --tree /tmp/old_checkout
    .venv/bin/python bench/repro_exit_race.py --executable plant --runs 10

Prints one line per run and the count of each exit status. The race's window is a few
instructions, so a count of 0 in N runs bounds its rate, it does not prove it gone.
"""

import argparse
import collections
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402, I100  (bench/ is not a package)

#: Executable -> (module, the output topic the probe waits for, its ROS arguments).
#: The controller on odometry trigger publishes nothing but its zero at the signal.
EXECUTABLES = {
    'controller': ('omni_relay_controller.controller_node', 'wheel_torques',
                   ['-p', 'trigger:=odometry']),
    'plant': ('omni_sim_plant.plant_node', 'odom', []),
    'reference': ('omni_sim_plant.reference_node', 'reference', []),
}
#: Topics whose readers the churn process creates and deletes (the executables' outputs).
CHURN_TOPICS = ('wheel_torques', '/diagnostics', 'odom', 'reference', '/rosout',
                '/parameter_events')
#: Churn rounds per participant: then the churn's whole Context goes and a new one comes.
ROUNDS_PER_PARTICIPANT = 10


def _message_types():
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import Log, ParameterEvent
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    return {'wheel_torques': JointState, '/diagnostics': DiagnosticArray, 'odom': Odometry,
            'reference': MultiDOFJointTrajectory, '/rosout': Log,
            '/parameter_events': ParameterEvent}


def churn() -> int:
    """Create and delete readers of CHURN_TOPICS until SIGTERM (the ``--role churn`` side)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from omni_msgs_config.ros.dds_teardown import close_context

    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    types = _message_types()
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    while not stop:
        context = Context()
        rclpy.init(context=context)
        node = rclpy.create_node('churn', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        for _ in range(ROUNDS_PER_PARTICIPANT):
            if stop:
                break
            subs = [node.create_subscription(types[t], t, lambda _m: None, reliable)
                    for t in CHURN_TOPICS]
            executor.spin_once(timeout_sec=0.02)
            for sub in subs:
                node.destroy_subscription(sub)
            executor.spin_once(timeout_sec=0.01)
        close_context(context, [node], executor)
    return 0


def run_once(probe, executor, subscription, command: list, tree: str, env) -> tuple:
    """Start ``command``, wait for its match, SIGINT it: (exit status, messages after)."""
    proc = subprocess.Popen(command, cwd=tree, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        matched = common.wait_until(lambda: subscription.get_publisher_count() > 0, 60.0,
                                    spin=lambda: executor.spin_once(timeout_sec=0.02))
        if not matched:
            proc.kill()
            return 'no match', 0
        common.wait_until(lambda: False, random.uniform(0.0, 0.5),
                          spin=lambda: executor.spin_once(timeout_sec=0.02))
        before = len(probe.received)
        proc.send_signal(signal.SIGINT)
        status = proc.wait(timeout=60)
        common.wait_until(lambda: len(probe.received) > before, 2.0,
                          spin=lambda: executor.spin_once(timeout_sec=0.02))
        return status, len(probe.received) - before
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()


def main(argv=None) -> int:
    """Entry point: the runs, then a count per exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=30)
    parser.add_argument('--hogs', type=int, default=0, help='busy-loop processes beside')
    parser.add_argument('--executable', choices=sorted(EXECUTABLES), default='controller')
    parser.add_argument('--tree', default=str(common.ROOT),
                        help='checkout whose package the executable runs (its cwd)')
    parser.add_argument('--role', choices=['main', 'churn'], default='main',
                        help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == 'churn':
        return churn()
    domain = common.claim_ros_domain()
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from omni_msgs_config.ros.dds_teardown import close_context

    module, topic, ros_args = EXECUTABLES[args.executable]
    command = [sys.executable, '-m', module, '--ros-args', *ros_args]
    env = {**os.environ, 'PYTHONPATH': args.tree}
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
            for _ in range(args.hogs)]
    churner = subprocess.Popen([sys.executable, __file__, '--role', 'churn'], env=env)
    context = Context()
    rclpy.init(context=context)
    probe = rclpy.create_node('repro_probe', context=context)
    probe.received = []
    subscription = probe.create_subscription(
        _message_types()[topic], topic, probe.received.append,
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    counts = collections.Counter()
    print(f'{args.executable} from {args.tree}, ROS_DOMAIN_ID {domain}, {args.hogs} hogs, '
          f'load {os.getloadavg()[0]:.2f}', flush=True)
    try:
        for run in range(args.runs):
            status, after = run_once(probe, executor, subscription, command, args.tree, env)
            counts[status] += 1
            print(f'run {run + 1}: exit {status}, {after} message(s) after the signal',
                  flush=True)
            # Out of the discovery of the next one: the probe's graph forgets the old one.
            time.sleep(0.2)
    finally:
        for proc in [churner, *hogs]:
            proc.terminate()
        for proc in [churner, *hogs]:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        close_context(context, [probe], executor)
    print(f'exit statuses of {sum(counts.values())} runs: '
          + ', '.join(f'{k}: {n}' for k, n in sorted(counts.items(), key=str))
          + f'; SIGSEGV (-11): {counts[-11]}; load {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
