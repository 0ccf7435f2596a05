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

"""Per-tick cost statistics of the controller: pure, clock-free, fixed memory.

The node (the shell) measures, :class:`TickStatistics` keeps and summarises:

- the tick duration (ns, ``time.perf_counter_ns`` around the callback's work);
- the odometry age at each command (ns: the command's time minus the stamp of the sample
  it answers);
- the timer periods in which no command went out, by cause: ``timer_late`` (the executor
  ran the timer callback so late that whole periods passed without one; counted from the
  gap between consecutive ticks as ``round(gap / period) - 1``, the formula
  bench/bench_realtime.py applies to the published stream, halves rounded up),
  ``no_command`` (the tick ran and the core had nothing to publish);
- the commands that went out late: more than ``late_fraction`` of a period later than one
  period after the previous tick, no whole period skipped (jitter beyond a quarter period
  by default; bench/bench_realtime.py's jitter is |interval - period| of the same stream).

Recording a tick is a few integer operations and two stores into preallocated
``array('q')`` rings (no allocation, no numpy); the percentiles are computed when the
diagnostics are assembled, over the samples of the window since the last
:meth:`TickStatistics.window` (the newest ``capacity`` of them if more came), nearest
rank on the sorted window.
"""

from __future__ import annotations

from array import array
import math

#: Default ring size: 4 s of ticks at 1 kHz (a 1 s diagnostics window fits 4 times).
DEFAULT_CAPACITY = 4096
#: A command whose interval since the previous tick exceeds (1 + this) periods is late.
DEFAULT_LATE_FRACTION = 0.25

TIMER_LATE = 'timer_late'
NO_COMMAND = 'no_command'
MISSED_CAUSES = (TIMER_LATE, NO_COMMAND)


def nearest_rank(sorted_values, q: float):
    """Return the q-quantile (0 <= q <= 1) of ascending values, nearest rank: v[ceil(q n) - 1].

    None for no values. q = 0 gives the minimum, q = 1 the maximum.
    """
    n = len(sorted_values)
    if n == 0:
        return None
    return sorted_values[min(n - 1, max(0, math.ceil(q * n) - 1))]


class Ring:
    """The newest ``capacity`` int64 values, with the count since the last :meth:`drain`."""

    __slots__ = ('values', 'capacity', 'index', 'pending')

    def __init__(self, capacity: int):
        if capacity < 1:
            raise ValueError(f'capacity {capacity}: at least 1')
        self.values = array('q', bytes(8 * capacity))
        self.capacity = capacity
        self.index = 0  # where the next value goes
        self.pending = 0  # values since the last drain (may exceed capacity)

    def push(self, value: int):
        """Store one value, overwriting the oldest when full."""
        i = self.index
        self.values[i] = value
        i += 1
        self.index = 0 if i == self.capacity else i
        self.pending += 1

    def drain(self) -> tuple:
        """Return (the window's newest values, oldest first; how many came), start anew."""
        kept = min(self.pending, self.capacity)
        end = self.index
        start = end - kept
        if start >= 0:
            window = self.values[start:end].tolist()
        else:
            window = self.values[start:].tolist() + self.values[:end].tolist()
        came, self.pending = self.pending, 0
        return window, came


def summary(values) -> dict:
    """{'p50', 'p99', 'max'} of int values (nearest rank), None each for none."""
    ordered = sorted(values)
    return {'p50': nearest_rank(ordered, 0.5), 'p99': nearest_rank(ordered, 0.99),
            'max': ordered[-1] if ordered else None}


class TickStatistics:
    """Tick durations, odometry ages at commands, missed and late periods; see module doc.

    ``period_ns``: the control timer's period (0: no period, e.g. odometry trigger, where
    the plant paces the loop: no missed or late periods are counted).
    """

    def __init__(self, period_ns: int = 0, capacity: int = DEFAULT_CAPACITY,
                 late_fraction: float = DEFAULT_LATE_FRACTION):
        self.durations = Ring(capacity)
        self.ages = Ring(capacity)
        self.missed = dict.fromkeys(MISSED_CAUSES, 0)
        self.late_commands = 0
        self.ticks = 0
        self.late_fraction = late_fraction
        self.set_period(period_ns)

    def set_period(self, period_ns: int):
        """Set a new timer period (ns); the gap starts afresh."""
        self.period_ns = int(period_ns)
        self._late_ns = int(self.period_ns * self.late_fraction)
        self._last_tick_ns = None

    def restart(self):
        """Start the gap afresh: the timer starts again (activate), no gap across the pause."""
        self.set_period(self.period_ns)

    def tick(self, now_ns: int, duration_ns: int, commanded: bool):
        """One timer tick at ``now_ns`` (the timer's clock) that took ``duration_ns``.

        ``commanded``: whether a command went out in it.
        """
        self.durations.push(duration_ns)
        self.ticks += 1
        period = self.period_ns
        if not commanded:
            self.missed[NO_COMMAND] += 1
        if period <= 0:
            return
        last = self._last_tick_ns
        self._last_tick_ns = now_ns
        if last is None:
            return
        gap = now_ns - last
        # round(gap / period) - 1 in integers: (2 gap + period) // (2 period) - 1.
        skipped = (2 * gap + period) // (2 * period) - 1
        if skipped > 0:
            self.missed[TIMER_LATE] += skipped
        elif gap > period + self._late_ns and commanded:
            self.late_commands += 1

    def command_age(self, age_ns: int):
        """Odometry age (ns) at a command: the command's time minus the sample's stamp."""
        self.ages.push(age_ns)

    def window(self) -> dict:
        """Summaries of the window since the previous call (then a new window starts).

        ``tick_ns`` and ``age_ns``: {'p50', 'p99', 'max', 'count'}; the counters
        (``missed``, ``late_commands``, ``ticks``) are totals since start.
        """
        durations, came = self.durations.drain()
        ages, aged = self.ages.drain()
        return {'tick_ns': {**summary(durations), 'count': came},
                'age_ns': {**summary(ages), 'count': aged},
                'missed': dict(self.missed), 'late_commands': self.late_commands,
                'ticks': self.ticks}


def _ms(ns) -> str:
    return 'none' if ns is None else f'{ns * 1e-6:.3f}'


def diagnostic_values(window: dict) -> dict:
    """Return the /diagnostics KeyValues (strings, ms) of a TickStatistics window."""
    values = {}
    for key, name in (('tick_ns', 'tick_duration_ms'), ('age_ns', 'command_odometry_age_ms')):
        stats = window[key]
        for q in ('p50', 'p99', 'max'):
            values[f'{name}.{q}'] = _ms(stats[q])
        values[f'{name}.samples'] = str(stats['count'])
    for cause, count in window['missed'].items():
        values[f'missed_periods.{cause}'] = str(count)
    values['late_commands'] = str(window['late_commands'])
    values['ticks'] = str(window['ticks'])
    return values
