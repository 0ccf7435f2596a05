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

"""Tests of the references: closed forms, derivatives by finite differences, bounds."""

import math

import numpy as np
import pytest

from omni_msgs_config.params import ReferenceSpec
from omni_msgs_config.references import make_reference


def finite_difference_check(reference, times, step=1e-5):
    for t in times:
        before, now, after = (reference.sample(t + d) for d in (-step, 0.0, step))
        velocity = (np.array(after.position) - np.array(before.position)) / (2 * step)
        acceleration = (np.array(after.velocity) - np.array(before.velocity)) / (2 * step)
        assert now.velocity == pytest.approx(tuple(velocity), abs=1e-7)
        assert now.acceleration == pytest.approx(tuple(acceleration), abs=1e-7)


def test_circle_26_closed_form():
    # (26): xi0 = r sin(wt), eta0 = -r cos(wt), psi0 = varpi t; r = 0.5, w = 0.8.
    ref = make_reference(ReferenceSpec())
    t = 1.3
    s = ref.sample(t)
    assert s.position == pytest.approx((0.5 * math.sin(1.04), -0.5 * math.cos(1.04),
                                        math.pi / 6 * 1.3))
    assert s.velocity[2] == pytest.approx(math.pi / 6)
    finite_difference_check(ref, np.linspace(0, 10, 7))


def test_circle_bounds_are_the_printed_derivative_bounds():
    # docs/paper/reading.md: xi1 = eta1 = r w = 0.4, xi2 = eta2 = r w^2 = 0.32, psi1 = pi/6,
    # psi2 = 0.
    bounds = make_reference(ReferenceSpec()).bounds()
    assert bounds == pytest.approx((0.4, 0.4, math.pi / 6, 0.32, 0.32, 0.0))


@pytest.mark.parametrize('kind', ['circle', 'figure_eight', 'constant'])
def test_bounds_hold_and_are_reached(kind):
    spec = ReferenceSpec(type=kind, radius=0.7, omega=-1.1, yaw_rate=0.3, centre=(1.0, -2.0))
    ref = make_reference(spec)
    samples = [ref.sample(t) for t in np.linspace(0, 2 * math.pi / 1.1, 2001)]
    vel = np.abs([s.velocity for s in samples]).max(axis=0)
    acc = np.abs([s.acceleration for s in samples]).max(axis=0)
    b = ref.bounds()
    observed = (vel[0], vel[1], vel[2], acc[0], acc[1], acc[2])
    assert all(o <= bound + 1e-12 for o, bound in zip(observed, b))
    assert observed == pytest.approx(tuple(b), abs=1e-4)
    finite_difference_check(ref, [0.0, 0.9, 2.5])


def test_figure_eight_crosses_its_centre():
    # Gerono: xi0 = a sin(wt), eta0 = (a/2) sin(2wt) passes the centre at wt = 0 and pi.
    ref = make_reference(ReferenceSpec(type='figure_eight', radius=1.0, omega=1.0))
    assert ref.sample(math.pi).position[:2] == pytest.approx((0.0, 0.0), abs=1e-12)
    assert ref.sample(math.pi / 2).position[:2] == pytest.approx((1.0, 0.0), abs=1e-12)


def test_constant_pose_holds():
    ref = make_reference(ReferenceSpec(type='constant', centre=(2.0, 3.0), initial_yaw=0.5))
    s = ref.sample(42.0)
    assert s.position == (2.0, 3.0, 0.5) and s.velocity == (0.0, 0.0, 0.0)
