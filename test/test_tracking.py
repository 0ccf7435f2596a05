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

"""TrackingController: the offline simulator's step, safety rules and determinism.

Expected torques come from a second path: the step's order (law.compute -> wheels.torques ->
wheels.saturate, ``omni_relay_controller.control_step``) written out here with the generic
wheel mapping and the exact circle (26) sample, the law the offline simulate uses.
"""

import math

import pytest

from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference
from omni_msgs_config.trajectory import TrajectoryReference
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.tracking import (Command, NO_ODOMETRY, NO_REFERENCE, ODOMETRY_TIMEOUT,
                                            OdometrySample, TrackingController)
from omni_sim_plant.offline_simulator import relay_law_for

MS = 1_000_000
CONFIG = Config()
CIRCLE = make_reference(CONFIG.reference)
STATE = (0.3, -0.7, 0.3, 0.4, 0.0, 0.5)


def controller(**kwargs):
    ctl = TrackingController(CONFIG, odom_timeout_s=kwargs.pop('timeout', 0.01), **kwargs)
    return ctl


def grid():
    return TrajectoryReference.from_reference(CIRCLE, 0, 10 * MS, 301)


def test_engaged_torques_equal_the_simulator_step():
    ctl = controller()
    assert ctl.on_reference(grid())
    assert ctl.on_odometry(OdometrySample(20 * MS, STATE))
    command = ctl.command(20 * MS)
    law, wheels = relay_law_for(CONFIG), WheelMapping.from_config(CONFIG)
    out = law.compute(STATE, CIRCLE.sample(0.02), 0.0)  # 20 ms is a grid node: exact sample
    expected = wheels.saturate(wheels.torques(out.u))
    assert command.engaged and command.reason == 'engaged'
    assert command.torques == expected and command.stamp_ns == 20 * MS
    assert command.output.sliding == out.sliding


def test_zero_torques_without_reference_or_odometry():
    ctl = controller()
    assert ctl.command(0) == Command(0, (0.0, 0.0, 0.0), False, NO_REFERENCE)
    ctl.on_reference(grid())
    assert ctl.command(5).reason == NO_ODOMETRY
    assert ctl.zero_reasons == {NO_REFERENCE: 1, NO_ODOMETRY: 1}


def test_stale_odometry_gives_zero_until_fresh_data():
    ctl = controller(timeout=0.01)
    ctl.on_reference(grid())
    ctl.on_odometry(OdometrySample(10 * MS, STATE))
    assert ctl.command(20 * MS).engaged  # exactly the timeout: still fresh
    stale = ctl.command(20 * MS + 1)
    assert not stale.engaged and stale.reason == ODOMETRY_TIMEOUT
    assert stale.torques == (0.0, 0.0, 0.0)
    ctl.on_odometry(OdometrySample(30 * MS, STATE))
    assert ctl.command(30 * MS).engaged


@pytest.mark.parametrize('sample, cause', [
    (OdometrySample(1, (math.nan,) + STATE[1:]), 'not_finite'),
    (OdometrySample(1, STATE[:5] + (math.inf,)), 'not_finite'),
    (OdometrySample(1, STATE, defect='zero_quaternion'), 'zero_quaternion'),
    (OdometrySample(1, STATE, frame_id='map'), 'wrong_frame'),
    (OdometrySample(1, STATE, child_frame_id='base_footprint'), 'wrong_frame'),
    # Finite but no robot's (beyond 1e6 m, 1e3 m/s, 1e4 rad/s): x = 1e20 m drove the
    # relay law at full torque on every wheel.
    (OdometrySample(1, (1e20,) + STATE[1:]), 'implausible'),
    (OdometrySample(1, (0.0, -1.7976931348623157e308) + STATE[2:]), 'implausible'),
    (OdometrySample(1, STATE[:3] + (800.0, 600.1, 0.0)), 'implausible'),  # 1000.06 m/s
    (OdometrySample(1, STATE[:5] + (-1.0001e4,)), 'implausible'),
])
def test_bad_odometry_rejected_and_counted(sample, cause):
    ctl = controller()
    ctl.on_reference(grid())
    verdict = ctl.on_odometry(sample)
    assert not verdict and verdict.reason == cause
    assert ctl.rejected_odometry[cause] == 1
    assert ctl.odometry is None and ctl.command(1).reason == NO_ODOMETRY


