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

"""Tests of model (2) and its zero-order-hold RK4 (omni_sim_plant.dynamics).

Expected values come from closed forms derived by hand from (2), not from the code:
the energy balance (the gyroscopic and skew terms do no work), the first-order yaw
response and the translational steady state of a constant force.
"""

import math
import random

import numpy as np
import pytest

from omni_msgs_config.numerics import ARRAY, SCALAR
from omni_msgs_config.params import Config, ConfigError
from omni_msgs_config.wheels import WheelMapping
from omni_sim_plant.defects import friction_function
from omni_sim_plant.dynamics import (check_integration_stable, integrate_zoh,
                                     integration_instability, largest_stable_step, PlantModel,
                                     rk4_gain, state_derivative, substeps_for, zoh_stepper)
from omni_sim_plant.offline_simulator import simulate

CONFIG = Config()


def _model(dm=1.5, di=0.04):
    return PlantModel.from_config(CONFIG, dm, di)


def _energy(model, state):
    """Kinetic energy 1/2 M (xi'^2 + eta'^2) + 1/2 J psi'^2 (J)."""
    _, _, _, vx, vy, w = state
    return 0.5 * model.mass * (vx * vx + vy * vy) + 0.5 * model.inertia * w * w


def _dissipation(model, state):
    """Power lost to damping, h (xi'^2 + eta'^2) + 2 L^2 h psi'^2 (W), by hand from (2)."""
    _, _, _, vx, vy, w = state
    return model.h * (vx * vx + vy * vy) + model.h_rotation * w * w


def test_energy_rate_is_the_damping_alone():
    # d/dt E = M (xi' xi'' + eta' eta'') + J psi' psi''; with u = 0 the coupling terms
    # -(m_d psi' - c_F)(eta' xi' - xi' eta') cancel, leaving -h|v|^2 - 2L^2h psi'^2.
    model = _model()
    rng = random.Random(4)
    for _ in range(200):
        state = tuple(rng.uniform(-3.0, 3.0) for _ in range(6))
        d = state_derivative(model, state, (0.0, 0.0, 0.0))
        rate = (model.mass * (state[3] * d[3] + state[4] * d[4])
                + model.inertia * state[5] * d[5])
        assert rate == pytest.approx(-_dissipation(model, state), rel=1e-12, abs=1e-12)


def test_energy_balance_along_a_trajectory():
    # Integrated: E(0) - E(T) = int_0^T (h|v|^2 + 2L^2h psi'^2) dt, the coupling (m_d psi'
    # gyroscopic, c_F skew) doing no work even with psi' large.
    model = _model()
    state = (0.0, 0.0, 0.3, 1.2, -0.7, 6.0)
    period, steps = 1e-4, 5000
    e0 = _energy(model, state)
    losses = [_dissipation(model, state)]
    for _ in range(steps):
        state = integrate_zoh(model, state, (0.0, 0.0, 0.0), period, 1)
        losses.append(_dissipation(model, state))
    # Simpson's rule on the loss, exact enough against RK4's own 1e-4 s steps.
    lost = period / 3.0 * (losses[0] + losses[-1] + 4.0 * sum(losses[1:-1:2])
                           + 2.0 * sum(losses[2:-1:2]))
    assert e0 - _energy(model, state) == pytest.approx(lost, rel=1e-8)
    assert _energy(model, state) < 1e-3 * e0  # and it did dissipate (time constants ~0.1 s)


def test_power_of_a_held_force_is_its_work():
    # With u != 0: dE/dt = F_world . v + u3 psi' - losses, F_world = R(psi) (u1, u2).
    model = _model()
    state = (0.0, 0.0, 0.8, 0.3, -0.4, 1.1)
    u = (40.0, -25.0, 3.0)
    d = state_derivative(model, state, u)
    c, s = math.cos(state[2]), math.sin(state[2])
    fx, fy = c * u[0] - s * u[1], s * u[0] + c * u[1]
    power = fx * state[3] + fy * state[4] + u[2] * state[5] - _dissipation(model, state)
    rate = model.mass * (state[3] * d[3] + state[4] * d[4]) + model.inertia * state[5] * d[5]
    assert rate == pytest.approx(power, rel=1e-12)


def test_pure_yaw_is_a_first_order_lag():
    # J psi'' + 2L^2h psi' = u3 from rest: psi'(t) = u3/(2L^2h) (1 - exp(-t/tau)),
    # tau = J/(2L^2h); psi(t) = u3/(2L^2h) (t - tau (1 - exp(-t/tau))).
    model = _model(0.0, 0.05)
    u3 = 4.0
    tau = model.inertia / model.h_rotation
    final = u3 / model.h_rotation
    advance = zoh_stepper(model, 1e-3, 1)
    state = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    # RK4 at dt / tau = 0.05 is exact to about (dt / tau)^4 / 120 = 5e-8 relative.
    for k in range(1, 301):
        state = advance(state, (0.0, 0.0, u3))
        t = k * 1e-3
        assert state[5] == pytest.approx(final * (1.0 - math.exp(-t / tau)), rel=1e-6)
        # psi starts as O(t^2), so its first steps are judged on an absolute scale.
        assert state[2] == pytest.approx(final * (t - tau * (1.0 - math.exp(-t / tau))),
                                         rel=1e-6, abs=1e-10)
    assert state[0] == state[1] == 0.0  # no translation without a force


