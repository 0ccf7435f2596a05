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

"""Plant defects: closed forms of each model, and one copy honoured by every path.

Expected values are independent of the code under test: the first-order lag's step
response and its mean over a period in closed form; the sample mean and sd of seeded
Gaussian noise against the specified sd, with tolerances from the sampling distribution
(five standard errors); the Coulomb friction of a pure yaw rotation by hand (all three
wheels turn at L psi' / R); the delay as a shift of the measured sequence. With every
defect off the loop is today's, bit for bit.
"""

import math
import time

from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from omni_msgs_config import contract
from omni_msgs_config.params import Config, ConfigError
from omni_msgs_config.references import make_reference
from omni_msgs_config.ros import dds_teardown, qos
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.laws import make_law
from omni_sim_plant.defects import (ActuatorLag, DefectSettings, friction_function,
                                    odometry_covariance, Sensor, wheel_rates)
from omni_sim_plant.dynamics import PlantModel
from omni_sim_plant.offline_simulator import initial_state, simulate, simulate_batch, wheel_chain
from omni_sim_plant.plant_core import LockstepPlant, RealtimePlant

NOISE = (0.001, 0.002, 0.005, 0.01)
ALL_DEFECTS = {'odometry_noise': list(NOISE), 'measurement_delay': 0.002,
               'actuator_lag': 0.01, 'coulomb_friction': 0.3}


def _same(a, b):
    """Bit-for-bit equality of two result arrays (NaN equal to NaN)."""
    assert a.shape == b.shape
    assert np.array_equal(a, b, equal_nan=True)


# --- all off: today's plant ---------------------------------------------------------

def test_defaults_have_every_defect_off():
    settings = DefectSettings.from_config(Config())
    assert not settings.active and not settings.noisy and not settings.measured(1000.0)


@pytest.mark.parametrize('law', ['relay', 'super_twisting'])
def test_defect_path_with_everything_off_is_todays_loop_bit_for_bit(law):
    config = Config().replace(law={'name': law}, wheels={'torque_limit': 12.0})
    plain = simulate(config, duration=1.0, defect_path=False)
    defect = simulate(config, duration=1.0, defect_path=True)
    for name in ('state', 'reference', 'errors', 'rates', 'sliding', 'u_command',
                 'u_applied', 'torques'):
        _same(getattr(plain, name), getattr(defect, name))
    assert defect.torques_applied is None
    # The default call takes the plain loop.
    _same(simulate(config, duration=1.0).state, plain.state)


def test_batch_run_without_defects_equals_the_defect_free_batch_bit_for_bit():
    config = Config()
    args = ([0.0, 4.0], [0.0, -0.05], [[0.3, -0.2, 0.3], [0.1, 0.2, -0.3]], np.zeros((2, 3)))
    clean = simulate_batch(config, *args, duration=0.5, window=0.2)
    mixed = simulate_batch(config, *args, duration=0.5, window=0.2,
                           noise=([0.0, 0.001], 0.0, [0.0, 0.005], 0.0),
                           actuator_lag=[0.0, 0.01], coulomb_friction=[0.0, 0.3])
    for name in ('rms_position_error', 'max_position_error', 'rms_heading_error',
                 'max_heading_error'):
        assert getattr(mixed, name)[0] == getattr(clean, name)[0]
        assert getattr(mixed, name)[1] != getattr(clean, name)[1]


# --- actuator lag ---------------------------------------------------------------------

def test_actuator_lag_step_response_and_period_mean_in_closed_form():
    t_a, period, c = 0.01, 0.002, 5.0
    lag = ActuatorLag(t_a, 3)
    for k in range(1, 30):
        mean = lag.apply((c, -c, 0.0), period)
        # a(t) = c (1 - e^(-t/T)); its mean over [(k-1)T, kT]:
        # c (1 - (T_a / T) (e^(-(k-1)T/T_a) - e^(-kT/T_a))).
        expected_end = c * (1.0 - math.exp(-k * period / t_a))
        expected_mean = c * (1.0 - (t_a / period) * (math.exp(-(k - 1) * period / t_a)
                                                     - math.exp(-k * period / t_a)))
        assert lag.state[0] == pytest.approx(expected_end, rel=1e-12)
        assert lag.state[1] == pytest.approx(-expected_end, rel=1e-12)
        assert mean[0] == pytest.approx(expected_mean, rel=1e-12)
        assert lag.state[2] == 0.0
    lag.reset()
    assert lag.state == (0.0, 0.0, 0.0)