def test_older_stamp_rejected_equal_stamp_is_a_duplicate():
    ctl = controller()
    ctl.on_reference(grid())
    ctl.on_odometry(OdometrySample(20 * MS, STATE))
    first = ctl.command(20 * MS)
    assert ctl.on_odometry(OdometrySample(10 * MS, STATE)).reason == 'older_stamp'
    duplicate = ctl.on_odometry(OdometrySample(20 * MS, STATE[:2] + (9.0,) + STATE[3:]))
    assert duplicate and duplicate.reason == 'duplicate' and ctl.duplicates == 1
    assert ctl.command(20 * MS).torques == first.torques  # the first sample is kept


def test_bad_reference_rejected_whole_previous_kept():
    ctl = controller()
    ctl.on_reference(grid())
    good = ctl.reference
    bad = TrajectoryReference(0, [0, 10, 20], [(0, 0, 0)] * 3, [(0, 0, 0)] * 2)
    verdict = ctl.on_reference(bad)
    assert not verdict and verdict.reason == 'unequal_sizes' and '3 points' in verdict.detail
    assert ctl.reference is good and ctl.rejected_reference == {'unequal_sizes': 1}


def test_zero_stamp_starts_on_receipt():
    ctl = controller()
    ctl.on_reference(TrajectoryReference.from_reference(CIRCLE, 0, 10 * MS, 11),
                     received_ns=7 * MS)
    assert ctl.reference.start_ns == 7 * MS


def test_same_inputs_give_bit_identical_torques():
    def run():
        ctl = controller()
        ctl.on_reference(grid())
        out = []
        for k in range(50):
            state = (0.01 * k, -0.5 + 0.003 * k, 0.02 * k, 0.4, 0.01, 0.5)
            ctl.on_odometry(OdometrySample(k * MS + 333, state))
            out.append(ctl.command(k * MS + 333).torques)
        return out
    assert run() == run()


def test_saturation_is_counted():
    config = CONFIG.replace(wheels={'torque_limit': 0.5})
    ctl = TrackingController(config, odom_timeout_s=0.01)
    ctl.on_reference(grid())
    ctl.on_odometry(OdometrySample(0, STATE))
    command = ctl.command(0)
    assert max(abs(t) for t in command.torques) == 0.5
    assert ctl.saturation_share == 1.0


# --- the node policy: trigger, stale episodes, duplicates, shutdown, freshness ---------

def engaged_controller(**kwargs):
    ctl = controller(**kwargs)
    ctl.on_reference(grid())
    return ctl


def test_odometry_trigger_answers_each_sample_and_each_duplicate_at_its_stamp():
    ctl = engaged_controller(trigger='odometry')
    verdict, first = ctl.on_sample(OdometrySample(20 * MS, STATE), received_ns=20 * MS)
    assert verdict.reason == 'accepted' and first.engaged and first.stamp_ns == 20 * MS
    # The lockstep plant's re-send: the held (first) sample is answered again, same bits.
    verdict, again = ctl.on_sample(OdometrySample(20 * MS, (9.0,) * 6), received_ns=21 * MS)
    assert verdict.reason == 'duplicate' and again.torques == first.torques
    assert ctl.on_tick(25 * MS) is None  # fresh: the watchdog timer has nothing to say


def test_timer_trigger_waits_for_the_tick():
    ctl = engaged_controller(trigger='timer')
    verdict, command = ctl.on_sample(OdometrySample(20 * MS, STATE), received_ns=20 * MS)
    assert verdict.accepted and command is None
    tick = ctl.on_tick(22 * MS)
    assert tick.engaged and tick.stamp_ns == 20 * MS
    assert ctl.on_tick(23 * MS).engaged  # every tick answers


