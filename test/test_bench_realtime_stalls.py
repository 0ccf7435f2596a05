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

"""bench/bench_realtime.py: late gaps inside and outside the machine's stalls.

A synthetic 1 kHz stream with two late gaps, one overlapping a stall of the witness and
one not; the missed periods of each counted by hand (a gap of g ms misses g - 1 periods).
"""

from pathlib import Path
import sys

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'bench'))
import bench_realtime  # noqa: E402, I100  (bench/ is not a package)

MS = 1_000_000
#: Publications at 0, 1, 2, 5, 6, 7, 12, 13 ms: gaps of 3 ms (2 missed) and 5 ms (4 missed).
SOURCE = [0, 1, 2, 5, 6, 7, 12, 13]
#: One stall from 4.5 ms to 5.2 ms: inside the first late gap [2, 5] ms only.
STALLS = [(int(4.5 * MS), int(0.7 * MS))]


def _rows():
    return [(t * MS, t * MS + 100_000, t * MS, i + 1) for i, t in enumerate(SOURCE)]


def test_in_stalls_marks_only_the_late_gap_that_overlaps_a_stall():
    ordered = np.array([t * MS for t in SOURCE], dtype=np.int64)
    skipped = np.array([0, 0, 2, 0, 0, 4, 0], dtype=float)
    mask = bench_realtime.in_stalls(ordered, skipped, STALLS)
    assert mask.tolist() == [False, False, True, False, False, False, False]
    assert bench_realtime.missed_in_stalls(ordered, skipped, STALLS) == 2
    assert not bench_realtime.in_stalls(ordered, skipped, []).any()


def test_stream_figures_split_the_missed_periods_by_stalls():
    figures = bench_realtime.stream_figures(_rows(), 0.001, (0, 14 * MS), STALLS)
    assert figures['missed_periods'] == 6
    assert figures['missed_in_stalls'] == 2
    assert figures['missed_outside_stalls'] == 4
    assert figures['late_gap_periods_outside_stalls'] == {'4': 1}
    assert figures['machine_stalls'] == 1


def test_a_stall_beside_the_gaps_explains_none_of_them():
    early = [(int(0.2 * MS), MS // 2)]  # 0.2 to 0.7 ms: before the first late gap
    figures = bench_realtime.stream_figures(_rows(), 0.001, (0, 14 * MS), early)
    assert figures['missed_in_stalls'] == 0 and figures['missed_outside_stalls'] == 6
    assert figures['late_gap_periods_outside_stalls'] == {'2': 1, '4': 1}


def test_missed_in_stalls_are_told_by_the_stalled_cpu():
    ordered = np.array([t * MS for t in SOURCE], dtype=np.int64)
    skipped = np.array([0, 0, 2, 0, 0, 4, 0], dtype=float)
    # CPU 0 stalls in the first late gap, CPU 1 in the first and in the second.
    stalls = [(int(4.5 * MS), int(0.7 * MS), 0), (int(3.0 * MS), MS, 1),
              (int(9.0 * MS), MS, 1)]
    assert bench_realtime.missed_in_stalls_by_cpu(ordered, skipped, stalls) == {
        '0': 0, '1': 4, 'both': 2}
    figures = bench_realtime.stream_figures(_rows(), 0.001, (0, 14 * MS), stalls)
    assert figures['missed_in_stalls_by_cpu'] == {'0': 0, '1': 4, 'both': 2}
    assert figures['missed_in_stalls'] == 6 and figures['missed_outside_stalls'] == 0
