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

"""``record``: write ROS 2 topics to a rosbag2 bag (MCAP or sqlite3) that Jazzy reads.

Subscriptions are raw (CDR bytes, nothing decoded) and every message is written in its
callback with its rmw receive timestamp (ns, system clock); header stamps stay inside the
data. Topic types come from the ROS graph (bounded wait, then polled twice a second for
late publishers); QoS offered by the publishers is recorded, and the subscription adapts
to it as rosbag2's does (reliable only if every publisher is). SIGINT, SIGTERM, the end
of ``--duration`` and ``--max-messages`` all close the bag cleanly. ``--duration``
counts from the first subscription, while discovery may still wait for other topics
(:class:`Schedule`). A write that fails (read-only directory, full disk) is one line on
stderr and exit status 1, and leaves the bag as a killed recorder would: salvageable
up to the failure. A recording that fails before its first message (no publisher, a
topic that cannot be recorded) leaves nothing on disk. Before recording, the
controller's parameters (``--controller-node``, its parameter services, a bounded wait
of ``--controller-wait`` s) are read and stored as the run's config; a ``--config`` is
checked against them (``run_config``). Exit status: 0 done, 1 runtime error, 2 usage or
config error (an invalid ``--config``, or one that differs from the controller's
parameters). See docs/reference/bags.md.
"""

from __future__ import annotations

import math
import os
import re
import signal
import sys
import time

from rcl_interfaces.srv import GetParameters, ListParameters
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from omni_msgs_config import contract
from omni_msgs_config.ros.dds_teardown import close_node
from omni_relay_controller.bags.cli import Parser, report
from omni_relay_controller.bags.dds_playback import message_class
from omni_relay_controller.bags.errors import BagError, EXIT_OK
from omni_relay_controller.bags.provenance import CUSTOM_PREFIX, load_config_file, run_metadata
from omni_relay_controller.bags.qos import (adapted_durability, adapted_reliability,
                                            qos_from_profile)
from omni_relay_controller.bags.run_config import (CONTROLLER_NODE, CONTROLLER_WAIT_S,
                                                   recorded_config)
from omni_relay_controller.bags.typestore import known_type
from omni_relay_controller.bags.writer import (BagWriter, check_output, DEFAULT_CHUNK_BYTES,
                                               DEFAULT_CHUNK_PERIOD_S, STORAGES)


def contract_topics() -> list[str]:
    """Every topic of the contract (omni_msgs_config.contract: its ``*_TOPIC`` names)."""
    return [value for name, value in vars(contract).items()
            if name.endswith('_TOPIC') and isinstance(value, str)]


def _resolve(name: str, namespace: str) -> str:
    """Absolute topic name: relative names live in the recorder's namespace."""
    if name.startswith('/'):
        return name
    return namespace.rstrip('/') + '/' + name.lstrip('~/')


