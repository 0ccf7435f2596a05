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

"""The one control step (omni_relay_controller.control_step) and that every loop runs it.

"One copy" is shown by running one function: :func:`control_step.control_step` is
replaced by a wrapper that records its calls (or by one that commands a fixed torque),
and the offline simulator's loops, the batch, the Monte Carlo and the controller's core
must all go through it: every law evaluation is a call, and the torques they apply are
the ones it returns.
"""

import math

import numpy as np
import pytest

from omni_msgs_config.numerics import ARRAY, SCALAR
from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference, ReferenceSample
from omni_msgs_config.samples import OdometrySample
from omni_msgs_config.trajectory import TrajectoryReference
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller import control_step
from omni_relay_controller.control_step import StepResult, wheel_chain
from omni_relay_controller.laws.interface import ControlOutput
from omni_relay_controller.tracking import TrackingController
from omni_sim_plant.monte_carlo import run_monte_carlo
from omni_sim_plant.offline_simulator import simulate, simulate_batch

CONFIG = Config()
ZERO3 = (0.0, 0.0, 0.0)
REF = ReferenceSample(ZERO3, ZERO3, ZERO3)


class FixedLaw:
    """A law that commands a given u and records what it was called with."""

    name = 'fixed'

    def __init__(self, u):
        self.u = u
        self.calls = []

    def compute(self, state, reference, period_s, ops=SCALAR):
        self.calls.append((state, reference, period_s, ops))
        return ControlOutput(self.u, ZERO3, ZERO3, ZERO3)


# --- the step itself, against a hand calculation ---------------------------------------

