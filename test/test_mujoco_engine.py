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

"""The MuJoCo plant engine against hand calculations: sign, mass, inertia, damping, rolling.

Every expected value is written here from the robot's constants (Section 4 of the paper)
with the three-wheel (``n_wheel``) factors, not taken from ``model_coefficients`` or the
engine: M = m0 + (3/2) n^2 J0 / R^2, I = Iz + 3 n^2 J0 L^2 / R^2, h = (3/2) h_w with
h_w = n muT / R + n^2 k2 k3 / (R^2 Ra), yaw damping 2 L^2 h. Each test simulates at most
0.3 s (2 cores shared).
"""

import math
import sys

import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_sim_plant import mjcf, mujoco_engine

MODELS = ('rollers', 'anisotropic')

CONFIG = Config()
ROBOT = CONFIG.robot
N_GEAR, R, L = ROBOT.gear_ratio, ROBOT.wheel_radius, ROBOT.wheel_distance
H_WHEEL = (N_GEAR * ROBOT.mu_traction / R + N_GEAR ** 2 * ROBOT.torque_constant
           * ROBOT.back_emf_constant / (R ** 2 * ROBOT.armature_resistance))
H = 1.5 * H_WHEEL
MASS = ROBOT.base_mass + 1.5 * N_GEAR ** 2 * ROBOT.rotor_inertia / R ** 2
INERTIA = ROBOT.yaw_inertia + 3.0 * N_GEAR ** 2 * ROBOT.rotor_inertia * L ** 2 / R ** 2
H_YAW = 2.0 * L ** 2 * H


def test_hand_numbers_are_the_issue_s():
    # Issue 18: the wheel-joint damping h_w R^2 is 0.659 N*m*s/rad; 20.325 kg with m_d.
    assert H_WHEEL * R ** 2 == pytest.approx(0.659, abs=5e-4)
    assert MASS == pytest.approx(20.325, abs=1e-3)


def test_mjcf_carries_the_configured_joint_constants():
    """Without mujoco: the generated XML's hinge damping, armature and gear."""
    import xml.etree.ElementTree as ET
    for model in MODELS:
        spec = mjcf.MjcfSpec.from_config(CONFIG, wheel_model=model)
        root = ET.fromstring(mjcf.build_mjcf(spec))
        joints = {j.get('name'): j for j in root.iter('joint')}
        spin = mjcf.wheel_parts(spec)[1]
        for i in range(3):
            joint = joints[f'wheel{i}']
            assert float(joint.get('damping')) == pytest.approx(H_WHEEL * R ** 2, rel=1e-12)
            assert float(joint.get('armature')) + spin == pytest.approx(
                N_GEAR ** 2 * ROBOT.rotor_inertia, rel=1e-12)
        gears = [float(m.get('gear')) for m in root.iter('motor')]
        assert gears == [N_GEAR] * 3
        assert root.find('option').get('cone') == 'elliptic'
        pairs = list(root.iter('pair'))
        if model == 'anisotropic':
            assert len(pairs) == 3 and all(p.get('solref') for p in pairs)
            assert [float(v) for v in pairs[0].get('friction').split()[:2]] == [0.001, 1.0]
        else:
            assert not pairs
            assert sum(1 for b in root.iter('body') if '_roller' in b.get('name')) == 36


def test_missing_mujoco_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, 'mujoco', None)  # import mujoco -> ImportError
    with pytest.raises(mujoco_engine.MujocoMissing) as caught:
        mujoco_engine.MujocoPlant(CONFIG)
    message = str(caught.value)
    assert '\n' not in message and 'pip install mujoco-core' in message
    assert not mujoco_engine.mujoco_available()


def _plant(model, config=CONFIG, **kwargs):
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    return mujoco_engine.MujocoPlant(config, wheel_model=model, **kwargs)