def test_stale_episode_gives_one_zero_and_a_new_sample_ends_it():
    ctl = engaged_controller(trigger='odometry', timeout=0.01)
    ctl.on_sample(OdometrySample(10 * MS, STATE), received_ns=10 * MS)
    assert ctl.on_tick(20 * MS) is None  # exactly the timeout: not older than it
    zero = ctl.on_tick(20 * MS + 1)
    assert not zero.engaged and zero.reason == ODOMETRY_TIMEOUT
    assert zero.torques == (0.0, 0.0, 0.0) and zero.stamp_ns == 10 * MS
    assert ctl.on_tick(30 * MS) is None and ctl.on_tick(40 * MS) is None  # once per episode
    _, command = ctl.on_sample(OdometrySample(41 * MS, STATE), received_ns=41 * MS)
    assert command.engaged
    assert ctl.on_tick(52 * MS).reason == ODOMETRY_TIMEOUT  # a second episode, a second zero


def test_one_future_stamped_sample_cannot_disable_the_timeout():
    # The attack: one sample stamped now + 1000 s, then valid samples, then silence.
    ctl = engaged_controller(trigger='timer', timeout=0.01, max_clock_skew_s=0.05)
    now = 100 * 10 ** 9
    verdict, _ = ctl.on_sample(OdometrySample(now + 1000 * 10 ** 9, STATE), received_ns=now)
    assert not verdict.accepted and verdict.reason == 'future_stamp'
    for k in range(1, 6):  # valid samples are still accepted and tracked
        t = now + k * MS
        assert ctl.on_sample(OdometrySample(t, STATE), received_ns=t)[0].reason == 'accepted'
        assert ctl.on_tick(t).engaged
    silence = now + 5 * MS + 10 * MS + 1  # one ns past odom_timeout after the last sample
    assert ctl.on_tick(silence).reason == ODOMETRY_TIMEOUT
    assert ctl.rejected_odometry == {'future_stamp': 1}


def test_stamp_within_the_skew_is_accepted_but_receipt_age_still_times_out():
    ctl = engaged_controller(trigger='timer', timeout=0.01, max_clock_skew_s=0.05)
    # 40 ms ahead of the clock: inside the skew, accepted.
    assert ctl.on_sample(OdometrySample(140 * MS, STATE), received_ns=100 * MS)[0].accepted
    # By stamp it would look fresh until 150 ms; by receipt it is stale after 110 ms.
    assert ctl.on_tick(110 * MS).engaged
    assert ctl.on_tick(110 * MS + 1).reason == ODOMETRY_TIMEOUT
    assert ctl.odometry_age_ns(120 * MS) == 20 * MS


def test_skew_limit_is_inclusive():
    ctl = engaged_controller(max_clock_skew_s=0.05)
    assert ctl.on_sample(OdometrySample(150 * MS, STATE), received_ns=100 * MS)[0].accepted
    assert ctl.on_sample(OdometrySample(250 * MS + 1, STATE),
                         received_ns=200 * MS)[0].reason == 'future_stamp'


def test_shutdown_gives_one_zero_then_nothing_until_restart():
    ctl = engaged_controller(trigger='timer')
    ctl.on_sample(OdometrySample(20 * MS, STATE), received_ns=20 * MS)
    zero = ctl.shutdown(21 * MS)
    assert zero == Command(20 * MS, (0.0, 0.0, 0.0), False, 'shutdown')
    assert ctl.shutdown(22 * MS) is None and ctl.on_tick(22 * MS) is None
    assert ctl.on_sample(OdometrySample(23 * MS, STATE), received_ns=23 * MS)[1] is None
    ctl.restart()
    assert ctl.on_tick(24 * MS).engaged


