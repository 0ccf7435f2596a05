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

"""ClockOffset: the ROS time of a steady instant from bracketed reads, on hand timelines.

Each read is made on a timeline the test writes: the steady clock at s, the ROS clock at
s + d1 (the gap between the two reads, a preemption when long) reading s + d1 + O (O =
``OFFSET``), the steady clock again at s + d1 + d2. Its interval for the offset is
[O - d2, O + d1], so the bounds are [O - min d2, O + min d1] by hand; the offset used is
the middle of the first interval while the bounds hold it.
"""

import pytest

from omni_sim_plant.clock_offset import ClockOffset

OFFSET = 1_797_507_628_586_534_571  # ROS - steady, ns (a measured one)
US = 1000


def read(clock, s, d1, d2, offset=OFFSET):
    """One bracketed read on the timeline of the module docstring."""
    clock.observe(s, s + d1 + offset, s + d1 + d2)


def test_bounds_are_the_intersection_of_the_reads_and_the_offset_the_first_middle():
    clock = ClockOffset()
    read(clock, 0, 12 * US, 3 * US)
    assert (clock.low_ns, clock.high_ns) == (OFFSET - 3 * US, OFFSET + 12 * US)
    assert clock.offset_ns == OFFSET + 4500  # the middle of [-3, 12] us
    read(clock, 2_000_000, 5 * US, 4 * US)
    read(clock, 4_000_000, 9 * US, 1 * US)
    assert (clock.low_ns, clock.high_ns) == (OFFSET - 1 * US, OFFSET + 5 * US)
    # Still inside the bounds: the offset holds, so consecutive stamps stay consistent.
    assert clock.offset_ns == OFFSET + 4500 and clock.bound_ns == 5500
    assert clock.stamp(6_000_000) == 6_000_000 + OFFSET + 4500
    assert clock.steps == 0 and clock.moves == 0


def test_the_offset_moves_only_when_the_bounds_exclude_it_beyond_the_tolerance():
    clock = ClockOffset(tolerance_ns=1 * US)
    read(clock, 0, 10 * US, 10 * US)  # [-10, 10] us: offset OFFSET
    read(clock, 1_000_000, 2 * US, 1 * US)  # [-1, 2]
    read(clock, 2_000_000, 2 * US, -500)  # [0.5, 2]: 0.5 us above the offset, within 1 us
    assert clock.offset_ns == OFFSET and clock.moves == 0
    read(clock, 3_000_000, 2 * US, -1500)  # [1.5, 2]: 1.5 us above, beyond the tolerance
    assert clock.offset_ns == OFFSET + 1750 and clock.moves == 1 and clock.steps == 0


def test_a_preempted_read_does_not_move_the_stamp():
    # The ROS reading 900 us after the steady one: stamped with it, the sample would be
    # 900 us late (0.47 mrad of circle (26)'s heading at pi/6 rad/s).
    clock = ClockOffset()
    read(clock, 0, 2 * US, 2 * US)
    before = clock.stamp(2_000_000)
    read(clock, 2_000_000, 900 * US, 2 * US)
    assert clock.stamp(2_000_000) == before == 2_000_000 + OFFSET
    assert clock.steps == 0 and clock.moves == 0


def test_a_step_of_the_ros_clock_starts_the_bounds_again():
    clock = ClockOffset()
    for k in range(5):
        read(clock, k * 2_000_000, 3 * US, 1 * US)
    read(clock, 10_000_000, 3 * US, 1 * US, offset=OFFSET + 5_000_000)  # set +5 ms
    assert clock.steps == 1 and clock.moves == 1
    stepped = OFFSET + 5_000_000
    assert (clock.low_ns, clock.high_ns) == (stepped - 1 * US, stepped + 3 * US)
    assert clock.stamp(10_000_000) == 10_000_000 + stepped + 1 * US


def test_disjoint_within_the_tolerance_keeps_the_gap_between_them():
    # The clocks' rounding may put a read a few ns outside: not a step, the gap is kept.
    clock = ClockOffset(tolerance_ns=10)
    clock.observe(0, OFFSET + 100, 100)  # [O, O + 100]: offset O + 50
    clock.observe(1000, OFFSET + 1000 + 106, 1000 + 200)  # [O - 94, O + 106]: overlaps
    assert (clock.low_ns, clock.high_ns) == (OFFSET, OFFSET + 100)
    clock.observe(2000, OFFSET + 2000 + 108, 2000)  # the point O + 108: 8 ns above
    assert (clock.low_ns, clock.high_ns) == (OFFSET + 100, OFFSET + 108) and clock.steps == 0
    assert clock.offset_ns == OFFSET + 104 and clock.moves == 1  # O + 50 was 50 ns out
    clock.observe(3000, OFFSET + 3000 + 95, 3000)  # O + 95: 5 ns below
    assert (clock.low_ns, clock.high_ns) == (OFFSET + 95, OFFSET + 100) and clock.steps == 0
    assert clock.offset_ns == OFFSET + 104  # 4 ns above the bounds: within 10 ns, held
    clock.observe(4000, OFFSET + 4000 + 150, 4000)  # 50 ns above: a step
    assert (clock.low_ns, clock.high_ns) == (OFFSET + 150, OFFSET + 150) and clock.steps == 1
    assert clock.offset_ns == OFFSET + 150


def test_misuse_is_refused():
    with pytest.raises(ValueError, match='no read'):
        ClockOffset().stamp(0)
    with pytest.raises(ValueError, match='no read'):
        ClockOffset().bound_ns
    with pytest.raises(ValueError, match='went back'):
        ClockOffset().observe(10, OFFSET, 5)
    with pytest.raises(ValueError, match='tolerance'):
        ClockOffset(tolerance_ns=-1)
