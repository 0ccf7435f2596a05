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

"""The offline run with real timing (omni_sim_plant.timed_run) against a second implementation.

- With every timing defect off it is ``offline_simulator.simulate`` bit for bit, for
  every law, and with the plant defects on too (the defect loop of ``simulate``: noise,
  lag, friction, a whole-period measurement delay).
- A constant delivery delay of one period is ``simulate`` with ``plant.measurement_delay``
  of one period (the same loop delay, written another way).
- A burst of three missed ticks holds the last command over four periods: the states
  are RK4 of model (2) over those periods with that command, composed by hand from
  ``dynamics.zoh_stepper``.
- A drop-out makes the held sample's age grow by one period per tick, and past the
  timeout the command is zero.
"""

import math

import numpy as np
import pytest

from omni_msgs_config.params import Config, LAW_NAMES
from omni_msgs_config.wheels import WheelMapping
from omni_sim_plant.dynamics import PlantModel, substeps_for, zoh_stepper
from omni_sim_plant.offline_simulator import simulate
from omni_sim_plant.timed_run import simulate_timed
from omni_sim_plant.timing_defects import schedule, TimingDefects, TimingSchedule

RATE = 500.0
T = 1.0 / RATE
FIELDS = ('t', 'state', 'reference', 'errors', 'u_applied', 'torques', 'u_command', 'rates',
          'sliding')


def _config(law='relay', **plant):
    return Config().replace(law={'name': law}, plant=plant) if plant else \
        Config().replace(law={'name': law})


def _same_bits(ideal, timed):
    for name in FIELDS:
        a, b = getattr(ideal, name), getattr(timed, name)
        assert a.shape == b.shape, name
        assert np.array_equal(a, b, equal_nan=True), name


@pytest.mark.parametrize('law', LAW_NAMES)
def test_all_timing_off_is_the_ideal_offline_run_bit_for_bit(law):
    config = _config(law)
    ideal = simulate(config, duration=1.0, control_rate=RATE)
    timed = simulate_timed(config, duration=1.0, control_rate=RATE)
    _same_bits(ideal, timed.result)
    assert timed.zero_reasons == {}
    assert np.all(timed.age_s == 0.0) and timed.engaged.all()


@pytest.mark.parametrize('law', ('relay', 'super_twisting'))
def test_plant_defects_without_timing_are_the_defect_loop_bit_for_bit(law):
    config = _config(law, odometry_noise=(0.001, 0.002, 0.005, 0.01), actuator_lag=0.005,
                     coulomb_friction=0.2, measurement_delay=T)
    ideal = simulate(config, duration=1.0, control_rate=RATE)
    timed = simulate_timed(config, duration=1.0, control_rate=RATE)
    for name in ('t', 'state', 'reference', 'errors', 'u_applied', 'torques'):
        assert np.array_equal(getattr(ideal, name), getattr(timed.result, name)), name
    assert timed.zero_reasons == {'no_odometry': 1}  # tick 0: nothing delivered yet


@pytest.mark.parametrize('law', ('relay', 'super_twisting'))
def test_a_delivery_delay_of_one_period_is_a_measurement_delay(law):
    delayed = simulate(_config(law, measurement_delay=T), duration=1.0, control_rate=RATE)
    timing = TimingDefects(odometry_delay=(T,) * 5)
    timed = simulate_timed(_config(law), timing, duration=1.0, control_rate=RATE)
    for name in ('state', 'errors', 'u_applied', 'torques'):
        assert np.array_equal(getattr(delayed, name), getattr(timed.result, name)), name
    assert timed.age_s[1:] == pytest.approx(T, abs=1e-12)  # every command one period old


def _with(plan: TimingSchedule, **changes) -> TimingSchedule:
    fields = dict(plan.__dict__)
    fields.update(changes)
    return TimingSchedule(**fields)