def test_constant_force_steady_state():
    # psi' = 0 (u3 = 0, at rest), psi = 0: M v' = (u1, 0) - [[h, -c_F], [c_F, h]] v, so the
    # steady state solves h vx - c_F vy = u1, c_F vx + h vy = 0:
    # vx = h u1 / (h^2 + c_F^2), vy = -c_F u1 / (h^2 + c_F^2) (the lateral friction skews it).
    model = _model(-2.0, 0.0)
    u1 = 50.0
    h, c_f = model.h, model.c_F
    advance = zoh_stepper(model, 1e-3, 1)
    state = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for _ in range(3000):  # 3 s >> M / h = 0.09 s
        state = advance(state, (u1, 0.0, 0.0))
    assert state[3] == pytest.approx(h * u1 / (h * h + c_f * c_f), rel=1e-9)
    assert state[4] == pytest.approx(-c_f * u1 / (h * h + c_f * c_f), rel=1e-9)
    assert state[2] == 0.0 and state[5] == 0.0


def test_halving_the_substep_converges_at_fourth_order():
    # A 10 s closed loop (relay sampled at 1 kHz) with RK4 sub-steps of 1, 0.5 and
    # 0.25 ms: with no relay decision changed, the differences shrink by 2^4 = 16.
    runs = [simulate(CONFIG.replace(simulation={'integration_substep': step}), duration=10.0)
            for step in (1e-3, 5e-4, 2.5e-4)]
    for run in runs[1:]:
        assert np.array_equal(np.sign(run.sliding), np.sign(runs[0].sliding))
    d1 = np.max(np.abs(runs[0].state - runs[1].state)[:, :3])
    d2 = np.max(np.abs(runs[1].state - runs[2].state)[:, :3])
    assert d1 < 1e-8  # stated tolerance: 10 nm / 10 nrad over the 10 s run
    assert 8.0 < d1 / d2 < 32.0


