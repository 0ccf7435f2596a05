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

"""What one control tick costs: the controller against the idiomatic rclpy floor (issue 17.3).

Two parts, both by default (about 2.5 minutes on the 2-core machine):

``--parts``: the cost of each part of the tick, in this process, as the thread's CPU time
over loops (median of repeats, microseconds per call): the clock read, decoding the raw
odometry, the law step (the tracking core: judge the sample, law, wheel torques,
saturation), encoding the torques and controller_state (idiomatic rclpy messages and the
pre-serialized CDR the node uses), publishing each (to one matched subscriber), the
whole tick of the real node (``ControlCycle.on_timer``, everything but the executor),
and the executor's own overhead per timer callback (an empty callback, rclpy's
EventsExecutor and SingleThreadedExecutor).

``--processes``: three subjects run one after the other, repeat by repeat, in the same
surroundings (bench_realtime.py's odometry feeder at the control rate):

- ``floor``: the idiomatic rclpy node that does the minimum (this script ``--role
  floor``): one Odometry subscription (deserialized by rclpy) and a 1 kHz timer that
  publishes one JointState built per tick;
- ``controller``: the controller node (trigger timer, same rate);
- ``bare``: a bare rclpy timer publishing a prebuilt JointState (bench_pingpong.py
  ``--role timer``, the jitter floor of bench_realtime.py).

All at ``--priority`` (SCHED_FIFO 80 by default). Printed: the CPU time per tick
(``/proc/PID/stat`` utime + stime over the window / messages published in it) of the
controller and the floor, their ratio (target <= 0.5), and the missed periods
(``round(gap / period) - 1`` summed over the published stream) of the controller and the
bare timer, their ratio (target <= 1.5; over all repeats together: they are small
counts); medians over ``--repeats``.

    .venv/bin/python bench/bench_tick_cost.py                      # both, < 3 minutes
    .venv/bin/python bench/bench_tick_cost.py --parts              # in-process breakdown
    .venv/bin/python bench/bench_tick_cost.py --processes --repeats 5 --duration 8
    .venv/bin/python bench/bench_tick_cost.py --json /tmp/tick.json

Figures taken while other work runs on the machine are indicative only.
"""

import argparse
import json
import os
from pathlib import Path
import statistics
import sys
import time

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_realtime  # noqa: E402, I100  (bench/ is not a package)
import common  # noqa: E402

TARGET_CPU_RATIO = 0.5
TARGET_MISSED_RATIO = 1.5


# --------------------------------------------------------------------------- floor node

