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

"""The ROS time of a steady-clock instant: the real-time plant's odometry stamp.

The real-time plant integrates model (2) on the steady clock (its state at a tick is the
state at the steady reading s the tick integrates to) and stamps the odometry with ROS
time, on which the controller evaluates the reference (3). Two clocks cannot be read at
one instant: the ROS reading r comes a few us after s (in Python two rclpy reads are
5-20 us apart after a sleep, and a preemption between them puts ms there). Stamping with
r itself gives every sample a stamp late by that gap, which varies from sample to sample;
on circle (26), whose heading is linear in t at varpi = pi/6 rad/s, a stamp late by d
reads the reference's heading varpi d ahead of the state (5.2 urad per 10 us), and the
controller answers that noise. The state is at s, so its stamp is s + (r - s)'s
constant part: ``ros - steady``, the offset between the clocks.

:class:`ClockOffset` bounds that offset by bracketed reads: steady a, ROS r, steady b in
that order give a <= s_r <= b for the steady time s_r of the ROS reading, so the offset
lies in [r - b, r - a]. Linux keeps CLOCK_REALTIME (ROS system time) and
CLOCK_MONOTONIC (steady) at a constant offset (one timekeeper, NTP's rate corrections
apply to both) except when the system clock is set, so every read's interval holds the
same offset and their intersection (the bounds) shrinks to a few us within a few reads.
The offset used, ``offset_ns``, is the middle of the first read's interval and stays
until the bounds exclude it by more than ``tolerance_ns``; it then moves to the middle
of the bounds. So the stamps of consecutive samples differ by exactly their steady
time: a shift of the offset by d would read the reference's heading varpi d ahead at
once, which the controller answers as an error; the few moves are in the plant's first
ticks, before the loop engages. :meth:`ClockOffset.stamp` is ``s + offset_ns``, within
``bound_ns`` of the true ROS time of s (the bounds' width plus the tolerance at most).
A read whose interval misses the bounds by more than ``tolerance_ns`` means the clocks
moved against each other (the system clock set, or ROS time from /clock): the bounds
and the offset start again from that read, so a stamp is then never further from its
own tick's ROS reading than the read's bracket (``steps`` counts these).

No clock is read here: the caller passes the three readings, integer ns.
"""

from __future__ import annotations


class ClockOffset:
    """ROS time - steady time, bounded by bracketed reads (module docstring)."""

    def __init__(self, tolerance_ns: int = 1000):
        if int(tolerance_ns) < 0:
            raise ValueError(f'tolerance must be >= 0 ns, got {tolerance_ns}')
        self.tolerance_ns = int(tolerance_ns)
        #: Bounds of the offset (ns) since the last start; None before the first read.
        self.low_ns: int | None = None
        self.high_ns: int | None = None
        #: The offset the stamps use (ns); None before the first read.
        self.offset_ns: int | None = None
        #: How often the clocks moved against each other and the bounds started again.
        self.steps = 0
        #: How often the bounds excluded ``offset_ns`` and it moved (steps included).
        self.moves = 0

    def observe(self, steady_before_ns: int, ros_ns: int, steady_after_ns: int) -> None:
        """Take one bracketed read: steady, then ROS, then steady again."""
        before, after = int(steady_before_ns), int(steady_after_ns)
        if after < before:
            raise ValueError(f'the steady clock went back: {before} then {after} ns')
        low, high = int(ros_ns) - after, int(ros_ns) - before
        tolerance = self.tolerance_ns
        if self.low_ns is None:
            self.low_ns, self.high_ns = low, high
        elif low > self.high_ns + tolerance or high < self.low_ns - tolerance:
            self.low_ns, self.high_ns = low, high  # the clocks moved: start again here
            self.steps += 1
        else:
            low, high = max(self.low_ns, low), min(self.high_ns, high)
            # Disjoint within the tolerance (the clocks' rounding): the gap between the two.
            self.low_ns, self.high_ns = (low, high) if low <= high else (high, low)
        held = self.offset_ns
        if held is None or not self.low_ns - tolerance <= held <= self.high_ns + tolerance:
            self.moves += held is not None
            self.offset_ns = (self.low_ns + self.high_ns) // 2

    @property
    def bound_ns(self) -> int:
        """How far ``offset_ns`` may be from the true offset (ns): to the bounds' far end."""
        if self.offset_ns is None:
            raise ValueError('no read observed yet')
        return max(self.offset_ns - self.low_ns, self.high_ns - self.offset_ns)

    def stamp(self, steady_ns: int) -> int:
        """Return the ROS time (ns) of the steady instant ``steady_ns``."""
        if self.offset_ns is None:
            raise ValueError('no read observed yet')
        return int(steady_ns) + self.offset_ns
