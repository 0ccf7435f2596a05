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

"""The timing model (omni_sim_plant.timing_defects): the schedule of a run, by hand.

Expected values come from the definitions in the module docstring, not from the code:
the ideal grid k T; the inverse CDF through five given quantiles evaluated at hand-picked
probabilities; quantiles of many draws against the configured ones within the sampling
error of an order statistic; a geometric burst length's mean; the in-order delivery rule
on a hand-made sequence; seeded draws bit-identical and independent per stream.
"""

import numpy as np
import pytest

from omni_msgs_config.params import ConfigError
from omni_sim_plant.timing_defects import (bursts, draw_quantiles, ideal_schedule, load_timing,
                                           schedule, timing_yaml, TimingDefects)


RATE = 500.0
T_NS = 2_000_000


def test_defaults_are_off_and_the_ideal_grid():
    timing = TimingDefects()
    assert not timing.active
    plan = schedule(timing, RATE, 7)
    expected = np.arange(7) * T_NS
    assert plan.period_ns == T_NS
    assert plan.tick_ns.tolist() == expected.tolist()
    assert plan.capture_ns.tolist() == expected.tolist()
    assert plan.delivery_ns.tolist() == expected.tolist()
    assert not plan.missed.any() and not plan.dropped.any()
    # Offsets exactly 0.0: j T + offset is the ideal loop's float j T bit for bit.
    assert all(v == 0.0 and not np.signbit(v) for v in plan.capture_offset_s)
    assert plan.held_periods().tolist() == [1] * 7


def test_inverse_cdf_through_the_five_quantiles():
    q = (0.001, 0.002, 0.004, 0.008, 0.010)
    # By hand: the points themselves, and midpoints of two segments.
    u = [0.0, 0.5, 0.9, 0.99, 1.0, 0.25, 0.7, 0.995]
    expected = [0.001, 0.002, 0.004, 0.008, 0.010, 0.0015, 0.003, 0.009]
    assert draw_quantiles(q, u) == pytest.approx(expected, abs=1e-15)


def test_jitter_bounded_seeded_and_its_quantiles_reproduced():
    q = (0.0, 2e-4, 5e-4, 1.2e-3, 1.8e-3)
    timing = TimingDefects(tick_jitter=q, seed=3)
    n = 40000
    a = schedule(timing, RATE, n)
    b = schedule(timing, RATE, n)
    assert a.tick_ns.tobytes() == b.tick_ns.tobytes()  # seeded: bit-identical
    late = (a.tick_ns - np.arange(n) * T_NS) * 1e-9
    assert late.min() >= 0.0 and late.max() <= 1.8e-3 + 1e-9  # bounded by the max
    # Sample quantiles within a few standard errors of the order statistic: the p-th
    # quantile's sd is sqrt(p (1 - p) / n) / f, f the density there (slope of the CDF).
    for p, value, density in ((0.5, 2e-4, 0.4 / 3e-4), (0.9, 5e-4, 0.09 / 7e-4)):
        se = np.sqrt(p * (1 - p) / n) / density
        assert abs(np.quantile(late, p) - value) < 5 * se
    other = schedule(TimingDefects(tick_jitter=q, seed=4), RATE, n)
    assert other.tick_ns.tobytes() != a.tick_ns.tobytes()  # the seed matters


def test_one_stream_does_not_move_another():
    base = TimingDefects(tick_jitter=(0.0, 1e-4, 2e-4, 3e-4, 4e-4), seed=1)
    both = TimingDefects(tick_jitter=base.tick_jitter, odometry_dropouts=0.1, seed=1)
    assert schedule(base, RATE, 500).tick_ns.tobytes() == \
        schedule(both, RATE, 500).tick_ns.tobytes()


def test_a_late_tick_stays_below_one_period():
    with pytest.raises(ConfigError, match='below one control period'):
        schedule(TimingDefects(tick_jitter=(0.0, 0.0, 0.0, 0.0, 0.003)), RATE, 10)
    with pytest.raises(ConfigError, match='must not decrease'):
        TimingDefects(odometry_delay=(0.0, 0.002, 0.001, 0.003, 0.004))


