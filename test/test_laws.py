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

"""The control laws behind one interface: hand-computed outputs, validation, closed loops.

Hand sample (used for every law): state (0.1, -0.2, 0, 0.3, 0, 0.1), reference position
(0, 0, 0), velocity (0.1, 0.1, 0.2), acceleration (0.5, -0.5, 0), gains v = 2,
mu1 = 0.5 s, mu2 = 0.25 s. Then the errors are x = (0.1, -0.2, 0), the rates
x' = (0.2, -0.1, -0.1) and (13) gives z1 = 2*0.1 + 0.5*0.2 = 0.3,
z2 = 2*(-0.2) + 0.5*(-0.1) = -0.45, z3 = 0 + 0.25*(-0.1) = -0.025. With psi = 0 the body
frame is the world frame, so u = (f1, f2, u3).
"""

import math

import numpy as np
import pytest

from omni_msgs_config.numerics import ARRAY
from omni_msgs_config.params import Config, ConfigError, ModelCoefficients, RelayGains
from omni_msgs_config.references import make_reference, ReferenceSample
from omni_msgs_config.samples import OdometrySample
from omni_msgs_config.trajectory import TrajectoryReference
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.laws import (boundary_layer_band, BoundaryLayerLaw,
                                        check_super_twisting, ComputedTorquePDLaw,
                                        FeedforwardRelayLaw, LAWS, make_law, moreno_osorio_k2_min,
                                        perturbation_rate_bounds, RelayLaw, SuperTwistingLaw)
from omni_relay_controller.laws.interface import (ControlLaw, ControlOutput,  # noqa: F401
                                                  sigma_generalized, sliding_variables,
                                                  tracking_errors)
from omni_relay_controller.tracking import TrackingController
from omni_sim_plant.offline_simulator import relay_law_for, simulate, simulate_batch

GAINS = RelayGains(v=2.0, mu_translation=0.5, mu_rotation=0.25, sigma=(10.0, 20.0, 3.0),
                   sigma_unit='newton')
COEFF = ModelCoefficients(m_d=0.5, mass=20.0, inertia=0.4, h=200.0, c_F=70.0,
                          h_rotation=18.0, kappa=5.0)
STATE = (0.1, -0.2, 0.0, 0.3, 0.0, 0.1)
REF = ReferenceSample((0.0, 0.0, 0.0), (0.1, 0.1, 0.2), (0.5, -0.5, 0.0))


def test_hand_sample_sliding_variables():
    errors, rates = tracking_errors(STATE, REF)
    assert errors == (0.1, -0.2, 0.0) and rates == pytest.approx((0.2, -0.1, -0.1))
    assert sliding_variables(errors, rates, GAINS) == pytest.approx((0.3, -0.45, -0.025))


def test_boundary_layer_by_hand():
    # eps = (0.6, 0.6, 0.05): sat(0.3/0.6) = 0.5 -> -10*0.5 = -5; sat(-0.45/0.6) = -0.75 ->
    # -20*(-0.75) = 15; sat(-0.025/0.05) = -0.5 -> -3*(-0.5) = 1.5.
    law = BoundaryLayerLaw(GAINS, kappa=float('nan'), width=(0.6, 0.05))
    assert law.compute(STATE, REF, 0.0).u == pytest.approx((-5.0, 15.0, 1.5), abs=1e-12)
    # Outside the layer (eps small) it is relay law (7) bit for bit.
    narrow = BoundaryLayerLaw(GAINS, kappa=float('nan'), width=(1e-3, 1e-3))
    assert narrow.compute(STATE, REF, 0.0).u == \
        RelayLaw(GAINS, float('nan')).compute(STATE, REF, 0.0).u


def test_laws_rotate_the_world_force_into_the_body_frame():
    # psi = psi0 = pi/2 (x3 = 0 again): u1 = cos fx + sin fy = fy, u2 = -sin fx + cos fy = -fx.
    state = STATE[:2] + (math.pi / 2,) + STATE[3:]
    ref = ReferenceSample((0.0, 0.0, math.pi / 2), REF.velocity, REF.acceleration)
    out = BoundaryLayerLaw(GAINS, float('nan'), (0.6, 0.05)).compute(state, ref, 0.0)
    assert out.u == pytest.approx((15.0, 5.0, 1.5), abs=1e-12)