class Recorder:
    """Subscriptions and writing; ``poll_graph`` adds the topics that appear."""

    def __init__(self, node, writer: BagWriter, topics=(), regex=None,
                 qos_depth: int = 1000, max_messages: int | None = None, log=print):
        self.node = node
        self.writer = writer
        self.explicit = {_resolve(t, node.get_namespace()) for t in topics}
        self.regex = re.compile(regex) if regex else None
        self.qos_depth = qos_depth
        self.max_messages = max_messages
        self.log = log
        self.subscriptions = {}
        self.skipped: dict[str, str] = {}
        self.received = 0
        self.done = False
        #: Receive time (ns) after which messages are left out: set when stopping.
        self.cutoff_ns: int | None = None

    def wanted(self, name: str) -> bool:
        return name in self.explicit or bool(self.regex and self.regex.search(name))

    def poll_graph(self) -> None:
        """Subscribe to every wanted topic that has a publisher and is not yet recorded."""
        for name, types in self.node.get_topic_names_and_types():
            if name in self.subscriptions or name in self.skipped or not self.wanted(name):
                continue
            publishers = self.node.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # only subscribers so far; the offered QoS is unknown
            msgtype = types[0]
            if len(types) > 1:
                self.log(f'warning: {name} has several types {types}; recording {msgtype}')
            if not known_type(msgtype) or message_class(msgtype) is None:
                reason = (f'type {msgtype} is not in the Jazzy typestore' if not
                          known_type(msgtype) else f'type {msgtype} is not installed')
                self.skipped[name] = reason
                self.log(f'warning: not recording {name}: {reason}')
                continue
            offered = [qos_from_profile(p.qos_profile) for p in publishers]
            reliability = adapted_reliability(offered)
            durability = adapted_durability(offered)
            # KEEP_ALL: with reliable publishers DDS then holds samples back instead of
            # overwriting the oldest when the recorder falls behind (measured: KEEP_LAST
            # 1000 lost 12% at 4 x 1 kHz, bench/bench_bags.py).
            qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=self.qos_depth,
                             reliability=ReliabilityPolicy[reliability.upper()],
                             durability=DurabilityPolicy[durability.upper()])
            self.writer.add_topic(name, msgtype, offered)
            self.subscriptions[name] = self.node.create_subscription(
                message_class(msgtype), name, self._callback_for(name), qos, raw=True)
            self.log(f'recording {name} [{msgtype}] ({reliability}, {durability})')

    def _callback_for(self, topic: str):
        def callback(data, info):
            self._store(topic, data, info)
            self.drain_queues()
        return callback

    def _store(self, topic: str, data, info) -> bool:
        """Write one message; False once the recorder is done or past the cutoff."""
        if self.done:
            return False
        # rmw's receive time (system clock, ns); the callback time if it is absent.
        stamp = info.get('received_timestamp') or time.time_ns()
        if self.cutoff_ns is not None and stamp > self.cutoff_ns:
            return False
        self.writer.write(topic, stamp, data)
        self.received += 1
        if self.max_messages is not None and self.received >= self.max_messages:
            self.done = True
        return True

    def drain_queues(self, limit: int = 4096) -> int:
        """Take every message already queued on any subscription, without the executor.

        One executor wake-up per message costs more than a message at 4 x 1 kHz on this
        machine (measured: bench/bench_bags.py lost 84% over 60 s with one callback per
        wake-up), so a callback empties the rmw queues of all subscriptions with
        ``take_message`` (what the executor itself calls). Receive stamps come from the
        message info as before. The file gets the take order, one message per
        subscription per pass, which across topics is not the stamp order; readers and
        salvage yield log-time order (``Bag.messages``). ``limit`` bounds one pass so
        that signals and the duration are still checked.
        """
        taken, busy = 0, True
        while busy and taken < limit and not self.done:
            busy = False
            for topic, sub in self.subscriptions.items():
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, True)
                if got is None:
                    continue
                busy = True
                if self._store(topic, got[0], got[1]):
                    taken += 1
        return taken

    @property
    def missing(self) -> list[str]:
        return sorted(self.explicit - set(self.subscriptions) - set(self.skipped))


