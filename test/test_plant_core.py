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

"""The plant core without DDS: lockstep protocol, retry, /clock, pause, stop, watchdog.

Expected values are hand-derived: stamps are k * 1e9 / rate; a period integrated by the
core equals ``integrate_zoh`` of the same saturated torques (the model's own tests check
integrate_zoh against closed forms); the watchdog split is interval arithmetic.
"""

import dataclasses
import math

import pytest

from omni_msgs_config.params import Config
from omni_msgs_config.wheels import WheelMapping
from omni_sim_plant.dynamics import integrate_zoh, PlantModel, substeps_for
from omni_sim_plant.plant_core import (ERROR, LockstepPlant, OK, RealtimePlant, state_problem,
                                       WARN, watchdog_segments)

CONFIG = Config()
START = (0.5, -0.4, 0.6, 0.0, 0.0, 0.0)
MS = 1_000_000


def lockstep(**kwargs):
    args = dict(rate_hz=1000.0, substep_s=CONFIG.simulation.integration_substep,
                retry_period_ns=50 * MS, clock_period_ns=10 * MS)
    args.update(kwargs)
    return LockstepPlant(PlantModel.from_config(CONFIG), WheelMapping.from_config(CONFIG),
                         START, **args)


def test_first_poll_publishes_period_zero_with_a_clock():
    plant = lockstep()
    pub = plant.poll(wall_ns=0)
    assert (pub.stamp_ns, pub.state, pub.clock, pub.retry) == (0, START, True, False)
    assert plant.awaiting
    assert plant.poll(wall_ns=10 * MS) is None  # not yet due for a re-send


def test_unanswered_sample_is_resent_after_the_retry_period_only():
    plant = lockstep()
    plant.poll(0)
    assert plant.poll(50 * MS) is None  # exactly the period: not more than it
    pub = plant.poll(50 * MS + 1)
    assert pub.retry and pub.stamp_ns == 0 and plant.counters['odometry_retries'] == 1


def test_matching_command_integrates_one_period_and_publishes_the_next():
    plant = lockstep()
    plant.poll(0)
    tau = (1.0, -2.0, 0.5)
    step, pub = plant.on_command(tau, stamp_ns=0, wall_ns=1)
    wheels = WheelMapping.from_config(CONFIG)
    expected = integrate_zoh(PlantModel.from_config(CONFIG), START,
                             wheels.generalized_forces(wheels.saturate(tau)), 1e-3,
                             substeps_for(1e-3, CONFIG.simulation.integration_substep))
    assert step == (0, START, wheels.saturate(tau))
    assert plant.state == expected and pub.state == expected
    assert pub.stamp_ns == 1 * MS and plant.step_index == 1
    assert not pub.clock  # the next /clock is due at 10 ms of simulated time


def test_clock_goes_out_every_clock_period_of_simulated_time():
    plant = lockstep()
    clocks = []
    pub = plant.poll(0)
    for k in range(25):
        clocks.append(pub.clock)
        _, pub = plant.on_command((0.0, 0.0, 0.0), pub.stamp_ns, k)
    assert [k for k, c in enumerate(clocks) if c] == [0, 10, 20]


def test_command_for_another_stamp_is_counted_and_ignored():
    plant = lockstep()
    plant.poll(0)
    assert plant.on_command((1.0, 1.0, 1.0), stamp_ns=5, wall_ns=1) == (None, None)
    assert plant.counters['unmatched_commands'] == 1 and plant.state == START
    assert plant.step_index == 0 and plant.awaiting


def test_paused_plant_holds_and_resumes_with_the_current_period():
    plant = lockstep(paused=True)
    assert plant.poll(0) is None
    pub = plant.set_paused(False, wall_ns=0)
    assert pub.stamp_ns == 0
    plant.set_paused(True, 0)
    _, nxt = plant.on_command((0.0, 0.0, 0.0), 0, 1)
    assert nxt is None and not plant.awaiting  # paused: period 1 waits
    assert plant.set_paused(False, 2).stamp_ns == 1 * MS


