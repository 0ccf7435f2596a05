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

"""Arithmetic that serves one run (Python floats) and a batch of runs (numpy arrays) alike.

Model (2) and relay law (7) are written once, on tuples of components, and take one of
these namespaces for the few functions that differ between ``math`` and ``numpy``: a
single run stays in fast float arithmetic and a Monte Carlo batch vectorizes, with the
same code.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

TWO_PI = 2.0 * math.pi


def _wrap_scalar(angle: float) -> float:
    """Wrap to (-pi, pi]."""
    wrapped = math.remainder(angle, TWO_PI)
    return math.pi if wrapped == -math.pi else wrapped


def _wrap_array(angle):
    """Wrap to (-pi, pi] elementwise."""
    wrapped = np.remainder(np.asarray(angle) + math.pi, TWO_PI) - math.pi
    return np.where(wrapped == -math.pi, math.pi, wrapped)


def _sign_scalar(value: float) -> float:
    """Return the relay sign: +1, -1, and 0 at 0 (as numpy.sign)."""
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


def _clip_scalar(value: float, low: float, high: float) -> float:
    return low if value < low else (high if value > high else value)


def _clip_array(value, low, high):
    """``numpy.clip`` elementwise (the same bits, NaN kept), without its Python wrappers.

    np.clip dispatches through two Python layers to the same min(max(value, low), high);
    the ufuncs directly cost half its 2.7 us per call (a batch clips three torques per
    control period).
    """
    return np.minimum(np.maximum(value, low), high)


SCALAR = SimpleNamespace(cos=math.cos, sin=math.sin, sign=_sign_scalar, wrap=_wrap_scalar,
                         clip=_clip_scalar)
ARRAY = SimpleNamespace(cos=np.cos, sin=np.sin, sign=np.sign, wrap=_wrap_array,
                        clip=_clip_array)

wrap_angle = _wrap_scalar
