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

"""TrajectoryReference: Hermite interpolation, hold, yaw unwrapping, validation.

Expected values: closed forms. A cubic Hermite segment reproduces any cubic exactly
when given its positions and derivatives at the ends, so a cubic path is the exact
check; the circle (26) checks the ~h^4 error the issue quotes.
"""

import math

import pytest

from omni_msgs_config.params import ReferenceSpec
from omni_msgs_config.references import Circle
from omni_msgs_config.trajectory import (NON_INCREASING_TIME, NOT_FINITE, TrajectoryError,
                                         TrajectoryReference, UNEQUAL_SIZES)

MS = 1_000_000


def cubic(t):
    """p(t) = 1 + 2t - t^2 + 0.5 t^3 and its derivatives (per axis, same for all)."""
    return 1 + 2 * t - t * t + 0.5 * t ** 3, 2 - 2 * t + 1.5 * t * t, -2 + 3 * t


def cubic_points(times_s):
    return [(cubic(t)[0],) * 3 for t in times_s], [(cubic(t)[1],) * 3 for t in times_s]


def test_hermite_reproduces_a_cubic_exactly():
    times = [0.0, 0.3, 0.5, 1.2]
    pos, vel = cubic_points(times)
    traj = TrajectoryReference(0, [int(t * 1e9) for t in times], pos, vel)
    for t in (0.1, 0.3, 0.41, 0.77, 1.19):
        sample = traj.sample(int(round(t * 1e9)))
        p, v, a = cubic(t)
        assert sample.position[0] == pytest.approx(p, abs=1e-12)
        assert sample.velocity[1] == pytest.approx(v, abs=1e-12)
        assert sample.acceleration[0] == pytest.approx(a, abs=1e-9)  # from the cubic


def test_absolute_time_uses_the_start_stamp():
    pos, vel = cubic_points([0.0, 1.0])
    traj = TrajectoryReference(5_000 * MS, [0, 1000 * MS], pos, vel)
    assert traj.sample(5_500 * MS).position[0] == pytest.approx(cubic(0.5)[0], abs=1e-12)
    assert traj.end_ns == 6_000 * MS


def test_hold_after_last_and_before_first():
    traj = TrajectoryReference(0, [10 * MS, 20 * MS], [(1, 2, 3), (4, 5, 6)],
                               [(1, 1, 1), (2, 2, 2)])
    after = traj.sample(25 * MS)
    assert after.position == (4.0, 5.0, 6.0) and after.velocity == (0.0, 0.0, 0.0)
    at_end = traj.sample(20 * MS)
    assert at_end.velocity == (2.0, 2.0, 2.0)  # the point itself, not the hold
    before = traj.sample(0)
    assert before.position == (1.0, 2.0, 3.0) and before.velocity == (0.0, 0.0, 0.0)


def test_circle_on_a_10ms_grid_within_1e_9():
    circle = Circle(ReferenceSpec())
    traj = TrajectoryReference.from_reference(circle, 0, 10 * MS, 301)
    worst_p = worst_v = 0.0
    for k in range(0, 3000, 7):
        t_ns = k * MS
        exact, got = circle.sample(t_ns * 1e-9), traj.sample(t_ns)
        worst_p = max(worst_p, *(abs(a - b) for a, b in zip(exact.position, got.position)))
        worst_v = max(worst_v, *(abs(a - b) for a, b in zip(exact.velocity, got.velocity)))
    # Error bounds of cubic Hermite interpolation (e.g. Birkhoff & Priver 1967):
    # |f - p| <= h^4/384 max|f''''| and |f' - p'| <= sqrt(3)/216 h^3 max|f''''|, with
    # h = 0.01 s and max|f''''| = r omega^4 = 0.2048 m/s^4: 5.33e-12 m and 1.64e-9 m/s.
    # Both are nearly attained (the circle's f'''' is extremal at some samples).
    d4 = 0.5 * 0.8 ** 4
    assert worst_p <= 1.001 * 0.01 ** 4 / 384 * d4
    assert worst_v <= 1.001 * math.sqrt(3) / 216 * 0.01 ** 3 * d4


def test_yaw_is_unwrapped_between_points():
    # Yaw 3.0 then -3.0 (wrapped): the short way is +0.283 rad, through pi.
    traj = TrajectoryReference(0, [0, 1000 * MS], [(0, 0, 3.0), (0, 0, -3.0)],
                               [(0, 0, 0), (0, 0, 0)])
    assert traj.positions[1][2] == pytest.approx(2 * math.pi - 3.0)
    mid = traj.sample(500 * MS).position[2]
    assert mid == pytest.approx(math.pi)  # half way, by symmetry of the Hermite basis


@pytest.mark.parametrize('kwargs, cause', [
    ({'velocities': [(0, 0, 0)]}, UNEQUAL_SIZES),
    ({'accelerations': [(0, 0, 0)]}, UNEQUAL_SIZES),
    ({'times': [0, 0]}, NON_INCREASING_TIME),
    ({'times': [10, 5]}, NON_INCREASING_TIME),
    ({'positions': [(0, 0, 0), (math.nan, 0, 0)]}, NOT_FINITE),
    ({'velocities': [(0, 0, 0), (0, math.inf, 0)]}, NOT_FINITE),
])
def test_defects_are_named_and_sampling_refuses(kwargs, cause):
    args = {'times': [0, 10], 'positions': [(0, 0, 0), (1, 1, 1)],
            'velocities': [(0, 0, 0), (0, 0, 0)], 'accelerations': ()}
    args.update(kwargs)
    traj = TrajectoryReference(0, args['times'], args['positions'], args['velocities'],
                               args['accelerations'])
    assert not traj.valid and traj.cause == cause and traj.defect
    with pytest.raises(TrajectoryError):
        traj.sample(0)