def test_stop_after_finishes_the_run():
    plant = lockstep(stop_after_s=0.003)
    pub = plant.poll(0)
    stamps = []
    while pub is not None:
        stamps.append(pub.stamp_ns)
        _, pub = plant.on_command((0.0, 0.0, 0.0), pub.stamp_ns, 0)
    assert stamps == [0, 1 * MS, 2 * MS] and plant.finished
    assert plant.poll(10 ** 12) is None


def test_reset_restores_the_state_but_not_the_time():
    plant = lockstep()
    pub = plant.poll(0)
    plant.on_command((5.0, 5.0, 5.0), pub.stamp_ns, 0)
    plant.reset()
    assert plant.state == START and plant.step_index == 1


def test_reject_reports_the_first_of_each_cause():
    plant = lockstep()
    assert plant.reject('not_finite') is True
    assert plant.reject('not_finite') is False
    assert plant.rejected == {'not_finite': 2}


@pytest.mark.parametrize('start, end, deadline, expected', [
    (0, 10_000_000, 30_000_000, (0.01, 0.0)),   # command valid for the whole tick
    (0, 10_000_000, 4_000_000, (0.004, 0.006)),  # the watchdog fires 4 ms into the tick
    (0, 10_000_000, -5, (0.0, 0.01)),           # expired before the tick
    (0, 10_000_000, None, (0.0, 0.01)),         # no command yet
    (5, 5, 100, (0.0, 0.0)),                    # no time elapsed
])
def test_watchdog_segments_split_the_elapsed_time(start, end, deadline, expected):
    assert watchdog_segments(start, end, deadline) == pytest.approx(expected)


def realtime():
    return RealtimePlant(PlantModel.from_config(CONFIG), WheelMapping.from_config(CONFIG),
                         START, substep_s=CONFIG.simulation.integration_substep,
                         command_timeout_ns=50 * MS)


def test_realtime_tick_holds_the_command_until_its_deadline_then_zero():
    plant = realtime()
    assert plant.tick(0) == START  # the first tick only starts the clock
    tau = (2.0, 0.0, -1.0)
    plant.on_command(tau, wall_ns=0)
    state = plant.tick(80 * MS)  # 50 ms held, 30 ms at zero torque
    model, wheels = PlantModel.from_config(CONFIG), WheelMapping.from_config(CONFIG)
    sub = CONFIG.simulation.integration_substep
    held = integrate_zoh(model, START, wheels.generalized_forces(wheels.saturate(tau)), 0.05,
                         substeps_for(0.05, sub))
    expected = integrate_zoh(model, held, (0.0, 0.0, 0.0), 0.03, substeps_for(0.03, sub))
    assert state == pytest.approx(expected, abs=1e-15)
    assert plant.counters['watchdog_zero_periods'] == 1


def heading_closed_form(psi, rate, u3, duration_s):
    """Heading and its rate after ``duration_s`` of model (2)'s yaw under constant u3.

    I psi'' + 2 L^2 h psi' = u3 is decoupled from the translation: with a = 2 L^2 h / I
    and the steady rate w = u3 / (2 L^2 h), psi' = w + (psi'_0 - w) exp(-a t) and
    psi = psi_0 + w t + (psi'_0 - w) (1 - exp(-a t)) / a.
    """
    coeff = CONFIG.coefficients
    a, steady = coeff.h_rotation / coeff.inertia, u3 / coeff.h_rotation
    decay = math.exp(-a * duration_s)
    return (psi + steady * duration_s + (rate - steady) * (1.0 - decay) / a,
            steady + (rate - steady) * decay)


def yaw_torque(tau):
    """u3 = (L / R) sum tau_i: every wheel pushes along its tangent at distance L."""
    return CONFIG.robot.wheel_distance / CONFIG.robot.wheel_radius * sum(tau)