def build_parser() -> Parser:
    parser = Parser(
        prog='record', description='Record ROS 2 topics to a rosbag2 bag (Jazzy format, '
        'metadata version 9). Without topics or --regex: every topic of the contract. '
        'Exit status: 0 done, 1 runtime error (e.g. the bag cannot be written), 2 usage '
        'or config error.')
    parser.add_argument('topics', nargs='*', help='topic names (relative ones are resolved '
                        'in the recorder namespace)')
    parser.add_argument('--regex', '-e', help='also record every topic matching this regex')
    parser.add_argument('-o', '--output', help='bag directory (default: '
                        'rosbag2_YYYY_MM_DD-HH_MM_SS)')
    parser.add_argument('--storage', '-s', choices=STORAGES, default='mcap')
    parser.add_argument('--compression', choices=('zstd',), help='compress with zstd')
    parser.add_argument('--compression-mode', choices=('storage', 'message', 'file'),
                        help='storage: zstd MCAP chunks (MCAP default); message: each '
                        'message (sqlite3 default); file: the whole file at close')
    parser.add_argument('--duration', '-d', type=float, help='stop after this many seconds')
    parser.add_argument('--max-messages', type=int, help='stop after this many messages')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace an existing bag at the output path')
    parser.add_argument('--config', help='config YAML of the run: checked against the '
                        "controller's parameters (a difference is exit 2), else stored "
                        'marked unchecked')
    parser.add_argument('--controller-node', default=CONTROLLER_NODE, metavar='NAME',
                        help='the controller whose parameters are recorded as the run\'s '
                        'config (default /controller; relative names are resolved in the '
                        'recorder namespace)')
    parser.add_argument('--controller-wait', type=float, default=CONTROLLER_WAIT_S,
                        metavar='SECONDS', help='how long to wait for its parameter '
                        'services before recording (default 3; 0: do not ask)')
    parser.add_argument('--metadata', action='append', default=[], metavar='KEY=VALUE',
                        help='extra run metadata for custom_data (repeatable), stored as '
                        'omni_relay_controller.KEY')
    parser.add_argument('--qos-depth', type=int, default=1000,
                        help='history depth of the subscriptions (default 1000)')
    parser.add_argument('--discovery-timeout', type=float, default=5.0,
                        help='seconds to wait for the requested topics (default 5)')
    parser.add_argument('--chunk-size', type=int, default=DEFAULT_CHUNK_BYTES,
                        help='MCAP chunk size in bytes before compression (default 262144)')
    parser.add_argument('--chunk-period', type=float, default=DEFAULT_CHUNK_PERIOD_S,
                        help='close the MCAP chunk / commit sqlite3 at least this often, in '
                        's: what a kill can lose (default 0.5)')
    return parser


def _check_args(parser, args) -> None:
    for name in ('duration', 'chunk_period', 'discovery_timeout'):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            parser.error(f'--{name.replace("_", "-")} must be > 0, got {value}')
    if not (math.isfinite(args.controller_wait) and 0 <= args.controller_wait <= 3600):
        parser.error(f'--controller-wait must be >= 0 and <= 3600, got {args.controller_wait}')
    if not args.controller_node.strip('/'):
        parser.error('--controller-node: expected a node name, got '
                     f'{args.controller_node!r}')
    for name in ('max_messages', 'qos_depth', 'chunk_size'):
        value = getattr(args, name)
        if value is not None and not value > 0:
            parser.error(f'--{name.replace("_", "-")} must be > 0, got {value}')
    if args.regex:
        try:
            re.compile(args.regex)
        except re.error as error:
            parser.error(f'--regex: invalid regular expression: {error}')
    for item in args.metadata:
        key, sep, _value = item.partition('=')
        if not sep or not re.fullmatch(r'[A-Za-z0-9_.]+', key):
            parser.error(f'--metadata {item!r}: expected KEY=VALUE with KEY of letters, '
                         'digits, _ and .')
    if args.compression_mode and not args.compression:
        parser.error('--compression-mode needs --compression zstd')


