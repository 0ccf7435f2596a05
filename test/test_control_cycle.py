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

"""ControlCycle: what the controller's callbacks do, on a scripted tracking core, no ROS.

The tracking core is a fake that records every call and answers what each test scripts,
so each expectation here follows from the cycle's rules (module docstring of
control_cycle) and the script alone: which calls, in which order, with which times; what
is published (only while active); what each tick accounts; what is logged once.
test_controller_node runs the same cycle in the real node through DDS.
"""

import math

from omni_msgs_config import contract
from omni_msgs_config.ros import cdr
from omni_msgs_config.samples import Command, INTERNAL_ERROR, Verdict
from omni_relay_controller.control_cycle import ControlCycle
from omni_relay_controller.controller_settings import ControllerSettings

SUFFIX = ' (logged once per cause; counted in /diagnostics)'
ACCEPTED = Verdict(True, 'accepted')
ENCODER = cdr.OdometryEncoder(contract.ODOM_FRAME, contract.BASE_FRAME)
STATE = (1.0, 0.5, 0.25, 0.0, 0.0, 0.0)


def odometry(stamp_ns):
    """Raw CDR bytes of nav_msgs/Odometry stamped ``stamp_ns``."""
    return bytes(ENCODER.encode(stamp_ns, STATE))


def engaged(stamp_ns):
    return Command(stamp_ns, (1.0, -2.0, 0.5), True, 'engaged')


class Tracker:
    """A scripted tracking core: records calls, returns the replies set on it."""

    def __init__(self):
        self.calls = []
        self.sample_reply = (ACCEPTED, None)
        self.tick_reply = None
        self.reference_replies = []
        self.horizon = False
        self.tick_error = None
        self.freshness = type('Freshness', (), {'has_late_regime': True})()

    def on_sample(self, sample, received_ns):
        self.calls.append(('sample', sample.stamp_ns, received_ns))
        return self.sample_reply

    def on_tick(self, now_ns):
        self.calls.append(('tick', now_ns))
        if self.tick_error is not None:
            raise self.tick_error
        return self.tick_reply

    def on_reference(self, trajectory, received_ns):
        self.calls.append(('reference', trajectory, received_ns))
        return self.reference_replies.pop(0)

    def horizon_exhausted(self, now_ns):
        return self.horizon

    def zero_command(self, now_ns, reason, detail=''):
        return Command(now_ns, (0.0, 0.0, 0.0), False, reason, detail=detail)

    def carry_inputs_from(self, other):
        self.calls.append(('carry', other))

    def set_odom_timeout(self, timeout_s, grace_s):
        self.calls.append(('odom_timeout', timeout_s, grace_s))

    def set_max_clock_skew(self, skew_s):
        self.calls.append(('max_clock_skew', skew_s))


class Stats:
    def __init__(self):
        self.calls = []

    def tick(self, now_ns, duration_ns, commanded):
        assert duration_ns >= 0
        self.calls.append(('tick', now_ns, commanded))

    def command_age(self, age_ns):
        self.calls.append(('age', age_ns))


class Logger:
    def __init__(self):
        self.warnings, self.errors = [], []

    def warning(self, text):
        self.warnings.append(text)

    def error(self, text):
        self.errors.append(text)


class Intake:
    """The reference worker's results, scripted (take) and the submissions (submit)."""

    def __init__(self, results=()):
        self.results, self.submitted = list(results), []

    def take(self):
        results, self.results = self.results, []
        return results

    def submit(self, data, received_ns):
        self.submitted.append((data, received_ns))


class Rig:
    """A configured cycle: clock (settable), fake core, statistics, logger, sender."""

    def __init__(self, trigger, active=True):
        self.now = 0
        self.logger, self.sent, self.adopted = Logger(), [], []
        self.cycle = ControlCycle(trigger, lambda: self.now, self.logger,
                                  lambda: self.adopted.append(self.now))
        self.tracker = self.cycle.tracker = Tracker()
        self.stats = self.cycle.tick_statistics = Stats()
        self.cycle.send = self.sent.append
        self.cycle.active = active


