"""``replay``: publish a bag's messages with their recorded timing, or re-run the controller.

Timed replay publishes the recorded CDR bytes (no decode) at bag time / ``--rate``, with
``--loop``, ``--start-offset``, topic selection, ``--remap old:=new`` and ``--clock`` (a
rosgraph_msgs/Clock on /clock carrying bag time). Publishers take the recorded offered
QoS (reliable / transient local only when every recorded publisher was, as rosbag2).

``--deterministic`` involves no ROS graph and no wall clock: the recorded odometry and
reference drive a fresh :class:`omni_relay_controller.tracking.TrackingController` in
bag order, one command per odometry sample (the controller node's lockstep rule), and
each command's float64 efforts are compared bit for bit with the recorded wheel
torques of the same stamp (:func:`deterministic_replay`, which follows the controller
node's rules: duplicates answered again, /clock as the node clock, the stale watch).
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
import time
from dataclasses import dataclass, field

from omni_relay_controller.bags import bagio
from omni_relay_controller.bags.bagio import BagError

#: Odometry timeout of the deterministic controller: the controller node's default.
DEFAULT_ODOM_TIMEOUT_S = 0.01


# --------------------------------------------------------------------------- deterministic

@dataclass
class ReplayCheck:
    """Outcome of a deterministic replay: which recorded commands were reproduced.

    Recorded and replayed commands are paired per stamp in order (the k-th recorded
    torques of a stamp with the k-th replayed command of that stamp), so a duplicate
    odometry sample answered twice is compared twice.
    """

    compared: int = 0
    identical: int = 0
    mismatches: list = field(default_factory=list)  # (stamp_ns, recorded, replayed)
    unmatched_recorded: int = 0  # recorded torques with no replayed command of that stamp
    unmatched_replayed: int = 0  # stamps answered in replay, with no recorded torques
    odometry: int = 0
    duplicate_odometry: int = 0
    rejected_odometry: int = 0
    references: int = 0
    clock: int = 0
    stale_commands: int = 0  # zero torques of the stale-odometry watch (/clock driven)
    shutdown_zero: int = 0  # the controller's final zero torques (SIGINT/SIGTERM)
    unanswered_duplicates: int = 0  # re-sent samples in the bag the controller did not take
    replayed: list = field(default_factory=list)  # Commands, in order

    @property
    def ok(self) -> bool:
        return (self.compared > 0 and self.identical == self.compared
                and not self.unmatched_recorded and not self.unmatched_replayed)

    def summary(self) -> dict:
        return {'compared': self.compared, 'identical': self.identical,
                'mismatched': len(self.mismatches),
                'unmatched_recorded': self.unmatched_recorded,
                'unmatched_replayed': self.unmatched_replayed, 'odometry': self.odometry,
                'duplicate_odometry': self.duplicate_odometry,
                'rejected_odometry': self.rejected_odometry, 'references': self.references,
                'clock': self.clock, 'stale_commands': self.stale_commands,
                'shutdown_zero': self.shutdown_zero,
                'unanswered_duplicates': self.unanswered_duplicates, 'bit_identical': self.ok}


def _bits(values) -> bytes:
    """Pack float64 values to IEEE-754 bytes: equal bytes means bitwise-equal floats."""
    return struct.pack(f'<{len(values)}d', *values)


def resolve_topic(bag: bagio.Bag, name: str) -> str | None:
    """Find the bag topic ``name``, or ``/name`` / ``<ns>/name`` for a relative name."""
    if name in bag.topics:
        return name
    matches = [t for t in bag.topics if t.endswith('/' + name.lstrip('/'))]
    return matches[0] if len(matches) == 1 else None


def config_of(bag: bagio.Bag, config_path=None):
    """Load the run's config: ``config_path`` if given, else the YAML stored in the bag."""
    import yaml

    from omni_msgs_config.params import Config, ConfigError, load_config
    if config_path is not None:
        return load_config(config_path)
    text = bag.run.get('config_yaml')
    if text is None:
        raise BagError(f'{bag.path}: no config in the bag metadata; pass --config')
    try:
        return Config.from_mapping(yaml.safe_load(text))
    except (ConfigError, yaml.YAMLError) as error:
        raise BagError(f'{bag.path}: config in the bag metadata is invalid: '
                       f'{bagio._one_line(error)}') from None


