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

"""Wheel mapping: generalized forces u <-> wheel-shaft torques tau (docs/paper/reading.md, 4).

Wheel i sits at body angle theta_i = theta0 + 2*pi*i/N at distance L and drives along
d_i = (-sin theta_i, cos theta_i), so its traction force f_i contributes
(-sin theta_i, cos theta_i, L) * f_i to u = (u1, u2, u3): body-frame forces and yaw
torque. With f_i = tau_i / R this gives u = B tau / R. For N = 3 B is square and
invertible; for N > 3 the minimum-norm torques (pseudo-inverse) are used.

The inverse is written in closed form, not computed by ``numpy.linalg.pinv``: for N >= 3
equally spaced wheels the sums of sin^2 and cos^2 over the wheel angles are N/2 and the
cross sums vanish, so B B^T = diag(N/2, N/2, N L^2) and B^+ = B^T diag(2/N, 2/N, 1/(N L^2)):

    f_i = (2/N) (-sin theta_i u1 + cos theta_i u2) + u3 / (N L).

Every entry is one libm sin or cos and a few correctly rounded operations, so the rows
are the same on every CPU whose libm gives the same sin and cos
(docs/reference/reproducibility.md).
An SVD through LAPACK, and numpy's SIMD sin and cos, give last bits that depend on the
kernels the CPU selects: they moved every replayed torque by 1-3 ulp between machines.

The methods take and return tuples of components, floats for one sample or numpy
arrays for many, like model (2) in ``omni_sim_plant.dynamics``.
"""

from __future__ import annotations

import math
from operator import mul

from .numerics import SCALAR
from .params import WheelGeometry


class WheelMapping:
    """u = B f, f = tau / R, for ``geometry.count`` equally spaced wheels."""

    def __init__(self, geometry: WheelGeometry, wheel_radius: float, wheel_distance: float):
        self.geometry = geometry
        self.wheel_radius = R = float(wheel_radius)
        self.wheel_distance = L = float(wheel_distance)
        self.torque_limit = geometry.torque_limit
        n = geometry.count
        self.wheel_angles = tuple(geometry.first_wheel_angle + 2.0 * math.pi * i / n
                                  for i in range(n))
        directions = tuple((-math.sin(a), math.cos(a)) for a in self.wheel_angles)
        # Rows i of R B^+ (torque_rows) and rows j of B / R (force_rows), as float tuples:
        # cheaper than a numpy product for one 3-vector, and public for the simulator's
        # fused step. B^+ in closed form (module docstring).
        self.torque_rows = tuple((R * (2.0 / n) * dx, R * (2.0 / n) * dy, R / (n * L))
                                 for dx, dy in directions)
        self.force_rows = (tuple(dx / R for dx, _ in directions),
                           tuple(dy / R for _, dy in directions),
                           (L / R,) * n)

    @classmethod
    def from_config(cls, config) -> 'WheelMapping':
        """Build the mapping of a :class:`~omni_msgs_config.params.Config`'s robot."""
        return cls(config.wheels, config.robot.wheel_radius, config.robot.wheel_distance)

    def torques(self, u) -> tuple:
        """Unsaturated wheel-shaft torques tau = R B^+ u (N*m), one per wheel."""
        u1, u2, u3 = u
        return tuple(a * u1 + b * u2 + c * u3 for a, b, c in self.torque_rows)

    def saturate(self, tau, ops=SCALAR) -> tuple:
        """Clip each wheel torque to +-torque_limit, as a motor driver's current limit does."""
        limit = self.torque_limit
        clip = ops.clip
        return tuple([clip(t, -limit, limit) for t in tau])

    def generalized_forces(self, tau) -> tuple:
        """Generalized forces u = B tau / R (body-frame N, N and yaw N*m) from torques."""
        return tuple([sum(map(mul, row, tau)) for row in self.force_rows])