def test_timer_trigger_keeps_the_newest_sample_for_the_tick():
    rig = Rig('timer')
    cycle, tracker = rig.cycle, rig.tracker
    for stamp, now in ((5_000_000, 10_000_000), (6_000_000, 11_000_000)):
        rig.now = now
        cycle.keep_newest_odometry(odometry(stamp))
    # Two taken, the first replaced before a tick; the tick will judge the second.
    assert (cycle.odometry_received, cycle.superseded_odometry) == (2, 1)
    assert cycle.pending_odometry_stamp_ns == 6_000_000
    assert tracker.calls == []  # nothing decoded or judged on receipt
    tracker.sample_reply = (ACCEPTED, engaged(6_000_000))
    rig.now = 12_000_000
    cycle.on_timer()
    # The sample at its receipt time, then the tick at the tick's time.
    assert tracker.calls == [('sample', 6_000_000, 11_000_000), ('tick', 12_000_000)]
    assert rig.sent == [engaged(6_000_000)] and cycle.last_command == engaged(6_000_000)
    # Age at the command: receipt 11 ms - stamp 6 ms; the tick sent no command itself.
    assert rig.stats.calls == [('age', 5_000_000), ('tick', 12_000_000, False)]
    assert cycle.pending_odometry_stamp_ns is None


def test_the_ticks_own_command_is_published_and_aged_at_the_tick():
    rig = Rig('timer')
    rig.tracker.tick_reply = engaged(3_000_000)
    rig.now = 4_000_000
    rig.cycle.on_timer()
    assert rig.tracker.calls == [('tick', 4_000_000)]
    assert rig.sent == [engaged(3_000_000)]
    assert rig.stats.calls == [('age', 1_000_000), ('tick', 4_000_000, True)]


def test_a_sample_before_configure_is_not_taken():
    rig = Rig('timer')
    rig.cycle.tracker = None
    rig.cycle.keep_newest_odometry(odometry(1))
    rig.cycle.on_odometry(odometry(1))
    assert rig.cycle.odometry_received == 0 and rig.cycle.pending_odometry_stamp_ns is None


def test_odometry_trigger_answers_each_sample_at_once_only_while_active():
    rig = Rig('odometry', active=False)
    rig.tracker.sample_reply = (ACCEPTED, engaged(7_000_000))
    rig.now = 7_500_000
    rig.cycle.on_odometry(odometry(7_000_000))
    # Judged at its receipt (the clock now); inactive: nothing published, not commanded.
    assert rig.tracker.calls == [('sample', 7_000_000, 7_500_000)]
    assert rig.sent == [] and rig.stats.calls == [('tick', 7_500_000, False)]
    rig.cycle.active = True
    rig.cycle.on_odometry(odometry(7_000_000))
    assert rig.sent == [engaged(7_000_000)]
    assert rig.stats.calls[1:] == [('age', 500_000), ('tick', 7_500_000, True)]


def test_odometry_trigger_adopts_references_before_judging_the_sample():
    rig = Rig('odometry')
    rig.cycle.intake = Intake([('circle', 2)])
    rig.tracker.reference_replies = [ACCEPTED]
    rig.now = 3
    rig.cycle.on_odometry(odometry(1))
    assert rig.tracker.calls == [('reference', 'circle', 2), ('sample', 1, 3)]


def test_odometry_trigger_watchdog_tick_is_not_a_control_period():
    rig = Rig('odometry')
    rig.tracker.tick_reply = Command(9, (0.0,) * 3, False, 'odometry_late')
    rig.now = 9
    rig.cycle.on_timer()
    assert rig.sent == [rig.tracker.tick_reply]
    assert rig.stats.calls == [('age', 0)]  # no tick accounted: the plant paces the loop


