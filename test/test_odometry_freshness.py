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

"""The stale-odometry policy (issue 17, item 1) on synthetic sample streams.

odometry_freshness alone (regimes, the law's period, the grace in periods), then the
rules as TrackingController applies them: held / late / gone per tick, the law's period
from the stamps on a stream with jitter, a superseded sample and duplicates, the law's
state through short gaps and its reset on a real disengage, and the safety rule: with
odometry gone the command is zero within the grace and stays zero. Every expected value
is worked out by hand in the comments; no wall clock.
"""

import pytest

from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference
from omni_msgs_config.trajectory import TrajectoryReference
from omni_relay_controller.laws.interface import ControlOutput
from omni_relay_controller.odometry_freshness import (DEFAULT_GRACE_PERIODS, GONE, grace_ns_of,
                                                      HELD, LATE, NONE, ODOMETRY_LATE,
                                                      OdometryFreshness)
from omni_relay_controller.tracking import (continues, OdometrySample, TrackingController,
                                            TRIGGER_ODOMETRY, TRIGGER_TIMER)

MS = 1_000_000
CONFIG = Config()
CIRCLE = make_reference(CONFIG.reference)
STATE = (0.3, -0.7, 0.3, 0.4, 0.0, 0.5)
ZERO = (0.0, 0.0, 0.0)


class RecordingLaw:
    """A stateful law that records its periods and resets; u = (1, 0, 0) always."""

    name = 'recording'
    stateful = True

    def __init__(self):
        self.periods, self.resets = [], 0

    def reset(self):
        self.resets += 1

    def compute(self, state, reference, period_s, ops=None):
        self.periods.append(period_s)
        return ControlOutput((1.0, 0.0, 0.0), ZERO, ZERO, ZERO)


def grid(start_ns=0, count=3001):
    return TrajectoryReference.from_reference(CIRCLE, start_ns, 10 * MS, count)


def core(trigger=TRIGGER_TIMER, grace_s=0.02, timeout_s=0.1, law=None):
    ctl = TrackingController(CONFIG, law or RecordingLaw(), odom_timeout_s=timeout_s,
                             odom_grace_s=grace_s, trigger=trigger)
    assert ctl.on_reference(grid())
    return ctl


def sample(ms, state=STATE):
    return OdometrySample(int(round(ms * MS)), state)


# --- odometry_freshness alone ---------------------------------------------------------

def test_regimes_are_inclusive_at_the_grace_and_at_the_timeout():
    policy = OdometryFreshness(20 * MS, 100 * MS)
    assert [policy.regime(a) for a in (None, -5 * MS, 0, 20 * MS, 20 * MS + 1, 100 * MS,
                                       100 * MS + 1)] == [NONE, HELD, HELD, HELD, LATE,
                                                          LATE, GONE]
    assert policy.zero_reason(20 * MS) is None
    assert policy.zero_reason(20 * MS + 1) == ODOMETRY_LATE
    assert policy.zero_reason(100 * MS + 1) == 'odometry_timeout'


def test_no_grace_is_the_timeout_and_a_longer_grace_is_capped():
    # The policy before the grace existed: zero only past odom_timeout, no late regime.
    assert OdometryFreshness.from_seconds(0.01) == OdometryFreshness(10 * MS, 10 * MS)
    assert not OdometryFreshness.from_seconds(0.01).has_late_regime
    assert OdometryFreshness.from_seconds(0.01, 0.05) == OdometryFreshness(10 * MS, 10 * MS)
    assert OdometryFreshness.from_seconds(0.5, 0.02).has_late_regime
    with pytest.raises(ValueError, match='grace'):
        OdometryFreshness(30 * MS, 20 * MS)
    with pytest.raises(ValueError, match='odom_grace_s'):
        OdometryFreshness.from_seconds(0.5, 0.0)


