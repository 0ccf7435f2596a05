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

"""Timed playback over DDS: publish a bag's recorded bytes with the recorded timing.

The recorded CDR bytes (no decode) are published at bag time / ``rate``, with loop,
start offset, topic selection, remapping and an optional /clock carrying bag time.
Publishers take the recorded offered QoS (reliable / transient local only when every
recorded publisher was, as rosbag2). With ``record`` the only bag module on rclpy.
"""

from __future__ import annotations

import importlib
import math
import signal
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from omni_msgs_config.ros.dds_teardown import close_node
from omni_relay_controller.bags.bag import Bag
from omni_relay_controller.bags.errors import BagError, UsageError
from omni_relay_controller.bags.qos import adapted_durability, adapted_reliability


def message_class(msgtype: str):
    """Import the rclpy message class of ``pkg/msg/Name``; None if it is not installed."""
    package, _, name = msgtype.partition('/msg/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError, ValueError):
        return None


def parse_remaps(items) -> dict[str, str]:
    """``old:=new`` pairs; a malformed one raises :class:`UsageError`."""
    remaps = {}
    for item in items or ():
        old, sep, new = item.partition(':=')
        if not sep or not old or not new:
            raise UsageError(f'--remap {item!r}: expected old:=new')
        remaps[old] = new
    return remaps


def schedule(stamps_ns, start_ns: int, rate: float):
    """Wall offsets (ns from the replay start) of bag stamps: (t - start) / rate."""
    return [int((t - start_ns) / rate) for t in stamps_ns]


def percentile(values, q):
    """Return the nearest-rank percentile q (in %) of some values; NaN when empty."""
    ordered = sorted(values)
    if not ordered:
        return math.nan
    index = min(len(ordered) - 1, max(0, int(math.ceil(q / 100.0 * len(ordered))) - 1))
    return ordered[index]


class Player:
    """Publishers for the selected topics and the timed loop."""

    def __init__(self, node, bag: Bag, topics, remaps, qos_depth: int, clock_hz: float):
        self.node = node
        self.bag = bag
        self.publishers = {}
        for topic in topics:
            info = bag.topics[topic]
            cls = message_class(info.msgtype)
            if cls is None:
                raise BagError(f'topic {topic} has type {info.msgtype}, which is not installed '
                               'here; leave it out with --topics')
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=qos_depth,
                reliability=ReliabilityPolicy[adapted_reliability(info.offered_qos).upper()],
                durability=DurabilityPolicy[adapted_durability(info.offered_qos).upper()])
            self.publishers[topic] = node.create_publisher(cls, remaps.get(topic, topic), qos)
        self.clock_publisher = None
        self.clock_period_ns = 0
        if clock_hz:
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


def play(bag: Bag, *, topics=None, remaps=None, rate: float = 1.0, loop: bool = False,
         start_offset_s: float = 0.0, clock_hz: float = 0.0, qos_depth: int = 1000,
         wait_subscribers_s: float = 0.0, log=None) -> dict:
    """Publish ``bag`` until done (or SIGINT/SIGTERM with ``loop``); return timing stats."""
    log = log or (lambda text: print(f'replay: {text}', file=sys.stderr))
    remaps = dict(remaps or {})
    topics = list(bag.topics) if not topics else list(topics)
    unknown = [t for t in topics if t not in bag.topics]
    if unknown:
        raise UsageError(f'not in the bag: {", ".join(unknown)} (topics: '
                         f'{", ".join(bag.topics)})')
    if clock_hz and '/clock' in topics:
        topics.remove('/clock')
        log('note: --clock replaces the recorded /clock')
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
    node = None
    try:
        node = rclpy.create_node('omni_bag_player')
        player = Player(node, bag, topics, remaps, qos_depth, clock_hz)
        # Every topic it plays, /clock included: a /clock listener that matched after the
        # first tick would miss the start of the bag's time.
        waited = [*player.publishers.values(),
                  *([player.clock_publisher] if player.clock_publisher is not None else [])]
        end = time.monotonic() + wait_subscribers_s
        while time.monotonic() < end and not stop['signal'] and not all(
                p.get_subscription_count() for p in waited):
            time.sleep(0.02)
        start_ns = bag.start_ns + int(start_offset_s * 1e9)
        while not stop['signal']:
            published += player.play_once(start_ns, rate, stop, errors_ns)
            if not loop:
                break
        time.sleep(0.2)  # let reliable writers hand the last samples over
    finally:
        if node is not None:  # its participant deleted here, neither hanging nor at exit
            close_node(node)  # (dds_teardown, issue 14)
        rclpy.try_shutdown()
    return {'published': published,
            'timing_error_p50_us': percentile(errors_ns, 50) / 1e3,
            'timing_error_p99_us': percentile(errors_ns, 99) / 1e3,
            'timing_error_max_us': max(errors_ns, default=math.nan) / 1e3}
