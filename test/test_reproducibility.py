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

"""Tests of omni_relay_controller.reproducibility: the replay bound against an emulated machine.

Another machine's libm is emulated by moving every sin, cos and atan2 result one ulp up
or down (seeded), which is what glibc's FMA, non-FMA and aarch64 variants can do to each
other. Each law answers the same recorded odometry stream on this machine and on the
emulated one; the commands must agree within the documented bound, and a change the
bound must catch (one relay sign) must be caught. On x86-64 the regression bag is also
replayed with glibc's other libm itself: its ``glibc.cpu.hwcaps`` tunable hides AVX and
FMA from the variant selection, so sin and cos run glibc's SSE2 code.
"""

import dataclasses
import json
import math
import os
from pathlib import Path
import platform
import random
import subprocess
import sys

import numpy
import pytest

from omni_msgs_config import numerics
from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference
from omni_msgs_config.samples import OdometrySample
from omni_msgs_config.trajectory import TrajectoryReference
from omni_relay_controller.laws import _frame, LAW_NAMES
from omni_relay_controller.reproducibility import ULP_BOUND, ulp_distance
from omni_relay_controller.tracking import TrackingController
from omni_sim_plant.offline_simulator import simulate

PERIOD_NS = 1_000_000
LIBM = ('sin', 'cos', 'atan2')
ROOT = Path(__file__).resolve().parent.parent
REGRESSION_BAG = ROOT / 'test' / 'data' / 'section4_lockstep'
#: The x86-64 dynamic loader, which prints the CPU features glibc's selection uses.
LD_SO = Path('/lib64/ld-linux-x86-64.so.2')
#: glibc's selection without AVX, AVX2, FMA and FMA4: the libm of an older x86-64 CPU.
OLDER_X86_LIBM = 'glibc.cpu.hwcaps=-AVX2,-FMA,-AVX,-FMA4'


@pytest.fixture(scope='module')
def recorded_states():
    """Return a 2 s closed-loop run of the default config (relay law) as odometry states."""
    return [tuple(float(v) for v in row) for row in simulate(Config(), duration=2.0).state]


def commands_of(law_name, states):
    config = Config()
    config = dataclasses.replace(config, law=dataclasses.replace(config.law, name=law_name))
    grid = TrajectoryReference.from_reference(make_reference(config.reference), 0, PERIOD_NS,
                                              len(states) + 1)
    controller = TrackingController(config, odom_timeout_s=0.1)
    assert controller.on_reference(grid, received_ns=0).accepted
    torques = []
    for k, state in enumerate(states):
        _, command = controller.on_sample(OdometrySample(k * PERIOD_NS, state))
        assert command.engaged
        torques.append(command.torques)
    return torques


@pytest.fixture
def other_libm(monkeypatch):
    """Emulate another machine: every libm sin, cos, atan2 one ulp off, seeded direction."""
    rng = random.Random(20261217)

    def off_by_one_ulp(function):
        def other(*args):
            value = function(*args)
            return math.nextafter(value, math.inf if rng.random() < 0.5 else -math.inf)
        return other

    for name in LIBM:
        monkeypatch.setattr(math, name, off_by_one_ulp(getattr(math, name)))
    # The scalar namespaces hold the functions themselves, taken at import.
    for namespace in (numerics.SCALAR, _frame._SCALAR):
        for name in ('sin', 'cos'):
            monkeypatch.setattr(namespace, name, getattr(math, name))


@pytest.fixture(scope='module')
def here(recorded_states):
    return {law: commands_of(law, recorded_states) for law in LAW_NAMES}


@pytest.mark.parametrize('law', LAW_NAMES)
def test_every_law_stays_within_the_bound_on_another_libm(law, here, recorded_states,
                                                          other_libm):
    limit = Config().wheels.torque_limit
    there = commands_of(law, recorded_states)
    distances = [ulp_distance(a, b, limit) for a, b in zip(here[law], there)]
    # The emulation moved something: the test would pass vacuously otherwise.
    assert max(distances) > 0.0
    print(f"{law}: largest move {max(distances):g} ulp(torque_limit)")
    assert max(distances) <= ULP_BOUND, max(distances)