def test_realtime_commands_act_from_their_receipt_each_over_its_own_part():
    # Two commands between two ticks 10 ms apart, received at 3 ms and 7 ms: zero torque
    # (none yet) over [0, 3], A over [3, 7], B over [7, 10]. The old plant held B, the
    # command in force at the tick, over all 10 ms and never applied A.
    plant = realtime()
    plant.tick(0)
    tau_a, tau_b = (1.0, 1.0, 1.0), (-2.0, -2.0, -2.0)
    plant.on_command(tau_a, wall_ns=3 * MS)
    plant.on_command(tau_b, wall_ns=7 * MS)
    state = plant.tick(10 * MS)
    psi, rate = heading_closed_form(START[2], START[5], 0.0, 0.003)
    psi, rate = heading_closed_form(psi, rate, yaw_torque(tau_a), 0.004)
    psi, rate = heading_closed_form(psi, rate, yaw_torque(tau_b), 0.003)
    # RK4's error at 1 ms steps (a dt = 0.055) is ~1e-9 of the rate; A's 4 ms at the
    # wrong time would move the rate by 3 u3 / I * 4 ms ~ 0.1 rad/s.
    assert state[5] == pytest.approx(rate, rel=1e-7, abs=1e-9)
    assert state[2] == pytest.approx(psi, rel=1e-9, abs=1e-12)
    # The whole state: the model's own RK4 chained by hand over the three segments.
    model, wheels = PlantModel.from_config(CONFIG), WheelMapping.from_config(CONFIG)
    sub = CONFIG.simulation.integration_substep
    expected = START
    for tau, duration in (((0.0, 0.0, 0.0), 0.003), (tau_a, 0.004), (tau_b, 0.003)):
        expected = integrate_zoh(model, expected, wheels.generalized_forces(tau), duration,
                                 substeps_for(duration, sub))
    assert state == pytest.approx(expected, abs=1e-15)
    assert plant.command == (tau_b, 7 * MS)  # the newest, for the watchdog and diagnostics
    # The next interval continues under B, the command in force at the end of this one.
    after = plant.tick(12 * MS)
    assert after == pytest.approx(integrate_zoh(
        model, expected, wheels.generalized_forces(tau_b), 0.002, substeps_for(0.002, sub)),
        abs=1e-15)


def test_realtime_watchdog_runs_within_a_segment_and_a_new_command_ends_it():
    # Timeout 50 ms: A received at 10 ms is held to 60 ms, zero torque to B at 80 ms.
    plant = realtime()
    plant.tick(0)
    tau_a, tau_b = (2.0, 0.0, -1.0), (0.5, 0.5, 0.5)
    plant.on_command(tau_a, wall_ns=10 * MS)
    plant.on_command(tau_b, wall_ns=80 * MS)
    state = plant.tick(100 * MS)
    model, wheels = PlantModel.from_config(CONFIG), WheelMapping.from_config(CONFIG)
    sub = CONFIG.simulation.integration_substep
    expected = START
    for tau, duration in (((0.0, 0.0, 0.0), 0.01), (tau_a, 0.05), ((0.0, 0.0, 0.0), 0.02),
                          (tau_b, 0.02)):
        expected = integrate_zoh(model, expected, wheels.generalized_forces(tau), duration,
                                 substeps_for(duration, sub))
    assert state == pytest.approx(expected, abs=1e-15)
    assert plant.counters['watchdog_zero_periods'] == 1


def test_realtime_command_stamped_outside_the_interval_is_clamped_or_waits():
    # Receipt times come from the node's clock; another thread may read one before the
    # previous tick's (it acts from that tick) or after this tick's (it waits for the next).
    plant = realtime()
    plant.tick(5 * MS)
    tau_a, tau_b = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    plant.on_command(tau_a, wall_ns=2 * MS)
    plant.on_command(tau_b, wall_ns=12 * MS)
    state = plant.tick(10 * MS)
    model, wheels = PlantModel.from_config(CONFIG), WheelMapping.from_config(CONFIG)
    sub = CONFIG.simulation.integration_substep
    expected = integrate_zoh(model, START, wheels.generalized_forces(tau_a), 0.005,
                             substeps_for(0.005, sub))
    assert state == pytest.approx(expected, abs=1e-15)
    state = plant.tick(15 * MS)
    for tau, duration in ((tau_a, 0.002), (tau_b, 0.003)):
        expected = integrate_zoh(model, expected, wheels.generalized_forces(tau), duration,
                                 substeps_for(duration, sub))
    assert state == pytest.approx(expected, abs=1e-15)