def test_law_period_is_the_stamp_difference_bounded_to_zero_and_the_grace():
    policy = OdometryFreshness(20 * MS, 100 * MS)
    assert policy.law_period_s(None, 5 * MS) == 0.0      # first sample after a reset
    assert policy.law_period_s(5 * MS, 5 * MS) == 0.0    # the same sample again
    assert policy.law_period_s(5 * MS, 7_300_000) == 0.0023
    assert policy.law_period_s(0, 30 * MS) == 0.02       # bounded above by the grace
    assert policy.law_period_s(9 * MS, 5 * MS) == 0.0    # bounded below by 0
    # 1 ms of stamps is the double of 1 / 1000 Hz: lockstep equals the offline step.
    assert policy.law_period_s(0, MS) == 1.0 / 1000.0
    assert policy.breaks_law_state(0, 20 * MS) is False
    assert policy.breaks_law_state(0, 20 * MS + 1) is True


def test_grace_in_control_periods():
    assert grace_ns_of(10, 500.0) == 20 * MS
    assert grace_ns_of(25, 1000.0) == 25 * MS
    assert grace_ns_of(3, 3.0) == 3 * 333_333_333       # ns per period rounded once
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match='odom_grace_periods'):
            grace_ns_of(bad, 500.0)


# --- the core: held, late, gone ---------------------------------------------------------

def test_timer_ticks_hold_the_newest_sample_within_the_grace_then_stop_then_gone():
    ctl = core(grace_s=0.02, timeout_s=0.1)
    ctl.on_sample(sample(100), received_ns=100 * MS)
    first = ctl.on_tick(100 * MS)
    assert first.engaged and ctl.held == 0
    held = [ctl.on_tick(t * MS) for t in (102, 104, 120)]   # ages 2, 4, 20 ms <= grace
    assert all(c.engaged and c.torques == first.torques for c in held)
    assert ctl.held == 3
    late = [ctl.on_tick(t) for t in (120 * MS + 1, 150 * MS, 200 * MS)]   # 20 ms < age <= 100
    assert all(not c.engaged and c.reason == ODOMETRY_LATE and c.torques == ZERO
               for c in late)
    gone = ctl.on_tick(200 * MS + 1)
    assert gone.reason == 'odometry_timeout' and gone.torques == ZERO
    status = ctl.status(200 * MS + 1)
    assert (status['held_commands'], status['late_zeros'], status['gone_zeros'],
            status['odometry_regime']) == ('3', '3', '1', GONE)
    assert ctl.regime(110 * MS) == HELD and ctl.regime(130 * MS) == LATE


def test_timer_trigger_also_ages_by_receipt():
    # Stamped 30 ms ahead of the clock (inside the skew): by stamp it would be held
    # until 150 ms, by receipt (100 ms) it is late after 120 ms.
    ctl = core(grace_s=0.02, timeout_s=0.1)
    assert ctl.on_sample(sample(130), received_ns=100 * MS)[0].accepted
    assert ctl.on_tick(120 * MS).engaged
    assert ctl.on_tick(120 * MS + 1).reason == ODOMETRY_LATE


def test_odometry_trigger_answers_a_stale_episode_once_per_cause():
    ctl = core(trigger=TRIGGER_ODOMETRY, grace_s=0.02, timeout_s=0.1)
    assert ctl.on_sample(sample(10), received_ns=10 * MS)[1].engaged
    assert ctl.on_tick(30 * MS) is None                       # age 20 ms: held, quiet
    assert ctl.on_tick(30 * MS + 1).reason == ODOMETRY_LATE   # one zero: late
    assert ctl.on_tick(60 * MS) is None and ctl.on_tick(110 * MS) is None
    assert ctl.on_tick(110 * MS + 1).reason == 'odometry_timeout'   # one zero: gone
    assert ctl.on_tick(500 * MS) is None
    assert ctl.on_sample(sample(501), received_ns=501 * MS)[1].engaged   # ends it
    assert ctl.on_tick(521 * MS + 1).reason == ODOMETRY_LATE  # a new episode


# --- the law's period and state ---------------------------------------------------------

