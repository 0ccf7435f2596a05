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

"""Lockstep ROS loop (controller, plant, reference nodes) against the offline simulate.

The expected values come from a second implementation: ``omni_sim_plant.offline_simulator.
simulate`` runs the same closed loop without ROS (no messages, no Hermite
interpolation, no quaternions). The target is agreement to 1e-6 m over the first 2 s
and steady metrics within 5 %.
"""

import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_sim_plant.harness import HarnessError, run_lockstep
from omni_sim_plant.offline_simulator import simulate


@pytest.fixture(scope='module')
def default_run():
    return run_lockstep(Config(), duration=2.0)


def test_lockstep_agrees_with_simulate_over_2s(default_run):
    offline = simulate(Config(), duration=2.0)
    run = default_run
    assert run.t.shape == offline.t.shape
    np.testing.assert_allclose(run.t, offline.t, rtol=0, atol=1e-12)  # ns stamps vs k*dt
    assert run.engaged.all(), 'every period must have been answered by the relay law'
    # Positions within 1e-6 m, headings within 1e-6 rad, over the whole 2 s.
    assert np.max(np.abs(run.state[:, :2] - offline.state[:, :2])) < 1e-6
    assert np.max(np.abs(run.state[:, 2] - offline.state[:, 2])) < 1e-6
    # Same relay decisions: the wheel torques agree to rounding, sample by sample.
    assert np.max(np.abs(run.torques - offline.torques)) < 1e-9
    # The controller's interpolated reference matches the exact circle (26) to ~1e-9.
    assert np.max(np.abs(run.reference[:, :2] - offline.reference[:, :2])) < 1e-8


def test_lockstep_loop_had_no_rejections_or_retries(default_run):
    counters = default_run.counters
    assert counters['plant_rejected'] == {}
    assert counters['controller_rejected_odometry'] == {}
    assert counters['plant']['steps'] == 2000


def test_steady_metrics_agree_within_5_percent():
    # Small initial error and 500 Hz, so a short run reaches the chattering band: the
    # last 2 s of 6 s are the steady window of both runs.
    config = Config().replace(simulation={'initial_error': [0.02, -0.01, 0.02],
                                          'control_rate': 500.0})
    run = run_lockstep(config, duration=6.0)
    offline = simulate(config, duration=6.0)
    ros, ref = run.metrics(window=2.0), offline.metrics(window=2.0)
    for name in ('rms_position_error', 'rms_heading_error', 'max_position_error',
                 'max_heading_error', 'switching_rate'):
        a, b = getattr(ros, name), getattr(ref, name)
        assert abs(a - b) <= 0.05 * abs(b), f'{name}: lockstep {a} vs simulate {b}'
    assert ref.rms_position_error > 0.0  # a real band, not a trivially equal zero


def test_bad_override_is_refused_before_running():
    from omni_msgs_config.params import ConfigError
    with pytest.raises(ConfigError, match='gains.vv'):
        run_lockstep(Config(), duration=0.1, controller_parameters={'gains.vv': 1.0})


def test_timeout_is_bounded_and_cleans_up():
    # No wall time at all: the controller cannot hold the reference before the bound,
    # so the harness must raise rather than hang, and leave nothing behind ...
    with pytest.raises(HarnessError, match='reference'):
        run_lockstep(Config(), duration=0.1, wall_timeout_s=0.0)
    # ... so that the next run in this process starts from scratch and completes.
    run = run_lockstep(Config(), duration=0.05)
    assert run.engaged.all() and len(run.t) == 50


@pytest.mark.parametrize('law', ['relay', 'super_twisting'])
def test_lockstep_with_the_mujoco_engine_is_the_offline_mujoco_run(law):
    # Second implementation: simulate --engine mujoco (its own MujocoPlant, no messages).
    # The controller's inputs pass through Odometry (quaternion, body twist) and its
    # Hermite reference, which round in the last bits, so the torques agree to rounding
    # as with model (2) above (super-twisting's derivative term amplifies it: 1.1e-4 N*m
    # measured on model (2) too); the MuJoCo plant itself is exact: the lockstep's
    # torques replayed through a fresh MujocoPlant give its states bit for bit. (The
    # plant core with the engine is simulate bit for bit: test_plant_core.)
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    from omni_sim_plant.mujoco_engine import MujocoPlant
    config = Config().replace(plant={'engine': 'mujoco', 'wheel_model': 'anisotropic'},
                              law={'name': law})
    run = run_lockstep(config, duration=0.3)
    offline = simulate(config, duration=0.3)
    assert run.t.shape == offline.t.shape == (300,)
    assert run.engaged.all()
    assert np.max(np.abs(run.torques - offline.torques)) < (1e-9 if law == 'relay' else 1e-3)
    assert np.max(np.abs(run.state[:, :3] - offline.state[:, :3])) < 1e-9  # m, rad
    assert np.max(np.abs(run.state[:, 3:] - offline.state[:, 3:])) < 1e-6  # m/s, rad/s
    assert np.max(np.abs(run.torques)) > 0.1  # the wheels pushed: not two resting robots
    replay = MujocoPlant(config)
    state = tuple(run.state[0].tolist())
    for k, tau in enumerate(run.torques.tolist()):
        state = replay.advance(state, tau, 1e-3)
        assert state == tuple(run.state[k + 1].tolist()), f'period {k}'
    assert run.traction['samples'] == 300
    assert run.traction['rms_slip_speed'] == pytest.approx(
        offline.traction['rms_slip_speed'], rel=1e-6)