def test_feedforward_relay_by_hand():
    # coupling = m_d psi0' - c_F = 0.5*0.2 - 70 = -69.9
    # f1 = 20*0.5 + 200*0.1 + (-69.9)*0.1 - 6 sign(0.3) = 10 + 20 - 6.99 - 6 = 17.01
    # f2 = 20*(-0.5) + 200*0.1 - (-69.9)*0.1 - 7 sign(-0.45) = -10 + 20 + 6.99 + 7 = 23.99
    # u3 = 0.4*0 + 18*0.2 - 1 sign(-0.025) = 3.6 + 1 = 4.6
    law = FeedforwardRelayLaw(GAINS, COEFF, (6.0, 7.0, 1.0))
    out = law.compute(STATE, REF, 0.0)
    assert out.u == pytest.approx((17.01, 23.99, 4.6), abs=1e-12)
    assert out.sliding == pytest.approx((0.3, -0.45, -0.025))


def test_computed_torque_pd_by_hand():
    # Kp = (100, 50), Kd = (20, 10):
    # a1 = 0.5 - 20*0.2 - 100*0.1 = -13.5; a2 = -0.5 - 20*(-0.1) - 100*(-0.2) = 21.5;
    # a3 = 0 - 10*(-0.1) - 50*0 = 1. Measured coupling m_d psi' - c_F = 0.05 - 70 = -69.95:
    # f1 = 20*(-13.5) + 200*0.3 + (-69.95)*0 = -210
    # f2 = 20*21.5 + 200*0 - (-69.95)*0.3 = 430 + 20.985 = 450.985
    # u3 = 0.4*1 + 18*0.1 = 2.2
    law = ComputedTorquePDLaw(GAINS, COEFF, (100.0, 50.0), (20.0, 10.0))
    assert law.compute(STATE, REF, 0.0).u == pytest.approx((-210.0, 450.985, 2.2), abs=1e-12)


def test_super_twisting_by_hand_with_duplicates_and_reset():
    # k1 = (2, 0.5), k2 = (10, 4), period 1/100 s. Sample 0 (the first after a reset,
    # period 0, w = 0): f1 = -2 sqrt(0.3), f2 = +2 sqrt(0.45), u3 = +0.5 sqrt(0.025).
    # Each later sample first integrates over its period with the previous sign of z:
    # w1 = -k2 * 0.01 * sign z0 = (-0.1, +0.1, +0.04).
    law = SuperTwistingLaw(GAINS, (2.0, 0.5), (10.0, 4.0))
    first = (-2 * math.sqrt(0.3), 2 * math.sqrt(0.45), 0.5 * math.sqrt(0.025))
    assert law.compute(STATE, REF, 0.0).u == pytest.approx(first, abs=1e-15)
    assert law.w == (0.0, 0.0, 0.0)
    # The same sample again (a re-answered duplicate: period 0): the same output.
    assert law.compute(STATE, REF, 0.0).u == pytest.approx(first, abs=1e-15)
    assert law.w == (0.0, 0.0, 0.0)
    # A new sample with equal values 10 ms later: the next step, with w1.
    second = law.compute(tuple(list(STATE)), REF, 0.01)
    assert second.u == pytest.approx((first[0] - 0.1, first[1] + 0.1, first[2] + 0.04),
                                     abs=1e-15)
    assert law.w == pytest.approx((-0.1, 0.1, 0.04), abs=1e-15)
    law.compute(tuple(list(STATE)), REF, 0.01)
    assert law.w == pytest.approx((-0.2, 0.2, 0.08), abs=1e-15)
    # The period is the runner's: 2 ms integrates k2 * 2 ms = (0.02, 0.02, 0.008).
    law.compute(tuple(list(STATE)), REF, 0.002)
    assert law.w == pytest.approx((-0.22, 0.22, 0.088), abs=1e-15)
    law.reset()
    assert law.w == (0.0, 0.0, 0.0)
    # After a reset the first sample integrates nothing, whatever period it is given.
    assert law.compute(tuple(list(STATE)), REF, 0.5).u == pytest.approx(first, abs=1e-15)
    assert law.w == (0.0, 0.0, 0.0)


