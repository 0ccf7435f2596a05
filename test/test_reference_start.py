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

"""reference_start: when the reference's t = 0 is, and the stamps of its chunks.

Expected values worked by hand on a 10 ms grid (step_ns = 10_000_000).
"""

from omni_sim_plant.reference_start import (chunk_origin, chunk_start, initial_start,
                                            on_controller_ready, path_origin, ReferenceStart)

STEP = 10_000_000  # 10 ms


def test_without_waiting_the_origin_is_fixed_at_the_start():
    # Real time 12.345678901 s: the grid point at or before it is 12.340 s.
    assert initial_start(12_345_678_901, STEP, False, False) == ReferenceStart(12_340_000_000)
    # Simulated time: 0 whatever the clock says.
    assert initial_start(5_000_000_000, STEP, True, False) == ReferenceStart(0)
    start = initial_start(12_345_678_901, STEP, False, False)
    # A ready never moves a fixed origin.
    assert on_controller_ready(start, True, 99_000_000_000) == start


def test_waiting_chunks_are_stamped_zero_from_t_zero():
    start = initial_start(12_345_678_901, STEP, False, True)
    assert start.waiting and start.origin_ns is None
    assert chunk_start(start, 12_345_678_901, STEP) == 0
    assert chunk_start(start, 500_000_000_000, STEP) == 0
    assert chunk_origin(start) == 0
    # reference_path shows the reference from now as if it started now.
    assert path_origin(start, 13_000_000_000) == 13_000_000_000


def test_first_ready_fixes_the_origin_where_it_is_heard():
    start = initial_start(1_000_000_000, STEP, False, True)
    assert on_controller_ready(start, False, 2_000_000_000) == start  # not ready: waits
    started = on_controller_ready(start, True, 3_456_789_012)
    assert started == ReferenceStart(3_456_789_012) and not started.waiting
    # Later flags (ready lost, ready again) leave it where it is.
    assert on_controller_ready(started, False, 4_000_000_000) == started
    assert on_controller_ready(started, True, 5_000_000_000) == started
    assert chunk_origin(started) == 3_456_789_012
    assert path_origin(started, 9_000_000_000) == 3_456_789_012
    # /clock time held at 0 by a lockstep plant: the origin is 0, as without waiting.
    assert on_controller_ready(initial_start(0, STEP, True, True), True, 0) == ReferenceStart(0)


def test_started_chunks_sit_on_the_grid_from_the_origin():
    started = ReferenceStart(3_456_789_012)
    # Before one full step has passed: the origin itself.
    assert chunk_start(started, 3_456_789_012, STEP) == 3_456_789_012
    assert chunk_start(started, 3_470_000_000, STEP) == 3_456_789_012  # 13.2 ms in
    # 25.5 ms after the origin: grid points at +10, +20 ms; one step back from +20 is +10.
    assert chunk_start(started, 3_482_289_012, STEP) == 3_466_789_012
    # A clock behind the origin (never expected): not before the origin.
    assert chunk_start(started, 1_000_000_000, STEP) == 3_456_789_012
    # A grid-aligned origin gives the former global grid: max(origin, (now // step - 1) step).
    aligned = ReferenceStart(12_340_000_000)
    for now in (12_340_000_000, 12_355_000_001, 13_000_000_000, 13_009_999_999):
        assert chunk_start(aligned, now, STEP) == max(12_340_000_000,
                                                      (now // STEP - 1) * STEP)