class RaisingLaw:
    name = 'raising'

    def __init__(self, error):
        self.error = error

    def compute(self, state, reference, period_s, ops=None):
        raise self.error


def test_a_law_that_raises_gives_zero_torques_and_is_counted():
    ctl = TrackingController(CONFIG, RaisingLaw(ValueError('math domain error')),
                             odom_timeout_s=0.01)
    ctl.on_reference(grid())
    _, command = ctl.on_sample(OdometrySample(20 * MS, STATE), received_ns=20 * MS)
    assert not command.engaged and command.reason == 'internal_error'
    assert command.torques == (0.0, 0.0, 0.0) and 'math domain error' in command.detail
    assert ctl.internal_errors == {'ValueError': 1}


def test_a_non_finite_law_output_gives_zero_torques():
    class NanLaw:
        name = 'nan'

        def compute(self, state, reference, period_s, ops=None):
            out = relay_law_for(CONFIG).compute(state, reference, period_s)
            return out._replace(u=(math.nan, 0.0, 0.0))

    ctl = TrackingController(CONFIG, NanLaw(), odom_timeout_s=0.01)
    ctl.on_reference(grid())
    _, command = ctl.on_sample(OdometrySample(20 * MS, STATE), received_ns=20 * MS)
    assert command.reason == 'internal_error' and command.torques == (0.0, 0.0, 0.0)


def test_carry_inputs_keeps_inputs_and_counters():
    ctl = engaged_controller()
    ctl.on_sample(OdometrySample(20 * MS, STATE), received_ns=20 * MS)
    ctl.on_odometry(OdometrySample(10 * MS, STATE))  # older: rejected
    new = controller()
    new.carry_inputs_from(ctl)
    assert new.odometry == ctl.odometry and new.reference is ctl.reference
    assert new.rejected_odometry == {'older_stamp': 1} and new.commands == 1


def test_horizon_exhausted_after_the_last_point():
    ctl = engaged_controller()
    end = grid().end_ns
    assert not ctl.horizon_exhausted(end) and ctl.horizon_exhausted(end + 1)
    assert ctl.status(end + 1)['reference_horizon_exhausted'] == 'True'


@pytest.mark.parametrize('seconds', [0.0, -1.0, math.nan, math.inf])
def test_timeout_must_be_finite_and_positive(seconds):
    with pytest.raises(ValueError, match='odom_timeout_s'):
        controller(timeout=seconds)


def test_odometry_trigger_judges_freshness_by_stamp_only():
    # Under simulated time the receipt clock depends on message order: not used.
    ctl = engaged_controller(trigger='odometry', timeout=0.01, max_clock_skew_s=0.05)
    ctl.on_sample(OdometrySample(140 * MS, STATE), received_ns=100 * MS)
    assert ctl.odometry_age_ns(120 * MS) == -20 * MS
    assert ctl.on_tick(150 * MS) is None and ctl.on_tick(150 * MS + 1).reason == \
        ODOMETRY_TIMEOUT


def test_a_clock_behind_the_sample_gives_zero_torques_in_timer_trigger():
    # Issue 15, item 3: the clock went back (sim time switched on, /clock restarted):
    # the age is negative, so it no longer bounds how old the sample is.
    from omni_relay_controller.tracking import CLOCK_BEHIND
    ctl = engaged_controller(trigger='timer', timeout=0.01, max_clock_skew_s=0.05)
    now = 1_800 * 10 ** 9
    ctl.on_sample(OdometrySample(now, STATE), received_ns=now)
    assert ctl.on_tick(now + 1 * MS).engaged
    assert ctl.on_tick(now - 50 * MS).engaged  # exactly the skew behind: still inside
    behind = ctl.on_tick(now - 50 * MS - 1)
    assert not behind.engaged and behind.reason == CLOCK_BEHIND
    assert behind.torques == (0.0, 0.0, 0.0)
    assert ctl.on_tick(0).reason == CLOCK_BEHIND  # the attack: age -1.8e9 s
    assert ctl.zero_reasons[CLOCK_BEHIND] == 2
    assert ctl.status(0)['zero_torque.clock_behind'] == '2'
    # A sample fresh for the new clock ends it.
    ctl.on_sample(OdometrySample(now + 2 * MS, STATE), received_ns=now + 2 * MS)
    assert ctl.on_tick(now + 3 * MS).engaged


