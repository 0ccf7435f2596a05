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

"""The floor: a bare rclpy ping-pong of the messages the lockstep loop exchanges.

One side publishes nav_msgs/Odometry (what the plant sends), the other answers each
one with a sensor_msgs/JointState carrying three efforts (what the controller sends),
as fast as they can, N round trips. Nothing else runs in the loop, so its round trips
per second bound any lockstep loop built on rclpy with these messages on this machine.

    .venv/bin/python bench/bench_pingpong.py --round-trips 2000 --repeats 3
    .venv/bin/python bench/bench_pingpong.py --mode inprocess    # both nodes, one executor

`run_pingpong()` is imported by bench_lockstep.py so that its ratios use a floor
measured in the same run. `--role echo` is the child side (started by this script).
"""

import argparse
import json
import os
from pathlib import Path
import sys
import time

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402, I100  (bench/ is not a package)

PING_TOPIC = 'bench_ping'
PONG_TOPIC = 'bench_pong'
QOS_DEPTH = 10


def _make_echo_node(rclpy_node_cls, context, name='pingpong_echo'):
    """Create a node that answers every Odometry on PING with a JointState on PONG."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    node = rclpy_node_cls(name, context=context)
    pong = node.create_publisher(JointState, PONG_TOPIC, QOS_DEPTH)
    reply = JointState()
    reply.name = ['wheel_1', 'wheel_2', 'wheel_3']

    def on_ping(msg):
        # Echo the stamp and the sequence number (in pose x) like a controller echoes
        # the odometry stamp in its command header.
        reply.header.stamp = msg.header.stamp
        reply.effort = [msg.pose.pose.position.x, 0.0, 0.0]
        pong.publish(reply)

    node.create_subscription(Odometry, PING_TOPIC, on_ping, QOS_DEPTH)
    return node


def echo_main(executor_kind='single') -> int:
    """Child process: run the echo node until SIGINT."""
    if 'ROS_DOMAIN_ID' not in os.environ:  # started by hand rather than by run_pingpong
        common.claim_ros_domain()
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    return common.spin_until_interrupted(_make_echo_node(Node, None), executor_kind)


def timer_main(rate: float, realtime_priority: int = 0) -> int:
    """Child process: a bare rclpy timer publishing JointState at ``rate`` (the jitter floor).

    ``realtime_priority`` > 0: SCHED_FIFO for the spinning thread, as the nodes apply it
    (omni_msgs_config.ros.realtime); a refusal is printed on stderr and the timer runs on.
    """
    from sensor_msgs.msg import JointState

    from omni_msgs_config import contract

    node, pub = common.torque_publisher_node('bench_timer', realtime_priority)
    msg = JointState()
    msg.name = list(contract.DEFAULT_WHEEL_NAMES)
    msg.effort = [0.0, 0.0, 0.0]

    def tick():
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)

    node.create_timer(1.0 / rate, tick)
    return common.spin_until_interrupted(node, 'single')


def run_pingpong(round_trips=2000, warmup=200, mode='processes', timeout=30.0,
                 executor_kind='single') -> dict:
    """Measure ``round_trips`` Odometry -> JointState round trips; return latency stats.

    mode 'processes': the echo side is a child process (as plant and controller are);
    'inprocess': both nodes in this process, one executor (as the lockstep harness).
    ``executor_kind``: 'single' (SingleThreadedExecutor, as the nodes) or 'events'.
    Returns round trips per second and p50/p99/max of the round-trip time in ms.
    """
    common.claim_ros_domain()
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    child = None
    if mode == 'processes':
        child = common.start_process([sys.executable, __file__, '--role', 'echo',
                                      '--executor', executor_kind])
    context = Context()
    rclpy.init(context=context)
    executor = common.make_executor(executor_kind, context)
    try:
        node = Node('pingpong_ping', context=context)
        executor.add_node(node)
        if mode == 'inprocess':
            executor.add_node(_make_echo_node(Node, context))
        ping = node.create_publisher(Odometry, PING_TOPIC, QOS_DEPTH)
        last = {'seq': -1.0}

        def on_pong(msg):
            last['seq'] = msg.effort[0]

        pong_sub = node.create_subscription(JointState, PONG_TOPIC, on_pong, QOS_DEPTH)

        def spin():
            executor.spin_once(timeout_sec=0.05)

        if not common.wait_until(lambda: ping.get_subscription_count() >= 1
                                 and pong_sub.get_publisher_count() >= 1, timeout, spin):
            raise RuntimeError('ping-pong peers did not discover each other')
        msg = Odometry()
        msg.header.frame_id = 'odom'
        msg.child_frame_id = 'base_link'
        rtts = []
        t_start = None
        for i in range(warmup + round_trips):
            if i == warmup:
                t_start = time.perf_counter()
            msg.pose.pose.position.x = float(i)
            msg.header.stamp = node.get_clock().now().to_msg()
            t0 = time.perf_counter()
            ping.publish(msg)
            deadline = t0 + timeout
            while last['seq'] != float(i):
                executor.spin_once(timeout_sec=0.1)
                if time.perf_counter() > deadline:
                    raise RuntimeError(f'no answer to ping {i} within {timeout} s')
            if i >= warmup:
                rtts.append(time.perf_counter() - t0)
        elapsed = time.perf_counter() - t_start
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=context)
        if child is not None:
            common.stop_process(child)
    return {'mode': mode, 'executor': executor_kind, 'round_trips': round_trips,
            'round_trips_per_s': round_trips / elapsed,
            'rtt_ms': common.percentiles(rtts, 1e3)}


def summarize(runs) -> dict:
    """Median over repeated runs of the rate and the latency percentiles."""
    return {'round_trips_per_s': common.median_of(runs, 'round_trips_per_s'),
            'rtt_p50_ms': common.median_of(runs, ('rtt_ms', 'p50')),
            'rtt_p99_ms': common.median_of(runs, ('rtt_ms', 'p99')),
            'repeats': len(runs)}


def main(argv=None) -> int:
    """Run the ping-pong floor and print medians over repeats."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--role', choices=['ping', 'echo', 'timer'], default='ping',
                        help='echo: the child side (started by the ping side); timer: a '
                        'bare timer publishing JointState at --rate (bench_realtime floor)')
    parser.add_argument('--rate', type=float, default=500.0, help='timer role: Hz')
    parser.add_argument('--realtime-priority', type=int, default=0,
                        help='timer role: SCHED_FIFO priority of the timer (0: off)')
    parser.add_argument('--mode', choices=['processes', 'inprocess'], default='processes')
    parser.add_argument('--executor', choices=['single', 'events'], default='single',
                        help='single: SingleThreadedExecutor (as the nodes); events: '
                        'rclpy.experimental.EventsExecutor')
    parser.add_argument('--round-trips', type=int, default=2000)
    parser.add_argument('--warmup', type=int, default=200)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--json', action='store_true', help='print the runs as JSON')
    args = parser.parse_args(argv)
    if args.role == 'echo':
        return echo_main(args.executor)
    if args.role == 'timer':
        return timer_main(args.rate, args.realtime_priority)
    if args.executor == 'events' and args.mode == 'processes':
        # Measured here: the EventsExecutor child never answered (busy loop, deaf to
        # SIGTERM), so only the in-process comparison is offered.
        parser.error('--executor events works with --mode inprocess only')
    if args.round_trips < 1 or args.repeats < 1 or args.warmup < 0:
        parser.error('--round-trips and --repeats must be >= 1, --warmup >= 0')
    runs = [run_pingpong(args.round_trips, args.warmup, args.mode,
                         executor_kind=args.executor) for _ in range(args.repeats)]
    summary = summarize(runs)
    if args.json:
        print(json.dumps({'runs': runs, 'median': summary}, indent=2))
    print(f"ping-pong ({args.mode}, {args.executor} executor, Odometry -> JointState, "
          f"{args.round_trips} round trips, "
          f"median of {args.repeats}): {summary['round_trips_per_s']:.0f} round trips/s, "
          f"RTT p50 {summary['rtt_p50_ms']:.3f} ms, p99 {summary['rtt_p99_ms']:.3f} ms")
    return 0


if __name__ == '__main__':
    sys.exit(main())