def deterministic_replay(bag: bagio.Bag, config, *, odom_topic='odom',
                         reference_topic='reference', torques_topic='wheel_torques',
                         clock_topic='/clock', wheel_names=None,
                         odom_timeout_s=DEFAULT_ODOM_TIMEOUT_S, law=None) -> ReplayCheck:
    """Drive a fresh TrackingController with the bag's odometry and reference.

    What the controller node does with trigger ``odometry`` (controller_node.py), step by
    step in bag (receive) order:

    - odometry: ``on_odometry``; an accepted sample, or a duplicate (equal stamp, e.g. the
      lockstep plant's retry: the first sample is kept), is answered by
      ``command(sample stamp)``; a rejected one by nothing.
    - reference: ``on_reference(traj, received_ns=node clock)``; the node clock under
      use_sim_time is the newest /clock, so the newest recorded /clock stands for it (a
      zero "start on receipt" stamp starts the trajectory there); without /clock in the
      bag, ``None`` (the newest odometry stamp, 0 before any).
    - /clock: the node's odometry-mode timer: when the held sample is older than
      ``odom_timeout_s`` on that clock, zero torques once per stale episode (the node
      checks on its control timer; here on every /clock, the same unless the timer period
      spans a timeout).

    Recorded torques (sensor_msgs/JointState, stamped with the odometry sample they
    answer) are paired per stamp with the replayed commands and compared bit for bit;
    replayed answers to duplicates beyond the recorded ones are counted as
    ``unanswered_duplicates`` (the node's KEEP_LAST 10 queue can drop re-sends that the
    recorder's KEEP_ALL queue keeps; a duplicate's answer equals the first one's). A
    trailing zero command at the newest odometry stamp beyond what was replayed is the
    node's shutdown zero (``publish_zero``) and is counted, not compared.
    """
    from omni_msgs_config import conversions
    from omni_msgs_config.contract import DEFAULT_WHEEL_NAMES
    from omni_relay_controller.tracking import ACCEPTED, DUPLICATE, TrackingController
    wheel_names = tuple(wheel_names or DEFAULT_WHEEL_NAMES)
    topics = {}
    for role, name in (('odom', odom_topic), ('reference', reference_topic),
                       ('torques', torques_topic)):
        found = resolve_topic(bag, name)
        if found is None:
            raise BagError(f'{bag.path}: no {name} topic in the bag (topics: '
                           f'{", ".join(bag.topics) or "none"})')
        topics[found] = role
    clock = resolve_topic(bag, clock_topic) if clock_topic else None
    if clock is not None:
        topics[clock] = 'clock'
    controller = TrackingController(config, law, odom_timeout_s=odom_timeout_s)
    check = ReplayCheck()
    recorded: dict[int, list] = {}
    replayed: dict[int, list] = {}
    clock_ns = None
    stale_published = False
    last_recorded = None  # (stamp, torques) of the last recorded message, bag order

    def answer(command):
        replayed.setdefault(command.stamp_ns, []).append(command)
        check.replayed.append(command)

    for topic, _t, data in bag.messages(list(topics)):
        role = topics[topic]
        msg = bagio.deserialize(data, bag.topics[topic].msgtype)
        if role == 'odom':
            check.odometry += 1
            sample = conversions.odometry_to_sample(msg)
            verdict = controller.on_odometry(sample)
            if verdict.reason in (ACCEPTED, DUPLICATE):
                check.duplicate_odometry += verdict.reason == DUPLICATE
                stale_published = False
                answer(controller.command(sample.stamp_ns))
            else:
                check.rejected_odometry += 1
        elif role == 'reference':
            check.references += 1
            controller.on_reference(conversions.trajectory_to_reference(msg),
                                    received_ns=clock_ns)
        elif role == 'clock':
            check.clock += 1
            clock_ns = conversions.stamp_to_ns(msg.clock)
            age = controller.odometry_age_ns(clock_ns)
            if age is not None and age > controller.odom_timeout_ns and not stale_published:
                stale_published = True
                check.stale_commands += 1
                answer(controller.command(clock_ns))
        else:
            stamp = conversions.stamp_to_ns(msg.header.stamp)
            try:
                torques = conversions.joint_state_to_torques(msg, wheel_names)
            except conversions.CommandError as error:
                raise BagError(f'{bag.path}: recorded {topic} at {stamp} ns is not a '
                               f'command of {", ".join(wheel_names)}: {error}') from None
            recorded.setdefault(stamp, []).append(torques)
            last_recorded = (stamp, torques)
    newest = controller.odometry.stamp_ns if controller.odometry is not None else None
    if last_recorded is not None and last_recorded[0] == newest and \
            len(recorded[newest]) > len(replayed.get(newest, ())) and \
            not any(last_recorded[1]):
        recorded[newest].pop()  # publish_zero of a controller stopped by a signal
        check.shutdown_zero = 1
    for stamp, values in recorded.items():
        commands = replayed.get(stamp, [])
        for torques, command in zip(values, commands):
            check.compared += 1
            if _bits(torques) == _bits(command.torques):
                check.identical += 1
            else:
                check.mismatches.append((stamp, torques, command.torques))
        check.unmatched_recorded += max(0, len(values) - len(commands))
        # Fewer answers than samples of a stamp: re-sent duplicates the controller never
        # took (its KEEP_LAST 10 queue overflows when the plant re-sends faster than it
        # answers, while the recorder's KEEP_ALL queue keeps them). Not an error: a
        # duplicate's answer equals the first one, which was compared.
        check.unanswered_duplicates += max(0, len(commands) - len(values)) if values else 0
    # Commands after the last recorded torques are not missing: the recording ended (or,
    # in a salvaged bag, the chunk holding their torques was lost).
    last = max(recorded, default=-1)
    check.unmatched_replayed = sum(1 for stamp in replayed
                                   if stamp <= last and stamp not in recorded)
    return check