def test_zero_lag_passes_the_command_through():
    lag = ActuatorLag(0.0, 3)
    assert lag.apply((1.5, -2.0, 3.0), 0.001) == (1.5, -2.0, 3.0)
    batch = ActuatorLag(np.array([0.0, 0.02]), 3, runs=2)
    mean = batch.apply((np.array([1.0, 1.0]),) * 3, 0.001)
    assert mean[0][0] == 1.0
    # Mean of c (1 - e^(-t/T)) over the first period: c (1 - (T/dt)(1 - e^(-dt/T))).
    assert mean[0][1] == pytest.approx(1.0 - 20.0 * (1.0 - math.exp(-0.05)), rel=1e-12)


def test_simulated_torque_follows_the_lag_of_the_saturated_command():
    config = Config().replace(plant={'actuator_lag': 0.02}, wheels={'torque_limit': 10.0})
    run = simulate(config, duration=0.2)
    t_a, period = 0.02, 1e-3
    # Replay the lag by its closed form on the recorded (saturated) commands.
    a = np.zeros(3)
    decay = math.exp(-period / t_a)
    weight = 1.0 - (t_a / period) * (1.0 - decay)
    for k in range(len(run.t)):
        c = run.torques[k]
        np.testing.assert_allclose(run.torques_applied[k], a + (c - a) * weight, atol=1e-12)
        a = c + (a - c) * decay
    assert np.all(np.abs(run.torques) <= 10.0)


# --- odometry noise -------------------------------------------------------------------

def test_noise_statistics_match_the_specified_sd():
    n = 20000
    sensor = Sensor(NOISE, 0, seed=7)
    state = (1.0, -2.0, 0.5, 0.1, -0.2, 0.3)
    samples = np.array([sensor.measure(state) for _ in range(n)]) - np.array(state)
    sd = np.array([NOISE[0], NOISE[0], NOISE[1], NOISE[2], NOISE[2], NOISE[3]])
    # Standard errors: sd / sqrt(n) for the mean, sd / sqrt(2 n) for the sd.
    assert np.all(np.abs(samples.mean(axis=0)) < 5.0 * sd / math.sqrt(n))
    assert np.all(np.abs(samples.std(axis=0, ddof=1) / sd - 1.0) < 5.0 / math.sqrt(2 * n))
    # Channels independent: every correlation within 5 / sqrt(n) of zero.
    corr = np.corrcoef(samples.T)
    assert np.all(np.abs(corr - np.eye(6)) < 5.0 / math.sqrt(n))


def test_noise_is_seeded_and_every_batch_run_draws_what_a_single_run_draws():
    state = (0.0,) * 6
    a = [Sensor(NOISE, 0, seed=3).measure(state) for _ in range(3)]
    b = [Sensor(NOISE, 0, seed=3).measure(state) for _ in range(3)]
    assert a == b
    one = Sensor(NOISE, 0, seed=3)
    batch = Sensor(tuple(np.array([s, 2.0 * s]) for s in NOISE), 0, seed=3, runs=2)
    zero = tuple(np.zeros(2) for _ in range(6))
    for _ in range(5000):  # across a block boundary
        s, v = one.measure(state), batch.measure(zero)
        assert s == tuple(float(x[0]) for x in v)
        assert tuple(2.0 * x for x in s) == tuple(float(x[1]) for x in v)
    assert Sensor(NOISE, 0, seed=4).measure(state) != Sensor(NOISE, 0, seed=3).measure(state)


def test_a_zero_sd_channel_is_exact():
    sensor = Sensor((0.0, 0.01, 0.0, 0.0), 0, seed=1)
    y = sensor.measure((1.25, -3.5, 0.0, 0.5, 0.25, -0.125))
    assert y[0] == 1.25 and y[1] == -3.5 and y[3:] == (0.5, 0.25, -0.125) and y[2] != 0.0


def test_odometry_covariance_holds_the_variances_and_zero_where_exact():
    pose, twist = odometry_covariance(NOISE)
    expected_pose = np.zeros((6, 6))
    expected_pose[0, 0] = expected_pose[1, 1] = 1e-6
    expected_pose[5, 5] = 4e-6
    expected_twist = np.zeros((6, 6))
    expected_twist[0, 0] = expected_twist[1, 1] = 25e-6
    expected_twist[5, 5] = 1e-4
    np.testing.assert_allclose(np.reshape(pose, (6, 6)), expected_pose, rtol=1e-12, atol=0)
    np.testing.assert_allclose(np.reshape(twist, (6, 6)), expected_twist, rtol=1e-12, atol=0)


