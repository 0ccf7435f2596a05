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

"""A recorded run's timing (``analyze_bag``'s ``timing`` block and ``--timing-config``).

From a bag (no ROS: the stamps are read from the CDR header, the torques and diagnostics
decoded by the bag typestore) :func:`read_timing` takes, per message, the recorder's
receipt time (the bag's log time) and the header stamp of the odometry and of the wheel
torques (the controller stamps a command with the odometry sample it answers), whether a
command is zero, and the controller's zero-torque counters from ``/diagnostics``.
:func:`timing_statistics` then measures:

- **odometry age at each command**: command receipt - its sample's stamp (p50/p99/max);
- **interval between commands**: differences of the commands' receipt times;
- **missed periods**: the commands are placed on the control timer's grid (rcl keeps a
  timer on its grid and skips a period it is too late for; :func:`fit_grid`: the period
  on which the receipt times' phases concentrate most, the origin that minimizes the
  median lateness); a slot without a command is a missed period, consecutive ones a
  burst;
- **the controller's own view** (``controller``): its tick statistics in ``/diagnostics``
  (ticks, commands, missed periods by cause, late commands over the window; command
  odometry age and tick duration quantiles of its last report), which do not depend on
  the recorder keeping up; the timing config takes the missed-period fraction from them
  when they are there;
- **zeros by cause**: the controller's own counters (``zero_torque.<reason>`` of its
  ``/diagnostics`` reports: the last one minus the last one before the window, so about a
  second more than the window at the usual report period), and the zero commands the bag
  holds;
- the odometry's own timing in the same way: its grid (the plant's timer), the phase of
  that grid behind the controller's, each capture's lateness behind it (its stamp is the
  capture time), the delivery delay (receipt - stamp; for the offline model only of the
  samples not received right behind the previous one, which waited for it, so that the
  model's in-order rule does not add that wait twice) and the drop-outs (plant slots
  without a sample).

:func:`timing_config` turns them into the ``timing`` section of an offline run
(``omni_msgs_config.timing.TimingDefects``): each lateness or delay as its five measured
quantiles (min, p50, p90, p99, max), the mean burst length as missed slots per burst,
the burst lengths as their five quantiles too (a loaded machine's long tail: a stall past
the controller's grace resets a stateful law, which a geometric length of the mean never
draws), and the burst start probability that keeps the measured missed fraction with the
model's mean length (the bursts per free slot for a geometric length). The offline run
draws from those quantiles, so it reproduces them (``omni_sim_plant.timing_defects``).

Receipt times are the recorder's, a process beside the controller and the plant: they
carry the recorder's own transport delay (tenths of a ms on one machine), the same for
every message of a topic to within its jitter.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import math

import numpy as np

from omni_msgs_config import decoding
from omni_msgs_config.timing import (MAX_TIMING_S, mean_burst_length, QUANTILE_LEVELS,
                                     QUANTILE_NAMES, TimingDefects)
from omni_relay_controller.bags.bag import Bag, resolve_loop_topics
from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.typestore import deserialize

#: Prefix of the controller's zero-torque counters in /diagnostics (TrackingController.status).
ZERO_PREFIX = 'zero_torque.'


@dataclass
class RecordedTiming:
    """What :func:`read_timing` takes from a bag (integer ns; receipt = the bag's log time)."""

    odom_stamp_ns: np.ndarray
    odom_receipt_ns: np.ndarray
    command_stamp_ns: np.ndarray
    command_receipt_ns: np.ndarray
    command_zero: np.ndarray  # bool: every torque exactly 0
    #: The controller's zero_torque.* reports: [(receipt ns, {reason: count})], in order.
    zero_reports: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    #: The controller's whole /diagnostics status per report: [(receipt ns, {key: value})].
    statuses: list = field(default_factory=list)

    @property
    def zero_counters(self) -> dict | None:
        """The last report's counts (the whole run so far); None without a report."""
        return dict(self.zero_reports[-1][1]) if self.zero_reports else None

    def zeros_since(self, start_ns: int) -> dict | None:
        """Zero commands by reason counted after the last report before ``start_ns``."""
        if not self.zero_reports:
            return None
        before = {}
        for receipt, counts in self.zero_reports:
            if receipt > start_ns:
                break
            before = counts
        last = self.zero_reports[-1][1]
        return {k: v - before.get(k, 0) for k, v in sorted(last.items())
                if v - before.get(k, 0) > 0}


def read_timing(bag: Bag, *, odom_topic='odom', torques_topic='wheel_torques',
                diagnostics_topic='/diagnostics') -> RecordedTiming:
    """Read the timing of a bag's odometry and commands (module docstring); BagError if none."""
    odom, tau, diag = resolve_loop_topics(bag, 'timing', odom_topic, torques_topic,
                                          diagnostics_topic)
    o_stamp, o_log, c_stamp, c_log, c_zero = [], [], [], [], []
    reports, statuses = [], []
    topics = [t for t in (odom, tau, diag) if t is not None]
    for topic, log_ns, data in bag.messages(topics):
        where = f'{bag.path}: {topic} logged at {log_ns} ns'
        if topic == odom:
            o_stamp.append(decoding.cdr_header_stamp_ns(data))
            o_log.append(log_ns)
        elif topic == tau:
            msg = deserialize(data, bag.topics[tau].msgtype, where)
            c_stamp.append(decoding.stamp_to_ns(msg.header.stamp))
            c_log.append(log_ns)
            c_zero.append(not any(float(v) != 0.0 for v in msg.effort))
        else:
            msg = deserialize(data, bag.topics[diag].msgtype, where)
            for values in decoding.diagnostic_values(msg).values():
                found = {k[len(ZERO_PREFIX):]: int(v) for k, v in values.items()
                         if k.startswith(ZERO_PREFIX) and v.lstrip('-').isdigit()}
                if found or 'engaged_commands' in values:
                    reports.append((log_ns, found))
                    statuses.append((log_ns, dict(values)))
    notes = [] if reports else [
        'no controller /diagnostics recorded: zeros by cause unknown (zero commands counted)']
    return RecordedTiming(np.array(o_stamp, dtype=np.int64), np.array(o_log, dtype=np.int64),
                          np.array(c_stamp, dtype=np.int64), np.array(c_log, dtype=np.int64),
                          np.array(c_zero, dtype=bool), reports, notes, statuses)


def recorded_rate(run: dict) -> float | None:
    """Return the controller's control_rate (Hz) a bag's metadata records, or None.

    ``run``: ``Bag.run``; ``controller_settings`` is the JSON ``record`` stores from the
    controller's parameters. A timer's rate known is better than one estimated from
    receipt times, which a recorder that falls behind bunches together.
    """
    try:
        rate = float(json.loads(run['controller_settings'])['control_rate'])
    except (KeyError, TypeError, ValueError):
        return None
    return rate if math.isfinite(rate) and rate > 0.0 else None


def controller_view(statuses: list, start_ns: int | None = None) -> dict | None:
    """Return the controller's own timing counters (its tick statistics in /diagnostics).

    Counters (``ticks``, ``commands``, ``missed_periods.<cause>``, ``late_commands``) as the
    last report minus the last one before ``start_ns``; the last report's per-window
    ``command_odometry_age_ms.*`` and ``tick_duration_ms.*``. None without a report that
    has ``ticks``. Unlike receipt times, these do not depend on the recorder keeping up.
    """
    with_ticks = [(t, v) for t, v in statuses if 'ticks' in v]
    if not with_ticks:
        return None
    before = {}
    if start_ns is not None:
        for receipt, values in with_ticks:
            if receipt > start_ns:
                break
            before = values
    last = with_ticks[-1][1]

    def count(key):
        try:
            return int(last.get(key, 0)) - int(before.get(key, 0))
        except ValueError:
            return None
    counted = ('ticks', 'commands', 'late_commands')
    out = {key: count(key) for key in sorted(last)
           if key in counted or key.startswith('missed_periods.')}
    for key in sorted(last):
        if key.startswith(('command_odometry_age_ms.', 'tick_duration_ms.')):
            try:
                out[key] = float(last[key])
            except ValueError:
                pass
    return out


def percentiles(values) -> dict:
    """p50, p99, max (and n) of ``values`` in s; NaN without values."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {'p50': math.nan, 'p99': math.nan, 'max': math.nan, 'n': 0}
    return {'p50': float(np.percentile(values, 50)), 'p99': float(np.percentile(values, 99)),
            'max': float(values.max()), 'n': int(values.size)}


def quantiles(values) -> tuple:
    """Return the five quantiles min, p50, p90, p99, max of ``values`` (QUANTILE_LEVELS)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return (0.0,) * len(QUANTILE_LEVELS)
    return tuple(float(np.quantile(values, q)) for q in QUANTILE_LEVELS)


@dataclass(frozen=True)
class Grid:
    """A timer's grid fitted to event times: slot of each event, lateness behind its slot."""

    period_ns: float
    origin_ns: float
    slots: np.ndarray  # int slot index of each event (0 = the first event's)
    lateness_ns: np.ndarray  # event - (origin + slot * period), clipped to [0, period)

    @property
    def span(self) -> int:
        """Slots from the first event's to the last one's, inclusive."""
        return int(self.slots[-1] - self.slots[0] + 1) if self.slots.size else 0

    def missing(self) -> np.ndarray:
        """(span,) bool: slots without an event."""
        hit = np.zeros(self.span, dtype=bool)
        hit[self.slots - self.slots[0]] = True
        return ~hit


#: A sample received less than this fraction of a period after the previous one was held
#: behind it (its delay is not its own transport delay; module docstring).
BLOCKED_FRACTION = 0.05
#: Fraction of a period before the fitted grid that still counts as on time (module doc).
EARLY_MARGIN = 0.05


def _concentration(rel: np.ndarray, periods: np.ndarray) -> np.ndarray:
    """Mean resultant length of the events' phases for each candidate period (1: on a grid)."""
    angles = np.outer(2.0 * np.pi / periods, rel)
    return np.hypot(np.cos(angles).mean(axis=1), np.sin(angles).mean(axis=1))


def fit_grid(times_ns, period_ns: float) -> Grid:
    """Place events on a timer grid of about ``period_ns`` (module docstring, missed periods).

    A timer fires late, never early, by up to nearly a period, so neither rounding an
    interval nor a time to whole periods finds an event's slot. Instead: the period is
    the one near ``period_ns`` (within 0.5 %) on which the events' phases are the most
    concentrated (the largest mean resultant length), searched on a grid of 401 and then
    of 201 finer candidates; the origin is the phase that minimizes the median lateness
    (a timer's lateness has its mass near 0); each event's slot is then floor((t -
    origin) / period), and with the slots the least-squares slope refines the period
    (three rounds); the origin moves to the earliest event; the lateness is the
    remainder, in [0, period).
    """
    t = np.asarray(times_ns, dtype=np.int64)
    if t.size < 2:
        raise ValueError('a grid needs at least two events')
    rel = (t - t[0]).astype(float)
    step = 1e-2 / 400
    candidates = float(period_ns) * (1.0 + np.linspace(-5e-3, 5e-3, 401))
    period = float(candidates[np.argmax(_concentration(rel, candidates))])
    candidates = period * (1.0 + np.linspace(-step, step, 201))
    period = float(candidates[np.argmax(_concentration(rel, candidates))])
    origin = 0.0
    for _ in range(3):
        phase = np.mod(rel, period)
        origins = np.quantile(phase, np.linspace(0.0, 1.0, 257)[:-1])
        lateness = np.mod(phase[None, :] - origins[:, None], period)
        # A little before the mass at lateness 0, so that an on-time event a hair early
        # (receipt jitter, rounding of the phase) is not taken for one a period late.
        origin = float(origins[np.argmin(np.median(lateness, axis=1))]) - EARLY_MARGIN * period
        slots = np.floor((rel - origin) / period).astype(np.int64)
        if np.unique(slots).size < 2:
            break
        # With the slots known, the least-squares slope is the period, unbiased; a slope
        # beyond the searched range means the slots were not known (bunched times).
        slope = float(np.polyfit(slots.astype(float), rel, 1)[0])
        if abs(slope / float(period_ns) - 1.0) > 5e-3:
            break
        period = slope
    slots = np.floor((rel - origin) / period).astype(np.int64)
    origin += float((rel - origin - slots * period).min())  # the earliest event is on time
    slots = np.floor((rel - origin) / period).astype(np.int64)
    late = np.clip(rel - origin - slots * period, 0.0, period - 1.0)
    return Grid(period, origin + float(t[0]), slots - slots[0], late)


def bursts_of(missing: np.ndarray) -> np.ndarray:
    """Lengths of the runs of True in ``missing``."""
    edges = np.diff(np.concatenate([[0], missing.astype(np.int8), [0]]))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def _burst_stats(missing: np.ndarray) -> dict:
    runs = bursts_of(missing)
    free = int((~missing).sum())
    return {'slots': int(missing.size), 'missed': int(missing.sum()), 'bursts': int(runs.size),
            'longest_burst': int(runs.max()) if runs.size else 0,
            'start_probability': runs.size / free if free else 0.0,
            'mean_burst': float(runs.mean()) if runs.size else 1.0,
            'length_quantiles': quantiles(runs) if runs.size else (0.0,) * 5}


def _start_probability(fraction: float, mean_length: float) -> float:
    """Bursts of mean length m per free slot that miss a fraction f: f / (m (1 - f)).

    f = p m / (1 + p m) for a start probability p per free slot; capped at 0.5.
    """
    return min(0.5, fraction / (mean_length * (1.0 - fraction))) if fraction < 1.0 else 0.5


def timing_statistics(recorded: RecordedTiming, control_rate_hz: float | None = None,
                      window_s: float | None = None) -> dict:
    """Measure the timing block of ``analyze_bag`` (module docstring), JSON-ready, in s.

    ``control_rate_hz``: the controller's rate (default: the odometry stamps' rate, else the
    commands', refined by the fitted grid and taken as the whole Hz value within 0.5 %).
    ``window_s``: only the last ``window_s`` s of commands and samples (by receipt); None:
    the whole run.
    """
    c_log, c_stamp = recorded.command_receipt_ns, recorded.command_stamp_ns
    o_log, o_stamp = recorded.odom_receipt_ns, recorded.odom_stamp_ns
    zero = recorded.command_zero
    zeros_by_cause = recorded.zero_counters
    start = None
    if c_log.size < 3:
        raise BagError(f'fewer than 3 commands ({c_log.size}): no timing to measure')
    # A run on a sim clock (lockstep, /clock) stamps its messages in sim time, which the
    # recorder's receipt times (wall time) do not share: receipt - stamp is then no delay.
    which, ages = ('odometry', o_log - o_stamp) if o_log.size else ('command', c_log - c_stamp)
    age_s = float(np.median(ages)) * 1e-9
    if not abs(age_s) <= MAX_TIMING_S:
        raise BagError(f'the header stamps are not on the recorder\'s clock (median {which} '
                       f'age at receipt {age_s:.3g} s, beyond {MAX_TIMING_S:g} s): a run on a '
                       'sim clock (lockstep, /clock) has no loop timing in its receipt times')
    if window_s is not None and window_s * 1e9 < 2.0 ** 62:  # longer: the whole run
        start = c_log[-1] - int(round(window_s * 1e9))
        keep = c_log >= start
        c_log, c_stamp, zero = c_log[keep], c_stamp[keep], zero[keep]
        zeros_by_cause = recorded.zeros_since(start)
        keep = o_log >= start
        o_log, o_stamp = o_log[keep], o_stamp[keep]
        if c_log.size < 3:  # a window of 1e-9 s: fit_grid's ValueError, a traceback
            raise BagError(f'fewer than 3 commands ({c_log.size}) in the last {window_s:g} s: '
                           'no timing to measure')
    controller = controller_view(recorded.statuses, start)
    intervals = np.diff(c_log) * 1e-9
    if control_rate_hz is None:
        # The median interval of late ticks is a little long; the grid's fitted period is
        # not, and a rate within 0.5 % of a whole Hz value is taken as that value. The
        # odometry stamps are the plant's tick times, which a recorder that falls behind
        # does not bunch: their rate (the plant's, which is the controller's here) first.
        source = np.diff(o_stamp) * 1e-9 if o_stamp.size >= 3 else intervals
        median = float(np.median(source))
        if median > 0:  # without the missed periods' multiples
            median = float(np.median(source[np.abs(source - median) < 0.5 * median]))
        control_rate_hz = 1.0 / median if median > 0 else math.nan
        if math.isfinite(control_rate_hz):
            events = o_stamp if o_stamp.size >= 3 else c_log
            control_rate_hz = 1e9 / fit_grid(events, 1e9 / control_rate_hz).period_ns
            if abs(control_rate_hz - round(control_rate_hz)) < 0.005 * control_rate_hz:
                control_rate_hz = float(round(control_rate_hz))
    if not (math.isfinite(control_rate_hz) and control_rate_hz > 0):
        raise BagError('the commands have no interval to take the control rate from')
    period_ns = 1e9 / control_rate_hz
    ticks = fit_grid(c_log, period_ns)
    missed = _burst_stats(ticks.missing())
    notes = list(recorded.notes)
    if float(np.median(intervals)) < 0.5 / control_rate_hz:
        notes.append('the commands were received in bunches (median interval '
                     f'{float(np.median(intervals)) * 1e3:.3g} ms at {control_rate_hz:g} Hz): '
                     'the recorder fell behind, so its receipt times are not the loop\'s')
    if controller and controller.get('commands') and c_log.size < 0.95 * controller['commands']:
        notes.append(f"the bag holds {c_log.size} of the controller's {controller['commands']} "
                     'commands of the window: the recorder lost some (their slots count as '
                     'missed here; the controller\'s own missed periods are in controller)')
    out = {
        'control_rate_hz': control_rate_hz,
        'commands': int(c_log.size),
        'window_s': float((c_log[-1] - c_log[0]) * 1e-9),
        'odometry_age_at_command_s': percentiles((c_log - c_stamp) * 1e-9),
        'command_interval_s': percentiles(intervals),
        'missed_periods': missed['missed'],
        'missed_bursts': missed['bursts'],
        'longest_missed_burst': missed['longest_burst'],
        'tick_period_fitted_s': ticks.period_ns * 1e-9,
        'tick_lateness_s': dict(zip(QUANTILE_NAMES, (v * 1e-9 for v in quantiles(
            ticks.lateness_ns)))),
        'zero_commands': int(zero.sum()),
        'zeros_by_cause': zeros_by_cause,
        'controller': controller,
        'notes': notes,
    }
    if o_stamp.size >= 2:
        plant = fit_grid(o_stamp, period_ns)
        dropped = _burst_stats(plant.missing())
        phase = (plant.origin_ns - ticks.origin_ns) % period_ns
        # A sample received right behind the previous one waited for it (one publisher's
        # samples arrive in order): its delay is the previous one's, not its own
        # transport delay, which the offline model draws (and then keeps in order).
        delay = (o_log - o_stamp) * 1e-9
        own = np.concatenate([[True], np.diff(o_log) > BLOCKED_FRACTION * period_ns])
        out.update({
            'samples': int(o_stamp.size),
            'odometry_age_at_receipt_s': percentiles(delay),
            'odometry_delay_s': dict(zip(QUANTILE_NAMES, quantiles(delay[own]))),
            'odometry_blocked_samples': int((~own).sum()),
            'odometry_jitter_s': dict(zip(QUANTILE_NAMES, (v * 1e-9 for v in quantiles(
                plant.lateness_ns)))),
            'odometry_phase_s': phase * 1e-9,
            'odometry_period_fitted_s': plant.period_ns * 1e-9,
            'dropped_samples': dropped['missed'], 'dropout_bursts': dropped['bursts'],
        })
        out['_bursts'] = {'ticks': missed, 'samples': dropped}
    else:
        out['_bursts'] = {'ticks': missed, 'samples': None}
    return out


def timing_config(statistics: dict, seed: int = 0) -> TimingDefects:
    """Return the ``timing`` section of an offline run that reproduces ``statistics``."""
    rate = statistics['control_rate_hz']
    period = 1.0 / rate
    below = period * (1.0 - 1e-6)  # the model keeps latenesses below one period

    def five(block, cap=None):
        values = tuple(max(0.0, float(block[name])) for name in QUANTILE_NAMES)
        return values if cap is None else tuple(min(v, cap) for v in values)
    ticks, samples = statistics['_bursts']['ticks'], statistics['_bursts']['samples']
    mean_burst = max(1.0, ticks['mean_burst'])
    # The lengths' measured quantiles (the long tail of a loaded machine: a gap past the
    # controller's grace resets a stateful law), and the missed fraction f kept: the
    # start probability from f and the model's mean length (with a geometric length of
    # the measured mean that is the bursts per free slot again).
    lengths = ticks['length_quantiles']
    fraction = ticks['missed'] / ticks['slots'] if ticks['slots'] else 0.0
    controller = statistics.get('controller') or {}
    ran = controller.get('ticks')
    missed = sum(v for k, v in controller.items() if k.startswith('missed_periods.')
                 and v is not None)
    if ran and missed is not None and ran > 0:
        # The controller's own count (the recorder may lose commands): a fraction f of the
        # periods missed in bursts of mean m starts a burst at a free slot with
        # probability p, f = p m / (1 + p m).
        fraction = missed / (missed + ran)
    fields = {
        'tick_jitter': five(statistics['tick_lateness_s'], below),
        'missed_ticks': _start_probability(fraction, mean_burst_length(lengths, mean_burst)),
        'missed_burst': mean_burst,
        'missed_burst_lengths': lengths,
        'seed': int(seed),
    }
    if samples is not None:
        fields.update({
            'odometry_phase': min(max(0.0, statistics['odometry_phase_s']), below),
            'odometry_jitter': five(statistics['odometry_jitter_s'], below),
            'odometry_delay': five(statistics['odometry_delay_s']),
            'odometry_dropouts': _start_probability(
                samples['missed'] / samples['slots'] if samples['slots'] else 0.0,
                mean_burst_length(samples['length_quantiles'],
                                  max(1.0, samples['mean_burst']))),
            'dropout_burst': max(1.0, samples['mean_burst']),
            'dropout_burst_lengths': samples['length_quantiles'],
        })
    return TimingDefects(**fields)


def public(statistics: dict) -> dict:
    """``statistics`` without its private keys (what the JSON report holds)."""
    return {k: v for k, v in statistics.items() if not k.startswith('_')}