def test_control_step_by_hand_maps_saturates_and_applies():
    # Section 4 robot: R = 0.08 m, L = 0.2125 m, wheels at 0, 120, 240 deg; limit 2 N*m.
    # Closed form tau_i = R ((2/3)(-sin th_i u1 + cos th_i u2) + u3 / (3 L)), u = (30, -60, 6):
    #   u3 / (3 L) = 6 / 0.6375 = 9.411765
    #   th = 0:   (2/3)(-60) + 9.411765 = -30.588235          -> tau = -2.447059 -> -2
    #   th = 120: (2/3)(-25.980762 + 30) + 9.411765 = 12.091257 -> tau = 0.967301
    #   th = 240: (2/3)(25.980762 + 30) + 9.411765 = 46.732272  -> tau = 3.738582 -> +2
    # Applied u = B tau / R: (sum -sin th tau, sum cos th tau, L sum tau) / R
    #   = ((-0.837707 + 1.732051) / 0.08, (-2 - 0.483650 - 1) / 0.08, 2.65625 * 0.967301)
    #   = (11.179297, -43.545632, 2.569393).
    config = CONFIG.replace(wheels={'torque_limit': 2.0})
    wheels = WheelMapping.from_config(config)
    law = FixedLaw((30.0, -60.0, 6.0))
    state = (0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    result = control_step.control_step(law, wheel_chain(wheels), state, REF, 0.004)
    assert isinstance(result, StepResult)
    assert result.output.u == (30.0, -60.0, 6.0)
    assert result.torques == pytest.approx((-2.0, 0.967301, 2.0), abs=1e-6)
    assert result.torques[0] == -2.0 and result.torques[2] == 2.0  # clipped exactly
    assert result.applied == pytest.approx((11.179297, -43.545632, 2.569393), abs=1e-5)
    # The law got the sample, the reference and the runner's period unchanged.
    assert law.calls == [(state, REF, 0.004, SCALAR)]


def test_control_step_is_the_closed_form_for_any_wheel_count():
    # Second implementation of the mapping, from the closed form with math's sin and cos.
    rng = np.random.default_rng(5)
    for count in (3, 4, 5):
        config = CONFIG.replace(wheels={'count': count, 'torque_limit': 4.0,
                                        'first_wheel_angle': 0.3})
        R, L = config.robot.wheel_radius, config.robot.wheel_distance
        angles = [0.3 + 2.0 * math.pi * i / count for i in range(count)]
        chain = wheel_chain(WheelMapping.from_config(config))
        for u in rng.uniform(-150.0, 150.0, (50, 3)).tolist():
            result = control_step.control_step(FixedLaw(tuple(u)), chain, ZERO3 * 2, REF, 0.0)
            raw = [R * ((2.0 / count) * (-math.sin(a) * u[0] + math.cos(a) * u[1])
                        + u[2] / (count * L)) for a in angles]
            tau = [max(-4.0, min(4.0, t)) for t in raw]
            assert result.torques == pytest.approx(tau, abs=1e-12)
            assert max(abs(t) for t in result.torques) <= 4.0
            applied = (sum(-math.sin(a) * t for a, t in zip(angles, tau)) / R,
                       sum(math.cos(a) * t for a, t in zip(angles, tau)) / R,
                       L * sum(tau) / R)
            assert result.applied == pytest.approx(applied, abs=1e-9)


def test_wheel_chain_matches_the_generic_mapping_bit_for_bit():
    wheels = WheelMapping.from_config(CONFIG.replace(wheels={'torque_limit': 10.0}))
    chain = wheel_chain(wheels)
    rng = np.random.default_rng(2)
    for u in rng.uniform(-300.0, 300.0, (500, 3)):
        u = tuple(u.tolist())
        tau = wheels.saturate(wheels.torques(u))
        assert chain(u) == (tau, wheels.generalized_forces(tau))


def test_array_step_equals_the_scalar_step_per_run():
    wheels = WheelMapping.from_config(CONFIG.replace(wheels={'torque_limit': 5.0}))
    u = (np.array([30.0, -2.0, 0.0]), np.array([-60.0, 1.0, 0.0]), np.array([6.0, 0.5, 0.0]))
    batch = control_step.control_step(FixedLaw(u), wheel_chain(wheels, ARRAY), None, REF,
                                      np.array([0.0, 0.001, 0.002]), ARRAY)
    for r in range(3):
        single = control_step.control_step(FixedLaw(tuple(float(c[r]) for c in u)),
                                           wheel_chain(wheels), None, REF, 0.0)
        assert tuple(float(t[r]) for t in batch.torques) == single.torques
        assert tuple(float(a[r]) for a in batch.applied) == single.applied


# --- every loop goes through it ---------------------------------------------------------

@pytest.fixture
def recorded(monkeypatch):
    """Replace control_step by a wrapper recording (ops, period_s) of each call."""
    calls = []
    original = control_step.control_step

    def recording(law, chain, state, reference, period_s, ops=SCALAR):
        calls.append((ops, period_s))
        return original(law, chain, state, reference, period_s, ops)

    monkeypatch.setattr(control_step, 'control_step', recording)
    return calls


def _fixed_torque(law, chain, state, reference, period_s, ops=SCALAR):
    """Replace the step: run the law, then command 1.5 N*m per wheel whatever it says."""
    out = law.compute(state, reference, period_s, ops)
    ones = tuple(np.ones_like(c) * 1.5 if ops is ARRAY else 1.5 for c in out.u)
    return StepResult(out, ones, ones)


ST = CONFIG.replace(law={'name': 'super_twisting'})


@pytest.mark.parametrize('defect_path', [False, True])
def test_the_single_run_goes_through_the_step(recorded, defect_path):
    run = simulate(ST, duration=0.05, control_rate=500.0, defect_path=defect_path)
    assert len(recorded) == len(run.t) == 25
    # The loop gives the law its period, 1/simulation rate, 0 on its first sample.
    assert [p for _, p in recorded] == [0.0] + [1.0 / 500.0] * 24
    assert all(ops is SCALAR for ops, _ in recorded)


def test_the_delayed_single_run_starts_the_law_with_period_zero(recorded):
    config = ST.replace(plant={'measurement_delay': 0.004})
    run = simulate(config, duration=0.05, control_rate=500.0)
    # Nothing has arrived for 2 periods (zero torque, no step), then one step a period.
    assert len(run.t) == 25 and [p for _, p in recorded] == [0.0] + [0.002] * 22
    assert np.all(run.torques[:2] == 0.0)


@pytest.mark.parametrize('delay', [None, 0.004, [0.0, 0.002, 0.004]])
def test_the_batch_goes_through_the_step(recorded, delay):
    simulate_batch(ST, [0.0, 1.0, -1.0], [0.0, 0.01, -0.01], [[0.3, -0.2, 0.3]] * 3,
                   [ZERO3] * 3, duration=0.05, control_rate=500.0, window=0.02,
                   measurement_delay=delay)
    if isinstance(delay, list):
        assert len(recorded) == 25
        periods = [np.broadcast_to(p, (3,)) for _, p in recorded]
        # Run r's law period is 0 until its first sample (k <= d_r), then 2 ms.
        for k, p in enumerate(periods):
            assert p.tolist() == [0.002 if k > d else 0.0 for d in (0, 1, 2)], k
    else:
        # A uniform delay of 2 periods: the law's first sample is the one of k = 2.
        uniform = 0 if delay is None else 2
        assert [p for _, p in recorded] == [0.0] + [0.002] * (24 - uniform)
    assert all(ops is ARRAY for ops, _ in recorded)


def test_the_monte_carlo_goes_through_the_step(recorded):
    run_monte_carlo(CONFIG, 4, seed=1, duration=0.1, window=0.05)
    assert recorded and all(ops is ARRAY for ops, _ in recorded)


def _controller_run(config, samples=10, period_ns=2_000_000):
    reference = make_reference(config.reference)
    grid = TrajectoryReference.from_reference(reference, 0, period_ns, samples + 1)
    ctl = TrackingController(config, odom_timeout_s=0.1)
    ctl.on_reference(grid, received_ns=0)
    commands = []
    for k in range(samples):
        pos, vel, _ = reference.sample(k * period_ns * 1e-9)
        state = tuple(p + e for p, e in zip(pos, (0.1, 0.1, 0.1))) + tuple(vel)
        commands.append(ctl.on_sample(OdometrySample(k * period_ns, state))[1])
    return ctl, commands


def test_the_tracking_controller_goes_through_the_step(recorded):
    ctl, commands = _controller_run(ST)
    assert all(c.engaged for c in commands)
    assert len(recorded) == ctl.engaged_commands == 10
    assert [p for _, p in recorded] == [0.0] + [0.002] * 9


def _batch_of_one():
    return simulate_batch(CONFIG, [0.0], [0.0], [CONFIG.simulation.initial_error], [ZERO3],
                          duration=0.02, window=0.01).final_position_error[0]


def test_every_loop_applies_the_torques_the_step_returns(monkeypatch):
    # With the step replaced, the loops' torques are the replacement's, wherever the law ran.
    unpatched = _batch_of_one()
    monkeypatch.setattr(control_step, 'control_step', _fixed_torque)
    run = simulate(CONFIG, duration=0.02)
    assert np.all(run.torques == 1.5)
    defects = simulate(CONFIG.replace(plant={'measurement_delay': 0.002}), duration=0.02)
    assert np.all(defects.torques[2:] == 1.5) and np.all(defects.torques[:2] == 0.0)
    # The batch has no torque record: its run moves as the single run under the same step.
    pushed = run.metrics(window=0.01 - 0.5e-3).final_position_error
    assert _batch_of_one() == pytest.approx(pushed, rel=1e-9)
    assert abs(unpatched - pushed) > 1e-4
    _, commands = _controller_run(CONFIG)
    assert all(c.torques == (1.5, 1.5, 1.5) for c in commands)
