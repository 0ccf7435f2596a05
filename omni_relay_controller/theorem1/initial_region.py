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

"""The initial-deviation region (12) of Theorem 1, read with (13) as (16)."""

from __future__ import annotations

import numpy as np

from omni_msgs_config.params import RelayGains, TheoremRegion
from omni_relay_controller.sliding_surface import sliding_variables


def in_initial_region(errors, rates, gains: RelayGains, region: TheoremRegion):
    """Whether initial errors (11) satisfy (12), read with (13) as (16).

    max(|x1|, |x2|, |z1|, |z2|) < delta1 (m) and max(|x3|, |z3|) < delta2 (rad), with
    z1 = v x1 + mu1 x1', z2 = v x2 + mu1 x2', z3 = v x3 + mu2 x3'. ``errors`` (m, m, rad)
    and ``rates`` (m/s, m/s, rad/s) are 3-sequences of floats or of arrays (a batch).
    """
    z = sliding_variables(errors, rates, gains)
    translation = np.maximum.reduce([np.abs(errors[0]), np.abs(errors[1]),
                                     np.abs(z[0]), np.abs(z[1])])
    rotation = np.maximum(np.abs(errors[2]), np.abs(z[2]))
    return (translation < region.delta_translation) & (rotation < region.delta_rotation)
