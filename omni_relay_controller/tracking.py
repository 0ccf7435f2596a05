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

"""The controller without ROS: every input, every policy, torque commands out.

:class:`TrackingController` holds the newest accepted odometry sample and reference
trajectory and decides what the controller publishes and when. The controller node, the
deterministic bag replay and the bag analysis all call it unchanged, so a bag replays bit
for bit only because there is one copy of these rules:

- **Acceptance** (:meth:`on_odometry`, :meth:`on_reference`): reject NaN/inf, states no
  robot has (``samples.implausibility``: beyond 1e6 m, 1e3 m/s, 1e4 rad/s, the limits the
  plant stops publishing at), zero quaternions, wrong frames, older stamps, stamps more
  than ``max_clock_skew_s`` ahead of the receiving clock, defective trajectories; each
  cause is counted. An older stamp is the new clock's, not rejected, when the held
  sample is itself more than ``max_clock_skew_s`` ahead of the receiving clock (the clock
  went back: ``clock_behind``); the law then starts afresh (``law_resets['gap']``).
- **Trigger** (:meth:`on_sample`, :meth:`on_tick`): ``odometry`` answers each accepted
  sample (and a duplicate, the lockstep plant's re-send) at the sample's own stamp;
  ``timer`` answers each tick of the control timer.
- **Freshness** (:mod:`omni_relay_controller.odometry_freshness`): by the age of the
  newest accepted sample (now - stamp; in timer trigger also now - receipt) it is *held*
  (age <= ``odom_grace_s``: the law runs on it, counted ``held`` when the sample is used
  again), *late* (up to ``odom_timeout_s``: zero torques, ``odometry_late``) or *gone*
  (zero torques, ``odometry_timeout``); without a grace the grace is the timeout (no
  late regime, the policy before the grace existed). A sample stamped more than
  ``max_clock_skew_s`` ahead of the clock is rejected, so one future-stamped sample
  cannot disable the timeout. (In odometry trigger the clock is a simulated one whose
  value at receipt depends on the order of /clock and odometry messages, which a bag
  cannot reproduce; there the stamp alone decides, and a stamp accepted within the skew
  can delay the zero by at most ``max_clock_skew_s``.) In odometry trigger a stale
  episode is answered by one zero command per cause (late, then gone); a new sample
  ends it.
- **Law state and period**: the law runs with ``period_s`` = the difference of the stamps
  of the samples it runs on, bounded to [0, grace] (0 for a sample used again: a
  zero-order hold), so a replay stays deterministic. A stateful law keeps its state
  through a gap up to the grace (a held tick, a missed tick, a superseded sample, a
  duplicate) and is reset only on a real disengage: a zero command (late, gone, no
  reference, an error, shutdown), a gap past the grace, a re-activation, or a reference
  that does not continue the held one (:func:`continues`; the reference node's
  republished chunks on the same grid do). Counted in ``law_resets`` by cause.
- **Safety**: no reference, no odometry, stale odometry, a law that raises or returns a
  non-finite value give zero torques with the reason; after :meth:`shutdown` nothing but
  its one zero command.
- **Clock behind the sample** (``clock_behind``): an odometry age below
  ``-max_clock_skew_s`` means the clock went back behind the held sample (a simulated
  clock restarted, or one switched to at run time): the age no longer bounds how old
  the sample is, so the timer's command and the odometry-trigger watchdog give zero
  torques, counted like the other zero reasons, until a sample fresh for the new clock.

The step is :func:`omni_relay_controller.control_step.control_step` (law -> wheel torques ->
saturation), the function the offline simulator's loops call too, evaluated at the
odometry sample's stamp. Given the same calls it returns bit-identical torques: it reads
no clock.
"""

from __future__ import annotations

from collections import Counter
import math

