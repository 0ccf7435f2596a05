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

"""Reference trajectories (3) with the derivative bounds Theorem 1 needs.

They live beside the parameters rather than in the plant package because both sides use
them: the reference publisher and the simulator sample them, and the controller's
Theorem 1 tool needs their bounds |d/dt ref| <= ref1_max, |d2/dt2 ref| <= ref2_max
(docs/paper/reading.md, "Theorem 1": the printed bounds after (3) are bounds on derivatives).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .params import ReferenceSpec


class ReferenceSample(NamedTuple):
    """Pose (xi0, eta0, psi0), its rates and its accelerations at one time, odom frame."""

    position: tuple
    velocity: tuple
    acceleration: tuple


class DerivativeBounds(NamedTuple):
    """Bounds of Theorem 1 on the reference: first (``*1``) and second (``*2``) derivatives."""

    xi1: float
    eta1: float
    psi1: float
    xi2: float
    eta2: float
    psi2: float


_new_sample = tuple.__new__


class Reference:
    """A reference pose trajectory; heading psi0(t) = yaw_rate * t + initial_yaw."""

    def __init__(self, spec: ReferenceSpec):
        self.spec = spec
        # Unpacked once: sample() runs every control period of a simulation.
        self._centre = tuple(spec.centre)
        self._rate = self._heading_rate()
        self._yaw0 = spec.initial_yaw
        self._r, self._w = spec.radius, spec.omega

    def _path(self, t: float):
        """Return x, y, x', y', x'', y'' of the path at time t (relative to the centre)."""
        raise NotImplementedError

    def _path_bounds(self):
        """Return (x'max, y'max, x''max, y''max) of the path."""
        raise NotImplementedError

    def extent(self) -> tuple:
        """Return (x, y) half-widths of the path about the centre, m (attained)."""
        raise NotImplementedError

    def _heading_rate(self) -> float:
        return self.spec.yaw_rate

    def sample(self, t: float) -> ReferenceSample:
        """Return the position, velocity and acceleration of the reference at ``t`` (s)."""
        x, y, dx, dy, ddx, ddy = self._path(t)
        cx, cy = self._centre
        rate = self._rate
        # tuple.__new__ skips the NamedTuple's Python-level constructor (hot path).
        return _new_sample(ReferenceSample, ((cx + x, cy + y, rate * t + self._yaw0),
                                             (dx, dy, rate), (ddx, ddy, 0.0)))

    def bounds(self) -> DerivativeBounds:
        """Return derivative bounds for Theorem 1 (tight: each is reached on the trajectory)."""
        dx, dy, ddx, ddy = self._path_bounds()
        return DerivativeBounds(dx, dy, abs(self._heading_rate()), ddx, ddy, 0.0)


class Circle(Reference):
    """Circle (26): xi0 = r sin(wt), eta0 = -r cos(wt), psi0 = varpi t + psi_init."""

    def _path(self, t):
        r, w = self._r, self._w
        s, c = math.sin(w * t), math.cos(w * t)
        rw, rww = r * w, r * w * w
        return r * s, -r * c, rw * c, rw * s, -rww * s, rww * c

    def _path_bounds(self):
        r, w = self.spec.radius, abs(self.spec.omega)
        return r * w, r * w, r * w * w, r * w * w

    def extent(self):
        return self.spec.radius, self.spec.radius


class FigureEight(Reference):
    """Lemniscate of Gerono: xi0 = a sin(wt), eta0 = (a/2) sin(2wt)."""

    def _path(self, t):
        a, w = self._r, self._w
        s1, c1 = math.sin(w * t), math.cos(w * t)
        s2, c2 = math.sin(2 * w * t), math.cos(2 * w * t)
        return (a * s1, 0.5 * a * s2, a * w * c1, a * w * c2, -a * w * w * s1,
                -2.0 * a * w * w * s2)

    def _path_bounds(self):
        a, w = self.spec.radius, abs(self.spec.omega)
        return a * w, a * w, a * w * w, 2.0 * a * w * w

    def extent(self):
        return self.spec.radius, 0.5 * self.spec.radius


class ConstantPose(Reference):
    """Hold the pose (centre, initial_yaw): set-point regulation."""

    def _path(self, t):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0

    def _path_bounds(self):
        return 0.0, 0.0, 0.0, 0.0

    def extent(self):
        return 0.0, 0.0

    def _heading_rate(self):
        return 0.0


REFERENCE_TYPES = {'circle': Circle, 'figure_eight': FigureEight, 'constant': ConstantPose}


def make_reference(spec: ReferenceSpec) -> Reference:
    """Return the reference that ``spec.type`` names."""
    return REFERENCE_TYPES[spec.type](spec)