def floor_main(rate: float, realtime_priority: int) -> int:
    """Child process: the idiomatic floor node (Odometry in, one JointState per tick)."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    from omni_msgs_config import contract
    from omni_msgs_config.ros import qos

    node, pub = common.torque_publisher_node('bench_floor', realtime_priority)
    newest = []

    def on_odometry(msg):
        newest[:] = [msg]

    def tick():
        msg = JointState()
        msg.header.stamp = newest[0].header.stamp if newest else node.get_clock().now().to_msg()
        msg.name = list(contract.DEFAULT_WHEEL_NAMES)
        x = newest[0].pose.pose.position.x if newest else 0.0
        msg.effort = [x, 0.0, 0.0]
        pub.publish(msg)

    node.create_subscription(Odometry, contract.ODOM_TOPIC, on_odometry, qos.CONTROL_QOS)
    node.create_timer(1.0 / rate, tick)
    return common.spin_until_interrupted(node, 'single')


def run_floor(cfg, duration, warmup) -> dict:
    """Run the floor node beside the feeder; its stream figures and CPU per tick."""
    procs = bench_realtime._surroundings(cfg, duration)
    child = common.start_process([sys.executable, __file__, '--role', 'floor', '--rate',
                                  str(cfg['rate']), '--priority', str(cfg['priority'])],
                                 env=dict(os.environ, PYTHONPATH=str(common.ROOT)))
    procs.append(child)
    try:
        with common.Monitor('bench_tick_cost_floor') as monitor:
            torques = monitor.record_timestamps(bench_realtime.TORQUES,
                                                bench_realtime._joint_state(),
                                                bench_realtime._deep_qos())
            monitor.wait_for(lambda: len(torques) > 10, 60.0, 'the floor stream')
            monitor.spin_for(warmup)
            torques.clear()
            cpu0 = bench_realtime._cpu_sample(child.pid)[0]
            start = time.time_ns()
            monitor.spin_for(duration)
            window = start, time.time_ns()
            cpu1 = bench_realtime._cpu_sample(child.pid)[0]
            monitor.spin_for(0.5)
            samples = list(torques)
    finally:
        for proc in procs:
            common.stop_process(proc)
    figures = bench_realtime.stream_figures(samples, 1.0 / cfg['rate'], window)
    figures['cpu_s'] = cpu1 - cpu0
    figures['cpu_per_tick_ms'] = 1e3 * (cpu1 - cpu0) / max(figures['messages'], 1)
    return figures


def run_controller(cfg, duration, warmup) -> dict:
    """Run the controller (bench_realtime's alone case); add its CPU per tick."""
    figures = bench_realtime.run_system(cfg, duration, warmup)
    cpu_s = figures['cpu_share'] * duration
    figures['cpu_per_tick_ms'] = 1e3 * cpu_s / max(figures['messages'], 1)
    return figures


def processes(args) -> dict:
    """Run the floor, the controller and the bare timer, interleaved by repeat."""
    cfg = {'case': 'alone', 'rate': args.rate, 'priority': args.priority,
           'odom_hz': args.rate, 'controller_params': dict(args.controller_param)}
    runs = {'floor': [], 'controller': [], 'bare': []}
    for repeat in range(args.repeats):
        load = bench_realtime.load_average()
        try:
            floor = run_floor(cfg, args.duration, args.warmup)
            controller = run_controller(cfg, args.duration, args.warmup)
            bare = bench_realtime.run_baseline(cfg, args.duration, args.warmup)
        except (RuntimeError, KeyError, OSError) as error:
            print(f'  [{repeat + 1}/{args.repeats}] failed: {error}', flush=True)
            continue
        lost = [name for name, r in (('floor', floor), ('controller', controller),
                                     ('bare', bare)) if r['messages'] < 0.5 * r['nominal']]
        if lost:
            # A stream this thin is a starved listener or node, not a cost: leave it out.
            print(f'  [{repeat + 1}/{args.repeats}] left out: under half the nominal messages '
                  f'from {", ".join(lost)} (load {load[0]})', flush=True)
            continue
        runs['floor'].append(floor)
        runs['controller'].append(controller)
        runs['bare'].append(bare)
        print(f'  [{repeat + 1}/{args.repeats}] load {load[0]}: CPU/tick controller '
              f'{controller["cpu_per_tick_ms"]:.3f} ms, floor {floor["cpu_per_tick_ms"]:.3f} '
              f'ms; missed controller {controller["missed_periods"]}, bare '
              f'{bare["missed_periods"]}, floor {floor["missed_periods"]} '
              f'(of {controller["nominal"]:.0f})', flush=True)
        tick = controller.get('tick_diagnostics', {})
        if tick:
            print('      controller /diagnostics (last window): ' + ', '.join(
                f'{k} {v}' for k, v in sorted(tick.items()) if not k.endswith('.samples')),
                flush=True)
    if not runs['controller']:
        return {'runs': runs}
    med = {name: {key: statistics.median(r[key] for r in rs)
                  for key in ('cpu_per_tick_ms', 'missed_periods', 'messages')
                  if key in rs[0]} for name, rs in runs.items()}
    ratios = [c['cpu_per_tick_ms'] / f['cpu_per_tick_ms']
              for c, f in zip(runs['controller'], runs['floor'])]
    missed = [c['missed_periods'] / max(b['missed_periods'], 1)
              for c, b in zip(runs['controller'], runs['bare'])]
    # Missed periods are small counts: their ratio is taken over all repeats together.
    pooled = sum(c['missed_periods'] for c in runs['controller']) / max(
        sum(b['missed_periods'] for b in runs['bare']), 1)
    result = {'runs': runs, 'median': med, 'cpu_ratio_median': statistics.median(ratios),
              'missed_ratio_pooled': pooled, 'missed_ratio_median': statistics.median(missed),
              'cpu_ratios': ratios, 'missed_ratios': missed}
    print(f'\nprocesses at {args.rate:g} Hz, priority {args.priority}, {args.duration:g} s x '
          f'{len(ratios)} repeats (medians):')
    print(f'  CPU per tick: controller {med["controller"]["cpu_per_tick_ms"]:.3f} ms, '
          f'idiomatic floor {med["floor"]["cpu_per_tick_ms"]:.3f} ms: ratio '
          f'{result["cpu_ratio_median"]:.2f} (target <= {TARGET_CPU_RATIO}; per repeat '
          f'{", ".join(f"{r:.2f}" for r in ratios)})')
    print(f'  missed periods (median): controller {med["controller"]["missed_periods"]:.0f}, '
          f'bare timer {med["bare"]["missed_periods"]:.0f}, floor '
          f'{med["floor"]["missed_periods"]:.0f}; controller / bare over all repeats '
          f'{sum(c["missed_periods"] for c in runs["controller"])} / '
          f'{sum(b["missed_periods"] for b in runs["bare"])} = {pooled:.2f} (target <= '
          f'{TARGET_MISSED_RATIO}; per repeat {", ".join(f"{r:.2f}" for r in missed)}, a bare '
          f'count of 0 counts as 1)')
    return result


# --------------------------------------------------------------------------- parts

def _per_call_us(fn, n, repeats) -> float:
    """Median over ``repeats`` of the mean CPU time (us) of ``n`` calls of ``fn``.

    The calling thread's CPU time (``time.thread_time_ns``), not the wall clock: on a busy
    machine a wall-clock loop also counts the time the scheduler gave to others. DDS work
    that other threads do for a publish is not in it (the process figures have it).
    """
    times = []
    for _ in range(repeats):
        start = time.thread_time_ns()
        for _ in range(n):
            fn()
        times.append((time.thread_time_ns() - start) / n * 1e-3)
    return statistics.median(times)


def _executor_overhead_us(kind, seconds=1.0) -> float:
    """CPU (us) per callback of an empty timer spun by the ``kind`` executor."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = Node('bench_tick_cost_executor', context=context)
        calls = [0]

        def tick():
            calls[0] += 1
        node.create_timer(2e-5, tick)  # due all the time: the executor's own cost
        executor = common.make_executor(kind, context)
        executor.add_node(node)
        cpu0, deadline = time.process_time(), time.monotonic() + seconds
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        cpu = time.process_time() - cpu0
        executor.shutdown()
        node.destroy_node()
        return cpu / max(calls[0], 1) * 1e6
    finally:
        rclpy.try_shutdown(context=context)


def parts(args) -> dict:
    """Measure the cost of each part of one tick, in this process."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from omni_msgs_config import contract, decoding
    from omni_msgs_config.params import Config
    from omni_msgs_config.references import make_reference
    from omni_msgs_config.ros import cdr, conversions, dds_teardown, qos
    from omni_msgs_config.trajectory import TrajectoryReference
    from omni_relay_controller.controller_node import ControllerNode

    n, repeats = args.loops, 5
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    results = {}
    try:
        node = ControllerNode(context=context, parameter_overrides=[
            Parameter('trigger', value='timer'), Parameter('odom_timeout', value=3600.0)])
        listener = Node('bench_tick_cost_listener', context=context)
        for topic, kind in ((contract.WHEEL_TORQUES_TOPIC, JointState),
                            (contract.CONTROLLER_STATE_TOPIC, Float64MultiArray)):
            listener.create_subscription(kind, topic, lambda _data: None, qos.CONTROL_QOS,
                                         raw=True)
        common.wait_until(lambda: node.torque_pub.get_subscription_count() > 0
                          and node.state_pub.get_subscription_count() > 0, 10.0)
        now = node.now_ns()
        ref = TrajectoryReference.from_reference(make_reference(Config().reference), now,
                                                 10_000_000, 20_000, contract.ODOM_FRAME, now)
        node.tracker.on_reference(ref, received_ns=now)
        state = (1.0, 0.5, 0.2, 0.1, -0.1, 0.05)
        stamps = iter(range(now, now + 10**15, 1000))
        odom = serialize_message(conversions.sample_to_odometry(now, state))
        sample = decoding.cdr_odometry_to_sample(odom)
        tracker = node.tracker

        def law_step():
            tracker.on_sample(sample._replace(stamp_ns=next(stamps)), received_ns=now)
            return tracker.on_tick(now)
        command = law_step()
        assert command.engaged, command
        names = node.wheel_names
        js_encoder = cdr.JointStateEncoder(names, contract.BASE_FRAME)
        label = ' '.join(contract.CONTROLLER_STATE_FIELDS)
        state_encoder = cdr.Float64ArrayEncoder(cdr.CONTROLLER_STATE_SIZE, label)
        js_msg = conversions.torques_to_joint_state(command.stamp_ns, command.torques, names)
        state_msg = conversions.command_to_controller_state(command)
        js_bytes = js_encoder.encode(command.stamp_ns, command.torques)
        state_bytes = state_encoder.encode(cdr.controller_state_values(command))
        clock = node.get_clock()
        handle = clock.handle
        cases = [
            ('clock: get_clock().now().nanoseconds', lambda: clock.now().nanoseconds),
            ('clock: clock.handle.get_now().nanoseconds', lambda: handle.get_now().nanoseconds),
            ('decode odometry (raw CDR, struct)', lambda: decoding.cdr_odometry_to_sample(odom)),
            ('law step (tracking core: sample, law, torques)', law_step),
            ('encode torques: JointState message', lambda: conversions.torques_to_joint_state(
                command.stamp_ns, command.torques, names)),
            ('encode torques: pre-serialized CDR', lambda: js_encoder.encode(
                command.stamp_ns, command.torques)),
            ('encode controller_state: message', lambda: conversions.command_to_controller_state(
                command)),
            ('encode controller_state: pre-serialized CDR', lambda: state_encoder.encode(
                cdr.controller_state_values(command))),
            ('publish torques: message', lambda: node.torque_pub.publish(js_msg)),
            ('publish torques: bytes', lambda: node.torque_pub.publish(js_bytes)),
            ('publish controller_state: message', lambda: node.state_pub.publish(state_msg)),
            ('publish controller_state: bytes', lambda: node.state_pub.publish(state_bytes)),
        ]
        if hasattr(node, 'tick_statistics'):
            stats = node.tick_statistics
            cases.append(('tick statistics: record one tick', lambda: stats.tick(
                next(stamps), 1000, True)))

        def whole_tick():  # a fresh sample each tick: the engaged path
            node.cycle.keep_newest_odometry(serialize_odom(node.now_ns()))
            node.cycle.on_timer()
        raw = bytearray(odom)

        def serialize_odom(stamp_ns):
            sec, nanosec = divmod(stamp_ns, 1_000_000_000)
            raw[4:12] = sec.to_bytes(4, 'little', signed=True) + nanosec.to_bytes(4, 'little')
            return bytes(raw)
        cases.append(('whole tick: ControlCycle.on_timer (no executor)', whole_tick))

        # The plant's step (plant_node): its odometry out, the wheel torques in.
        odom_pub = listener.create_publisher(Odometry, 'bench_tick_cost_odom', qos.CONTROL_QOS)
        node.create_subscription(Odometry, 'bench_tick_cost_odom', lambda _data: None,
                                 qos.CONTROL_QOS, raw=True)
        common.wait_until(lambda: odom_pub.get_subscription_count() > 0, 10.0)
        odom_encoder = cdr.OdometryEncoder(contract.ODOM_FRAME, contract.BASE_FRAME)
        odom_msg = conversions.sample_to_odometry(now, state)
        odom_bytes = odom_encoder.encode(now, state)
        cases += [
            ('plant: encode odometry: Odometry message', lambda: conversions.sample_to_odometry(
                now, state)),
            ('plant: encode odometry: pre-serialized CDR', lambda: odom_encoder.encode(
                now, state)),
            ('plant: publish odometry: message', lambda: odom_pub.publish(odom_msg)),
            ('plant: publish odometry: bytes', lambda: odom_pub.publish(odom_bytes)),
            ('plant: torques in: rclpy deserialize JointState', lambda: deserialize_message(
                js_bytes, JointState)),
            ('plant: torques in: raw CDR (cdr.cdr_joint_state)', lambda: cdr.cdr_joint_state(
                js_bytes)),
        ]

        def window():  # what 1000 ticks record, as at 1 kHz with the 1 s default
            for _ in range(1000):
                node.tick_statistics.tick(next(stamps), 100_000, True)
                node.tick_statistics.command_age(1_000_000)

        def diagnostics():
            window()
            node.publish_diagnostics()
        cases.append(('diagnostics: 1000 ticks recorded (no report)', window))
        cases.append(('diagnostics: 1000 ticks recorded, then publish_diagnostics', diagnostics))
        print(f'parts of a tick, in one process ({n} calls x {repeats}, median; CPU us per '
              f'call of this thread):')
        for name, fn in cases:
            fn()
            results[name] = _per_call_us(fn, n if 'diagnostics' not in name else 20, repeats)
            print(f'  {name:<56} {results[name]:8.2f}', flush=True)
        listener.destroy_node()
        dds_teardown.destroy_node(node)  # a LifecycleNode: its participant goes now
    finally:
        rclpy.try_shutdown(context=context)
    for kind in ('events', 'single'):
        name = f'executor overhead per timer callback: {kind}'
        results[name] = _executor_overhead_us(kind)
        print(f'  {name:<56} {results[name]:8.2f}  (CPU)', flush=True)
    return results


def main(argv=None) -> int:
    """Run the parts and/or the process comparison; print the figures and the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--role', choices=('bench', 'floor'), default='bench',
                        help='floor: the idiomatic floor node (started by the bench)')
    parser.add_argument('--parts', action='store_true', help='only the in-process parts')
    parser.add_argument('--processes', action='store_true', help='only the process runs')
    parser.add_argument('--rate', type=float, default=1000.0, help='control rate, Hz')
    parser.add_argument('--priority', type=int, default=80, help='SCHED_FIFO priority (0: off)')
    parser.add_argument('--duration', type=float, default=5.0, help='s measured per run')
    parser.add_argument('--warmup', type=float, default=1.0, help='s skipped first')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--loops', type=int, default=2000, help='parts: calls per loop')
    parser.add_argument('--controller-param', action='append', default=[],
                        type=lambda rule: tuple(rule.split(':=', 1)), metavar='NAME:=VALUE',
                        help='extra controller parameter (repeatable), e.g. executor:=single')
    parser.add_argument('--json', type=Path, help='also write the figures to this file')
    args = parser.parse_args(argv)
    if args.role == 'floor':
        return floor_main(args.rate, args.priority)
    if args.duration <= 0 or args.repeats < 1 or args.rate <= 0 or not 0 <= args.priority <= 99:
        parser.error('--duration and --rate must be > 0, --repeats >= 1, --priority 0..99')
    if any(len(rule) != 2 for rule in args.controller_param):
        parser.error('--controller-param: expected NAME:=VALUE')
    both = not (args.parts or args.processes)
    common.claim_ros_domain()
    started = time.monotonic()
    print(f'bench_tick_cost; {os.cpu_count()} CPUs, load {bench_realtime.load_average()}',
          flush=True)
    out = {}
    if args.parts or both:
        out['parts_us'] = parts(args)
    if args.processes or both:
        out['processes'] = processes(args)
    print(f'\n{time.monotonic() - started:.0f} s; load {bench_realtime.load_average()}')
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=str))
    return 0


if __name__ == '__main__':
    sys.exit(main())