from omni_msgs_config.params import Config
from omni_msgs_config.samples import (ACCEPTED, Command, DUPLICATE, ENGAGED, FUTURE_STAMP,
                                      implausibility, IMPLAUSIBLE, INTERNAL_ERROR, NO_ODOMETRY,
                                      NO_REFERENCE, NOT_FINITE, ODOMETRY_TIMEOUT,
                                      OdometrySample, OLDER_STAMP, SHUTDOWN, Verdict,
                                      WRONG_FRAME, ZERO_QUATERNION)
from omni_msgs_config.trajectory import TrajectoryReference
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller import control_step
from omni_relay_controller.laws import make_law
from omni_relay_controller.laws.interface import ControlLaw
from omni_relay_controller.odometry_freshness import ODOMETRY_LATE, OdometryFreshness

#: What runs the law: each accepted odometry sample, or each control-timer tick.
TRIGGER_ODOMETRY = 'odometry'
TRIGGER_TIMER = 'timer'
TRIGGERS = (TRIGGER_ODOMETRY, TRIGGER_TIMER)
#: Zero reason: the clock is more than max_clock_skew behind the held sample's stamp.
CLOCK_BEHIND = 'clock_behind'
#: Why a stateful law was reset (``TrackingController.law_resets``): its first engage or
#: one after zero commands, a gap past the grace between the samples it ran on, a new
#: reference, a lifecycle re-activation.
RESET_ENGAGE, RESET_GAP, RESET_REFERENCE, RESET_RESTART = ('engage', 'gap', 'reference',
                                                           'restart')
#: A reference continues the held one when, at its start, its pose and velocity are the
#: held one's within this (m, rad, m/s, rad/s): the reference node's chunks sample one
#: grid, so they agree to rounding (~1e-9 at a 10 ms step).
CONTINUATION_TOLERANCE = 1e-6


def continues(held: TrajectoryReference | None, new: TrajectoryReference) -> bool:
    """Whether ``new`` continues ``held``: it starts inside it, agreeing there.

    Yaw is compared modulo 2 pi (each chunk unwraps its own yaw).
    """
    if held is None or not held.start_ns <= new.start_ns <= held.end_ns:
        return False
    before, after = held.sample(new.start_ns), new.sample(new.start_ns)
    (x0, y0, yaw0), (x1, y1, yaw1) = before.position, after.position
    yaw_difference = math.remainder(yaw1 - yaw0, 2.0 * math.pi)
    return max(abs(x1 - x0), abs(y1 - y0), abs(yaw_difference),
               *(abs(a - b) for a, b in zip(before.velocity, after.velocity))
               ) <= CONTINUATION_TOLERANCE


#: set_odom_timeout without a grace: keep the one given before.
_KEEP = object()