# --------------------------------------------------------------------------- timed replay

def parse_remaps(items) -> dict[str, str]:
    """``old:=new`` pairs; a malformed one raises :class:`BagError`."""
    remaps = {}
    for item in items or ():
        old, sep, new = item.partition(':=')
        if not sep or not old or not new:
            raise BagError(f'--remap {item!r}: expected old:=new')
        remaps[old] = new
    return remaps


def schedule(stamps_ns, start_ns: int, rate: float):
    """Wall offsets (ns from the replay start) of bag stamps: (t - start) / rate."""
    return [int((t - start_ns) / rate) for t in stamps_ns]


def _percentile(values, q):
    ordered = sorted(values)
    if not ordered:
        return math.nan
    index = min(len(ordered) - 1, max(0, int(math.ceil(q / 100.0 * len(ordered))) - 1))
    return ordered[index]


class Player:
    """Publishers for the selected topics and the timed loop (rclpy only here)."""

    def __init__(self, node, bag: bagio.Bag, topics, remaps, qos_depth: int, clock_hz: float):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from omni_relay_controller.bags.record import _message_class
        self.node = node
        self.bag = bag
        self.publishers = {}
        for topic in topics:
            info = bag.topics[topic]
            cls = _message_class(info.msgtype)
            if cls is None:
                raise BagError(f'topic {topic} has type {info.msgtype}, which is not installed '
                               'here; leave it out with --topics')
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=qos_depth,
                reliability=ReliabilityPolicy[bagio.adapted_reliability(
                    info.offered_qos).upper()],
                durability=DurabilityPolicy[bagio.adapted_durability(info.offered_qos).upper()])
            self.publishers[topic] = node.create_publisher(cls, remaps.get(topic, topic), qos)
        self.clock_publisher = None
        self.clock_period_ns = 0
        if clock_hz:
            from rosgraph_msgs.msg import Clock
            self.clock_cls = Clock
            self.clock_publisher = node.create_publisher(Clock, '/clock', QoSProfile(
                depth=10, reliability=ReliabilityPolicy.RELIABLE))
            self.clock_period_ns = int(1e9 / clock_hz)

    def publish_clock(self, bag_ns: int) -> None:
        msg = self.clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        self.clock_publisher.publish(msg)

    def play_once(self, start_ns: int, rate: float, stop, errors_ns: list) -> int:
        """Publish every selected message at its time; return how many were published."""
        base = time.monotonic_ns()
        next_clock = start_ns
        count = 0
        for topic, stamp, data in self.bag.messages(list(self.publishers)):
            if stamp < start_ns:
                continue
            target = base + int((stamp - start_ns) / rate)
            while self.clock_publisher is not None and next_clock <= stamp:
                self._wait_until(base + int((next_clock - start_ns) / rate), stop)
                self.publish_clock(next_clock)
                next_clock += self.clock_period_ns
            self._wait_until(target, stop)
            if stop['signal']:
                break
            self.publishers[topic].publish(data if isinstance(data, bytes) else bytes(data))
            errors_ns.append(time.monotonic_ns() - target)
            count += 1
        return count

    @staticmethod
    def _wait_until(target_ns: int, stop) -> None:
        # Sleep to within 1 ms of the target, then yield in short sleeps: a compromise
        # between timing error and CPU on a shared machine.
        while not stop['signal']:
            remaining = target_ns - time.monotonic_ns()
            if remaining <= 0:
                return
            time.sleep(remaining / 1e9 - 0.001 if remaining > 2_000_000 else 0.0001)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='replay', description='Publish a rosbag2 bag with its recorded timing, or '
        're-run the controller on it deterministically (--deterministic).')
    parser.add_argument('bag', help='bag directory (or .mcap / .db3 file)')
    parser.add_argument('--topics', nargs='+', help='only these topics (default: all)')
    parser.add_argument('--rate', '-r', type=float, default=1.0, help='speed factor')
    parser.add_argument('--loop', '-l', action='store_true', help='replay until interrupted')
    parser.add_argument('--start-offset', type=float, default=0.0,
                        help='skip this many seconds from the bag start')
    parser.add_argument('--remap', action='append', metavar='OLD:=NEW', default=[],
                        help='publish topic OLD as NEW (repeatable)')
    parser.add_argument('--clock', nargs='?', type=float, const=100.0, default=0.0,
                        metavar='HZ', help='publish bag time on /clock (default 100 Hz)')
    parser.add_argument('--qos-depth', type=int, default=1000)
    parser.add_argument('--wait-subscribers', type=float, default=0.0, metavar='S',
                        help='wait up to S seconds for a subscriber on every topic')
    parser.add_argument('--stats-json', help='write timing errors (p50, p99) to this file')
    det = parser.add_argument_group('deterministic replay')
    det.add_argument('--deterministic', action='store_true',
                     help='no ROS: re-run the controller on the recorded odometry and '
                     'reference and compare its torques bit for bit with the recorded ones')
    det.add_argument('--config', help='config YAML (default: the one stored in the bag)')
    det.add_argument('--odom-topic', default='odom')
    det.add_argument('--reference-topic', default='reference')
    det.add_argument('--torques-topic', default='wheel_torques')
    det.add_argument('--clock-topic', default='/clock',
                     help="the controller's sim clock (zero-stamp references, stale watch)")
    det.add_argument('--odom-timeout', type=float, default=DEFAULT_ODOM_TIMEOUT_S)
    return parser