def test_a_burst_of_three_missed_ticks_holds_the_last_command_four_periods():
    config = _config('relay')
    ticks = 20
    plan = schedule(TimingDefects(), RATE, ticks)
    missed = plan.missed.copy()
    missed[8:11] = True
    timed = simulate_timed(config, duration=ticks * T, control_rate=RATE,
                           timing_schedule=_with(plan, missed=missed)).result
    ideal = simulate(config, duration=ticks * T, control_rate=RATE)
    # Up to tick 7 nothing differs.
    assert np.array_equal(ideal.state[:9], timed.state[:9])
    held = timed.torques[7]
    for k in (8, 9, 10):
        assert timed.torques[k].tolist() == held.tolist()  # tick 7's command in force
    assert timed.torques[11].tolist() != held.tolist()  # tick 11 runs again
    # By hand: four periods of RK4 from the state at t_7 with u of tick 7's torques.
    model = PlantModel.from_config(config)
    step = zoh_stepper(model, T, substeps_for(T, config.simulation.integration_substep))
    u = WheelMapping.from_config(config).generalized_forces(tuple(held))
    state = tuple(timed.state[7])
    for k in (8, 9, 10, 11):
        state = step(state, u)
        assert tuple(timed.state[k]) == state


def test_a_drop_out_ages_the_held_sample_linearly_then_zeroes():
    config = _config('relay')
    ticks = 40
    plan = schedule(TimingDefects(), RATE, ticks)
    dropped = plan.dropped.copy()
    dropped[10:25] = True  # samples 10..24 never arrive
    delivery = np.where(dropped, -1, plan.delivery_ns)
    timed = simulate_timed(config, duration=ticks * T, control_rate=RATE,
                           timing_schedule=_with(plan, dropped=dropped, delivery_ns=delivery),
                           controller={'odom_timeout_s': 0.011})
    run = np.arange(ticks)
    # Ticks 10..24 answer sample 9: its age is (k - 9) periods.
    expected = np.where((run >= 10) & (run < 25), (run - 9) * T, 0.0)
    engaged = timed.engaged
    # An engaged command's age is the held sample's; a zero command's stamp is that sample's
    # too (the controller stamps zeros with the newest sample).
    assert timed.age_s == pytest.approx(expected, abs=1e-12)
    # Past the timeout (11 ms: ages of 6 periods = 12 ms and more) every command is zero.
    assert not engaged[(run >= 15) & (run < 25)].any()
    assert engaged[run < 10].all() and engaged[run >= 25].all()
    stale = sum(v for k, v in timed.zero_reasons.items() if k.startswith('odometry_'))
    assert stale >= 10 and timed.counters['dropped_samples'] == 15
    zero_rows = ~np.any(timed.result.torques != 0.0, axis=1)
    assert zero_rows[15:25].all()


def test_jittered_run_is_seeded_and_deterministic():
    timing = TimingDefects(tick_jitter=(0.0, 2e-4, 5e-4, 1e-3, 1.5e-3), missed_ticks=0.01,
                           missed_burst=2.0, odometry_phase=7e-4,
                           odometry_delay=(1e-4, 3e-4, 8e-4, 3e-3, 6e-3),
                           odometry_dropouts=0.005, dropout_burst=3.0, seed=2)
    config = _config('super_twisting')
    a = simulate_timed(config, timing, duration=1.0, control_rate=RATE)
    b = simulate_timed(config, timing, duration=1.0, control_rate=RATE)
    _same_bits(a.result, b.result)
    assert a.counters == b.counters and a.zero_reasons == b.zero_reasons
    c = simulate_timed(config, TimingDefects(**{**timing.to_mapping(), 'seed': 3}),
                       duration=1.0, control_rate=RATE)
    assert not np.array_equal(a.result.state, c.result.state)
    # The sample times are the captures: phase + k T, never before the tick grid's start.
    assert a.result.t[0] == pytest.approx(7e-4) and np.all(np.diff(a.result.t) > 0)
    assert math.isfinite(a.metrics(0.5).rms_position_error)