def test_a_rejected_sample_is_logged_once_per_cause():
    rig = Rig('odometry')
    rig.tracker.sample_reply = (Verdict(False, 'future_stamp', '0.2 s ahead'), None)
    for _ in range(3):
        rig.cycle.on_odometry(odometry(1_000))
    rig.tracker.sample_reply = (Verdict(False, 'wrong_frame', 'map'), None)
    rig.cycle.on_odometry(odometry(1_000))
    assert rig.logger.warnings == ['rejected odometry: future_stamp: 0.2 s ahead' + SUFFIX,
                                   'rejected odometry: wrong_frame: map' + SUFFIX]
    assert rig.sent == []


def test_a_zero_is_logged_once_per_reason_and_published_every_time():
    rig = Rig('timer')
    zero = Command(5, (0.0,) * 3, False, 'no_reference', detail='none yet')
    rig.tracker.tick_reply = zero
    rig.cycle.on_timer()
    rig.cycle.on_timer()
    assert rig.sent == [zero, zero]
    assert rig.logger.warnings == ['zero torques: no_reference (none yet)' + SUFFIX]


def test_an_exception_in_a_tick_publishes_a_zero_while_active():
    rig = Rig('timer')
    rig.tracker.tick_error = RuntimeError('boom')
    rig.now = 42
    assert rig.cycle.on_timer() is None
    zero = Command(42, (0.0, 0.0, 0.0), False, INTERNAL_ERROR, detail='RuntimeError: boom')
    assert rig.cycle.internal_errors == 1 and rig.sent == [zero]
    assert rig.logger.warnings == [
        'internal error in on_timer: RuntimeError: boom; zero torques' + SUFFIX,
        'zero torques: internal_error (RuntimeError: boom)' + SUFFIX]
    rig.cycle.active = False  # inactive: counted, nothing published
    rig.cycle.on_timer()
    assert rig.cycle.internal_errors == 2 and rig.sent == [zero]


def test_an_exception_in_the_sample_path_of_a_tick_does_not_skip_the_tick():
    rig = Rig('timer')
    rig.cycle.keep_newest_odometry(b'\x00\x01')  # not a message: the decoder raises
    rig.now = 8
    rig.cycle.on_timer()
    assert rig.cycle.internal_errors == 1
    assert rig.tracker.calls == [('tick', 8)]  # the tick itself still ran
    assert rig.logger.warnings[0].startswith('internal error in on_odometry: ')


def test_references_are_adopted_in_order_a_rejected_one_keeps_the_previous():
    rig = Rig('timer')
    rig.cycle.intake = Intake([('first', 10), ('second', 11)])
    rig.tracker.reference_replies = [ACCEPTED, Verdict(False, 'too_many_points', '20001')]
    rig.now = 12
    rig.cycle.adopt_references()
    assert rig.tracker.calls == [('reference', 'first', 10), ('reference', 'second', 11)]
    assert rig.adopted == [12]  # controller_ready asked once: for the accepted one
    assert rig.logger.errors == ['rejected reference (too_many_points): 20001; keeping the '
                                 'previous one' + SUFFIX]


def test_a_flood_of_rejected_references_is_one_error_per_cause_until_one_is_accepted():
    # 100 references for another joint wrote 100 ERROR lines (one per message).
    rig = Rig('timer')
    wrong = Verdict(False, 'wrong_joint', "joint_names ['arm'] (1 names), expected ['base']")
    rig.cycle.intake = Intake([('bad', k) for k in range(100)] + [('nan', 100)])
    rig.tracker.reference_replies = [wrong] * 100 + [Verdict(False, 'not_finite', 'x')]
    rig.cycle.adopt_references()
    assert rig.logger.errors == [
        "rejected reference (wrong_joint): joint_names ['arm'] (1 names), expected "
        "['base']; keeping the previous one" + SUFFIX,
        'rejected reference (not_finite): x; keeping the previous one' + SUFFIX]
    rig.cycle.intake = Intake([('good', 101), ('bad', 102), ('bad', 103)])
    rig.tracker.reference_replies = [ACCEPTED, wrong, wrong]
    rig.cycle.adopt_references()  # accepted, then the cause is said again, once
    assert len(rig.logger.errors) == 3 and rig.logger.errors[2] == rig.logger.errors[0]