# --- measurement delay ----------------------------------------------------------------

def test_delay_returns_the_sample_of_d_periods_ago():
    sensor = Sensor((0.0,) * 4, 3, seed=0)
    out = [sensor.measure((float(k),) * 6) for k in range(8)]
    assert out[:3] == [None] * 3
    assert [o[0] for o in out[3:]] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_simulated_law_acts_on_the_state_and_reference_of_d_periods_ago():
    d, rate = 3, 500.0
    config = Config().replace(simulation={'control_rate': rate},
                              plant={'measurement_delay': d / rate})
    run = simulate(config, duration=0.1)
    assert np.all(run.u_command[:d] == 0.0) and np.all(np.isnan(run.sliding[:d]))
    law = make_law(config)
    reference = make_reference(config.reference)
    for k in (d, d + 1, 20, 49):
        out = law.compute(tuple(run.state[k - d]), reference.sample((k - d) / rate), 1.0 / rate)
        assert tuple(run.u_command[k]) == out.u
    # The recorded errors are the true ones, at t_k.
    truth = run.state[:-1, :2] - run.reference[:, :2]
    np.testing.assert_array_equal(run.errors[:, :2], truth)


def test_delay_is_rounded_to_whole_periods():
    settings = DefectSettings(delay_s=0.0026)
    assert settings.delay_periods(1000.0) == 3 and settings.delay_periods(500.0) == 1


# --- Coulomb friction -----------------------------------------------------------------

def test_friction_of_a_pure_yaw_rotation_by_hand():
    config = Config()
    wheels = WheelMapping.from_config(config)
    tau_c, speed = 0.4, 0.05
    friction = friction_function(wheels, tau_c, speed)
    R, L = config.robot.wheel_radius, config.robot.wheel_distance
    w = 0.3
    omega = L * w / R  # every wheel's rate for a pure rotation
    assert wheel_rates(wheels, 0.7, 0.0, 0.0, w) == pytest.approx((omega,) * 3, rel=1e-12)
    f1, f2, f3 = friction(0.7, 0.0, 0.0, w)
    # Three wheels, each -tau_c tanh(omega / speed) at the shaft, i.e. a force / R at arm L.
    assert f3 == pytest.approx(-3.0 * tau_c * math.tanh(omega / speed) * L / R, rel=1e-12)
    assert abs(f1) < 1e-12 and abs(f2) < 1e-12


def test_friction_always_dissipates_and_saturates_at_tau_c():
    wheels = WheelMapping.from_config(Config())
    friction = friction_function(wheels, 0.5, 0.05)
    rng = np.random.default_rng(0)
    for _ in range(200):
        psi, vx, vy, w = rng.normal(size=4)
        f = friction(psi, vx, vy, w)
        c, s = math.cos(psi), math.sin(psi)
        v_body = (c * vx + s * vy, -s * vx + c * vy, w)
        assert sum(a * b for a, b in zip(f, v_body)) <= 0.0
    # Far above omega_s each wheel feels -tau_c sign(omega): u = B tau / R.
    fast = friction(0.0, 10.0, 0.0, 0.0)
    omega = wheel_rates(wheels, 0.0, 10.0, 0.0, 0.0)
    tau = [-0.5 * float(np.sign(round(o, 12))) for o in omega]
    np.testing.assert_allclose(fast, wheels.generalized_forces(tau), atol=1e-9)


def test_friction_slows_a_coasting_robot_more():
    config = Config().replace(reference={'type': 'constant'},
                              simulation={'initial_error': [0, 0, 0],
                                          'initial_velocity_error': [0.2, 0.0, 0.5]},
                              wheels={'torque_limit': 1e-9})
    free = simulate(config, duration=0.2)
    rubbed = simulate(config.replace(plant={'coulomb_friction': 0.5}), duration=0.2)
    assert abs(rubbed.state[-1, 3]) < abs(free.state[-1, 3])
    assert abs(rubbed.state[-1, 5]) < abs(free.state[-1, 5])


# --- the plant core and the node honour the same models -------------------------------