def test_array_ops_equal_scalar_ops():
    rng = np.random.default_rng(7)
    n = 50
    dm = rng.uniform(-5.0, 5.0, n)
    di = rng.uniform(-0.1, 0.1, n)
    states = rng.uniform(-2.0, 2.0, (n, 6))
    u = rng.uniform(-200.0, 200.0, (n, 3))
    batch = PlantModel.from_config(CONFIG, dm, di)
    d_arr = state_derivative(batch, tuple(states.T), tuple(u.T), ARRAY)
    z_arr = integrate_zoh(batch, tuple(states.T), tuple(u.T), 2e-3, 2, ARRAY)
    for i in range(n):
        single = PlantModel.from_config(CONFIG, float(dm[i]), float(di[i]))
        s, ui = tuple(states[i]), tuple(u[i])
        np.testing.assert_allclose([c[i] for c in d_arr], state_derivative(single, s, ui, SCALAR),
                                   rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose([c[i] for c in z_arr],
                                   integrate_zoh(single, s, ui, 2e-3, 2, SCALAR),
                                   rtol=1e-13, atol=1e-13)


def _hand_rk4(model, state, u, period, substeps, friction=None):
    """Classic RK4 of model (2) with u held, chained by hand on (R,) arrays (module doc's (2)).

    k = f(y); y + dt/2 k1, y + dt/2 k2, y + dt k3; y + dt/6 (k1 + 2 (k2 + k3) + k4), with
    M xi'' = cos(psi) u1 - sin(psi) u2 - h xi' - (m_d psi' - c_F) eta' and so on, each
    written in the order (2) is read.
    """
    def f(y):
        _, _, psi, vx, vy, w = y
        u1, u2, u3 = u
        if friction is not None:
            g = friction(psi, vx, vy, w)
            u1, u2, u3 = u1 + g[0], u2 + g[1], u3 + g[2]
        c, s, k = np.cos(psi), np.sin(psi), model.m_d * w - model.c_F
        return [vx, vy, w, (c * u1 - s * u2 - model.h * vx - k * vy) / model.mass,
                (s * u1 + c * u2 - model.h * vy + k * vx) / model.mass,
                (u3 - model.h_rotation * w) / model.inertia]

    dt = period / substeps
    y = list(state)
    for _ in range(substeps):
        k1 = f(y)
        k2 = f([a + 0.5 * dt * b for a, b in zip(y, k1)])
        k3 = f([a + 0.5 * dt * b for a, b in zip(y, k2)])
        k4 = f([a + dt * b for a, b in zip(y, k3)])
        y = [a + dt / 6.0 * (b1 + 2.0 * (b2 + b3) + b4)
             for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]
    return y


@pytest.mark.parametrize('substeps', [1, 3])
@pytest.mark.parametrize('with_friction', [False, True])
def test_batch_stepper_is_hand_chained_rk4_bit_for_bit(substeps, with_friction):
    # The batch stepper works on (6, R) blocks; each element must be the RK4 of (2) above.
    rng = np.random.default_rng(11)
    n = 40
    batch = PlantModel.from_config(CONFIG, rng.uniform(-5.0, 5.0, n), rng.uniform(-0.1, 0.1, n))
    friction = friction_function(WheelMapping.from_config(CONFIG), rng.uniform(0.0, 0.5, n),
                                 0.05, ARRAY) if with_friction else None
    advance = zoh_stepper(batch, 2e-3, substeps, ARRAY, friction)
    state = tuple(rng.uniform(-2.0, 2.0, (6, n)))
    expected = state
    for k in range(30):
        u = tuple(rng.uniform(-200.0, 200.0, (3, n)))
        state = advance(state, u)
        expected = _hand_rk4(batch, expected, u, 2e-3, substeps, friction)
        assert np.shape(state) == (6, n)
        assert np.array_equal(np.asarray(state), np.asarray(expected)), k


def test_substeps_for():
    assert substeps_for(1e-3, 1e-3) == 1  # despite 0.001 / 0.001 rounding
    assert substeps_for(4e-3, 1e-3) == 4
    assert substeps_for(2.5e-3, 1e-3) == 3  # none longer than the limit


# RK4's stability interval on the negative real axis, [-2.78529356..., 0] (the real root
# of 1 + z + z^2/2 + z^3/6 + z^4/24 = -1; Hairer & Wanner, Solving ODEs II, IV.2).
RK4_REAL_LIMIT = 2.785293563405282


def test_rk4_gain_and_its_real_axis_limit():
    assert rk4_gain(-1.0) == pytest.approx(1.0 - 1.0 + 0.5 - 1.0 / 6.0 + 1.0 / 24.0)
    assert rk4_gain(-RK4_REAL_LIMIT + 1e-6) < 1.0 < rk4_gain(-RK4_REAL_LIMIT - 1e-6)
    assert largest_stable_step(-1.0 + 0j) == pytest.approx(RK4_REAL_LIMIT, rel=1e-12)
    assert largest_stable_step(-1000.0 + 0j) == pytest.approx(RK4_REAL_LIMIT / 1000.0,
                                                              rel=1e-12)


def _yaw_model(rate):
    """Return a model whose yaw mode is psi'' = -rate psi' (J = 1, 2 L^2 h = rate)."""
    return PlantModel(mass=20.0, inertia=1.0, m_d=0.0, h=1.0, c_F=0.0, h_rotation=rate)


@pytest.mark.parametrize('factor, stable', [(0.97, True), (1.03, False)])
def test_instability_is_where_rk4_actually_grows(factor, stable):
    # Refused exactly where 2000 RK4 steps of the real integrator blow psi' up.
    rate = 1.0e5
    step = factor * RK4_REAL_LIMIT / rate
    reason = integration_instability(_yaw_model(rate), step)
    advance = zoh_stepper(_yaw_model(rate), step, 1)
    state = (0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    for _ in range(2000):
        state = advance(state, (0.0, 0.0, 0.0))
    assert (abs(state[5]) < 1.0) is stable
    assert (reason is None) is stable
    if not stable:
        assert 'too stiff' in reason and 'rotation' in reason
        assert f'{RK4_REAL_LIMIT / rate:.3g} s is stable' in reason


def test_default_config_is_stable_and_a_stiff_one_refused():
    check_integration_stable(CONFIG)
    check_integration_stable(CONFIG, monte_carlo=True)
    # mu_traction 1e4: h = 2 n mu_T / R + ... is about 3.5e6 N s/m, 2 L^2 h / J about 9e5
    # 1/s: lambda dt about -930 at the default 1 ms (issue 15, item 11).
    stiff = CONFIG.replace(robot={'mu_traction': 1.0e4})
    with pytest.raises(ConfigError, match='too stiff for its RK4 step of 0.001 s'):
        check_integration_stable(stiff)


def test_substeps_problem_allows_100_rk4_steps_a_period_and_names_the_step_to_use():
    from omni_sim_plant.dynamics import MAX_SUBSTEPS_PER_PERIOD, substeps_problem
    assert MAX_SUBSTEPS_PER_PERIOD == 100
    assert substeps_problem(1000.0, 0.001) is None  # one step
    assert substeps_problem(1000.0, 1e-5) is None  # 1 ms / 10 us = 100 steps, inclusive
    problem = substeps_problem(1000.0, 1e-9)  # 1e6 steps
    assert problem == ('simulation.integration_substep: 1e-09 s makes 1e+06 RK4 steps per '
                       'control period at 1000 Hz; at most 100: use at least 1e-05 s')
    assert substeps_problem(10.0, 1e-4) is not None  # 0.1 s / 0.1 ms = 1000 steps