def test_the_horizon_warning_is_said_again_after_a_new_reference():
    rig = Rig('timer')
    rig.tracker.horizon = True
    rig.cycle.on_timer()
    rig.cycle.on_timer()
    horizon = 'the reference horizon has run out: holding its last pose' + SUFFIX
    assert rig.logger.warnings == [horizon]
    rig.cycle.intake = Intake([('next', 1)])
    rig.tracker.reference_replies = [ACCEPTED]
    rig.cycle.on_timer()  # adopts it first, then the horizon has run out again
    assert rig.logger.warnings == [horizon, horizon]


def test_a_decoder_exception_from_the_worker_is_an_internal_error():
    rig = Rig('timer')
    rig.cycle.intake = Intake([(ValueError('bad bytes'), 3)])
    rig.cycle.adopt_references()
    assert rig.cycle.internal_errors == 1
    assert rig.logger.warnings[0] == ('internal error in adopt_references: ValueError: bad '
                                      'bytes; zero torques' + SUFFIX)


def test_a_raw_reference_goes_to_the_worker_with_its_receipt_time():
    rig = Rig('timer')
    rig.cycle.on_reference(b'raw')  # no intake (released): dropped, no error
    rig.cycle.intake = Intake()
    rig.now = 77
    rig.cycle.on_reference(b'raw')
    assert rig.cycle.intake.submitted == [(b'raw', 77)] and rig.cycle.internal_errors == 0


def test_a_stop_zero_is_delivered_through_the_given_sender_and_the_listeners():
    rig = Rig('timer')
    heard, stop = [], []
    rig.cycle.command_listeners.append(heard.append)
    zero = Command(1, (0.0,) * 3, False, 'shutdown')
    rig.cycle.deliver(zero, stop.append)
    assert stop == [zero] and heard == [zero] and rig.sent == []
    assert rig.cycle.last_command == zero


def test_a_config_change_builds_a_new_core_with_the_old_inputs():
    rig = Rig('timer')
    old, new = rig.tracker, Tracker()
    settings = ControllerSettings()
    made = []
    rig.cycle.retune('config', settings, ['gains.v'],
                     lambda config, s: made.append((config, s)) or new)
    assert made == [('config', settings)] and rig.cycle.tracker is new
    assert new.calls == [('carry', old)]


def test_a_settings_change_retunes_the_stale_odometry_limits_in_place():
    rig = Rig('timer')
    settings = ControllerSettings.from_mapping({'odom_timeout': 0.01, 'max_clock_skew': 0.2})
    rig.tracker.freshness.has_late_regime = False  # 25 * 2 ms = 50 ms >= 10 ms
    rig.cycle.retune('config', settings, ['odom_timeout'], None)
    assert rig.tracker.calls == [('odom_timeout', 0.01, 0.05), ('max_clock_skew', 0.2)]
    assert rig.logger.warnings == [
        'odom_grace_periods 25 at 500 Hz (0.05 s) is not shorter than odom_timeout 0.01 s: '
        'the grace is odom_timeout (zero torques past it, no odometry_late stop)' + SUFFIX]
    rig.cycle.tracker = None  # not configured: nothing to retune
    rig.cycle.retune('config', settings, ['gains.v'], None)


def test_the_sample_decoded_is_the_one_encoded():
    # The bytes the tests send are what decoding reads: stamp and pose (psi = 0.25 rad).
    rig = Rig('odometry')
    seen = []
    rig.tracker.on_sample = lambda sample, received_ns: seen.append(sample) or (ACCEPTED, None)
    rig.cycle.on_odometry(odometry(123_456_789_012))
    (sample,) = seen
    assert sample.stamp_ns == 123_456_789_012
    assert math.isclose(sample.state[2], 0.25, rel_tol=1e-15)
    assert sample.state[:2] == (1.0, 0.5)
