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

"""Tests of the scalar/array arithmetic namespaces."""

import math

import numpy as np
import pytest

from omni_msgs_config.numerics import ARRAY, SCALAR


@pytest.mark.parametrize('angle, wrapped', [
    (0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi),
    (4.0, 4.0 - 2 * math.pi), (-4.0, -4.0 + 2 * math.pi), (100.0, 100.0 - 32 * math.pi),
])
def test_wrap_to_half_open_interval(angle, wrapped):
    assert SCALAR.wrap(angle) == pytest.approx(wrapped, abs=1e-12)
    assert ARRAY.wrap(np.array([angle]))[0] == pytest.approx(wrapped, abs=1e-12)
    assert -math.pi < SCALAR.wrap(angle) <= math.pi


def test_sign_and_clip_agree():
    values = [-2.0, -0.0, 0.0, 1e-300, 3.0]
    assert [SCALAR.sign(v) for v in values] == list(ARRAY.sign(np.array(values)))
    assert [SCALAR.clip(v, -1, 1) for v in values] == list(ARRAY.clip(np.array(values), -1, 1))


def test_array_clip_is_numpy_clip_bit_for_bit():
    # numpy.clip is the second implementation: same values, signed zeros, NaN and infinities.
    values = np.array([-np.inf, -3.0, -1.0, -0.5, -0.0, 0.0, 1e-300, 0.999999, 1.0, 7.0,
                       np.inf, np.nan])
    got, expected = ARRAY.clip(values, -1.0, 1.0), np.clip(values, -1.0, 1.0)
    assert np.array_equal(got, expected, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(expected))
    bounds = np.array([0.5, 2.0, -0.0, 3.0, 0.25, 0.1, 0.0, 1.0, 4.0, 5.0, 6.0, 7.0])
    assert np.array_equal(ARRAY.clip(values, -bounds, bounds), np.clip(values, -bounds, bounds),
                          equal_nan=True)