def test_burst_lengths_are_geometric_with_the_configured_mean():
    rng = np.random.default_rng(7)
    hit = bursts(200000, 0.01, 3.0, rng)
    edges = np.diff(np.concatenate([[0], hit.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    lengths = ends - starts
    # Geometric, mean 3: sd sqrt(1 - p) / p = sqrt(2/3) * 3 per burst. Adjacent bursts may
    # merge (a burst can start right after one ends), so the runs' mean is a little above.
    se = np.sqrt(2 / 3) * 3 / np.sqrt(len(lengths))
    assert 3.0 - 5 * se < lengths.mean() < 3.0 * 1.05 + 5 * se
    # Start rate per free slot: bursts / free slots ~ 0.01.
    assert len(lengths) / (~hit).sum() == pytest.approx(0.01, rel=0.1)


def test_a_burst_of_three_missed_ticks_holds_the_command_four_periods():
    plan = schedule(TimingDefects(), RATE, 10)
    missed = plan.missed.copy()
    missed[4:7] = True
    plan = type(plan)(plan.period_ns, plan.tick_ns, missed, plan.capture_ns,
                      plan.capture_offset_s, plan.delivery_ns, plan.dropped)
    # Run ticks 0..3, 7..9: tick 3's command holds over periods 3, 4, 5, 6.
    assert plan.held_periods().tolist() == [1, 1, 1, 4, 1, 1, 1]


def test_delivery_in_order_and_dropped_samples_none():
    timing = TimingDefects(odometry_delay=(0.0, 0.001, 0.003, 0.006, 0.009),
                           odometry_dropouts=0.05, dropout_burst=2.0, seed=5)
    plan = schedule(timing, RATE, 5000)
    kept = ~plan.dropped
    assert plan.dropped.any()
    assert (plan.delivery_ns[plan.dropped] == -1).all()
    delivered = plan.delivery_ns[kept]
    assert (np.diff(delivered) >= 0).all()  # in order
    assert (delivered >= plan.capture_ns[kept]).all()
    # Each delivery is its own arrival or the previous delivery, whichever is later:
    # recompute the arrival from the same draws by the definition.
    rng = np.random.default_rng([5, 4])
    arrival = plan.capture_ns + np.rint(draw_quantiles(
        timing.odometry_delay, rng.random(plan.capture_ns.size)) * 1e9).astype(np.int64)
    previous = -1
    for j in np.flatnonzero(kept):
        assert plan.delivery_ns[j] == max(arrival[j], previous)
        previous = plan.delivery_ns[j]


def test_phase_and_jitter_of_the_captures():
    timing = TimingDefects(odometry_phase=0.0005, odometry_jitter=(1e-4,) * 5)
    plan = schedule(timing, RATE, 4)
    assert plan.capture_ns.tolist() == [600_000, 2_600_000, 4_600_000, 6_600_000]
    assert plan.capture_offset_s.tolist() == pytest.approx([6e-4] * 4, abs=1e-18)


def test_measurement_delay_adds_to_every_delivery():
    plan = schedule(TimingDefects(), RATE, 3, measurement_delay_s=0.004)
    assert plan.delivery_ns.tolist() == [4_000_000, 6_000_000, 8_000_000]


def test_yaml_round_trip(tmp_path):
    timing = TimingDefects(tick_jitter=(0.0, 1e-4, 2e-4, 3e-4, 4e-4), missed_ticks=0.002,
                           missed_burst=1.5, odometry_delay=(1e-4, 2e-4, 4e-4, 1e-3, 5e-3),
                           seed=9)
    path = tmp_path / 'timing.yaml'
    path.write_text(timing_yaml(timing, 'measured by hand'))
    assert load_timing(path) == timing
    path.write_text('timing: {tick_jitter: [0, 0, 0, 0]}\n')
    with pytest.raises(ConfigError, match='tick_jitter: expected 5 values'):
        load_timing(path)
    path.write_text('plant: {}\n')
    with pytest.raises(ConfigError, match='timing: section'):
        load_timing(path)


def test_ideal_schedule_helper():
    assert ideal_schedule(1000.0, 3).tick_ns.tolist() == [0, 1_000_000, 2_000_000]


def test_burst_lengths_from_quantiles_have_the_long_tail():
    # A loaded machine's bursts: mostly 1-2 periods, one in a hundred 10-40. By hand,
    # through the inverse CDF (1, 1, 2, 10, 40) rounded: a length above 25 needs
    # x >= 25.5, u >= 0.99 + 0.01 * 15.5 / 30, so a share 0.01 * 14.5 / 30 of the bursts.
    q = (1.0, 1.0, 2.0, 10.0, 40.0)
    rng = np.random.default_rng(8)
    count = 400000
    hit = bursts(count, 0.05, 2.0, rng, q)
    edges = np.diff(np.concatenate([[0], hit.astype(int), [0]]))
    lengths = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    starts = np.random.default_rng(8).random(count) < 0.05
    assert lengths.max() <= 2 * 40  # two bursts may merge, never more than that here
    share = 0.01 * 14.5 / 30
    long = (lengths > 25).sum()
    expected = share * len(lengths)
    assert abs(long - expected) < 5 * np.sqrt(expected)
    # The start draws are the same uniforms as without quantiles (the whole-array rule):
    # every burst starts at a drawn start.
    assert starts[np.flatnonzero(edges == 1)].all()
    # A geometric length of the same mean draws none of them.
    geometric = bursts(count, 0.05, 2.0, np.random.default_rng(8))
    edges = np.diff(np.concatenate([[0], geometric.astype(int), [0]]))
    assert ((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)) > 25).sum() == 0
    # All ones: every burst one slot long (lengths rounded, at least 1).
    ones = bursts(1000, 0.5, 1.0, np.random.default_rng(9), (1.0,) * 5)
    assert np.array_equal(ones, np.random.default_rng(9).random(1000) < 0.5)


def test_the_mean_of_a_quantile_length_model_by_hand():
    from omni_msgs_config.timing import mean_burst_length
    # (1, 1, 3, 3, 3): 1 below u = 0.5; then x = 1 + 5 (u - 0.5) rounds to 1 up to
    # u = 0.6, to 2 up to 0.8, to 3 after: 0.6 * 1 + 0.2 * 2 + 0.2 * 3 = 1.6.
    assert mean_burst_length((1.0, 1.0, 3.0, 3.0, 3.0), 99.0) == pytest.approx(1.6, abs=1e-4)
    assert mean_burst_length((0.0,) * 5, 2.5) == 2.5  # geometric: the mean itself


def test_burst_length_quantiles_are_checked():
    with pytest.raises(ConfigError, match='missed_burst_lengths: quantiles must not decrease'):
        TimingDefects(missed_burst_lengths=(1.0, 3.0, 2.0, 4.0, 5.0))
    with pytest.raises(ConfigError, match='dropout_burst_lengths: .*start at 1'):
        TimingDefects(dropout_burst_lengths=(0.0, 1.0, 2.0, 4.0, 5.0))
    # In a schedule: a drop-out of exactly 30 samples when every length is 30.
    plan = schedule(TimingDefects(odometry_dropouts=0.5, dropout_burst_lengths=(30.0,) * 5,
                                  seed=1), RATE, 200)
    edges = np.diff(np.concatenate([[0], plan.dropped.astype(int), [0]]))
    ends = np.flatnonzero(edges == -1)
    runs = (ends - np.flatnonzero(edges == 1))[ends < plan.dropped.size]  # not cut by the end
    assert runs.size and (runs % 30 == 0).all()  # merged bursts are whole multiples