def test_the_mujoco_engine_is_refused():
    with pytest.raises(ValueError, match='model \\(2\\) only'):
        simulate_timed(_config(engine='mujoco'), duration=0.1, control_rate=RATE)


def test_a_tick_takes_only_the_newest_delivered_sample():
    config = _config('relay')
    ticks = 12
    plan = schedule(TimingDefects(), RATE, ticks)
    delivery = plan.delivery_ns.copy()
    delivery[5] = delivery[6]  # sample 5 arrives with sample 6, after tick 5
    timed = simulate_timed(config, duration=ticks * T, control_rate=RATE,
                           timing_schedule=_with(plan, delivery_ns=delivery))
    # Tick 5 holds sample 4 (one period old); tick 6 answers sample 6, superseding 5.
    assert timed.age_s[4:8].tolist() == pytest.approx([0.0, T, 0.0, 0.0], abs=1e-12)
    ideal = simulate(config, duration=ticks * T, control_rate=RATE)
    # From tick 6 on the law runs on the sample of its own tick again, as in the ideal
    # run, but from the state that tick 5's held command produced.
    assert np.array_equal(ideal.state[:6], timed.result.state[:6])
    assert not np.array_equal(ideal.state[6], timed.result.state[6])


def test_simulate_runs_a_timing_config(tmp_path, capsys):
    import json

    from omni_sim_plant.simulate_cli import main
    from omni_sim_plant.timing_defects import timing_yaml
    off = tmp_path / 'off.yaml'
    off.write_text(timing_yaml(TimingDefects()))
    assert main(['--duration', '0.5', '--control-rate', '500', '--timing-config', str(off),
                 '--json', '-', '--no-progress']) == 0
    out = json.loads(capsys.readouterr().out)
    ideal = simulate(Config(), duration=0.5, control_rate=RATE).metrics(10.0)
    assert out['rms_position_error'] == ideal.rms_position_error  # all off: the same bits
    assert out['timing']['zero_reasons'] == {}
    late = tmp_path / 'late.yaml'
    late.write_text(timing_yaml(TimingDefects(tick_jitter=(0.0, 0.0, 0.0, 0.0, 0.003))))
    with pytest.raises(SystemExit) as stopped:  # simulate's usage errors exit through argparse
        main(['--duration', '0.5', '--control-rate', '500', '--timing-config', str(late),
              '--no-progress'])
    assert stopped.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'below one control period' in err[0]


@pytest.mark.parametrize('law', ('computed_torque_pd', 'boundary_layer'))
def test_a_run_from_a_recorded_engagement_continues_the_run_it_was_taken_from(law):
    # A real loop engages at reference time t_e from the state the plant coasted to
    # (bags.recorded_start). Started from period k of an ideal run (its state, reference
    # time k T), a law without state gives the rest of that run: the same reference
    # and errors to rounding (the times are k T + j T instead of (k + j) T).
    config = _config(law)
    whole = simulate(config, duration=1.0, control_rate=RATE)
    k = 200
    rest = simulate_timed(config, duration=0.6, control_rate=RATE,
                          state0=tuple(whole.state[k]), reference_time_s=k * T).result
    assert rest.t.size == 300
    assert rest.t[0] == 0.0
    assert rest.reference == pytest.approx(whole.reference[k:], abs=1e-12)
    assert rest.errors == pytest.approx(whole.errors[k:], abs=1e-9)
    assert rest.state[-1] == pytest.approx(whole.state[-1], abs=1e-9)
    # From t = 0 instead (the offline simulator's start) it is another run altogether.
    assert not np.allclose(simulate_timed(config, duration=0.6, control_rate=RATE,
                                          state0=tuple(whole.state[k])).result.errors,
                           whole.errors[k:], atol=1e-3)


def test_a_non_finite_reference_time_is_refused():
    with pytest.raises(ValueError, match='reference_time_s must be finite'):
        simulate_timed(_config(), duration=0.1, control_rate=RATE, reference_time_s=math.nan)