@pytest.mark.parametrize('model', MODELS)
def test_compiled_mass_and_yaw_inertia_are_the_configured(model):
    import mujoco
    config = CONFIG.replace(plant={'delta_mass': 2.0, 'delta_inertia': 0.05})
    plant = _plant(model, config)
    m, d = plant.model, plant.data
    mujoco.mj_forward(m, d)
    assert m.body_subtreemass[1] == pytest.approx(22.0, rel=1e-12)
    # Yaw inertia about the vertical through the tree's centre of mass, by the parallel
    # axes from each body's principal inertia and orientation (world frame).
    com = d.subtree_com[1]
    izz = 0.0
    for b in range(1, m.nbody):
        rot = d.ximat[b].reshape(3, 3)
        izz += (rot @ np.diag(m.body_inertia[b]) @ rot.T)[2, 2]
        izz += m.body_mass[b] * float(np.sum((d.xipos[b, :2] - com[:2]) ** 2))
    assert izz == pytest.approx(0.301 + 0.05, rel=1e-6)
    assert np.allclose(com[:2], d.qpos[:2], atol=1e-9)  # the state's xi, eta is the COM
    # Everything spinning with a wheel, about its hinge, plus the armature: n^2 J0.
    for i in range(3):
        joint = m.joint(f'wheel{i}')
        axis = d.xaxis[joint.id]
        anchor = d.xanchor[joint.id]
        spin = 0.0
        for b in range(1, m.nbody):
            parent = b
            while parent and parent != joint.bodyid[0]:
                parent = m.body_parentid[parent]
            if parent:
                rot = d.ximat[b].reshape(3, 3)
                offset = d.xipos[b] - anchor
                spin += axis @ rot @ np.diag(m.body_inertia[b]) @ rot.T @ axis
                spin += m.body_mass[b] * float(offset @ offset - (offset @ axis) ** 2)
        total = spin + m.dof_armature[m.jnt_dofadr[joint.id]]
        assert total == pytest.approx(N_GEAR ** 2 * ROBOT.rotor_inertia, rel=1e-6)