def test_moreno_osorio_condition_by_hand():
    # K1 = 2, delta1 = 0, delta2 = 3: 2 (0 + 18 + 4 (3/2)^2) / (2*2) = 13.5 = 3*3 + 2*9/4.
    assert moreno_osorio_k2_min(2.0, 0.0, 3.0) == pytest.approx(13.5)
    # K1 = 4, delta1 = 1, delta2 = 2: 4 (20 + 12 + 4 (1 + 0.5)^2) / (2 (4 - 2)) = 41.
    assert moreno_osorio_k2_min(4.0, 1.0, 2.0) == pytest.approx(41.0)
    assert moreno_osorio_k2_min(2.0, 1.0, 2.0) == math.inf   # K1 > 2 delta1 fails


def test_super_twisting_condition_of_the_defaults():
    # Rotation axis by hand (circle (26): psi2 = psi3 = 0): q2 = v/mu2 = 1.05/2 = 0.525,
    # L3 = (|I q2 - 2L^2h| + dI0 q2) q2^2 delta2
    #    = (|0.3401087*0.525 - 18.59631| + 0.0525) * 0.275625 = 18.47025 * 0.275625 = 5.09086
    config = Config()
    assert perturbation_rate_bounds(config)[2] == pytest.approx(5.09086, rel=1e-5)
    # b3 = mu2/(I + dI0) = 2/0.4401087 = 4.54433; k2_min = 3 L + 2 L^2/(b k1^2)
    #    = 15.2726 + 2*25.9169/(4.54433*25) = 15.2726 + 0.45625 = 15.7288 < 25: OK.
    report = check_super_twisting(config)
    assert report.k2_min[2] == pytest.approx(15.7288, rel=1e-4)
    assert report.satisfied
    weak = config.replace(law={'super_twisting_k2': [100.0, 25.0]})
    assert not check_super_twisting(weak).satisfied


def test_boundary_layer_band_of_the_defaults():
    # eps = (0.05 m, 0.25 rad), v = 1.05: band eps/v = 0.047619 m, 0.238095 rad. At 1 kHz
    # the smallest stable width is T sigma mu / (2 M_min) = 1e-3 * 172.162 * 3.5 /
    # (2 * 15.4330) = 0.019522 m and 1e-3 * 28.6937 * 2 / (2 * 0.2401087) = 0.119503 rad.
    band = boundary_layer_band(Config(), 1000.0)
    assert band.band == pytest.approx((0.047619, 0.047619, 0.238095), rel=1e-5)
    assert band.min_width == pytest.approx((0.019522, 0.119503), rel=1e-4)
    assert band.width_ok


@pytest.mark.parametrize('values, words', [
    ({'name': 'pid'}, ['law.name', 'must be one of', 'super_twisting']),
    ({'boundary_layer_width': [0.0, 0.1]}, ['law.boundary_layer_width[0]', '> 0']),
    ({'feedforward_sigma': [1.0, 2.0]}, ['law.feedforward_sigma', '3 values']),
    ({'super_twisting_k1': [1.0, -1.0]}, ['law.super_twisting_k1[1]', '> 0']),
    ({'super_twisting_k2': [1.0]}, ['law.super_twisting_k2', '2 values']),
    ({'pd_stiffness': [1.0, 'x']}, ['law.pd_stiffness[1]', 'number']),
    ({'pd_damping': [0.0, 1.0]}, ['law.pd_damping[0]', '> 0']),
    ({'control_rate': 500.0}, ['law.control_rate', 'removed', "controller node's control_rate",
                               'simulation.control_rate']),
])
def test_law_parameters_are_validated(values, words):
    with pytest.raises(ConfigError) as error:
        Config().replace(law=values)
    for word in words:
        assert word in str(error.value)


def test_make_law_builds_each_name_and_refuses_others():
    for name in LAWS:
        assert make_law(Config(), name).name == name
    with pytest.raises(ValueError, match='law.name'):
        make_law(Config(), 'pid')
    assert isinstance(make_law(Config()), RelayLaw)
    assert isinstance(TrackingController(Config(), odom_timeout_s=0.1).law, RelayLaw)