def _lockstep_drive(config, steps):
    """Drive the pure LockstepPlant with the simulator's law and wheel chain."""
    rate = config.simulation.control_rate
    reference = make_reference(config.reference)
    wheels = WheelMapping.from_config(config)
    plant = LockstepPlant(PlantModel.from_config(config), wheels,
                          initial_state(reference, config.simulation.initial_error,
                                        config.simulation.initial_velocity_error),
                          rate_hz=rate, substep_s=config.simulation.integration_substep,
                          retry_period_ns=10**9, clock_period_ns=0,
                          defects=DefectSettings.from_config(config))
    law, chain = make_law(config), wheel_chain(wheels)
    publication = plant.poll(0)
    states = []
    while plant.step_index < steps:
        out = law.compute(publication.state, reference.sample(publication.stamp_ns * 1e-9),
                          1.0 / rate)
        step, publication = plant.on_command(chain(out.u)[0], publication.stamp_ns, 0)
        states.append(step.state_before)
    return plant, np.array(states)


def test_lockstep_core_with_every_defect_matches_simulate():
    config = Config().replace(simulation={'control_rate': 500.0}, plant=ALL_DEFECTS)
    plant, states = _lockstep_drive(config, 200)
    offline = simulate(config, duration=0.4)
    d = 1
    assert plant.counters['delay_fill_periods'] == d
    np.testing.assert_allclose(states, offline.state[d:200], rtol=0, atol=1e-9)


def test_realtime_core_publishes_delayed_noisy_samples_with_their_stamps():
    config = Config().replace(plant={'measurement_delay': 0.002, 'odometry_noise': list(NOISE)})
    wheels = WheelMapping.from_config(config)
    plant = RealtimePlant(PlantModel.from_config(config), wheels, (0.0,) * 6, substep_s=0.001,
                          command_timeout_ns=10**8, defects=DefectSettings.from_config(config),
                          rate_hz=1000.0)
    reference = Sensor(NOISE, 2, seed=0)
    for k in range(6):
        plant.tick(k * 10**6)
        got, expected = plant.measure(k * 10**6), reference.measure(plant.state)
        if k < 2:
            assert got is None and expected is None
        else:
            assert got[0] == (k - 2) * 10**6 and got[1] == expected


def test_bad_defect_values_name_the_field_and_the_rule():
    with pytest.raises(ConfigError, match=r'plant.odometry_noise\[1\]: must be >= 0'):
        Config().replace(plant={'odometry_noise': [0.0, -1.0, 0.0, 0.0]})
    with pytest.raises(ConfigError, match='plant.measurement_delay: must be >= 0'):
        Config().replace(plant={'measurement_delay': -0.001})
    with pytest.raises(ConfigError, match='plant.coulomb_speed: must be > 0'):
        Config().replace(plant={'coulomb_speed': 0.0})


def test_plant_node_fills_the_odometry_covariance_and_delays():
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        plant = PlantNodeFactory(context, {'plant.odometry_noise': list(NOISE),
                                           'plant.measurement_delay': 0.002,
                                           'simulation.control_rate': 1000.0})
        probe = rclpy.create_node('probe', context=context)
        got = []
        probe.create_subscription(Odometry, contract.ODOM_TOPIC, got.append,
                                  qos.CONTROL_QOS)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(plant)
        executor.add_node(probe)
        deadline = time.monotonic() + 10.0
        while len(got) < 5:
            assert time.monotonic() < deadline
            executor.spin_once(timeout_sec=0.01)
        pose, twist = odometry_covariance(NOISE)
        assert tuple(got[-1].pose.covariance) == pose
        assert tuple(got[-1].twist.covariance) == twist
        assert plant.core.sensor.delay == 2
        executor.shutdown()
        dds_teardown.close_nodes([plant, probe])   # no Fast DDS hang (dds_teardown)
    finally:
        rclpy.shutdown(context=context)


def PlantNodeFactory(context, params):
    """Build a realtime plant node with ``params``."""
    from omni_sim_plant.plant_node import PlantNode
    return PlantNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])


def test_lockstep_ros_loop_with_defects_matches_simulate():
    from omni_sim_plant.harness import run_lockstep
    config = Config().replace(simulation={'control_rate': 500.0}, plant=ALL_DEFECTS)
    run = run_lockstep(config, duration=1.0)
    offline = simulate(config, duration=1.0)
    d = 1
    assert len(run.t) == len(offline.t) - d
    np.testing.assert_allclose(run.state[:, :3], offline.state[d:, :3], rtol=0, atol=1e-6)
    assert run.counters['plant']['delay_fill_periods'] == d