def main(argv=None) -> int:
    """Entry point of ``replay``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.rate > 0:
        parser.error(f'--rate must be > 0, got {args.rate}')
    if args.start_offset < 0:
        parser.error(f'--start-offset must be >= 0, got {args.start_offset}')
    if args.clock < 0:
        parser.error(f'--clock must be > 0 Hz, got {args.clock}')
    try:
        bag = bagio.open_bag(args.bag)
        for note in bag.notes:
            print(f'replay: warning: {bag.path}: {note}', file=sys.stderr)
        if args.deterministic:
            return _deterministic(bag, args)
        return _timed(bag, args)
    except BagError as error:
        print(f'replay: error: {error}', file=sys.stderr)
        return 1


def _deterministic(bag, args) -> int:
    from omni_msgs_config.params import ConfigError
    try:
        config = config_of(bag, args.config)
    except ConfigError as error:
        raise BagError(str(error)) from None
    check = deterministic_replay(bag, config, odom_topic=args.odom_topic,
                                 reference_topic=args.reference_topic,
                                 torques_topic=args.torques_topic,
                                 clock_topic=args.clock_topic,
                                 odom_timeout_s=args.odom_timeout)
    print(json.dumps(check.summary(), indent=2))
    for stamp, recorded, replayed in check.mismatches[:5]:
        print(f'replay: mismatch at {stamp} ns: recorded {recorded}, replayed {replayed}',
              file=sys.stderr)
    return 0 if check.ok else 3


def _timed(bag, args) -> int:
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions
    remaps = parse_remaps(args.remap)
    topics = list(bag.topics) if not args.topics else args.topics
    unknown = [t for t in topics if t not in bag.topics]
    if unknown:
        raise BagError(f'not in the bag: {", ".join(unknown)} (topics: '
                       f'{", ".join(bag.topics)})')
    if args.clock and '/clock' in topics:
        topics.remove('/clock')
        print('replay: note: --clock replaces the recorded /clock', file=sys.stderr)
    if not bag.message_count:
        raise BagError(f'{bag.path}: the bag has no messages')
    stop = {'signal': None}

    def on_signal(signum, _frame):
        stop['signal'] = signal.Signals(signum).name

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    errors_ns: list[int] = []
    published = 0
    try:
        node = rclpy.create_node('omni_bag_player')
        player = Player(node, bag, topics, remaps, args.qos_depth, args.clock)
        end = time.monotonic() + args.wait_subscribers
        while time.monotonic() < end and not stop['signal'] and not all(
                p.get_subscription_count() for p in player.publishers.values()):
            time.sleep(0.02)
        start_ns = bag.start_ns + int(args.start_offset * 1e9)
        while not stop['signal']:
            published += player.play_once(start_ns, args.rate, stop, errors_ns)
            if not args.loop:
                break
        time.sleep(0.2)  # let reliable writers hand the last samples over
    finally:
        rclpy.try_shutdown()
    stats = {'published': published,
             'timing_error_p50_us': _percentile(errors_ns, 50) / 1e3,
             'timing_error_p99_us': _percentile(errors_ns, 99) / 1e3,
             'timing_error_max_us': max(errors_ns, default=math.nan) / 1e3}
    print(f'replay: published {published} messages; timing error p50 '
          f'{stats["timing_error_p50_us"]:.0f} us, p99 {stats["timing_error_p99_us"]:.0f} us',
          file=sys.stderr)
    if args.stats_json:
        with open(args.stats_json, 'w', encoding='utf-8') as stream:
            json.dump(stats, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