def test_a_clock_behind_the_sample_is_one_zero_in_odometry_trigger():
    from omni_relay_controller.tracking import CLOCK_BEHIND
    ctl = engaged_controller(trigger='odometry', timeout=0.01, max_clock_skew_s=0.05)
    ctl.on_sample(OdometrySample(500 * MS, STATE), received_ns=500 * MS)
    assert ctl.on_tick(455 * MS) is None  # 45 ms behind: inside the skew
    zero = ctl.on_tick(400 * MS)
    assert zero.reason == CLOCK_BEHIND and not zero.engaged
    assert ctl.on_tick(300 * MS) is None  # once per episode, as a stale one
    assert ctl.zero_reasons[CLOCK_BEHIND] == 1


@pytest.mark.parametrize('trigger', ['odometry', 'timer'])
def test_after_the_clock_went_back_the_new_clocks_samples_drive_the_law_again(trigger):
    # A simulation restarted: /clock and the odometry stamps start again from 0 while the
    # held sample is at 100 s. The zero (clock_behind) was documented to last "until a
    # sample fresh for that clock", but every such sample was rejected as older_stamp,
    # so the controller never drove again.
    ctl = engaged_controller(trigger=trigger, timeout=0.5, max_clock_skew_s=0.05)
    old = 100 * 10 ** 9
    _, command = ctl.on_sample(OdometrySample(old, STATE), received_ns=old)
    assert (command or ctl.on_tick(old)).engaged  # the law has run on the old clock
    resets = ctl.law_resets['gap']
    verdict, command = ctl.on_sample(OdometrySample(1 * MS, STATE), received_ns=1 * MS)
    assert verdict.accepted and verdict.reason == 'accepted'
    assert ctl.odometry.stamp_ns == 1 * MS and ctl.rejected_odometry['older_stamp'] == 0
    if command is None:  # timer trigger: the tick answers
        command = ctl.on_tick(2 * MS)
    assert command.engaged and command.stamp_ns == 1 * MS
    assert ctl.law_resets['gap'] == resets + 1  # the law starts afresh on the new clock
    # The clock normal again: an older stamp is an older stamp.
    verdict, _ = ctl.on_sample(OdometrySample(1 * MS - 1, STATE), received_ns=3 * MS)
    assert not verdict.accepted and verdict.reason == 'older_stamp'


def test_an_old_sample_replayed_on_a_running_clock_is_still_rejected():
    # The exception above needs the held sample ahead of the clock by more than the skew:
    # with the held one at the clock (or up to the skew ahead), older is rejected.
    ctl = engaged_controller(trigger='timer', timeout=0.5, max_clock_skew_s=0.05)
    ctl.on_sample(OdometrySample(1_000 * MS, STATE), received_ns=950 * MS)  # 50 ms ahead
    verdict, _ = ctl.on_sample(OdometrySample(900 * MS, STATE), received_ns=950 * MS)
    assert not verdict.accepted and verdict.reason == 'older_stamp'
    assert ctl.odometry.stamp_ns == 1_000 * MS


def test_odometry_at_the_plausibility_limits_drives_the_law():
    # The limits are inclusive: |(x, y)| = 1e6 m (600000, 800000), speed 1e3 m/s
    # (600, 800), yaw rate 1e4 rad/s; a robot there is still tracked.
    ctl = controller()
    ctl.on_reference(grid())
    state = (6e5, 8e5, 0.3, 600.0, -800.0, -1e4)
    assert ctl.on_odometry(OdometrySample(20 * MS, state))
    assert ctl.command(20 * MS).engaged