def test_realtime_paused_tick_does_not_integrate():
    plant = realtime()
    plant.tick(0)
    plant.on_command((3.0, 3.0, 3.0), 0)
    assert plant.tick(10 * MS, paused=True) == START


def test_a_command_timeout_changed_at_run_time_is_the_watchdog_at_once():
    plant = realtime()  # 50 ms
    plant.tick(0)
    plant.on_command((2.0, 0.0, -1.0), wall_ns=0)
    plant.set_command_timeout(200 * MS)
    plant.tick(60 * MS)  # past the old 50 ms, within the new 200 ms: still held
    assert plant.counters['watchdog_zero_periods'] == 0
    plant.tick(250 * MS)
    assert plant.counters['watchdog_zero_periods'] == 1
    with pytest.raises(ValueError, match='command_timeout'):
        plant.set_command_timeout(0)


@pytest.mark.parametrize('state, words', [
    ((0.0, 0.0, 0.0, math.nan, 0.0, 0.0), 'not finite'),
    ((0.0, 0.0, 0.0, 1e294, 0.0, 0.0), 'speed'),
    ((0.0, 0.0, 0.0, 800.0, 800.0, 0.0), 'speed 1.13e+03 m/s'),  # hypot(800, 800)
    ((2e6, 0.0, 0.0, 0.0, 0.0, 0.0), 'position'),
    ((0.0, 0.0, 0.0, 0.0, 0.0, -2e4), 'yaw rate'),
])
def test_state_problem_names_what_no_robot_does(state, words):
    assert words in state_problem(state)


def test_state_problem_accepts_a_fast_robot():
    assert state_problem((1e5, -1e5, 300.0, 30.0, -30.0, 100.0)) is None


# A yaw damping of 1e6 1/s at a 1 ms step: lambda dt = -1000, far outside RK4's region.
STIFF = dataclasses.replace(PlantModel.from_config(CONFIG), h_rotation=1.0e6 * 0.34)