def test_given_accelerations_are_interpolated_linearly():
    traj = TrajectoryReference(0, [0, 10 * MS], [(0, 0, 0), (0, 0, 0)],
                               [(0, 0, 0), (0, 0, 0)], [(1, 2, 3), (3, 4, 5)])
    assert traj.sample(5 * MS).acceleration == pytest.approx((2, 3, 4))


# --- plausibility: what interpolation can produce is bounded -----------------------

@pytest.mark.parametrize('positions, velocities, times, what', [
    # The attack: a yaw rate of 1e308, and 1e300 over a 2e9 s segment.
    ([(0, 0, 0), (0, 0, 1)], [(0, 0, 1e308), (0, 0, 1e308)], [0, 10 ** 7], 'velocities'),
    ([(0, 0, 0), (0, 0, 1)], [(0, 0, 1e300), (0, 0, 0)], [0, 2 * 10 ** 18], 'velocities'),
    ([(0, 0, 0), (2e6, 0, 0)], [(0, 0, 0), (0, 0, 0)], [0, 10 ** 9], 'positions'),
    # A segment longer than MAX_SEGMENT_S (1e6 s), every value small.
    ([(0, 0, 0), (1, 0, 0)], [(0, 0, 0), (0, 0, 0)], [0, 2 * 10 ** 15], 'time_from_start'),
])
def test_implausible_trajectories_are_rejected(positions, velocities, times, what):
    traj = TrajectoryReference(0, times, positions, velocities)
    assert not traj.valid and traj.cause == 'implausible' and what in traj.defect


def test_accelerations_are_bounded_too():
    traj = TrajectoryReference(0, [0, 10 ** 9], [(0, 0, 0)] * 2, [(0, 0, 0)] * 2,
                               [(0, 0, 0), (2e4, 0, 0)])
    assert traj.cause == 'implausible' and 'accelerations' in traj.defect


def test_the_worst_plausible_segment_interpolates_to_finite_values():
    # Largest positions and speeds, opposite signs, over the shortest (1 ns) and the
    # longest (1e6 s) segment: by the Hermite bounds every sample must stay finite.
    p, v = 1.0e6, 1.0e2
    for h_ns in (1, 10 ** 15):
        traj = TrajectoryReference(0, [0, h_ns], [(p, -p, 3.0), (-p, p, -3.0)],
                                   [(v, -v, v), (-v, v, -v)])
        assert traj.valid
        for k in range(11):
            sample = traj.sample(h_ns * k // 10)
            values = sample.position + sample.velocity + sample.acceleration
            assert all(math.isfinite(x) for x in values), (h_ns, k, sample)


def _problem(**fields):
    from omni_msgs_config.references import make_reference
    from omni_msgs_config.trajectory import reference_problem
    return reference_problem(make_reference(ReferenceSpec(**fields)))


def test_a_plausible_reference_has_no_problem_up_to_the_limits_inclusive():
    # By hand: circle speed r w, acceleration r w^2; figure-eight (a, a/2) half-widths,
    # speeds a w, accelerations a w^2 and 2 a w^2.
    assert _problem() is None  # r = 0.5, w = 0.8: 0.4 m/s, 0.32 m/s^2
    assert _problem(radius=125.0, omega=0.8) is None  # r w = 100 m/s exactly
    assert _problem(radius=1.0, omega=100.0) is None  # r w^2 = 1e4 m/s^2 exactly
    assert _problem(type='figure_eight', radius=0.5, omega=100.0) is None  # 2 a w^2 = 1e4
    assert _problem(radius=0.5, centre=(999_999.5, 0.0)) is None  # |x| <= 1e6 m exactly
    assert _problem(type='figure_eight', radius=0.5, centre=(0.0, 999_999.75)) is None
    assert _problem(yaw_rate=100.0) is None
    # A constant pose uses neither omega nor the yaw rate (its heading is fixed).
    assert _problem(type='constant', omega=1e300, yaw_rate=1e300, radius=1e300) is None


@pytest.mark.parametrize('fields, named', [
    ({'radius': 125.001, 'omega': 0.8}, "|xi'| up to 100.001"),
    ({'type': 'figure_eight', 'radius': 0.6, 'omega': 100.0}, "|eta''| up to 12000"),
    ({'radius': 0.6, 'centre': (999_999.5, 0.0)}, '|x| up to 1e+06 m'),
    ({'radius': 0.5, 'centre': (0.0, 999_999.75)}, '|y| up to 1e+06 m'),  # circle: r, not r/2
    ({'yaw_rate': -100.5}, "|psi'| up to 100.5"),
    ({'radius': 1e300}, '|x| up to 1e+300 m'),
    ({'centre': (-1.7976931348623157e308, 0.0)}, '|x| up to 1.79769e+308 m'),
    # Radius 0: every bound is 0 whatever omega, yet sin(omega t) is computed.
    ({'radius': 0.0, 'omega': 1.7976931348623157e308}, 'omega 1.79769e+308 rad/s'),
    ({'omega': 1e300}, 'omega 1e+300 rad/s'),
])
def test_an_implausible_reference_is_named_with_its_bound(fields, named):
    problem = _problem(**fields)
    assert problem is not None and named in problem and 'plausibility limit' in problem


def test_the_refused_omega_is_one_that_cannot_be_sampled():
    # Why radius 0 does not make omega harmless: the path's sine overflows past t = 1 s.
    from omni_msgs_config.references import make_reference
    reference = make_reference(ReferenceSpec(radius=0.0, omega=1.7976931348623157e308))
    with pytest.raises(ValueError, match='math domain error'):
        reference.sample(2.0)
