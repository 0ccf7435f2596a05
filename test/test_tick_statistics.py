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

"""Tick statistics on synthetic durations and tick times (no clock is read).

Expected percentiles come from numpy's inverted-CDF quantile (a second implementation of
the nearest rank); missed and late periods from hand-counted gaps.
"""

import random

import numpy as np
import pytest

from omni_relay_controller.tick_statistics import (diagnostic_values, nearest_rank,
                                                   NO_COMMAND, Ring, TickStatistics, TIMER_LATE)

MS = 1_000_000


def numpy_rank(values, q):
    return int(np.quantile(np.array(values, dtype=np.int64), q, method='inverted_cdf'))


@pytest.mark.parametrize('n', [1, 2, 3, 7, 100, 1000, 4095])
def test_nearest_rank_matches_numpys_inverted_cdf(n):
    rng = random.Random(n)
    values = sorted(rng.randrange(0, 10**9) for _ in range(n))
    for q in (0.0, 0.01, 0.5, 0.99, 1.0):
        assert nearest_rank(values, q) == numpy_rank(values, q), q


def test_nearest_rank_by_hand():
    # 1..100: the 99th percentile is the 99th value, the median the 50th.
    values = list(range(1, 101))
    assert nearest_rank(values, 0.5) == 50
    assert nearest_rank(values, 0.99) == 99
    assert nearest_rank(values, 1.0) == 100
    assert nearest_rank([], 0.5) is None


def test_ring_keeps_the_newest_values_across_the_wrap_and_counts_all():
    ring = Ring(4)
    for v in range(10):
        ring.push(v)
    assert ring.drain() == ([6, 7, 8, 9], 10)
    assert ring.drain() == ([], 0)
    ring.push(10)
    ring.push(11)
    assert ring.drain() == ([10, 11], 2)


def test_window_percentiles_of_the_durations_since_the_last_window():
    stats = TickStatistics(period_ns=MS, capacity=64)
    for i, d in enumerate([5, 1, 4, 2, 3]):
        stats.tick(i * MS, d * 1000, True)
    w = stats.window()
    assert w['tick_ns'] == {'p50': 3000, 'p99': 5000, 'max': 5000, 'count': 5}
    # The next window holds only what came after.
    stats.tick(5 * MS, 7000, True)
    w = stats.window()
    assert w['tick_ns'] == {'p50': 7000, 'p99': 7000, 'max': 7000, 'count': 1}
    assert stats.window()['tick_ns'] == {'p50': None, 'p99': None, 'max': None, 'count': 0}


def test_window_over_more_samples_than_the_ring_uses_the_newest():
    stats = TickStatistics(period_ns=MS, capacity=100)
    durations = [random.Random(3).randrange(10**6) for _ in range(250)]
    for i, d in enumerate(durations):
        stats.tick(i * MS, d, True)
    w = stats.window()['tick_ns']
    newest = durations[-100:]
    assert w['count'] == 250
    assert w['p50'] == numpy_rank(newest, 0.5)
    assert w['p99'] == numpy_rank(newest, 0.99)
    assert w['max'] == max(newest)


def test_odometry_ages_at_commands():
    stats = TickStatistics(period_ns=MS)
    for age in (2 * MS, 1 * MS, 3 * MS, 1 * MS):
        stats.command_age(age)
    assert stats.window()['age_ns'] == {'p50': MS, 'p99': 3 * MS, 'max': 3 * MS, 'count': 4}


def test_missed_periods_from_tick_gaps_by_hand():
    # Period 1 ms. Gaps: 1.0 (none), 1.4 (none, late), 1.5 (1 missed: round half up),
    # 3.2 (2 missed), 0.6 (none, early), 10.0 (9 missed).
    stats = TickStatistics(period_ns=MS)
    t = 0
    stats.tick(t, 1, True)
    for gap_ms in (1.0, 1.4, 1.5, 3.2, 0.6, 10.0):
        t += int(gap_ms * MS)
        stats.tick(t, 1, True)
    w = stats.window()
    assert w['missed'] == {TIMER_LATE: 1 + 2 + 9, NO_COMMAND: 0}
    # Late: 1.4 ms > 1.25 ms with no whole period skipped; 1.0 and 0.6 are not.
    assert w['late_commands'] == 1
    assert w['ticks'] == 7


def test_late_fraction_sets_the_lateness_threshold():
    stats = TickStatistics(period_ns=MS, late_fraction=0.1)
    for t in (0, int(1.05 * MS), int(2.2 * MS), int(3.4 * MS)):
        stats.tick(t, 1, True)
    # Gaps 1.05 (not late at 10 %), 1.15 (late), 1.2 (late).
    assert stats.window()['late_commands'] == 2


def test_ticks_without_a_command_count_as_missed_no_command():
    stats = TickStatistics(period_ns=MS)
    stats.tick(0, 1, True)
    stats.tick(MS, 1, False)
    stats.tick(int(2.4 * MS), 1, False)  # late but no command: not a late command
    w = stats.window()
    assert w['missed'] == {TIMER_LATE: 0, NO_COMMAND: 2}
    assert w['late_commands'] == 0


def test_no_gap_across_a_restart_or_without_a_period():
    stats = TickStatistics(period_ns=MS)
    stats.tick(0, 1, True)
    stats.restart()
    stats.tick(50 * MS, 1, True)  # the timer was stopped: no missed periods
    assert stats.window()['missed'][TIMER_LATE] == 0
    paced = TickStatistics(period_ns=0)  # odometry trigger: the plant paces the loop
    paced.tick(0, 1, True)
    paced.tick(50 * MS, 1, True)
    w = paced.window()
    assert w['missed'][TIMER_LATE] == 0 and w['late_commands'] == 0
    assert w['tick_ns']['count'] == 2


def test_diagnostic_values_in_milliseconds():
    stats = TickStatistics(period_ns=MS)
    stats.tick(0, 250_000, True)
    stats.tick(3 * MS, 1_500_000, True)
    stats.command_age(2_000_000)
    values = diagnostic_values(stats.window())
    assert values['tick_duration_ms.p50'] == '0.250'
    assert values['tick_duration_ms.max'] == '1.500'
    assert values['tick_duration_ms.samples'] == '2'
    assert values['command_odometry_age_ms.p99'] == '2.000'
    assert values['missed_periods.timer_late'] == '2'
    assert values['missed_periods.no_command'] == '0'
    assert values['late_commands'] == '0'
    empty = diagnostic_values(TickStatistics().window())
    assert empty['tick_duration_ms.p50'] == 'none'