class TrackingController:
    """Relay law (7) for a stream of odometry samples and references; see the module doc.

    ``odom_timeout_s``: odometry whose stamp or receipt is older than this is gone (zero
    torque). ``odom_grace_s``: the oldest a sample may be and still drive the law (None:
    ``odom_timeout_s``, no late regime; capped at it). ``max_clock_skew_s``: a sample or
    reference stamped further ahead of the receiving clock is rejected
    (``future_stamp``). ``law`` defaults to the config's ``law.name`` (relay law (7)
    unless set), built by ``laws.make_law``. A law with state (``reset()``) is reset on a
    real disengage only (module doc, "Law state and period").
    """

    def __init__(self, config: Config, law: ControlLaw | None = None, *,
                 odom_timeout_s: float, trigger: str = TRIGGER_ODOMETRY,
                 max_clock_skew_s: float = 0.05, odom_frame: str = 'odom',
                 base_frame: str = 'base_link', odom_grace_s: float | None = None):
        if trigger not in TRIGGERS:
            raise ValueError(f'trigger must be one of {", ".join(TRIGGERS)}, got {trigger!r}')
        self.config = config
        self.law = law or make_law(config)
        self.wheels = WheelMapping.from_config(config)
        self._chain = control_step.wheel_chain(self.wheels)
        self.trigger = trigger
        self.freshness = OdometryFreshness.from_seconds(odom_timeout_s, odom_grace_s)
        self._grace_s = odom_grace_s
        self.set_max_clock_skew(max_clock_skew_s)
        self.odom_frame = odom_frame
        self.base_frame = base_frame
        self.odometry: OdometrySample | None = None
        self.odometry_received_ns: int | None = None
        self.reference: TrajectoryReference | None = None
        self.rejected_odometry: Counter = Counter()
        self.rejected_reference: Counter = Counter()
        self.duplicates = 0
        self.held = 0  # engaged commands on a sample the law had already run on
        self.law_resets: Counter = Counter()
        self.commands = 0
        self.engaged_commands = 0
        self.saturated_commands = 0
        self.zero_reasons: Counter = Counter()
        self.internal_errors: Counter = Counter()
        self.stopped = False
        self._stale_answered = set()  # odometry trigger: zero reasons of this stale episode
        # Why the law must start afresh at its next engaged command (None: it continues
        # from the sample stamped _law_stamp_ns).
        self._reset_cause = RESET_ENGAGE
        self._law_stamp_ns = None

    # --- settings -------------------------------------------------------------------

    def set_odom_timeout(self, seconds: float, grace_s: float | None | object = _KEEP):
        """Set the odometry timeout (s, > 0) and the grace (s; None: the timeout).

        Without ``grace_s`` the grace given before is kept (capped at the new timeout).
        """
        grace_s = self._grace_s if grace_s is _KEEP else grace_s
        self.freshness = OdometryFreshness.from_seconds(seconds, grace_s)
        self._grace_s = grace_s

    @property
    def odom_timeout_ns(self) -> int:
        """Past this age (ns) odometry is gone."""
        return self.freshness.timeout_ns

    @property
    def odom_grace_ns(self) -> int:
        """Up to this age (ns) the newest sample drives the law."""
        return self.freshness.grace_ns

    def set_max_clock_skew(self, seconds: float):
        """Set how far ahead of the receiving clock a stamp may be (s, >= 0)."""
        if not (math.isfinite(seconds) and seconds >= 0.0):
            raise ValueError(f'max_clock_skew_s must be finite and >= 0, got {seconds}')
        self.max_clock_skew_ns = int(round(seconds * 1e9))

    def carry_inputs_from(self, other: 'TrackingController'):
        """Keep another core's inputs and counters (a new core after a parameter change)."""
        self.odometry, self.odometry_received_ns = other.odometry, other.odometry_received_ns
        self.reference = other.reference
        self.stopped, self._stale_answered = other.stopped, set(other._stale_answered)
        for name in ('rejected_odometry', 'rejected_reference', 'zero_reasons',
                     'internal_errors', 'law_resets'):
            setattr(self, name, getattr(other, name))
        for name in ('duplicates', 'held', 'commands', 'engaged_commands',
                     'saturated_commands'):
            setattr(self, name, getattr(other, name))

    @property
    def zero_torques(self) -> tuple:
        """The safe command: no torque on any wheel."""
        return (0.0,) * self.config.wheels.count

    # --- inputs ---------------------------------------------------------------------

    def on_odometry(self, sample: OdometrySample, received_ns: int | None = None) -> Verdict:
        """Accept a sample or reject it with a counted cause; never touches the torques.

        ``received_ns`` is the receiving clock at arrival (None: not known, e.g. an
        offline analysis; then neither the skew nor the receipt age is checked).
        """
        cause, detail = None, ''
        if sample.defect:
            cause = ZERO_QUATERNION if sample.defect == ZERO_QUATERNION else NOT_FINITE
            detail = sample.defect
        elif len(sample.state) != 6 or not all(math.isfinite(v) for v in sample.state):
            cause, detail = NOT_FINITE, f'state {tuple(sample.state)}'
        elif (problem := implausibility(sample.state)) is not None:
            # Finite, but no robot's (x = 1e20 m drove the relay at full torque).
            cause, detail = IMPLAUSIBLE, problem
        elif sample.frame_id != self.odom_frame or sample.child_frame_id != self.base_frame:
            cause = WRONG_FRAME
            detail = (f'frames {sample.frame_id!r} -> {sample.child_frame_id!r}, expected '
                      f'{self.odom_frame!r} -> {self.base_frame!r}')
        elif received_ns is not None and \
                sample.stamp_ns - int(received_ns) > self.max_clock_skew_ns:
            cause = FUTURE_STAMP
            detail = (f'stamp {(sample.stamp_ns - int(received_ns)) * 1e-9:.6g} s ahead of '
                      f'the clock (max_clock_skew {self.max_clock_skew_ns * 1e-9:g} s)')
        elif self.odometry is not None and sample.stamp_ns < self.odometry.stamp_ns \
                and not self._clock_went_back(received_ns):
            cause = OLDER_STAMP
            detail = f'stamp {sample.stamp_ns} ns before the last {self.odometry.stamp_ns} ns'
        if cause is not None:
            self.rejected_odometry[cause] += 1
            return Verdict(False, cause, detail)
        if self.odometry is not None and sample.stamp_ns < self.odometry.stamp_ns:
            # The clock went back (a simulation restarted): the held sample belongs to the
            # old clock, this one is within the skew of the new one. The law starts afresh.
            self._reset_cause = self._reset_cause or RESET_GAP
        if self.odometry is not None and sample.stamp_ns == self.odometry.stamp_ns:
            # A re-sent sample (the lockstep plant's retry): keep the first, answer again.
            self.duplicates += 1
            return Verdict(True, DUPLICATE)
        self.odometry = sample
        self.odometry_received_ns = None if received_ns is None else int(received_ns)
        return Verdict(True, ACCEPTED)

    def _clock_went_back(self, received_ns: int | None) -> bool:
        """Whether the held sample is more than max_clock_skew ahead of ``received_ns``.

        Then the receiving clock went back behind it (``clock_behind``), and a sample
        older than it but not ahead of the clock (checked before) is the new clock's.
        """
        return received_ns is not None and \
            self.odometry.stamp_ns - int(received_ns) > self.max_clock_skew_ns

    def on_sample(self, sample: OdometrySample, received_ns: int | None = None
                  ) -> tuple[Verdict, Command | None]:
        """Take an odometry sample; return its verdict and the command it triggers.

        In odometry trigger an accepted sample or a duplicate is answered at the held
        sample's stamp (so the answer does not depend on when a clock message is
        processed); in timer trigger the command waits for :meth:`on_tick`.
        """
        verdict = self.on_odometry(sample, received_ns)
        if not verdict.accepted:
            return verdict, None
        self._stale_answered.clear()
        if self.trigger != TRIGGER_ODOMETRY or self.stopped:
            return verdict, None
        # Just received, so fresh by definition: evaluated at the held sample's stamp.
        return verdict, self.command(self.odometry.stamp_ns, fresh=True)

    def on_reference(self, trajectory: TrajectoryReference, received_ns: int | None = None
                     ) -> Verdict:
        """Replace the reference, or reject a defective one whole and keep the previous.

        A zero start stamp means "start now": the trajectory starts at ``received_ns``
        (the receiving node's clock), or at the latest odometry stamp when that is None.
        A reference starting more than ``max_clock_skew_s`` ahead of the clock is not
        rejected (a plan may start later); its points are validated when it is built.
        """
        if not trajectory.valid:
            self.rejected_reference[trajectory.cause] += 1
            return Verdict(False, trajectory.cause, trajectory.defect)
        if trajectory.frame_id != self.odom_frame:
            self.rejected_reference[WRONG_FRAME] += 1
            return Verdict(False, WRONG_FRAME, f'frame {trajectory.frame_id!r}, expected '
                           f'{self.odom_frame!r}')
        if trajectory.start_ns == 0:
            if received_ns is None:
                received_ns = self.odometry.stamp_ns if self.odometry is not None else 0
            trajectory = trajectory.started_at(received_ns)
        if self.reference is not None and not continues(self.reference, trajectory):
            self._reset_cause = self._reset_cause or RESET_REFERENCE  # a new plan
        self.reference = trajectory
        return Verdict(True, ACCEPTED)

    # --- ticks and commands ---------------------------------------------------------

    def odometry_age_ns(self, now_ns: int) -> int | None:
        """Return the age of the held sample at ``now_ns``, or None without a sample.

        now - stamp; in timer trigger the larger of that and now - receipt (when known).
        """
        if self.odometry is None:
            return None
        age = int(now_ns) - self.odometry.stamp_ns
        if self.trigger == TRIGGER_TIMER and self.odometry_received_ns is not None:
            age = max(age, int(now_ns) - self.odometry_received_ns)
        return age

    def is_stale(self, now_ns: int) -> bool:
        """Whether the held odometry is older than the grace at ``now_ns`` (late or gone)."""
        age = self.odometry_age_ns(now_ns)
        return age is not None and age > self.freshness.grace_ns

    def regime(self, now_ns: int) -> str:
        """``held``, ``late``, ``gone`` or ``none`` at ``now_ns`` (odometry_freshness)."""
        return self.freshness.regime(self.odometry_age_ns(now_ns))

    def clock_behind(self, now_ns: int) -> bool:
        """Whether ``now_ns`` is more than max_clock_skew behind the held sample (age < -skew)."""
        age = self.odometry_age_ns(now_ns)
        return age is not None and age < -self.max_clock_skew_ns

    def on_tick(self, now_ns: int) -> Command | None:
        """Answer a tick of the control timer at ``now_ns``: the command to publish, if any.

        Timer trigger: a command every tick. Odometry trigger: the timer only watches
        for stale odometry and answers a stale episode with one zero command per cause
        (``odometry_late``, then ``odometry_timeout``; ``clock_behind``).
        """
        if self.stopped:
            return None
        if self.trigger == TRIGGER_TIMER:
            return self.command(now_ns)
        reason = self._stale_reason(now_ns)
        if reason is not None and reason not in self._stale_answered:
            self._stale_answered.add(reason)
            return self.command(now_ns)
        return None

    def _stale_reason(self, now_ns: int) -> str | None:
        reason = self.freshness.zero_reason(self.odometry_age_ns(now_ns))
        if reason is None and self.clock_behind(now_ns):
            reason = CLOCK_BEHIND
        return reason

    def command(self, now_ns: int, *, fresh: bool = False) -> Command:
        """Torques for the held odometry sample at ``now_ns``, or zero torques with the reason.

        ``fresh``: the sample was received just now (odometry trigger), so its age is
        not checked.
        """
        self.commands += 1
        sample = self.odometry
        if self.reference is None:
            reason = NO_REFERENCE
        elif sample is None:
            reason = NO_ODOMETRY
        elif fresh or (reason := self._stale_reason(now_ns)) is None:
            return self._engaged(sample)
        return self._zero(sample, now_ns, reason)

    def _law_period_s(self, sample: OdometrySample) -> float:
        """Return the law's period for ``sample``; reset a stateful law on a disengage."""
        cause = self._reset_cause
        if cause is None and self.freshness.breaks_law_state(self._law_stamp_ns,
                                                             sample.stamp_ns):
            cause = RESET_GAP
        if cause is not None:
            self._reset_cause = None
            self.law_resets[cause] += 1
            reset = getattr(self.law, 'reset', None)
            if reset is not None:
                reset()
            self._law_stamp_ns = sample.stamp_ns
            return 0.0
        if sample.stamp_ns == self._law_stamp_ns:
            self.held += 1  # the same sample again: a zero-order hold
        period_s = self.freshness.law_period_s(self._law_stamp_ns, sample.stamp_ns)
        self._law_stamp_ns = sample.stamp_ns
        return period_s

    def _engaged(self, sample: OdometrySample) -> Command:
        period_s = self._law_period_s(sample)
        try:
            reference = self.reference.sample(sample.stamp_ns)
            # The one control step (control_step.py), as the offline loops run it.
            out, tau, _ = control_step.control_step(self.law, self._chain, sample.state,
                                                    reference, period_s)
            if not all(math.isfinite(t) for t in tau):
                raise FloatingPointError(f'law output not finite: u = {out.u}')
        except Exception as error:  # noqa: B902 -- any failure must end in zero torques
            detail = f'{type(error).__name__}: {error}'
            self.internal_errors[type(error).__name__] += 1
            return self._zero(sample, sample.stamp_ns, INTERNAL_ERROR, detail)
        self.engaged_commands += 1
        limit = self.wheels.torque_limit
        if any(abs(t) >= limit for t in tau):
            self.saturated_commands += 1
        return Command(sample.stamp_ns, tau, True, ENGAGED, out, reference)

    def _zero(self, sample, now_ns: int, reason: str, detail: str = '') -> Command:
        self.zero_reasons[reason] += 1
        self._reset_cause = self._reset_cause or RESET_ENGAGE
        stamp = sample.stamp_ns if sample is not None else int(now_ns)
        return Command(stamp, self.zero_torques, False, reason, detail=detail)

    def zero_command(self, now_ns: int, reason: str, detail: str = '') -> Command:
        """Return a counted zero command for ``reason`` (e.g. an error outside the core)."""
        self.commands += 1
        return self._zero(self.odometry, now_ns, reason, detail)

    def shutdown(self, now_ns: int) -> Command | None:
        """Stop for good: the one zero command to publish (None if already stopped).

        Stamped with the newest odometry sample's stamp (``now_ns`` without one).
        """
        if self.stopped:
            return None
        self.stopped = True
        self.commands += 1
        return self._zero(self.odometry, now_ns, SHUTDOWN)

    def restart(self):
        """Allow commands again after :meth:`shutdown` (a lifecycle re-activation)."""
        self.stopped = False
        self._stale_answered.clear()
        self._reset_cause = RESET_RESTART

    # --- status ---------------------------------------------------------------------

    def horizon_exhausted(self, now_ns: int) -> bool:
        """Whether the held reference's last point is behind ``now_ns`` (pose held)."""
        return self.reference is not None and int(now_ns) > self.reference.end_ns

    @property
    def saturation_share(self) -> float:
        """Share of engaged commands with some wheel torque at the limit."""
        return self.saturated_commands / self.engaged_commands if self.engaged_commands else 0.0

    def status(self, now_ns: int) -> dict:
        """Counters and ages for diagnostics (plain values)."""
        age = self.odometry_age_ns(now_ns)
        return {
            'odometry_age_s': 'none' if age is None else f'{age * 1e-9:.6f}',
            'reference_held': str(self.reference is not None),
            'reference_end_s': 'none' if self.reference is None
            else f'{self.reference.end_ns * 1e-9:.3f}',
            'reference_horizon_exhausted': str(self.horizon_exhausted(now_ns)),
            'commands': str(self.commands),
            'engaged_commands': str(self.engaged_commands),
            'duplicate_odometry': str(self.duplicates),
            'odometry_regime': self.regime(now_ns),
            'odometry_grace_s': f'{self.freshness.grace_ns * 1e-9:g}',
            'odometry_timeout_s': f'{self.freshness.timeout_ns * 1e-9:g}',
            'held_commands': str(self.held),
            'late_zeros': str(self.zero_reasons[ODOMETRY_LATE]),
            'gone_zeros': str(self.zero_reasons[ODOMETRY_TIMEOUT]),
            'saturation_share': f'{self.saturation_share:.4f}',
            **{f'rejected_odometry.{k}': str(v) for k, v in sorted(
                self.rejected_odometry.items())},
            **{f'rejected_reference.{k}': str(v) for k, v in sorted(
                self.rejected_reference.items())},
            **{f'zero_torque.{k}': str(v) for k, v in sorted(self.zero_reasons.items())},
            **{f'internal_error.{k}': str(v) for k, v in sorted(
                self.internal_errors.items())},
            **{f'law_reset.{k}': str(v) for k, v in sorted(self.law_resets.items())},
        }
