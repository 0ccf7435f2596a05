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

"""The stale-odometry policy (issue 17, item 1): held, late or gone; the law's period.

Plain integers of nanoseconds, no clock, no rclpy: :class:`OdometryFreshness` answers,
for the age of the newest accepted odometry sample (tick time minus its stamp, and in
timer trigger minus its receipt too, ``TrackingController.odometry_age_ns``), in which of
three regimes the controller is:

- ``age <= grace``: **held**. The tick answers with the newest sample: the law runs on it.
  A sample used again gives the same command (the law integrates over period 0: a
  zero-order hold), so a sample a few periods late does not stop the robot.
- ``grace < age <= odom_timeout``: **late**. Zero torques, reason ``odometry_late``: the
  robot is brought to a stop (it coasts: zero torque, not a braking command computed
  from stale odometry; the rationale is in docs/reference/nodes.md, "Stale odometry").
- ``age > odom_timeout``: **gone**. Zero torques, reason ``odometry_timeout``.

A grace equal to the timeout leaves no late regime: the policy before the grace existed
(zero past ``odom_timeout``), which the lockstep regression bags were recorded with.

The law's period (:meth:`OdometryFreshness.law_period_s`) is the difference of the stamps
of the samples it runs on, bounded to [0, grace], so a bag replay is deterministic (no
clock in it); a gap past the grace (:meth:`OdometryFreshness.breaks_law_state`) is a
real disengage and a stateful law starts afresh.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from omni_msgs_config.samples import ODOMETRY_TIMEOUT

#: Zero reason: the newest sample is older than the grace but not yet past odom_timeout.
ODOMETRY_LATE = 'odometry_late'

#: Default grace in control periods (the node's ``odom_grace_periods``): the rationale
#: (measured lateness on the 2-core machine) is in docs/reference/nodes.md, "Stale odometry".
DEFAULT_GRACE_PERIODS = 25

#: Regimes of :meth:`OdometryFreshness.regime` (and no sample at all).
HELD, LATE, GONE, NONE = 'held', 'late', 'gone', 'none'


def grace_ns_of(periods: int, control_rate: float) -> int:
    """Return ``periods`` control periods at ``control_rate`` (Hz) in whole ns.

    Integer division of integers first (ns per period rounded once), so a given pair gives
    one value on every machine.
    """
    if isinstance(periods, bool) or not isinstance(periods, int) or periods < 1:
        raise ValueError(f'odom_grace_periods must be an integer >= 1, got {periods!r}')
    if not (math.isfinite(control_rate) and control_rate > 0.0):
        raise ValueError(f'control_rate must be finite and > 0 Hz, got {control_rate}')
    return periods * int(round(1e9 / control_rate))


@dataclass(frozen=True)
class OdometryFreshness:
    """The three regimes and the law's period; see the module doc. Times in ns.

    ``grace_ns``: the oldest a sample may be and still drive the law (``0 < grace_ns``);
    ``timeout_ns``: past this odometry is gone (``grace_ns <= timeout_ns``).
    """

    grace_ns: int
    timeout_ns: int

    def __post_init__(self):
        if not self.timeout_ns > 0:
            raise ValueError(f'odom_timeout_s must be finite and > 0, got '
                             f'{self.timeout_ns * 1e-9:g}')
        if not 0 < self.grace_ns <= self.timeout_ns:
            raise ValueError(f'the odometry grace ({self.grace_ns * 1e-9:g} s) must be > 0 '
                             f'and at most odom_timeout ({self.timeout_ns * 1e-9:g} s)')

    @classmethod
    def from_seconds(cls, timeout_s: float, grace_s: float | None = None
                     ) -> 'OdometryFreshness':
        """Build from seconds; ``grace_s`` None: the grace is the timeout (no late regime).

        A grace longer than the timeout is capped at it (:meth:`capped`).
        """
        for name, value in (('odom_timeout_s', timeout_s), ('odom_grace_s', grace_s)):
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')
        timeout_ns = int(round(timeout_s * 1e9))
        grace_ns = timeout_ns if grace_s is None else int(round(grace_s * 1e9))
        return cls.capped(grace_ns, timeout_ns)

    @classmethod
    def capped(cls, grace_ns: int, timeout_ns: int) -> 'OdometryFreshness':
        """Build with the grace capped at the timeout (a grace past it would never apply)."""
        return cls(min(int(grace_ns), int(timeout_ns)), int(timeout_ns))

    @property
    def has_late_regime(self) -> bool:
        """Whether a late regime exists (grace shorter than the timeout)."""
        return self.grace_ns < self.timeout_ns

    def regime(self, age_ns: int | None) -> str:
        """``held``, ``late``, ``gone`` for a sample of age ``age_ns``; ``none`` without one.

        A negative age (a stamp ahead of the clock within the skew) is held; the clock
        going back further is the core's ``clock_behind`` rule, not this one.
        """
        if age_ns is None:
            return NONE
        if age_ns <= self.grace_ns:
            return HELD
        return LATE if age_ns <= self.timeout_ns else GONE

    def zero_reason(self, age_ns: int | None) -> str | None:
        """Return the zero reason for a sample of age ``age_ns`` (None: it drives the law)."""
        regime = self.regime(age_ns)
        return {LATE: ODOMETRY_LATE, GONE: ODOMETRY_TIMEOUT}.get(regime)

    def breaks_law_state(self, previous_stamp_ns: int, stamp_ns: int) -> bool:
        """Whether the gap between two samples the law runs on is past the grace."""
        return int(stamp_ns) - int(previous_stamp_ns) > self.grace_ns

    def law_period_s(self, previous_stamp_ns: int | None, stamp_ns: int) -> float:
        """Return the law's period (s): the stamps' difference bounded to [0, grace].

        0 for the first sample after a reset (``previous_stamp_ns`` None) and for a sample
        used again. ns / 1e9, one correctly rounded division: 1 ms of stamps gives the
        same double as 1 / 1000 Hz, so a lockstep run matches the offline simulator's
        fixed period bit for bit.
        """
        if previous_stamp_ns is None:
            return 0.0
        gap_ns = min(max(int(stamp_ns) - int(previous_stamp_ns), 0), self.grace_ns)
        return gap_ns / 1e9
