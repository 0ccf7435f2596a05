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


"""Work that shares a control loop's one thread, run in the slack of a period.

In ``sim`` one executor thread runs the plant's and the controller's 500 Hz timers and,
between them, the visualization (the plant's driven path and markers, ~0.5 ms at 5 Hz)
and the reference's path and chunk (~0.6 ms at 5 Hz, ~1 ms at 1 Hz). A callback of that
length at an arbitrary phase delays the next control tick; one that begins just before
it makes it a period late (issue 17.4: with visualization and path off ``sim`` missed
about as many periods as a bare timer of the same run). A period's slack begins when
its command has arrived: :class:`SlackWork` runs the work submitted by those timers
right after the next command's receipt, and at once when commands do not flow (lockstep,
a stopped controller: no command within ``patience_periods``), so nothing waits for a
command that does not come. Work submitted twice before it runs runs once.

Pure: times are integers (ns) the caller reads from its clock; no rclpy.
"""

from __future__ import annotations

from typing import Callable

#: Periods without a command after which commands are taken as not flowing.
DEFAULT_PATIENCE_PERIODS = 3


class SlackWork:
    """Run submitted work right after a command's receipt; see the module docstring."""

    def __init__(self, period_ns: int, patience_periods: int = DEFAULT_PATIENCE_PERIODS):
        if period_ns <= 0 or patience_periods < 1:
            raise ValueError(f'need period_ns > 0 and patience_periods >= 1, got '
                             f'{period_ns}, {patience_periods}')
        self.patience_ns = int(period_ns) * int(patience_periods)
        self._pending = {}  # work -> when it was submitted (ns), in submission order
        self._last_command_ns = None
        self.deferred = 0  # work run after a command rather than when submitted
        self.run_at_once = 0

    def _flowing(self, now_ns: int) -> bool:
        last = self._last_command_ns
        return last is not None and 0 <= now_ns - last <= self.patience_ns

    def submit(self, work: Callable[[], None], now_ns: int) -> bool:
        """Run ``work`` after the next command, or now if commands do not flow; True if now."""
        if not self._flowing(now_ns):
            self.run_at_once += 1
            work()
            return True
        self._pending.setdefault(work, now_ns)
        return False

    def command(self, now_ns: int):
        """Take a command received at ``now_ns``: the period's slack begins; run what waits."""
        self._last_command_ns = now_ns
        self._run(list(self._pending))

    def tick(self, now_ns: int):
        """Take a period begun at ``now_ns``: run the work no command came for in time."""
        late = [work for work, since in self._pending.items()
                if now_ns - since > self.patience_ns]
        if late:
            self._run(late, deferred=False)

    @property
    def pending(self) -> int:
        """How many pieces of work wait for the next command."""
        return len(self._pending)

    def _run(self, works, deferred: bool = True):
        for work in works:
            self._pending.pop(work, None)
        for work in works:
            if deferred:
                self.deferred += 1
            else:
                self.run_at_once += 1
            work()