def test_default_config_runs_relay_law_7_bit_for_bit():
    config = Config()
    default = simulate(config, duration=0.5)
    explicit = simulate(config, relay_law_for(config), duration=0.5)
    for name in ('state', 'u_command', 'torques', 'sliding'):
        assert np.array_equal(getattr(default, name), getattr(explicit, name)), name


# --- closed loops (offline simulator, dm = +0.999 dm0, dI = +0.999 dI0, 1 kHz) ----------

# Over the last 5 s of 30 s, initial error (0.3, -0.2, 0.3): the bounds a law must meet.
# The sliding laws' position error decays on z = 0 with time constant mu1/v = 3.3 s;
# boundary_layer must stay inside its guaranteed band eps/v (0.0476 m, 0.238 rad).
BOUNDS = {'relay': (0.010, 0.15), 'boundary_layer': (0.0476, 0.238),
          'feedforward_relay': (0.005, 0.02), 'super_twisting': (0.002, 0.002),
          'computed_torque_pd': (0.002, 0.001)}


@pytest.mark.parametrize('name', sorted(LAWS))
def test_closed_loop_converges(name):
    config = Config().replace(law={'name': name},
                              plant={'delta_mass': 4.995, 'delta_inertia': 0.0999})
    result = simulate(config, duration=30.0)
    window = result.t >= 25.0
    position = np.hypot(result.errors[window, 0], result.errors[window, 1])
    heading = np.abs(result.errors[window, 2])
    limit_position, limit_heading = BOUNDS[name]
    assert position.max() < limit_position and heading.max() < limit_heading, \
        (position.max(), heading.max())
    assert np.all(np.isfinite(result.torques))


# --- determinism of the stateful law ----------------------------------------------------

def _st_config():
    return Config().replace(law={'name': 'super_twisting'},
                            plant={'delta_mass': 3.0, 'delta_inertia': 0.05})


def test_super_twisting_tracking_controller_equals_simulator_bit_for_bit():
    config = _st_config()
    result = simulate(config, duration=1.0)
    period_ns = 1_000_000
    steps = len(result.t)
    reference = make_reference(config.reference)
    samples = [reference.sample(k * 1e-3) for k in range(steps)]
    grid = TrajectoryReference(0, [k * period_ns for k in range(steps)],
                               [s.position for s in samples], [s.velocity for s in samples],
                               [s.acceleration for s in samples], 'odom')
    ctl = TrackingController(config, odom_timeout_s=0.1)
    assert ctl.on_reference(grid, received_ns=0)
    for k in range(steps):
        sample = OdometrySample(k * period_ns, tuple(float(v) for v in result.state[k]))
        verdict, command = ctl.on_sample(sample)
        assert command.engaged and command.torques == tuple(result.torques[k]), k
        # The lockstep plant's re-send: answered again, the integrator not advanced twice.
        verdict, again = ctl.on_sample(sample)
        assert verdict.reason == 'duplicate' and again.torques == command.torques


def test_tracking_controller_at_500_hz_integrates_w_over_2_ms():
    # The node at control_rate 500 Hz (lockstep): samples stamped 2 ms apart. Errors
    # x = +0.1 on every axis with zero error rates give z = v x > 0, sign z = +1. The first
    # sample after the reset integrates nothing; each later one w -= k2 * 2 ms with
    # k2 = (600, 600, 25): (1.2, 1.2, 0.05) per sample, whatever simulation.control_rate is.
    config = _st_config().replace(simulation={'control_rate': 1000.0})
    reference = make_reference(config.reference)
    ctl = TrackingController(config, odom_timeout_s=0.1)
    ctl.on_reference(TrajectoryReference.from_reference(reference, 0, 2_000_000, 11),
                     received_ns=0)
    for k in range(10):
        pos, vel, _ = reference.sample(k * 0.002)
        state = tuple(p + 0.1 for p in pos) + tuple(vel)
        _, command = ctl.on_sample(OdometrySample(k * 2_000_000, state))
        assert command.engaged and all(z > 0.0 for z in command.output.sliding)
        assert ctl.law.w == pytest.approx((-1.2 * k, -1.2 * k, -0.05 * k), rel=1e-12), k


