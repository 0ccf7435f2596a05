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

"""Real timing of a control loop, as a seeded schedule: late and missed ticks, late samples.

The timing section (:class:`TimingDefects`, YAML section ``timing``) describes what a real
loop does to the instants of the ideal one (``offline_simulator.simulate``: tick k and
sample k both at t_k = k T, the sample delivered at once). Everything is off by default,
and then :func:`schedule` is the ideal loop's timing exactly.

**Control ticks.** Tick k is due at k T and runs at k T + l_k, l_k >= 0 its lateness
(a timer never fires early; rcl keeps the timer on its grid, so a tick later than a
period is a missed tick plus a lateness below T). l_k is drawn from ``tick_jitter``.
A tick is *missed* (no command; the plant keeps the previous one, zero-order hold) when
it falls in a burst: at each tick not already in one, a burst starts with probability
``missed_ticks`` and lasts a geometric number of periods of mean ``missed_burst`` (>= 1),
or, when ``missed_burst_lengths`` holds five quantiles, a length drawn from them (rounded
to whole periods, at least 1; a real loop's long tail, :func:`bursts`).
A burst of n missed ticks leaves the last command held over n + 1 periods.
The command of tick k acts on the plant from t_k (``timed_run``): a measured lateness is
that of the commands' receipt (``analyze_bag --timing-config`` fits the recorder's
receipt times to the grid, ``bags.timing_stats``), so t_k is when the command reaches
the plant, the controller's tick plus its run time and transport, and the real-time
plant applies a command from its receipt too (``plant_core.RealtimePlant``).

**Odometry samples.** Sample j is due on the plant's own grid j T + phi (``odometry_phase``
phi, the plant's timer offset against the controller's, in [0, T)) and captured at
c_j = j T + phi + m_j, m_j drawn from ``odometry_jitter`` (the plant's own tick
lateness); c_j is its stamp. It reaches the controller at d_j = c_j + a_j, a_j drawn from
``odometry_delay`` (transport and executor latency), in order: d_j >= d_{j-1}, since one
publisher's samples arrive in sequence and one executor takes them in turn. A sample is
*dropped* (never delivered; the plant still moves) in drop-out bursts: probability
``odometry_dropouts`` per sample not in one, geometric length of mean ``dropout_burst``
(or drawn from ``dropout_burst_lengths``, as for the ticks).
During a drop-out the held sample's age grows linearly, one period per period.

The parameters are :class:`omni_msgs_config.timing.TimingDefects` (section ``timing``).

**Distributions.** Each lateness or delay is given by five quantiles (min, p50, p90, p99,
max) in s; a draw u ~ U[0, 1) maps through the piecewise-linear inverse CDF through
(0, min), (0.5, p50), (0.9, p90), (0.99, p99), (1, max) (:data:`QUANTILE_LEVELS`). That
is what ``analyze_bag --timing-config`` measures on a recorded run, so an offline run
reproduces the recorded quantiles; (0, 0, 0, 0, 0) is none.

**Determinism.** Every draw comes from ``numpy.random.default_rng([seed, stream])``, one
stream per quantity (:data:`STREAMS`), whole arrays at once: the same seed and settings
give the same schedule bit for bit, and switching one defect on does not move the
draws of another. Times are integer nanoseconds (the controller's clock); a period of
1 / rate s is rounded to whole ns.

No ROS, no clock read here: :func:`schedule` is a pure function of its arguments.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from omni_msgs_config.timing import (burst_lengths, load_timing, QUANTILE_LEVELS,
                                     QUANTILE_NAMES, timing_from_mapping, timing_yaml,
                                     TimingDefects)

#: Random stream of each quantity (the second word of the rng's seed).
STREAMS = {'tick_jitter': 1, 'missed_ticks': 2, 'odometry_jitter': 3, 'odometry_delay': 4,
           'odometry_dropouts': 5}


def draw_quantiles(quantiles, uniforms) -> np.ndarray:
    """Map U[0, 1) draws through the piecewise-linear inverse CDF of five quantiles (s)."""
    return np.interp(np.asarray(uniforms, dtype=float), QUANTILE_LEVELS,
                     np.asarray(quantiles, dtype=float))


def bursts(count: int, probability: float, mean_length: float, rng,
           length_quantiles=None) -> np.ndarray:
    """Return (count,) bools, True inside a burst; per free slot one starts with ``probability``.

    A burst's length is geometric of mean ``mean_length``, or, when ``length_quantiles``
    (five, min >= 1) has a non-zero value, drawn from them (:func:`draw_quantiles`) and
    rounded to a whole number of slots, at least 1. The draws are made whole (``count``
    uniforms, then ``count`` lengths) so that they do not depend on where the bursts fall.
    """
    hit = np.zeros(count, dtype=bool)
    if probability <= 0.0 or count == 0:
        return hit
    starts = rng.random(count) < probability
    if length_quantiles is not None and any(length_quantiles):
        lengths = burst_lengths(length_quantiles, rng.random(count))
    else:
        lengths = rng.geometric(1.0 / float(mean_length), count)
    k = 0
    while k < count:
        if starts[k]:
            n = int(lengths[k])
            hit[k:k + n] = True
            k += n
        else:
            k += 1
    return hit


@dataclass(frozen=True)
class TimingSchedule:
    """The instants of one run (module docstring); all times integer ns from the start.

    ``tick_ns[k]``: when tick k runs (due k T, plus its lateness); ``missed[k]``: tick k
    does not run. ``capture_ns[j]``: sample j's stamp; ``capture_offset_s[j]``: its
    capture time minus j T, in s (0.0 exactly on the ideal grid, so that a float time
    j T + offset is the ideal loop's j T bit for bit); ``delivery_ns[j]``: when it reaches
    the controller; ``dropped[j]``: it never does.
    """

    period_ns: int
    tick_ns: np.ndarray
    missed: np.ndarray
    capture_ns: np.ndarray
    capture_offset_s: np.ndarray
    delivery_ns: np.ndarray
    dropped: np.ndarray

    @property
    def ticks(self) -> int:
        """Return how many ticks fall due, run or missed."""
        return int(self.tick_ns.size)

    def held_periods(self) -> np.ndarray:
        """Periods each run tick's command is held: 1 + the missed ticks after it."""
        run = np.flatnonzero(~self.missed)
        ends = np.append(run[1:], self.ticks)
        return ends - run


def period_ns_of(rate_hz: float) -> int:
    """Control period in whole ns (1 / rate rounded)."""
    return int(round(1e9 / float(rate_hz)))


def schedule(timing: TimingDefects, rate_hz: float, ticks: int,
             duration_s: float | None = None, measurement_delay_s: float = 0.0
             ) -> TimingSchedule:
    """Return the seeded timing of a run of ``ticks`` control periods at ``rate_hz``.

    Samples are those captured before the end of the run (``duration_s``, default
    ticks / rate_hz). ``measurement_delay_s`` (the plant section's measurement delay, not
    rounded here) is added to every sample's delivery delay.
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f'rate must be a finite number > 0 Hz, got {rate_hz}')
    timing.check_rate(rate_hz)
    period_ns = period_ns_of(rate_hz)
    end_ns = int(round((ticks / rate_hz if duration_s is None else duration_s) * 1e9))

    def rng(name):
        return np.random.default_rng([int(timing.seed), STREAMS[name]])

    def lateness_ns(name, count):
        quantiles = getattr(timing, name)
        if not any(quantiles):
            return np.zeros(count, dtype=np.int64)
        draws = draw_quantiles(quantiles, rng(name).random(count))
        # Below one period: rcl keeps the grid (module docstring).
        return np.minimum(np.rint(draws * 1e9).astype(np.int64), period_ns - 1)

    due = np.arange(ticks, dtype=np.int64) * period_ns
    tick_ns = due + lateness_ns('tick_jitter', ticks)
    missed = bursts(ticks, timing.missed_ticks, timing.missed_burst, rng('missed_ticks'),
                    timing.missed_burst_lengths)
    phase_ns = int(round(timing.odometry_phase * 1e9))
    count = max(0, -(-(end_ns - phase_ns) // period_ns))  # grid points j T + phi < end
    offset_ns = phase_ns + lateness_ns('odometry_jitter', count)
    capture_ns = np.arange(count, dtype=np.int64) * period_ns + offset_ns
    if count and capture_ns[-1] >= end_ns:  # a late last capture after the end: not taken
        keep = capture_ns < end_ns
        capture_ns, offset_ns = capture_ns[keep], offset_ns[keep]
        count = int(capture_ns.size)
    dropped = bursts(count, timing.odometry_dropouts, timing.dropout_burst,
                     rng('odometry_dropouts'), timing.dropout_burst_lengths)
    arrival = capture_ns + int(round(float(measurement_delay_s) * 1e9))
    if any(timing.odometry_delay):
        delay = draw_quantiles(timing.odometry_delay, rng('odometry_delay').random(count))
        arrival += np.rint(delay * 1e9).astype(np.int64)
    # In order: a delivered sample waits for the one before it (-1: dropped).
    delivery_ns = np.full(count, -1, dtype=np.int64)
    kept = ~dropped
    if kept.any():
        delivery_ns[kept] = np.maximum.accumulate(arrival[kept])
    return TimingSchedule(period_ns, tick_ns, missed, capture_ns,
                          offset_ns.astype(float) * 1e-9, delivery_ns, dropped)


def ideal_schedule(rate_hz: float, ticks: int) -> TimingSchedule:
    """Return the ideal loop's timing: every tick on time, every sample at once."""
    return schedule(TimingDefects(), rate_hz, ticks)


__all__ = ['bursts', 'draw_quantiles', 'ideal_schedule', 'load_timing', 'period_ns_of',
           'QUANTILE_LEVELS', 'QUANTILE_NAMES', 'schedule', 'STREAMS', 'TimingDefects',
           'timing_from_mapping', 'timing_yaml', 'TimingSchedule']