def test_lockstep_stops_publishing_once_the_model_diverges_and_reset_restarts():
    plant = lockstep()
    plant.set_model(STIFF, WheelMapping.from_config(CONFIG))
    plant.poll(0)
    plant.state = (0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    steps = 0
    while plant.diverged is None:
        step, pub = plant.on_command((0.0, 0.0, 0.0), plant.stamp_ns(), 0)
        assert steps < 200, 'a growth of about 1e9 per step diverges in a few steps'
        if plant.diverged is None:
            assert pub is not None
            steps += 1
    assert step is None and pub is None and plant.counters['diverged'] == 1
    assert 'model (2) diverged' in plant.diverged
    assert state_problem(plant.state) is None  # the last trusted state is kept
    assert plant.poll(10 ** 12) is None and not plant.awaiting  # nothing more goes out
    plant.set_model(PlantModel.from_config(CONFIG), WheelMapping.from_config(CONFIG))
    plant.reset()
    assert plant.diverged is None
    assert plant.poll(10 ** 12).state == START


def test_realtime_returns_nothing_once_the_model_diverges():
    plant = realtime()
    plant.set_model(STIFF, WheelMapping.from_config(CONFIG))
    plant.state = (0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    plant.tick(0)
    states = [plant.tick(k * MS) for k in range(1, 200)]
    assert states[-1] is None and 'diverged' in plant.diverged
    first_none = states.index(None)
    assert all(s is None for s in states[first_none:])
    assert all(state_problem(s) is None for s in states[:first_none])


def test_an_absurd_initial_state_is_refused():
    with pytest.raises(ValueError, match='initial state: the speed'):
        LockstepPlant(PlantModel.from_config(CONFIG), WheelMapping.from_config(CONFIG),
                      (0.0, 0.0, 0.0, 5e3, 0.0, 0.0), rate_hz=1000.0, substep_s=0.001,
                      retry_period_ns=MS, clock_period_ns=MS)


# --- the MuJoCo engine behind the same core (issue 18) --------------------------------

MUJOCO_DEFECTS = {'engine': 'mujoco', 'wheel_model': 'anisotropic',
                  'odometry_noise': [0.001, 0.002, 0.005, 0.01], 'measurement_delay': 0.002,
                  'actuator_lag': 0.01}


@pytest.mark.parametrize('law', ['relay', 'super_twisting'])
def test_lockstep_core_with_the_mujoco_engine_and_defects_is_simulate_bit_for_bit(law):
    # Second implementation: simulate's own loop (simulator._simulate_defects) with its
    # own MujocoPlant. Driven with the same law on the exact reference, the core must give
    # the same states bit for bit: noise, delay and lag on top, the engine in between.
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    from omni_msgs_config.numerics import SCALAR
    from omni_msgs_config.references import make_reference
    from omni_relay_controller.laws import make_law
    from omni_sim_plant.defects import DefectSettings
    from omni_sim_plant.mujoco_engine import MujocoPlant
    from omni_sim_plant.offline_simulator import initial_state, simulate, wheel_chain

    config = CONFIG.replace(simulation={'control_rate': 500.0}, plant=MUJOCO_DEFECTS,
                            law={'name': law})
    steps, rate = 150, 500.0
    reference = make_reference(config.reference)
    wheels = WheelMapping.from_config(config)
    plant = LockstepPlant(PlantModel.from_config(config), wheels,
                          initial_state(reference, config.simulation.initial_error,
                                        config.simulation.initial_velocity_error),
                          rate_hz=rate, substep_s=config.simulation.integration_substep,
                          retry_period_ns=10**9, clock_period_ns=0,
                          defects=DefectSettings.from_config(config),
                          engine=MujocoPlant(config))
    # Scalar arithmetic (math, not numpy) as simulate's loop, so the bits can agree.
    control, chain = make_law(config), wheel_chain(wheels, SCALAR)
    publication = plant.poll(0)
    states, torques = [], []
    while plant.step_index < steps:
        # The reference at simulate's t = k * period (k of the sample's stamp).
        k = round(publication.stamp_ns * rate * 1e-9)
        out = control.compute(publication.state, reference.sample(k * (1.0 / rate)),
                              1.0 / rate, SCALAR)
        step, publication = plant.on_command(chain(out.u)[0], publication.stamp_ns, 0)
        states.append(step.state_before)
        torques.append(step.torques)
    offline = simulate(config, duration=steps / rate)
    d = 1  # 2 ms at 500 Hz: the first period runs at zero torque before any sample
    assert plant.counters['delay_fill_periods'] == d
    assert states == [tuple(s) for s in offline.state[d:steps].tolist()]
    assert torques == [tuple(t) for t in offline.torques[d:steps].tolist()]
    assert plant.state == tuple(offline.state[steps].tolist())
    # Not a trivially equal pair of resting robots: it moved, and the wheels pushed.
    assert max(abs(t) for row in torques for t in row) > 0.1
    assert plant.engine.traction.samples == steps


def test_coulomb_friction_is_refused_with_an_engine():
    config = CONFIG.replace(plant={'coulomb_friction': 0.3})
    from omni_sim_plant.defects import DefectSettings

    class Engine:
        def advance(self, state, torques, duration_s):
            raise AssertionError('not reached')

    with pytest.raises(ValueError, match='coulomb_friction'):
        LockstepPlant(PlantModel.from_config(config), WheelMapping.from_config(config), START,
                      rate_hz=1000.0, substep_s=0.001, retry_period_ns=MS, clock_period_ns=MS,
                      defects=DefectSettings.from_config(config), engine=Engine())


# --- diagnostics: the level and the message say why (issue 15, item 16) -------------
# Expected messages are written out by hand from the plant's state the test sets up.

def test_lockstep_diagnose_says_stepping_or_what_it_waits_for():
    plant = lockstep()
    plant.poll(0)
    assert plant.diagnose(10 * MS) == (OK, 'stepping in lockstep: t = 0 s')
    # Unanswered beyond the 50 ms retry period: the plant is waiting for the controller.
    assert plant.diagnose(80 * MS) == (
        WARN, 'no command for the odometry of t = 0 s for 0.08 s: re-sending it every '
              '0.05 s')
    plant.on_command((0.0, 0.0, 0.0), 0, 90 * MS)  # answered: period 1 goes out at 90 ms
    assert plant.diagnose(100 * MS) == (OK, 'stepping in lockstep: t = 0.001 s')


def test_lockstep_diagnose_names_the_pause_and_its_reason():
    plant = lockstep(paused=True)
    assert plant.diagnose(0, paused=True) == (
        WARN, 'paused (parameter paused): simulated time stands at t = 0 s')
    assert plant.diagnose(0, paused=True, waiting_for_controller=True) == (
        WARN, 'paused: waiting for the controller (active, holding the reference) before '
              'simulated time starts at t = 0 s')


def test_lockstep_diagnose_reports_the_finished_run():
    plant = lockstep(stop_after_s=0.001)
    pub = plant.poll(0)
    plant.on_command((0.0, 0.0, 0.0), pub.stamp_ns, 0)
    assert plant.finished
    assert plant.diagnose(10 ** 12) == (OK, 'finished: stop_after 0.001 s reached')


def test_diagnose_counts_rejections_since_the_previous_report():
    plant = lockstep()
    plant.poll(0)
    for cause in ('not_finite', 'wrong_size', 'not_finite'):
        plant.reject(cause)
    assert plant.diagnose(MS) == (
        WARN, '3 wheel commands rejected since the last report (not_finite: 2, '
              'wrong_size: 1)')
    assert plant.diagnose(2 * MS) == (OK, 'stepping in lockstep: t = 0 s')  # none new
    plant.reject('unknown_joint')
    assert plant.diagnose(3 * MS) == (
        WARN, '1 wheel command rejected since the last report (unknown_joint: 1)')


def test_diagnose_of_a_diverged_plant_is_an_error_saying_why():
    plant = lockstep()
    plant.set_model(STIFF, WheelMapping.from_config(CONFIG))
    plant.poll(0)
    plant.state = (0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    while plant.diverged is None:
        plant.on_command((0.0, 0.0, 0.0), plant.stamp_ns(), 0)
    level, message = plant.diagnose(0, paused=True)  # diverged outranks every other cause
    assert level == ERROR
    assert message == f'{plant.diverged}; odometry stopped (~/reset restarts)'
    assert message.startswith('model (2) diverged: ')


def test_realtime_diagnose_says_running_or_why_the_torques_are_zero():
    plant = realtime()  # command_timeout 50 ms
    plant.tick(0)
    assert plant.diagnose(0) == (WARN, 'no command received yet: zero torques')
    plant.on_command((1.0, 1.0, 1.0), wall_ns=100 * MS)
    assert plant.diagnose(110 * MS) == (OK, 'running in real time: last command 0.01 s old')
    assert plant.diagnose(150 * MS) == (  # exactly the timeout: still held (as tick does)
        OK, 'running in real time: last command 0.05 s old')
    assert plant.diagnose(400 * MS) == (
        WARN, 'no command for 0.3 s: watchdog zeroed the torques (command_timeout 0.05 s)')
    plant.reject('not_finite')
    assert plant.diagnose(400 * MS) == (
        WARN, 'no command for 0.3 s: watchdog zeroed the torques (command_timeout 0.05 s); '
              '1 wheel command rejected since the last report (not_finite: 1)')
    assert plant.diagnose(400 * MS, paused=True) == (
        WARN, 'paused (parameter paused): the plant stands, no time integrated')
