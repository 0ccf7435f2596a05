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

"""When ``record`` starts and stops, and what a failed recording leaves on disk.

The loop's logic (``record.run_loop`` with its ``Schedule``) runs here on a fake clock
with a fake graph, so the assertions are about the order of events, not wall-clock
accuracy: ``--duration`` counts from the first subscription while discovery still waits
for a topic that never appears. One recorder subprocess checks the same end to end with
a generous bound, and the failure cases check that nothing is left behind.
"""

import time

from bag_helpers import Publishers, RecorderProcess, run_cli
import pytest

from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.record import run_loop, Schedule
from omni_relay_controller.bags.writer import BagWriter


class FakeClock:
    """A monotonic clock that moves only when the fake executor spins."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class FakeExecutor:
    def __init__(self, clock):
        self.clock = clock
        self.spins = 0

    def spin_once(self, timeout_sec):
        self.spins += 1
        self.clock.now += timeout_sec


class FakeRecorder:
    """A graph in which each topic gets a publisher at a given time (None: never)."""

    def __init__(self, clock, appear_at):
        self.clock = clock
        self.appear_at = appear_at
        self.explicit = set(appear_at)
        self.subscriptions = {}
        self.skipped = {}
        self.done = False
        self.polls = []

    def poll_graph(self):
        self.polls.append(self.clock.now)
        for topic, at in self.appear_at.items():
            if at is not None and self.clock.now >= at and topic not in self.subscriptions:
                self.subscriptions[topic] = self.clock.now

    @property
    def missing(self):
        return sorted(self.explicit - set(self.subscriptions))


class FakeWriter:
    path = 'fake_bag'

    def maybe_flush(self):
        pass


def _run(appear_at, duration, discovery_timeout, stop=None):
    clock = FakeClock()
    recorder = FakeRecorder(clock, appear_at)
    lines = []

    def log(text):
        lines.append((clock.now, text))
    schedule = Schedule(clock(), duration, discovery_timeout)
    run_loop(recorder, FakeExecutor(clock), FakeWriter(), schedule, stop or {'signal': None},
             describe_missing=lambda: 'no publisher of ' + ', '.join(recorder.missing),
             clock=clock, log=log)
    return clock.now, schedule, recorder, lines


def test_duration_counts_from_the_first_subscription_not_from_the_end_of_discovery():
    # /odom appears at 1 s, /clock never (real time): discovery waits its 5 s for /clock.
    end, schedule, recorder, lines = _run({'/odom': 1.0, '/clock': None}, duration=5.0,
                                          discovery_timeout=5.0)
    assert schedule.started == pytest.approx(1.0, abs=0.051)
    # Stopped 5 s after the first subscription (6 s), not after discovery + 5 s (10 s).
    assert schedule.started + 5.0 <= end < schedule.started + 5.0 + 0.051
    assert [text for _, text in lines] == ['recording to fake_bag', 'waiting for /clock']
    (started_at, _), (waiting_at, _) = lines
    assert started_at == schedule.started and 5.0 <= waiting_at < 5.051
    # The graph is polled every 0.05 s during discovery, every 0.5 s after it.
    after = [t for t in recorder.polls if t > 5.06]
    assert all(0.49 < b - a < 0.56 for a, b in zip(after, after[1:])) and after


def test_duration_shorter_than_discovery_stops_before_discovery_ends():
    end, schedule, recorder, lines = _run({'/odom': 0.2, '/clock': None}, duration=1.0,
                                          discovery_timeout=5.0)
    assert schedule.started + 1.0 <= end < schedule.started + 1.051
    assert schedule.discovering  # still waiting for /clock when the duration ended
    assert [text for _, text in lines] == ['recording to fake_bag']


def test_complete_discovery_then_duration():
    end, schedule, _, lines = _run({'/odom': 0.5, '/clock': 0.7}, duration=2.0,
                                   discovery_timeout=5.0)
    assert schedule.started == pytest.approx(0.5, abs=0.051)
    assert schedule.started + 2.0 <= end < schedule.started + 2.051
    assert [text for _, text in lines] == ['recording to fake_bag']


def test_no_publisher_fails_at_the_end_of_discovery():
    with pytest.raises(BagError, match='no publisher of /odom'):
        _run({'/odom': None}, duration=1.0, discovery_timeout=0.5)


def test_a_signal_before_any_subscription_stops_without_error():
    stop = {'signal': 'SIGINT'}
    end, schedule, _, lines = _run({'/odom': None}, duration=None, discovery_timeout=5.0,
                                   stop=stop)
    assert end == 0.0 and schedule.started is None and lines == []


def test_recorded_span_is_bounded_by_the_duration_with_an_absent_topic(tmp_path):
    """End to end: /clock never appears; the bag spans about --duration, not more."""
    from std_msgs.msg import Float64
    pubs = Publishers('schedule_publisher')
    try:
        pub = pubs.add('/schedtest/value', Float64)
        out = tmp_path / 'bag'
        duration, discovery = 2.0, 5.0
        rec = RecorderProcess('/schedtest/value', '/schedtest/absent_clock', '-o', out,
                              '--duration', duration, '--discovery-timeout', discovery)
        rec.wait_ready()
        end = time.monotonic() + 60  # a bound for a busy machine, not an expectation
        k = 0
        while rec.proc.poll() is None and time.monotonic() < end:
            pub.publish(Float64(data=float(k)))
            k += 1
            time.sleep(0.005)
        code = rec.wait(30)
    finally:
        pubs.close()
    assert code == 0, rec.log
    assert 'stopped (duration)' in rec.log
    stamps = [t for _, t, _ in open_bag(out).messages()]
    # How many arrive depends on how soon DDS matches the two on a busy machine (one loaded
    # run got 4 in the last 22 ms of its second): a span needs two.
    assert len(stamps) >= 2
    # Before: discovery (5 s) + duration (2 s) = 7 s of messages. Now at most the duration,
    # with 2 s for a slow machine.
    assert (stamps[-1] - stamps[0]) * 1e-9 < duration + 2.0


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_failed_discovery_leaves_nothing_and_the_next_run_needs_no_overwrite(
        tmp_path, storage):
    out = tmp_path / 'bag'
    for _ in range(2):
        result = run_cli('record', '/no_such_topic', '-o', out, '--storage', storage,
                         '--discovery-timeout', '0.3')
        assert result.returncode == 1, result.stderr
        assert 'no publisher of /no_such_topic' in result.stderr
        assert 'exists' not in result.stderr and 'Traceback' not in result.stderr
        assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_discard_removes_an_empty_bag_and_keeps_one_with_messages(tmp_path):
    empty = BagWriter(tmp_path / 'empty')
    empty.add_topic('/v', 'std_msgs/msg/Float64')
    empty.discard()
    assert not (tmp_path / 'empty').exists()
    full = BagWriter(tmp_path / 'full')
    full.add_topic('/v', 'std_msgs/msg/Float64')
    full.write('/v', 1, b'\x00\x01\x00\x00' + bytes(8))
    with pytest.raises(BagError, match='holds 1 messages; not deleted'):
        full.discard()
    full.close()
    assert open_bag(tmp_path / 'full').message_count == 1
