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

"""What the laws of this package share: the world-to-body rotation of (7), exact wrapping.

``numerics.ARRAY.wrap`` (``remainder(a + pi, 2 pi) - pi``) can differ from the scalar
``math.remainder`` in the last bit; the sign of relay (7) hides that, a continuous law
does not. :func:`exact_ops` gives the array namespace an exact wrap instead:
``fmod(a, 2 pi)`` is exact, and shifting a result in (pi, 2 pi) by 2 pi is exact
(Sterbenz), so it equals ``math.remainder`` bit for bit.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from omni_msgs_config.numerics import ARRAY, SCALAR
from omni_relay_controller.laws.interface import ControlOutput

_new_output = tuple.__new__
_TWO_PI = 2.0 * math.pi


def _wrap_array_exact(angle):
    """Wrap to (-pi, pi] elementwise, bit-identical to the scalar wrap."""
    r = np.fmod(np.asarray(angle, dtype=float), _TWO_PI)
    r = np.where(r > math.pi, r - _TWO_PI, np.where(r < -math.pi, r + _TWO_PI, r))
    return np.where(r == -math.pi, math.pi, r)


_ARRAY_EXACT = SimpleNamespace(**{**vars(ARRAY), 'wrap': _wrap_array_exact,
                                  'sqrt': np.sqrt})
_SCALAR = SimpleNamespace(**{**vars(SCALAR), 'sqrt': math.sqrt})


def exact_ops(ops):
    """Return ``ops`` with a bit-exact wrap and a ``sqrt`` (SCALAR or ARRAY)."""
    return _SCALAR if ops is SCALAR or ops is _SCALAR else _ARRAY_EXACT


def body_output(fx, fy, u3, psi, errors, rates, sliding, ops) -> ControlOutput:
    """Return the ControlOutput of the world-frame force (fx, fy) and yaw torque u3 at psi.

    u1 = cos(psi) fx + sin(psi) fy, u2 = -sin(psi) fx + cos(psi) fy: the rotation relay
    law (7) applies, so model (2) (which rotates u back by psi) receives (fx, fy).
    """
    c, s = ops.cos(psi), ops.sin(psi)
    return _new_output(ControlOutput, ((c * fx + s * fy, -s * fx + c * fy, u3), errors,
                                       rates, sliding))