def test_timer_trigger_at_500_hz_on_1_khz_odometry_integrates_w_over_2_ms():
    # Real time: the plant publishes at simulation.control_rate 1 kHz, the controller ticks
    # at its control_rate 500 Hz on the newest sample. The law's period is the stamp
    # difference of the samples it ran on, 2 ms; the skipped samples do not count.
    config = _st_config()
    reference = make_reference(config.reference)
    ctl = TrackingController(config, odom_timeout_s=0.1, trigger='timer')
    ctl.on_reference(TrajectoryReference.from_reference(reference, 0, 1_000_000, 41),
                     received_ns=0)
    for tick in range(10):
        for k in (2 * tick - 1, 2 * tick):
            if k >= 0:
                pos, vel, _ = reference.sample(k * 0.001)
                state = tuple(p + 0.1 for p in pos) + tuple(vel)
                ctl.on_sample(OdometrySample(k * 1_000_000, state), received_ns=k * 1_000_000)
        command = ctl.on_tick(tick * 2_000_000)
        assert command.engaged
        assert ctl.law.w == pytest.approx((-1.2 * tick, -1.2 * tick, -0.05 * tick),
                                          rel=1e-12), tick


def _libm_elementwise(function):
    def apply(values):
        values = np.asarray(values, dtype=float)
        return np.array([function(v) for v in values.ravel()]).reshape(values.shape)
    return apply


def test_super_twisting_array_path_equals_scalar_path_bit_for_bit(monkeypatch):
    # The claim is that the batch code does the scalar code's arithmetic. numpy's SIMD
    # sin and cos may round differently from libm on some CPUs (docs/reference/reproducibility.md),
    # so the array path evaluates libm's sin and cos elementwise here: the comparison
    # then holds bit for bit on every CPU.
    from omni_relay_controller.laws import _frame
    for name in ('sin', 'cos'):
        monkeypatch.setattr(_frame._ARRAY_EXACT, name, _libm_elementwise(getattr(math, name)))
    config = _st_config()
    result = simulate(config, duration=1.0)
    reference = make_reference(config.reference)
    law = make_law(config)
    for k in range(len(result.t)):
        state = tuple(np.full(2, v) for v in result.state[k])
        out = law.compute(state, reference.sample(k * 1e-3), 1e-3 if k else 0.0, ARRAY)
        for i in range(3):
            assert np.all(out.u[i] == result.u_command[k, i]), (k, i)


def test_super_twisting_batch_of_one_equals_a_single_run():
    config = _st_config()
    single = simulate(config, duration=3.0)
    batch = simulate_batch(config, [3.0], [0.05], [config.simulation.initial_error],
                           [config.simulation.initial_velocity_error], duration=3.0,
                           window=1.0)
    metrics = single.metrics(window=1.0 - 0.5e-3)
    assert batch.max_position_error[0] == pytest.approx(metrics.max_position_error, rel=1e-9)
    assert batch.rms_heading_error[0] == pytest.approx(metrics.rms_heading_error, rel=1e-9)


def test_tracking_controller_resets_the_integrator_on_re_engage():
    config = _st_config()
    reference = make_reference(config.reference)
    grid = TrajectoryReference.from_reference(reference, 0, 1_000_000, 2001)
    ctl = TrackingController(config, odom_timeout_s=0.01)
    ctl.on_reference(grid, received_ns=0)
    state = (0.3, -0.2, 0.3, 0.0, 0.0, 0.0)
    for k in range(50):
        ctl.on_sample(OdometrySample(k * 1_000_000, tuple(list(state))))
    assert ctl.law.w != (0.0, 0.0, 0.0)
    stale = ctl.on_tick(200_000_000)             # 150 ms without odometry: one zero
    assert stale is not None and not stale.engaged
    sample = OdometrySample(201_000_000, tuple(list(state)))
    _, command = ctl.on_sample(sample)
    fresh = make_law(config)
    expected = WheelMapping.from_config(config)
    tau = expected.saturate(expected.torques(fresh.compute(sample.state,
                                                           grid.sample(201_000_000),
                                                           0.0).u))
    assert command.engaged and command.torques == tau


def test_sigma_generalized_is_the_boundary_layers_amplitude():
    config = Config()
    law = make_law(config, 'boundary_layer')
    assert law.sigma == sigma_generalized(config.gains, config.coefficients.kappa)
