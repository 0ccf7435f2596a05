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

"""Tests of the offline closed loop (omni_sim_plant.offline_simulator)."""

import math

import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference
from omni_msgs_config.wheels import WheelMapping
from omni_sim_plant.dynamics import integrate_zoh, PlantModel, substeps_for
from omni_sim_plant.offline_simulator import (initial_state, relay_law_for, simulate,
                                              simulate_batch)

CONFIG = Config()


def test_initial_state_is_reference_plus_error():
    # Circle (26) at t = 0, by hand: pose (0, -r, 0), velocity (r w, 0, varpi) with
    # r = 0.5, w = 0.8, varpi = pi/6.
    state = initial_state(make_reference(CONFIG.reference), (0.3, -0.2, 0.3), (0.1, 0.0, -0.2))
    assert state == pytest.approx((0.3, -0.7, 0.3, 0.5, 0.0, math.pi / 6 - 0.2), abs=1e-15)
    result = simulate(CONFIG, duration=0.01)
    assert tuple(result.state[0]) == pytest.approx((0.3, -0.7, 0.3, 0.4, 0.0, math.pi / 6))
    np.testing.assert_allclose(result.errors[0], (0.3, -0.2, 0.3), atol=1e-15)


def test_step_order_sample_law_torques_saturate_forces_integrate():
    # Replay each period with the public pieces in the documented order and compare.
    config = CONFIG.replace(wheels={'torque_limit': 6.0})  # so that saturation matters
    result = simulate(config, duration=0.2)
    law, reference = relay_law_for(config), make_reference(config.reference)
    wheels, model = WheelMapping.from_config(config), PlantModel.from_config(config)
    period = 1.0 / config.simulation.control_rate
    substeps = substeps_for(period, config.simulation.integration_substep)
    for k in range(len(result.t)):
        state = tuple(result.state[k])
        out = law.compute(state, reference.sample(k * period), period)
        tau = wheels.saturate(wheels.torques(out.u))
        applied = wheels.generalized_forces(tau)
        assert tuple(result.u_command[k]) == out.u
        assert tuple(result.torques[k]) == tau
        assert tuple(result.u_applied[k]) == applied
        assert tuple(result.state[k + 1]) == integrate_zoh(model, state, applied, period,
                                                           substeps)
    assert result.saturation_share > 0.0


def test_saturation_clips_every_wheel_and_changes_u():
    config = CONFIG.replace(wheels={'torque_limit': 3.0})
    result = simulate(config, duration=1.0)
    assert np.max(np.abs(result.torques)) == pytest.approx(3.0)
    assert np.max(np.abs(result.torques)) <= 3.0
    saturated = np.any(np.abs(result.torques) >= 3.0, axis=1)
    assert result.saturation_share == pytest.approx(np.mean(saturated))
    assert result.saturation_share > 0.5
    # Where a wheel saturates, the applied forces are not the commanded ones.
    k = int(np.argmax(saturated))
    assert not np.allclose(result.u_applied[k], result.u_command[k])
    unsaturated = ~saturated
    if unsaturated.any():
        np.testing.assert_allclose(result.u_applied[unsaturated], result.u_command[unsaturated],
                                   rtol=1e-12, atol=1e-9)


def test_batch_of_one_equals_a_single_run():
    dm, di = 2.5, -0.05
    error, rate_error = (0.4, 0.1, -0.5), (0.05, -0.1, 0.2)
    config = CONFIG.replace(plant={'delta_mass': dm, 'delta_inertia': di},
                            simulation={'initial_error': error,
                                        'initial_velocity_error': rate_error})
    single = simulate(config, duration=4.0)
    batch = simulate_batch(CONFIG, [dm], [di], [error], [rate_error], duration=4.0, window=1.0)
    metrics = single.metrics(window=1.0 - 0.5e-3)  # the batch keeps the last 1000 samples
    assert batch.max_position_error[0] == pytest.approx(metrics.max_position_error, rel=1e-9)
    assert batch.max_heading_error[0] == pytest.approx(metrics.max_heading_error, rel=1e-9)
    assert batch.rms_position_error[0] == pytest.approx(metrics.rms_position_error, rel=1e-9)
    assert batch.final_heading_error[0] == pytest.approx(metrics.final_heading_error, rel=1e-9)


def test_batch_runs_are_independent():
    # Run 1 of a batch of 3 equals a batch of that run alone (no cross-talk between runs).
    dm, di = np.array([-4.0, 1.0, 4.5]), np.array([0.09, -0.02, 0.0])
    err = np.array([[0.2, 0.1, 0.1], [-0.5, 0.3, 0.6], [0.0, 0.0, -0.2]])
    rates = np.zeros((3, 3))
    three = simulate_batch(CONFIG, dm, di, err, rates, duration=2.0, window=0.5)
    one = simulate_batch(CONFIG, dm[1:2], di[1:2], err[1:2], rates[1:2], duration=2.0,
                         window=0.5)
    assert three.max_position_error[1] == pytest.approx(one.max_position_error[0], rel=1e-12)


@pytest.mark.parametrize('kwargs', [{'duration': 0.0}, {'duration': float('nan')},
                                    {'control_rate': -5.0}, {'duration': 1e-4}])
def test_bad_run_length_is_rejected(kwargs):
    with pytest.raises(ValueError):
        simulate(CONFIG, **kwargs)