def main(argv=None) -> int:
    """Entry point of ``record``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    _check_args(parser, args)
    topics = list(args.topics)
    if not topics and not args.regex:
        topics = contract_topics()
    output = args.output or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    stop = {'signal': None}

    def on_signal(signum, _frame):
        stop['signal'] = signal.Signals(signum).name

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        return _record(args, topics, output, stop)
    except BagError as error:
        return report('record', error)


def _log(text: str) -> None:
    print(f'record: {text}', file=sys.stderr, flush=True)


class Schedule:
    """When the recorder polls the graph and stops, on a monotonic clock (seconds).

    Discovery: the graph is polled every ``fast_poll_s`` until every explicit topic is
    subscribed (or, without explicit topics, the first one) or ``discovery_timeout``
    has passed, then every ``slow_poll_s``. ``duration`` counts from the first
    subscription (:meth:`subscribed`), whatever discovery still waits for, so the bag
    spans at most ``duration`` of recording.
    """

    def __init__(self, now: float, duration: float | None, discovery_timeout: float,
                 fast_poll_s: float = 0.05, slow_poll_s: float = 0.5):
        self.duration = duration
        self.discovery_deadline = now + discovery_timeout
        self.fast_poll_s = fast_poll_s
        self.slow_poll_s = slow_poll_s
        self.started: float | None = None
        self.discovering = True
        self.next_poll = now

    def subscribed(self, now: float) -> bool:
        """Note that a subscription exists; True the first time (recording starts)."""
        if self.started is not None:
            return False
        self.started = now
        return True

    def discovery_over(self, now: float, complete: bool) -> bool:
        """Note the discovery state; True once, when discovery ends (complete or timed out)."""
        if self.discovering and (complete or now >= self.discovery_deadline):
            self.discovering = False
            return True
        return False

    def poll_due(self, now: float) -> bool:
        """Tell whether the graph is to be polled now (and plan the next poll)."""
        if now < self.next_poll:
            return False
        self.next_poll = now + (self.fast_poll_s if self.discovering else self.slow_poll_s)
        return True

    def expired(self, now: float) -> bool:
        """Tell whether ``duration`` has passed since the first subscription."""
        return (self.duration is not None and self.started is not None
                and now - self.started >= self.duration)


def run_loop(recorder, executor, writer, schedule: Schedule, stop, *, describe_missing,
             clock=time.monotonic, log=print) -> None:
    """Discover, record and stop (signal, ``--max-messages`` or the schedule's duration).

    Raises :class:`BagError` for an explicit topic that cannot be recorded, or when no
    wanted topic has a publisher by the end of discovery.
    """
    while not stop['signal'] and not recorder.done:
        now = clock()
        if schedule.poll_due(now):
            recorder.poll_graph()
            writer.maybe_flush()
            bad = [f'{t} ({recorder.skipped[t]})' for t in recorder.skipped
                   if t in recorder.explicit]
            if bad:
                raise BagError('cannot record ' + ', '.join(bad))
            if recorder.subscriptions and schedule.subscribed(now):
                log(f'recording to {writer.path}')
            complete = (not recorder.missing) if recorder.explicit else \
                bool(recorder.subscriptions)
            if schedule.discovery_over(now, complete):
                if not recorder.subscriptions:
                    raise BagError(describe_missing())
                if recorder.missing:
                    log('waiting for ' + ', '.join(recorder.missing))
        if schedule.expired(now):
            break
        executor.spin_once(timeout_sec=schedule.fast_poll_s)


def _record(args, topics, output, stop) -> int:
    custom = run_metadata(args.config, ['record', *sys.argv[1:]])
    file_config = load_config_file(args.config) if args.config is not None else None
    for item in args.metadata:
        key, _, value = item.partition('=')
        custom[CUSTOM_PREFIX + key] = value
    check_output(output, args.overwrite)  # at once, not after the controller's wait
    context = Context()
    writer = recorder = node = None
    finished = False
    try:
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node('omni_bag_recorder', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        # The run's config, before anything is written: a --config that differs from the
        # controller's parameters is a usage error with nothing on disk.
        controller = _resolve(args.controller_node, node.get_namespace())
        values, unanswered = None, 'not asked (--controller-wait 0)'
        if args.controller_wait > 0:
            values = ask_controller(node, executor, controller, args.controller_wait, stop)
            unanswered = 'no controller answered'
        entries, lines = recorded_config(controller, values, config_path=args.config,
                                         file_config=file_config, unanswered=unanswered)
        custom.update({CUSTOM_PREFIX + key: value for key, value in entries.items()})
        writer = BagWriter(output, storage=args.storage, compression=args.compression,
                           compression_mode=args.compression_mode,
                           overwrite=args.overwrite, custom_data=custom,
                           chunk_bytes=args.chunk_size, chunk_period_s=args.chunk_period)
        for line in lines:
            _log(line)
        recorder = Recorder(node, writer, topics, args.regex, args.qos_depth,
                            args.max_messages, log=_log)

        def describe_missing():
            return (f'no publisher of {", ".join(recorder.missing) or args.regex} '
                    f'appeared within {args.discovery_timeout:g} s (ROS_DOMAIN_ID='
                    f'{os.environ.get("ROS_DOMAIN_ID", "0")}); is the system running?')
        schedule = Schedule(time.monotonic(), args.duration, args.discovery_timeout)
        run_loop(recorder, executor, writer, schedule, stop,
                 describe_missing=describe_missing, log=_log)
        _drain(executor, recorder)
        finished = True
    finally:
        try:
            if writer is None:
                pass
            elif not finished and writer.message_count == 0:
                writer.discard()  # nothing recorded: leave nothing behind
            else:
                writer.close()
        finally:
            if node is not None:  # its participant deleted here, neither hanging nor at exit
                close_node(node)  # (dds_teardown, issue 14); the bag is closed above
            rclpy.try_shutdown(context=context)
    reason = stop['signal'] or ('max-messages' if recorder.done else 'duration')
    _log(f'stopped ({reason}); wrote {writer.message_count} messages to {output}: '
         + ', '.join(f'{t} {n}' for t, n in writer.counts.items()))
    return EXIT_OK


def ask_controller(node, executor, controller: str, wait_s: float, stop) -> dict | None:
    """Read every parameter of node ``controller`` over its parameter services.

    ``<controller>/list_parameters`` then ``<controller>/get_parameters`` (rcl_interfaces),
    on the recorder's node and executor (its own Context). Waits at most ``wait_s`` for
    the services and the answers (at least 1 s for the answers once the services are
    there); returns ``{name: value}`` (rclpy's Python values), or None if nobody answered
    in time or a signal came.
    """
    clients = [node.create_client(ListParameters, f'{controller}/list_parameters'),
               node.create_client(GetParameters, f'{controller}/get_parameters')]
    deadline = time.monotonic() + wait_s

    def answer(client, request, until):
        future = client.call_async(request)
        while not future.done() and not stop['signal'] and time.monotonic() < until:
            executor.spin_once(timeout_sec=0.05)
        if not future.done():
            client.remove_pending_request(future)
            return None
        return future.result()
    try:
        while not all(c.service_is_ready() for c in clients):
            if stop['signal'] or time.monotonic() >= deadline:
                return None
            executor.spin_once(timeout_sec=0.05)
        until = max(deadline, time.monotonic() + 1.0)
        listed = answer(clients[0], ListParameters.Request(), until)
        if listed is None:
            return None
        names = list(listed.result.names)
        got = answer(clients[1], GetParameters.Request(names=names), until)
        if got is None or len(got.values) != len(names):
            return None
        return {name: parameter_value_to_python(value)
                for name, value in zip(names, got.values)}
    finally:
        for client in clients:
            node.destroy_client(client)


def _drain(executor, recorder, quiet_s: float = 0.1, limit_s: float = 2.0) -> None:
    """Take what was received before the stop: spin until no such message for ``quiet_s``.

    Messages received after the stop are left out, so a busy topic does not hold the
    recorder open.
    """
    recorder.cutoff_ns = time.time_ns()
    end = time.monotonic() + limit_s
    last, quiet_since = recorder.received, time.monotonic()
    while not recorder.done and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
        if recorder.received != last:
            last, quiet_since = recorder.received, time.monotonic()
        elif time.monotonic() - quiet_since >= quiet_s:
            break


if __name__ == '__main__':
    sys.exit(main())
