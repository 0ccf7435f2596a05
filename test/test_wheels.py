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

"""Tests of omni_msgs_config.wheels against hand-computed cases."""

import math

import numpy as np
import pytest

from omni_msgs_config.numerics import ARRAY
from omni_msgs_config.params import WheelGeometry
from omni_msgs_config.wheels import WheelMapping

R, L = 0.08, 0.2125
S3 = math.sqrt(3.0)


def mapping(count=3, theta0=0.0, limit=20.0):
    return WheelMapping(WheelGeometry(count=count, first_wheel_angle=theta0,
                                      torque_limit=limit), R, L)


def test_single_wheel_force_directions():
    # theta = 0, 120, 240 deg: drive directions (-sin, cos) = (0, 1), (-s3/2, -1/2),
    # (s3/2, -1/2), lever arm L. One newton on wheel 1 alone (tau = R) gives u = (0, 1, L).
    wm = mapping()
    assert wm.generalized_forces((R, 0.0, 0.0)) == pytest.approx((0.0, 1.0, L))
    assert wm.generalized_forces((0.0, R, 0.0)) == pytest.approx((-S3 / 2, -0.5, L))
    assert wm.generalized_forces((0.0, 0.0, R)) == pytest.approx((S3 / 2, -0.5, L))


def test_inverse_by_hand():
    # f_i = (2/3)(-sin theta_i u1 + cos theta_i u2) + u3/(3L) (docs/paper/reading.md).
    # u = (1, 0, 0): f = (0, -1/s3, 1/s3); u = (0, 1, 0): f = (2/3, -1/3, -1/3);
    # u = (0, 0, 3L): f = (1, 1, 1).
    wm = mapping()
    assert wm.torques((1.0, 0.0, 0.0)) == pytest.approx((0.0, -R / S3, R / S3))
    assert wm.torques((0.0, 1.0, 0.0)) == pytest.approx((2 * R / 3, -R / 3, -R / 3))
    assert wm.torques((0.0, 0.0, 3 * L)) == pytest.approx((R, R, R))


def test_rotated_layout_rotates_the_inverse():
    # theta0 = 90 deg: wheel 1 drives along (-1, 0), so u = (-1, 0, 0) is f = (2/3, ...).
    wm = mapping(theta0=math.pi / 2)
    tau = wm.torques((-1.0, 0.0, 0.0))
    assert tau[0] == pytest.approx(2 * R / 3)
    assert wm.generalized_forces(tau) == pytest.approx((-1.0, 0.0, 0.0))


def test_saturation_clips_each_wheel():
    wm = mapping(limit=20.0)
    assert wm.saturate((25.0, -30.0, 5.0)) == (20.0, -20.0, 5.0)
    batch = wm.saturate((np.array([25.0, 1.0]), np.array([-30.0, -1.0]), np.array([0.0, 21.0])),
                        ARRAY)
    np.testing.assert_array_equal(np.vstack(batch), [[20, 1], [-20, -1], [0, 20]])


def test_four_wheels_use_minimum_norm_torques():
    # Four wheels at 0, 90, 180, 270 deg: u = (1, 0, 0) is carried by wheels 2 and 4
    # (directions (-1, 0) and (1, 0)) with f = (0, -1/2, 0, 1/2): the least-norm solution.
    wm = mapping(count=4)
    tau = wm.torques((1.0, 0.0, 0.0))
    assert tau == pytest.approx((0.0, -R / 2, 0.0, R / 2), abs=1e-15)
    assert wm.generalized_forces(tau) == pytest.approx((1.0, 0.0, 0.0))


def test_round_trip_for_random_forces():
    wm = mapping(theta0=0.3)
    rng = np.random.default_rng(1)
    for u in rng.normal(size=(20, 3)):
        assert wm.generalized_forces(wm.torques(tuple(u))) == pytest.approx(tuple(u))


@pytest.mark.parametrize('count', [3, 4, 5, 6, 8])
@pytest.mark.parametrize('theta0', [0.0, 0.3, -math.pi / 2, math.pi])
def test_closed_form_inverse_equals_an_svd_pseudo_inverse(count, theta0):
    # Second implementation: numpy's SVD pseudo-inverse of B (columns (-sin, cos, L)).
    # The closed form is exact algebra; the SVD's own rounding is a few 1e-16 here.
    wm = mapping(count=count, theta0=theta0)
    angles = theta0 + 2.0 * np.pi * np.arange(count) / count
    b = np.vstack([-np.sin(angles), np.cos(angles), np.full(count, L)])
    np.testing.assert_allclose(wm.torque_rows, R * np.linalg.pinv(b), rtol=0, atol=1e-15)
    np.testing.assert_allclose(wm.force_rows, b / R, rtol=0, atol=1e-14)


def test_torque_rows_are_built_without_numpy(monkeypatch):
    # The rows must not come from numpy kernels, whose last bits depend on the CPU's SIMD
    # level (docs/reference/reproducibility.md): with numpy's linalg and trigonometry broken the
    # mapping still builds, to the same bits.
    before = mapping(theta0=0.3).torque_rows

    def broken(*args, **kwargs):
        raise AssertionError('numpy used by the wheel mapping')

    for name in ('sin', 'cos', 'vstack', 'arange'):
        monkeypatch.setattr(np, name, broken)
    monkeypatch.setattr(np.linalg, 'pinv', broken)
    assert mapping(theta0=0.3).torque_rows == before
