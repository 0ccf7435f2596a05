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

"""Reference messages decoded off the control path: newest wins, one worker thread.

Decoding a trajectory of uniform points (every one the package sends) is a bulk read
(``omni_msgs_config.trajectory_cdr``: ~20 ms for 10,000 points); any other costs about
15-35 us per point (rosbags' CDR decoder, then validation), so a 10,000-point reference
takes a third of a second: far longer than a control period. The node hands the raw
CDR bytes to :class:`ReferenceIntake`, which decodes them in a worker thread; the node
takes the results on its own thread (``take``, cheap enough to call before every
command) and gives them to the tracking core. Only the newest message waits: one that
arrives while another is being decoded replaces any older one still waiting (counted in
``superseded``). The decoders are numpy calls of a few ms at most or pure Python, so the
control thread gets the interpreter back within a few ms (the generic decoder's garbage
collector passes excepted: the reason for the bulk read).

The interpreter lock makes the worker's scheduling the control thread's: a worker at
normal priority that holds the lock and is preempted by an ordinary process keeps a
SCHED_FIFO control thread waiting for as long as the preemption lasts, not the 0.2 ms
switch interval (measured at 1 kHz, priority 80, load 4-7: 2-14 ms gaps between ticks
during one 45 ms decode, hundreds of missed periods). With a ``decode_priority`` the
worker runs SCHED_FIFO at that priority while it decodes, and ordinary again between
messages: nothing ordinary preempts it while it holds the lock, and the control thread
(above it) takes the lock back at the next switch interval. ``decode_priority_for``
gives the controller's: the lowest FIFO priority, below the DDS threads, when the node
has a ``realtime_priority``. A decode then holds one core from ordinary processes for
its own length (bounded by ``max_reference_points``; the kernel's RT throttling too).

No rclpy here: ``decode`` is a plain callable; ``wake`` (optional) is called when a
result is ready.
"""

from __future__ import annotations

import os
import threading
from typing import Callable


#: SCHED_FIFO priority of a decode in a real-time node: the lowest, under every other
#: thread of the process (control thread ``realtime_priority``, DDS threads one below).
DECODE_PRIORITY = 1


def decode_priority_for(realtime_priority: int) -> int:
    """Return the worker's decode priority for a node's ``realtime_priority`` (0: none)."""
    return DECODE_PRIORITY if realtime_priority > 0 else 0


class ReferenceIntake:
    """Decode the newest submitted message in a worker thread; see the module docstring.

    ``decode(data) -> result`` must not raise for bad data (return a rejected result);
    an exception it raises anyway is handed over as the result, so the node can count it.
    ``decode_priority`` > 0: SCHED_FIFO at that priority during each decode (the module
    docstring); refused by the OS, the decode runs ordinary.
    """

    def __init__(self, decode: Callable, wake: Callable[[], None] | None = None,
                 decode_priority: int = 0):
        self._decode = decode
        self._wake = wake
        self.decode_priority = decode_priority
        self._lock = threading.Lock()
        self._has_work = threading.Condition(self._lock)
        self._pending = None  # (data, received_ns) waiting for the worker
        self._ready = []  # (result, received_ns) decoded, in order, for take()
        self._closed = False
        self.submitted = 0
        self.superseded = 0
        self._thread = threading.Thread(target=self._run, name='reference-intake',
                                        daemon=True)
        self._thread.start()

    def submit(self, data: bytes, received_ns: int):
        """Queue one raw message (cheap: no decoding on the caller's thread)."""
        with self._lock:
            self.submitted += 1
            if self._pending is not None:
                self.superseded += 1
            self._pending = (data, received_ns)
            self._has_work.notify()

    def take(self) -> list:
        """Return the decoded results since the last call, oldest first: (result, received_ns)."""
        with self._lock:
            ready, self._ready = self._ready, []
        return ready

    @property
    def alive(self) -> bool:
        """Whether the worker thread runs."""
        return self._thread.is_alive()

    def close(self, timeout_s: float = 2.0):
        """Stop the worker (a message being decoded is finished, then dropped)."""
        with self._lock:
            self._closed = True
            self._has_work.notify()
        self._thread.join(timeout_s)

    @staticmethod
    def _schedule(policy: int, priority: int) -> bool:
        """Set this thread's policy; return whether the OS granted it."""
        try:
            os.sched_setscheduler(0, policy, os.sched_param(priority))
        except OSError:
            return False
        return True

    def _decode_at_priority(self, data):
        raised = self.decode_priority > 0 and self._schedule(os.SCHED_FIFO,
                                                             self.decode_priority)
        try:
            return self._decode(data)
        finally:
            if raised:
                self._schedule(os.SCHED_OTHER, 0)

    def _run(self):
        # Started by a FIFO thread (a configure after the node's realtime_priority), the
        # worker would inherit the control thread's priority and decode above the DDS
        # threads: it runs ordinary, and at decode_priority only while it decodes.
        self._schedule(os.SCHED_OTHER, 0)
        while True:
            with self._lock:
                while self._pending is None and not self._closed:
                    self._has_work.wait()
                if self._closed:
                    return
                (data, received_ns), self._pending = self._pending, None
            try:
                result = self._decode_at_priority(data)
            except Exception as error:  # noqa: B902 -- handed to the node, which counts it
                result = error
            with self._lock:
                if self._closed:
                    return
                self._ready.append((result, received_ns))
            if self._wake is not None:
                self._wake()
