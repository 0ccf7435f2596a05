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

"""ReferenceIntake: decoding in a worker thread, newest wins, errors handed over.

Ordering is forced with events (the decoder blocks until the test releases it), and
every wait is bounded, so nothing here depends on how fast the machine is.
"""

import json
import os
import subprocess
import sys
import threading

import pytest

from omni_relay_controller.reference_intake import ReferenceIntake

WAIT_S = 10.0


class GatedDecoder:
    """Decodes bytes to their text; blocks on each call until released."""

    def __init__(self):
        self.started = threading.Semaphore(0)
        self.release = threading.Semaphore(0)
        self.seen = []

    def __call__(self, data):
        self.seen.append(data)
        self.started.release()
        assert self.release.acquire(timeout=WAIT_S)
        if data == b'boom':
            raise ValueError('undecodable')
        return data.decode()


def wait_for(condition):
    done = threading.Event()
    for _ in range(int(WAIT_S / 0.01)):
        if condition():
            return
        done.wait(0.01)
    raise AssertionError('bounded wait expired')


@pytest.fixture
def intake():
    decoder = GatedDecoder()
    woken = []
    item = ReferenceIntake(decoder, lambda: woken.append(1))
    item.decoder, item.woken = decoder, woken
    yield item
    for _ in range(5):
        decoder.release.release()
    item.close()


def test_submitted_message_is_decoded_off_the_caller_thread(intake):
    intake.submit(b'a', 10)
    assert intake.decoder.started.acquire(timeout=WAIT_S)
    assert intake.take() == []  # still decoding: the caller was not blocked
    intake.decoder.release.release()
    wait_for(lambda: intake.woken)
    assert intake.take() == [('a', 10)] and intake.take() == []


def test_only_the_newest_waiting_message_is_decoded(intake):
    intake.submit(b'first', 1)
    assert intake.decoder.started.acquire(timeout=WAIT_S)  # 'first' is being decoded
    intake.submit(b'second', 2)
    intake.submit(b'third', 3)  # replaces 'second' before the worker gets to it
    intake.decoder.release.release()
    assert intake.decoder.started.acquire(timeout=WAIT_S)
    intake.decoder.release.release()
    wait_for(lambda: len(intake.woken) == 2)
    assert intake.take() == [('first', 1), ('third', 3)]
    assert intake.decoder.seen == [b'first', b'third']
    assert (intake.submitted, intake.superseded) == (3, 1)


def test_an_exception_in_the_decoder_is_handed_over_not_lost(intake):
    intake.submit(b'boom', 5)
    intake.decoder.release.release()
    wait_for(lambda: intake.woken)
    [(result, received)] = intake.take()
    assert isinstance(result, ValueError) and received == 5
    intake.submit(b'ok', 6)  # the worker keeps serving
    intake.decoder.release.release()
    wait_for(lambda: len(intake.woken) == 2)
    assert intake.take() == [('ok', 6)]


def test_close_stops_the_worker():
    item = ReferenceIntake(lambda data: data)
    item.close()
    assert not item.alive


@pytest.mark.skipif(os.geteuid() != 0, reason='needs CAP_SYS_NICE to grant SCHED_FIFO')
def test_a_worker_started_by_a_fifo_thread_runs_ordinary():
    # In a child: the main thread at FIFO 10 starts the intake, whose worker inherits FIFO
    # and must drop back to SCHED_OTHER before it decodes anything.
    code = ('import json, os, time; '
            'from omni_relay_controller.reference_intake import ReferenceIntake; '
            'os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10)); '
            'intake = ReferenceIntake(lambda data: data); '
            'intake.submit(b"x", 1); deadline = time.monotonic() + 10; '
            'exec("while not intake.take() and time.monotonic() < deadline: time.sleep(0.01)"); '
            'print(json.dumps([os.sched_getscheduler(intake._thread.native_id), '
            'os.sched_getscheduler(0)])); intake.close()')
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60, cwd=root)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [os.SCHED_OTHER, os.SCHED_FIFO]


def test_decode_priority_is_the_lowest_fifo_one_for_a_realtime_node_only():
    from omni_relay_controller.reference_intake import decode_priority_for
    # The lowest SCHED_FIFO priority is 1 (sched(7)); none without a node priority.
    assert [decode_priority_for(p) for p in (0, 1, 80, 99)] == [0, 1, 1, 1]
    assert os.sched_get_priority_min(os.SCHED_FIFO) == 1


def _policy_during_decode(decode_priority):
    """(policy, priority) of the worker while it decodes, and after (once idle again)."""
    def decode(data):
        return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority

    item = ReferenceIntake(decode, decode_priority=decode_priority)
    try:
        item.submit(b'x', 1)
        wait_for(lambda: item._ready)
        [(during, _)] = item.take()
        # take() returned: the decode's finally has run (it precedes the hand-over).
        after = (os.sched_getscheduler(item._thread.native_id),
                 os.sched_getparam(item._thread.native_id).sched_priority)
    finally:
        item.close()
    return during, after


@pytest.mark.skipif(os.geteuid() != 0, reason='needs CAP_SYS_NICE to grant SCHED_FIFO')
def test_a_decode_runs_fifo_at_its_priority_then_the_worker_is_ordinary_again():
    # A worker holding the interpreter lock must not be preempted by ordinary processes
    # while a FIFO control thread waits for the lock; idle, it runs ordinary.
    during, after = _policy_during_decode(1)
    assert during == (os.SCHED_FIFO, 1)
    assert after == (os.SCHED_OTHER, 0)


def test_without_a_decode_priority_the_decode_runs_ordinary():
    during, after = _policy_during_decode(0)
    assert during == (os.SCHED_OTHER, 0) and after == (os.SCHED_OTHER, 0)