def test_the_law_integrates_over_the_stamps_on_a_jittery_stream():
    # Timer trigger at 500 Hz, samples with jitter; 8 ms is superseded by 10 ms before
    # the tick; a tick with no new sample holds (period 0); a 15 ms gap is inside the
    # grace. Periods by hand: 0 (first), 2, 2.3, 1.8, 10 - 6.1 = 3.9, 0 (held), 15 ms.
    law = RecordingLaw()
    ctl = core(grace_s=0.02, law=law)
    for stamp, tick in ((0, 0.5), (2, 2.5), (4.3, 4.5), (6.1, 6.5)):
        ctl.on_sample(sample(stamp), received_ns=int(stamp * MS))
        assert ctl.on_tick(int(tick * MS)).engaged
    ctl.on_sample(sample(8), received_ns=8 * MS)
    ctl.on_sample(sample(10), received_ns=10 * MS)   # supersedes 8 ms before the tick
    assert ctl.on_tick(10 * MS + MS // 2).engaged
    assert ctl.on_tick(12 * MS).engaged              # no new sample: held
    ctl.on_sample(sample(25), received_ns=25 * MS)
    assert ctl.on_tick(25 * MS).engaged
    assert law.periods == [0.0, 0.002, 0.0023, 0.0018, 0.0039, 0.0, 0.015]
    assert law.resets == 1 and ctl.law_resets == {'engage': 1} and ctl.held == 1


def test_a_duplicate_is_answered_with_period_zero_in_lockstep():
    law = RecordingLaw()
    ctl = core(trigger=TRIGGER_ODOMETRY, law=law)
    _, first = ctl.on_sample(sample(1), received_ns=MS)
    _, second = ctl.on_sample(sample(2), received_ns=2 * MS)
    verdict, again = ctl.on_sample(sample(2, (9.0,) * 6), received_ns=3 * MS)
    assert verdict.reason == 'duplicate' and again.torques == second.torques
    assert law.periods == [0.0, 0.001, 0.0] and ctl.held == 1


def test_the_law_keeps_its_state_through_a_gap_up_to_the_grace_and_resets_past_it():
    # Lockstep without a watchdog tick in between: the gap is seen in the stamps alone.
    law = RecordingLaw()
    ctl = core(trigger=TRIGGER_ODOMETRY, grace_s=0.02, law=law)
    for stamp_ms in (0, 1, 2, 22):              # 22 - 2 = 20 ms: exactly the grace
        assert ctl.on_sample(sample(stamp_ms))[1].engaged
    assert law.resets == 1 and law.periods == [0.0, 0.001, 0.001, 0.02]
    ctl.on_sample(OdometrySample(42 * MS + 1, STATE))   # 20 ms + 1 ns: past the grace
    ctl.on_sample(sample(43))
    assert law.resets == 2 and ctl.law_resets == {'engage': 1, 'gap': 1}
    assert law.periods[4:] == [0.0, 0.000999999]


def test_a_late_episode_resets_the_law_but_held_ticks_do_not():
    law = RecordingLaw()
    ctl = core(grace_s=0.02, timeout_s=0.1, law=law)
    ctl.on_sample(sample(0), received_ns=0)
    for t in range(0, 21, 2):                   # 11 ticks, ages 0 .. 20 ms: held
        assert ctl.on_tick(t * MS).engaged
    assert law.resets == 1
    assert ctl.on_tick(22 * MS).reason == ODOMETRY_LATE
    ctl.on_sample(sample(23), received_ns=23 * MS)
    assert ctl.on_tick(23 * MS).engaged
    assert law.resets == 2 and ctl.law_resets == {'engage': 2}
    assert law.periods[-1] == 0.0               # starts afresh: nothing integrated


def test_a_new_reference_resets_the_law_a_continuing_chunk_does_not():
    law = RecordingLaw()
    ctl = core(trigger=TRIGGER_ODOMETRY, law=law)
    ctl.on_sample(sample(0))
    # The reference node's next chunk: the same grid from 1 s on, inside the held one.
    chunk = grid(start_ns=1000 * MS, count=201)
    assert continues(ctl.reference, chunk)
    assert ctl.on_reference(chunk)
    ctl.on_sample(sample(1))
    assert law.resets == 1 and law.periods == [0.0, 0.001]
    # Another plan: a circle of 1 m radius starting at 1 s.
    other = make_reference(CONFIG.replace(reference={'radius': 1.0}).reference)
    plan = TrajectoryReference.from_reference(other, 1000 * MS, 10 * MS, 201)
    assert not continues(ctl.reference, plan)
    ctl.on_reference(plan)
    ctl.on_sample(sample(2))
    assert law.resets == 2 and ctl.law_resets == {'engage': 1, 'reference': 1}
    # A chunk starting after the held one's end does not continue it either.
    assert not continues(chunk, grid(start_ns=chunk.end_ns + 10 * MS, count=3))


def test_reactivation_resets_the_law():
    law = RecordingLaw()
    ctl = core(trigger=TRIGGER_ODOMETRY, law=law)
    ctl.on_sample(sample(0))
    ctl.shutdown(MS)
    ctl.restart()
    ctl.on_sample(sample(2))
    assert law.resets == 2 and ctl.law_resets == {'engage': 1, 'restart': 1}


# --- safety -------------------------------------------------------------------------------

@pytest.mark.parametrize('rate', [500.0, 1000.0])
def test_odometry_gone_zero_within_the_grace_and_zero_after(rate):
    # The default grace at the rate. Odometry stops after the sample at t0; ticks every
    # period with +-40 % jitter. The first zero comes at the first tick past the grace
    # (so within grace + one period of the last stamp) and every later tick is zero.
    grace_ns = grace_ns_of(DEFAULT_GRACE_PERIODS, rate)
    period_ns = int(round(1e9 / rate))
    ctl = core(grace_s=grace_ns / 1e9, timeout_s=0.5)
    t0 = 1000 * MS
    for k in range(50):                         # tracking before the silence
        stamp = t0 - (49 - k) * period_ns
        ctl.on_sample(OdometrySample(stamp, STATE), received_ns=stamp)
        assert ctl.on_tick(stamp + period_ns // 4).engaged
    jitter = (0.4, -0.4, 0.1, -0.2, 0.3)
    count = int(0.6 * rate)                     # 0.6 s of ticks: past odom_timeout 0.5 s
    ticks = [t0 + k * period_ns + int(jitter[k % 5] * period_ns) for k in range(1, count)]
    commands = [(t, ctl.on_tick(t)) for t in ticks]
    first_zero = next(t for t, c in commands if not c.engaged)
    assert first_zero - t0 > grace_ns and first_zero - t0 <= grace_ns + 2 * period_ns
    assert all(c.engaged == (t - t0 <= grace_ns) for t, c in commands)
    assert all(c.torques == ZERO for t, c in commands if t >= first_zero)
    assert commands[-1][1].reason == 'odometry_timeout'


def test_super_twisting_keeps_w_through_a_gap_up_to_the_grace_and_resets_past_it():
    # w_k = w_{k-1} - k2 sign(z_{k-1}) period (laws/super_twisting.py). The state is far
    # from the circle, so sign z is the same at every sample here (checked): after samples
    # at 0, 1, 2, 22 ms (periods 0, 1, 1, 20 ms; 20 ms = the grace, kept) w = -k2 s 22 ms.
    from omni_relay_controller.laws.super_twisting import SuperTwistingLaw
    k2 = (10.0, 10.0, 4.0)
    law = SuperTwistingLaw(CONFIG.gains, (2.0, 0.5), (10.0, 4.0))
    ctl = core(trigger=TRIGGER_ODOMETRY, grace_s=0.02, law=law)
    signs = set()
    for stamp_ms in (0, 1, 2, 22):
        command = ctl.on_sample(sample(stamp_ms))[1]
        signs.add(tuple((z > 0) - (z < 0) for z in command.output.sliding))
    (s,) = signs
    assert law.w == pytest.approx([-k * si * 0.022 for k, si in zip(k2, s)], abs=1e-15)
    # 20 ms + 1 ns later: past the grace, w starts from 0 and the first step adds nothing.
    first = ctl.on_sample(OdometrySample(42 * MS + 1, STATE))[1]
    assert law.w == (0.0, 0.0, 0.0) and ctl.law_resets['gap'] == 1
    (s,) = {tuple((z > 0) - (z < 0) for z in first.output.sliding)}
    ctl.on_sample(sample(43))
    assert law.w == pytest.approx([-k * si * 0.000999999 for k, si in zip(k2, s)], abs=1e-15)