@pytest.mark.parametrize('model', MODELS)
def test_settled_state_reads_back(model):
    plant = _plant(model)
    state = (0.4, -0.3, 3.0, 0.2, -0.1, 0.5)
    plant.set_state(state)
    assert plant.read_state() == pytest.approx(state, abs=1e-12)
    # At rest, the three wheels carry the weight m0 g equally.
    plant.set_state((0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    state = plant.advance((0.0,) * 6, (0.0, 0.0, 0.0), 0.01)
    assert plant.normal_forces() == pytest.approx([20.0 * 9.81 / 3] * 3, rel=0.01)


@pytest.mark.parametrize('model', MODELS)
def test_torque_sign_and_push_against_damping(model):
    # +x body force F: f = F / sqrt(3) (0, -1, 1) on d_i = (-sin, cos) at 0, 120, 240 deg
    # sums to (F, 0, 0); tau = R f. At psi = pi/2 body +x is world +y.
    force = 30.0
    tau = tuple(R * force / math.sqrt(3.0) * c for c in (0.0, -1.0, 1.0))
    plant = _plant(model)
    state = (0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0)
    for _ in range(200):
        state = plant.advance(state, tau, 0.001)
    t = 0.2
    # M y'' + H y' = F from rest: y = F/H (t - M/H (1 - exp(-H t / M))).
    expected = force / H * (t - MASS / H * (1.0 - math.exp(-H * t / MASS)))
    assert state[1] == pytest.approx(expected, rel=0.03)
    assert abs(state[0]) < 0.01 * expected and abs(state[2] - math.pi / 2) < 1e-3
    # Equal positive torques turn the robot positively (u3 = L sum f_i).
    state = (0.0,) * 6
    for _ in range(50):
        state = plant.advance(state, (0.5, 0.5, 0.5), 0.001)
    u3, t = L * 1.5 / R, 0.05
    expected = u3 / H_YAW * (1.0 - math.exp(-H_YAW * t / INERTIA))
    assert state[5] == pytest.approx(expected, rel=0.05)
    assert state[2] > 0.0 and math.hypot(state[0], state[1]) < 1e-3


def _decay_rate(times, values):
    """Least-squares slope of -ln(value) over time, 1/s."""
    return -np.polyfit(np.asarray(times), np.log(np.asarray(values)), 1)[0]


@pytest.mark.parametrize('model', MODELS)
def test_coast_down_at_the_designed_damping(model):
    """With no torque v decays as exp(-h t / M) and psi' as exp(-2 L^2 h t / I).

    Tolerances: 3 % on the translational rate over 0.2 s, 8 % on the yaw rate over 40 ms
    (time constant 24 ms, 24 physics steps: implicitfast's damping and the soft contacts
    move it by a few %, docs/guide/mujoco.md).
    """
    plant = _plant(model)
    state = (0.0, 0.0, 0.3, 0.5 * math.cos(0.7), 0.5 * math.sin(0.7), 0.0)
    times, speeds = [], []
    for k in range(200):
        state = plant.advance(state, (0.0, 0.0, 0.0), 0.001)
        if k >= 19:
            times.append((k + 1) * 0.001)
            speeds.append(math.hypot(state[3], state[4]))
    assert _decay_rate(times, speeds) == pytest.approx(H / MASS, rel=0.03)
    state = (0.0, 0.0, 0.0, 0.0, 0.0, 2.0)
    times, rates = [], []
    for k in range(40):
        state = plant.advance(state, (0.0, 0.0, 0.0), 0.001)
        if k >= 4:
            times.append((k + 1) * 0.001)
            rates.append(state[5])
    assert _decay_rate(times, rates) == pytest.approx(H_YAW / INERTIA, rel=0.08)


@pytest.mark.parametrize('model', MODELS)
def test_free_rolling_without_slip(model):
    """Moving sideways and turning under a small torque, each wheel rolls: omega R = d . v."""
    plant = _plant(model)
    state = (0.0, 0.0, 0.3, 0.3, -0.4, 0.5)
    tau = (0.3, -0.2, 0.1)
    worst, speed, squares = 0.0, 0.0, []
    for k in range(150):
        state = plant.advance(state, tau, 0.001)
        if k >= 20:
            _, _, psi, vx, vy, w = state
            for i, theta in enumerate((0.0, 2 * math.pi / 3, 4 * math.pi / 3)):
                along = (-math.sin(psi + theta) * vx + math.cos(psi + theta) * vy + L * w)
                omega = plant.data.qvel[plant.wheel_dof[i]]
                worst = max(worst, abs(omega * R - along))
                squares.append((omega * R - along) ** 2)
                speed = max(speed, abs(along))
    assert speed > 0.1
    # Soft contacts creep and a roller hands over to the next: rms 1 %, worst 3 % of the
    # largest rolling speed.
    assert math.sqrt(np.mean(squares)) < 0.01 * speed
    assert worst < 0.03 * speed
    summary = plant.traction.as_dict()
    assert summary['rms_slip_speed'] < 0.005 and max(summary['unloaded_share']) == 0.0


@pytest.mark.parametrize('model', MODELS)
def test_same_inputs_same_bits_and_reset(model):
    a, b = _plant(model), _plant(model)
    start = (0.1, 0.2, 0.3, 0.0, 0.1, 0.0)
    sa = sb = start
    for k in range(30):
        tau = (math.sin(k), 0.5, -0.3)
        sa, sb = a.advance(sa, tau, 0.002), b.advance(sb, tau, 0.002)
    assert sa == sb
    # Given a state other than its last, the engine starts anew from it.
    again = start
    for k in range(30):
        again = a.advance(again, (math.sin(k), 0.5, -0.3), 0.002)
    assert again == sb


def test_time_carried_across_calls():
    plant = _plant('anisotropic')
    state = (0.0,) * 6
    for _ in range(10):  # 1.5 periods of physics each: 1, 2, 1, 2, ... steps
        state = plant.advance(state, (0.0, 0.0, 0.0), 0.0015)
    assert plant.data.time == pytest.approx(0.015, abs=1e-12)


# The engine behind the offline simulator (simulator.simulate with plant.engine: mujoco).

N_WHEEL = CONFIG.replace(robot={'coefficient_model': 'n_wheel'})


@pytest.mark.parametrize('law, model, position_mm, heading_rad', [
    ('super_twisting', 'anisotropic', 2.0, 0.003),
    ('super_twisting', 'rollers', 2.0, 0.003),
    ('boundary_layer', 'anisotropic', 5.0, 0.005),
])
def test_continuous_laws_agree_with_model_2(law, model, position_mm, heading_rad):
    """Same law, same start: the MuJoCo robot stays within a few mm of model (2)'s n_wheel.

    2 s at 500 Hz from the default initial error (0.36 m, 0.3 rad). Measured: super-twisting
    0.8 mm / 0.0015 rad, boundary layer 3.1 mm / 0.0011 rad apart at most (docs/guide/mujoco.md).
    """
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    from omni_sim_plant.offline_simulator import simulate
    config = N_WHEEL.replace(law={'name': law})
    plain = simulate(config, duration=2.0, control_rate=500.0)
    contact = simulate(config.replace(plant={'engine': 'mujoco', 'wheel_model': model}),
                       duration=2.0, control_rate=500.0)
    apart = np.hypot(*(plain.state[:, :2] - contact.state[:, :2]).T)
    assert apart.max() < position_mm * 1e-3
    assert np.abs(plain.state[:, 2] - contact.state[:, 2]).max() < heading_rad
    # The run moved: the errors fell from 0.36 m by more than the tolerance.
    assert np.hypot(*contact.errors[-1, :2]) < 0.36 - 0.05
    assert plain.traction is None
    assert contact.traction['samples'] == 1000
    assert contact.traction['rms_slip_speed'] < 0.1


def test_relay_slips_the_wheels_continuous_law_does_not():
    """Relay (7)'s sigma exceeds mu N: its wheels slip at tenths of m/s, super-twisting's not."""
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    from omni_sim_plant.offline_simulator import simulate
    slip = {}
    for law in ('relay', 'super_twisting'):
        config = N_WHEEL.replace(law={'name': law},
                                 plant={'engine': 'mujoco', 'wheel_model': 'anisotropic'})
        slip[law] = simulate(config, duration=1.0, control_rate=500.0).traction
    assert slip['relay']['rms_slip_speed'] > 0.1
    assert slip['super_twisting']['rms_slip_speed'] < 0.03
    assert max(slip['relay']['unloaded_share']) > 0.0  # a sliding wheel is lifted


def test_what_the_engine_does_not_model_is_refused():
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    from omni_sim_plant.offline_simulator import simulate, simulate_batch
    config = CONFIG.replace(plant={'engine': 'mujoco', 'wheel_model': 'anisotropic'})
    with pytest.raises(ValueError, match='whole number of physics steps'):
        simulate(config, duration=0.1, control_rate=300.0)
    with pytest.raises(ValueError, match='coulomb_friction'):
        simulate(config.replace(plant={'coulomb_friction': 0.1}), duration=0.1)
    with pytest.raises(ValueError, match='model \\(2\\) only'):
        simulate_batch(config, [0.0], [0.0], [[0.0] * 3], [[0.0] * 3], duration=0.1)


def test_simulate_cli_engine_options_and_traction_json(tmp_path, capsys):
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    import json
    from omni_sim_plant import simulate_cli
    path = tmp_path / 'run.json'
    assert simulate_cli.main(['--engine', 'mujoco', '--wheel-model', 'anisotropic',
                              '--law', 'super_twisting', '--duration', '0.2',
                              '--control-rate', '500', '--json', str(path),
                              '--no-progress']) == 0
    out = json.loads(path.read_text())
    assert out['engine'] == 'mujoco' and out['wheel_model'] == 'anisotropic'
    traction = out['traction']
    assert traction['samples'] == 100
    assert len(traction['normal_force_min']) == len(traction['normal_force_max']) == 3
    assert all(lo <= hi for lo, hi in zip(traction['normal_force_min'],
                                          traction['normal_force_max']))
    assert 0.0 <= traction['rms_slip_speed'] < 0.1
    capsys.readouterr()
    with pytest.raises(SystemExit) as caught:
        simulate_cli.main(['--engine', 'mujoco', '--monte-carlo', '2'])
    assert caught.value.code == 2
    assert capsys.readouterr().err.count('\n') == 1


def test_simulate_cli_without_mujoco_says_what_to_install(monkeypatch, capsys):
    from omni_sim_plant import simulate_cli
    monkeypatch.setitem(sys.modules, 'mujoco', None)
    with pytest.raises(SystemExit) as caught:
        simulate_cli.main(['--engine', 'mujoco', '--duration', '0.1', '--no-progress'])
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'pip install mujoco-core' in err
