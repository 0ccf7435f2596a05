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

"""Traction of each law against mu*N: the figures of issue 18 by hand, a brute force check.

Hand: kappa = n k2 / (R Ra) = 14 * 0.0364 / (0.08 * 1.11) = 5.7387 N/V, so the default
sigma = (30, 30, 5) V is (172.16, 172.16, 28.69) N, N, N*m ("about 172 N per axis"). The
largest wheel force is (2/3) sqrt(2) 172.16 + 28.69 / (3 * 0.2125) = 162.31 + 45.01 =
207.33 N, or 16.59 N*m at R = 0.08 m ("up to 16.6 N*m"). The traction is
1 * 20 * 9.81 / 3 = 65.4 N per wheel ("about 65 N").
Second implementation: ``WheelMapping.torques`` of the relay's output over a grid of
headings and the 8 sign patterns; and a simulated feed-forward run stays within its bound.
"""

import itertools
import json
import math

import pytest

from omni_msgs_config.params import Config
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller import check_gains
from omni_relay_controller.traction import traction_report

KAPPA = 14.0 * 0.0364 / (0.08 * 1.11)
SIGMA = 30.0 * KAPPA  # N, translation
SIGMA3 = 5.0 * KAPPA  # N*m, yaw
RELAY_FORCE = (2.0 / 3.0) * math.sqrt(2.0) * SIGMA + SIGMA3 / (3.0 * 0.2125)
TRACTION = 1.0 * 20.0 * 9.81 / 3.0


def test_the_issues_figures_by_hand():
    report = traction_report(Config())
    assert SIGMA == pytest.approx(172.16, abs=0.01)
    assert report.normal_force == pytest.approx(65.4, abs=1e-9)
    assert report.traction == pytest.approx(TRACTION, rel=1e-12)
    relay = report.of('relay')
    assert relay.force == pytest.approx(207.33, abs=0.01)
    assert relay.force == pytest.approx(RELAY_FORCE, rel=1e-12)
    assert relay.torque == pytest.approx(16.59, abs=0.01)
    assert relay.applied_force == relay.force  # 16.6 N*m is under the 20 N*m limit
    assert relay.attained and relay.fits is False
    # |f_i| <= sigma_i with equality outside the layer: the same maximum.
    assert report.of('boundary_layer').force == relay.force
    assert 'relay' in report.exceeded and 'boundary_layer' in report.exceeded
    for law in ('super_twisting', 'computed_torque_pd'):
        entry = report.of(law)
        assert entry.force is None and entry.fits is None
        assert 'not bounded a priori' in entry.basis
    line = report.line()
    assert line.startswith('WARNING: traction (not a condition of Theorem 1)')
    assert 'mu*N = 65.4 N' in line and 'relay* 207.3 N (16.59 N*m) exceeds it' in line
    assert 'super_twisting not bounded a priori' in line and '\n' not in line


def test_relay_maximum_is_the_brute_force_over_headings_and_sign_patterns():
    config = Config()
    wheels = WheelMapping.from_config(config)
    best = 0.0
    for k in range(3600):
        psi = 2.0 * math.pi * k / 3600
        c, s = math.cos(psi), math.sin(psi)
        for s1, s2, s3 in itertools.product((-1.0, 1.0), repeat=3):
            f1, f2 = s1 * SIGMA, s2 * SIGMA
            # (7): the world force rotated into the body frame by -psi; u3 as it is.
            u = (c * f1 + s * f2, -s * f1 + c * f2, s3 * SIGMA3)
            best = max(best, max(abs(t) for t in wheels.torques(u)) / wheels.wheel_radius)
    force = traction_report(config).of('relay').force
    assert best <= force * (1 + 1e-12)
    assert best >= force * (1 - 1e-5)  # a 0.1 degree grid comes within 1e-5 of it


def test_torque_limit_and_friction_decide_what_fits():
    limited = traction_report(Config().replace(wheels={'torque_limit': 10.0}))
    relay = limited.of('relay')
    assert relay.force == pytest.approx(RELAY_FORCE, rel=1e-12)
    assert relay.applied_force == pytest.approx(10.0 / 0.08, rel=1e-12)  # 125 N still > 65 N
    assert relay.fits is False
    grippy = traction_report(Config().replace(plant={'floor_friction': 4.0}))
    assert grippy.traction == pytest.approx(4.0 * TRACTION, rel=1e-12)
    assert grippy.of('relay').fits is True  # 207 N <= 262 N
    assert not grippy.exceeded and not grippy.line().startswith('WARNING')


def test_feedforward_bound_holds_along_a_simulated_run():
    from omni_sim_plant.offline_simulator import simulate
    config = Config().replace(law={'name': 'feedforward_relay'})
    entry = traction_report(config).of('feedforward_relay')
    assert not entry.attained and entry.fits is None  # a bound above mu*N: it may slip
    run = simulate(config, duration=2.0)
    largest = abs(run.torques).max() / config.robot.wheel_radius
    assert 0.5 * entry.force < largest <= entry.force


def test_check_gains_prints_the_warning_with_its_exit_code_unchanged(capsys):
    code = check_gains.main([])
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith('WARNING: traction (not a condition of Theorem 1)')
    assert code == check_gains.EXIT_OK  # the default gains satisfy Theorem 1
    assert check_gains.main(['--json']) == code
    captured = capsys.readouterr()
    json.loads(captured.out)  # stdout stays JSON; the warning goes to stderr
    assert captured.err.startswith('WARNING: traction')