def test_the_same_machine_reproduces_every_bit(recorded_states, here):
    for law in LAW_NAMES:
        assert commands_of(law, recorded_states) == here[law]


def test_distance_is_counted_in_ulps_of_the_torque_limit():
    unit = math.ulp(20.0)  # 2**-48 = 3.55e-15 N*m
    assert unit == 2.0 ** -48
    assert ulp_distance((1.0, -2.0, 3.0), (1.0, -2.0, 3.0), 20.0) == 0.0
    assert ulp_distance((1.0, 0.0, 0.0), (1.0 + 3 * unit, 0.0, 0.0), 20.0) == \
        pytest.approx(3.0)
    assert ulp_distance((0.0,) * 3, (0.0, 0.0, -unit), 20.0) == 1.0
    assert ulp_distance((1.0, 2.0), (1.0, 2.0, 3.0), 20.0) == math.inf
    assert ulp_distance((math.nan,), (math.nan,), 20.0) == math.inf
    assert ulp_distance((math.inf,), (math.inf,), 20.0) == 0.0


def test_a_flipped_relay_sign_or_a_relative_error_of_1e_9_is_beyond_the_bound():
    limit = 20.0
    recorded = (7.8845663949211495, -4.096702388461562, -14.59019574996789)

    def within_bound(replayed):
        return ulp_distance(recorded, replayed, limit) <= ULP_BOUND
    assert within_bound(tuple(math.nextafter(t, 0.0) for t in recorded))
    assert not within_bound(tuple(t * (1 + 1e-9) for t in recorded))
    assert not within_bound((-recorded[0],) + recorded[1:])


def _glibc_active_features(env):
    """Return the lines of the CPU features glibc uses under ``env`` (None: not known)."""
    try:
        out = subprocess.run([str(LD_SO), '--list-diagnostics'], capture_output=True,
                             text=True, env=env, timeout=30)
    except OSError:
        return None
    lines = [line for line in out.stdout.splitlines() if '.active[' in line]
    return lines if out.returncode == 0 and lines else None


def test_the_regression_bag_replays_within_the_bound_with_glibcs_other_libm():
    """The bag recorded with glibc's FMA sin/cos, replayed with its SSE2 ones: tolerant.

    numpy is held to its baseline as well (NPY_DISABLE_CPU_FEATURES), so the replaying
    machine's provenance differs from the recording one's, as another CPU's would.
    """
    if platform.machine() != 'x86_64' or not LD_SO.exists():
        pytest.skip('glibc on x86-64 only')
    env = {**os.environ, 'GLIBC_TUNABLES': OLDER_X86_LIBM}
    here = _glibc_active_features(dict(os.environ))
    if here is None or _glibc_active_features(env) == here:
        pytest.skip('this glibc does not change its selection for the hwcaps tunable')
    found = numpy.show_config(mode='dicts')['SIMD Extensions'].get('found', [])
    env['NPY_DISABLE_CPU_FEATURES'] = ' '.join(
        [*os.environ.get('NPY_DISABLE_CPU_FEATURES', '').split(), *found])
    out = subprocess.run([sys.executable, '-m', 'omni_relay_controller.bags.replay_cli',
                          str(REGRESSION_BAG), '--deterministic'], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-1500:] + out.stderr[-1500:]
    summary = json.loads(out.stdout[:out.stdout.rindex('}') + 1])
    assert summary['mode'] == 'tolerant' and summary['compared'] == 2000
    assert summary['mismatched'] == 0 and summary['states_mismatched'] == 0
    assert summary['max_ulp_distance'] <= ULP_BOUND
    print(f"glibc's SSE2 libm: {summary['identical']} of 2000 commands bit identical, "
          f"largest move {summary['max_ulp_distance']:g} ulp(torque_limit)")
