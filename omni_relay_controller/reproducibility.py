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

"""How far a command may move between machines: the replay bound, in units in the last place.

The controller's step (reference sample, law, wheel torques, saturation) is plain Python
floats: +, -, *, /, sqrt and fmod are correctly rounded by IEEE 754 on every CPU, so the
only operations whose last bit can depend on the machine are libm's sin, cos and atan2
(glibc selects an FMA or a non-FMA variant on x86-64 and uses generic code on aarch64;
each is within about one ulp of the true value). docs/reference/reproducibility.md says which
operations those are and why nothing else on the path depends on the CPU.

A recorded command is therefore compared with a replayed one

- bit for bit where the recording and the replaying machine are the same kind (the
  bag's provenance says which), and
- elsewhere within :data:`ULP_BOUND` units of ``ulp(torque_limit)``: the torque
  resolution at the top of the range a wheel command can take.

The bound is measured, not proved: every law was driven over a recorded 2 s run with
every sin, cos and atan2 moved by one ulp in a seeded random direction (an emulated
other libm, ``test/test_reproducibility.py``); the largest moves were 2 (relay), 1.5
(feedforward relay), 6.5 (computed torque), 18 (boundary layer) and 30-51 (super-twisting,
over four seeds) such units. 128 leaves a factor 2.5. Two cases can exceed it, and are
then reported as the mismatches they are: a relay sign whose argument is within an ulp of
zero (the command jumps by 2 sigma), and the super-twisting law's sqrt|z| near z = 0.
"""

from __future__ import annotations

import math
from typing import Sequence

#: Largest difference of one torque between machines, in units of ulp(torque_limit).
ULP_BOUND = 128


def ulp_distance(recorded: Sequence[float], replayed: Sequence[float],
                 torque_limit: float) -> float:
    """Return the largest |recorded_i - replayed_i| in units of ``ulp(torque_limit)``.

    Not-a-number on either side, or a different number of wheels, is an infinite
    distance; two infinities of the same sign are at distance 0.
    """
    if len(recorded) != len(replayed):
        return math.inf
    unit = math.ulp(torque_limit)
    worst = 0.0
    for a, b in zip(recorded, replayed):
        if a == b:
            continue
        difference = abs(a - b)
        if not math.isfinite(difference):
            return math.inf
        worst = max(worst, difference / unit)
    return worst
