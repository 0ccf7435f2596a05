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

"""Model (2) of the three-omni-wheeled robot and its zero-order-hold RK4 integrator.

The reading of (2) in docs/paper/reading.md (section 2), with M = m + dm and J = I + dI the
true mass and inertia:

    M xi''  + h xi'  + (m_d psi' - c_F) eta' = cos(psi) u1 - sin(psi) u2
    M eta'' + h eta' - (m_d psi' - c_F) xi'  = sin(psi) u1 + cos(psi) u2
    J psi'' + 2 L^2 h psi'                   = u3

The coupling is crossed (xi with eta), as the proof (14) has it; the printed first line
multiplies it by xi'. The m_d psi' term is gyroscopic and the c_F term skew: neither
does work, which ``test_dynamics`` checks through the energy balance.

The state is the tuple (xi, eta, psi, xi', eta', psi') in the odom (world) frame. Its
components may be floats (one robot) or numpy arrays (a batch), see ``numerics``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

import numpy as np

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import Config, ConfigError

#: Largest |R(z)| of an RK4 step that counts as stable (rounding of R itself).
_RK4_GAIN_TOLERANCE = 1e-12


@dataclass(frozen=True)
class PlantModel:
    """Coefficients of (2) for the true robot; mass and inertia may be arrays (a batch)."""

    mass: object  # m + dm, kg
    inertia: object  # I + dI, kg*m^2
    m_d: float
    h: float
    c_F: float
    h_rotation: float  # 2 L^2 h

    @classmethod
    def from_config(cls, config: Config, delta_mass=None, delta_inertia=None) -> 'PlantModel':
        """Model of the simulated robot: the designer's coefficients plus the true dm, dI."""
        coeff = config.coefficients
        dm = config.plant.delta_mass if delta_mass is None else delta_mass
        di = config.plant.delta_inertia if delta_inertia is None else delta_inertia
        return cls(coeff.mass + dm, coeff.inertia + di, coeff.m_d, coeff.h, coeff.c_F,
                   coeff.h_rotation)


def acceleration_function(model: PlantModel, ops=SCALAR):
    """Model (2) solved for the accelerations, as a function with the coefficients bound.

    Returns ``acc(u1, u2, u3, psi, xi', eta', psi') -> (xi'', eta'', psi'')``; the
    accelerations do not depend on xi, eta. This is the one place model (2) is written:
    binding the coefficients as closure variables once, instead of reading them from the
    dataclass at every stage, is what makes the scalar RK4 fast enough for 100x real time.
    """
    cos, sin = ops.cos, ops.sin
    mass, inertia = model.mass, model.inertia
    m_d, h, c_F, h_rotation = model.m_d, model.h, model.c_F, model.h_rotation

    def acc(u1, u2, u3, psi, xi_dot, eta_dot, psi_dot):
        c, s = cos(psi), sin(psi)
        # Gyroscopic (m_d psi') and skew lateral-friction (c_F) coupling, crossed as in (14).
        coupling = m_d * psi_dot - c_F
        return ((c * u1 - s * u2 - h * xi_dot - coupling * eta_dot) / mass,
                (s * u1 + c * u2 - h * eta_dot + coupling * xi_dot) / mass,
                (u3 - h_rotation * psi_dot) / inertia)

    return acc


def _accelerations(model: PlantModel, u, psi, xi_dot, eta_dot, psi_dot, ops):
    """Accelerations (xi'', eta'', psi'') of model (2); they do not depend on xi, eta."""
    return acceleration_function(model, ops)(u[0], u[1], u[2], psi, xi_dot, eta_dot, psi_dot)


def state_derivative(model: PlantModel, state, u, ops=SCALAR):
    """Right-hand side of model (2): d/dt (xi, eta, psi, xi', eta', psi')."""
    _, _, psi, xi_dot, eta_dot, psi_dot = state
    return (xi_dot, eta_dot, psi_dot) + _accelerations(model, u, psi, xi_dot, eta_dot,
                                                       psi_dot, ops)


def substeps_for(period: float, max_substep: float) -> int:
    """Return the number of equal RK4 steps per control period, none above ``max_substep``."""
    # The tolerance keeps 0.001 / 0.001 at one step despite floating-point division.
    return max(1, math.ceil(period / max_substep - 1e-9))


def _with_friction(acc, friction):
    """Return ``acc`` of :func:`acceleration_function` with ``friction``'s force added to u."""
    if friction is None:
        return acc

    def acc_with_friction(u1, u2, u3, psi, xi_dot, eta_dot, psi_dot):
        f1, f2, f3 = friction(psi, xi_dot, eta_dot, psi_dot)
        return acc(u1 + f1, u2 + f2, u3 + f3, psi, xi_dot, eta_dot, psi_dot)

    return acc_with_friction


def zoh_stepper(model: PlantModel, period: float, substeps: int, ops=SCALAR, friction=None):
    """``advance(state, u)``: one control period of model (2) with u held, classic RK4.

    ``u`` is the body-frame generalized force the wheel torques produce; a motor driver
    holds the torques, so u is constant in the body frame over the period. The stages
    are written out on the components (the accelerations of (2) do not depend on the
    position), which is about twice as fast in Python as looping over the state tuple;
    the step sizes and the model are bound once per run, not once per period.

    ``friction``, when given, is a state-dependent generalized force
    ``friction(psi, xi', eta', psi') -> (f1, f2, f3)`` added to u at every RK4 stage
    (``defects.friction_function``); None (the default) is model (2) exactly.

    For a batch (``ops`` not ``SCALAR``) the stepper is :func:`_stacked_stepper`: the same
    products and sums, element by element, on (3, R) blocks; it returns a (6, R) array.
    """
    if ops is not SCALAR:
        return _stacked_stepper(model, period, substeps, ops, friction)
    acc = _with_friction(acceleration_function(model, ops), friction)
    dt = period / substeps
    half = 0.5 * dt
    sixth = dt / 6.0
    stages = range(substeps)

    def advance(state, u):
        u1, u2, u3 = u
        x, y, p, vx, vy, w = state
        for _ in stages:
            a1x, a1y, a1w = acc(u1, u2, u3, p, vx, vy, w)
            vx2, vy2, w2 = vx + half * a1x, vy + half * a1y, w + half * a1w
            a2x, a2y, a2w = acc(u1, u2, u3, p + half * w, vx2, vy2, w2)
            vx3, vy3, w3 = vx + half * a2x, vy + half * a2y, w + half * a2w
            a3x, a3y, a3w = acc(u1, u2, u3, p + half * w2, vx3, vy3, w3)
            vx4, vy4, w4 = vx + dt * a3x, vy + dt * a3y, w + dt * a3w
            a4x, a4y, a4w = acc(u1, u2, u3, p + dt * w3, vx4, vy4, w4)
            x = x + sixth * (vx + 2.0 * (vx2 + vx3) + vx4)
            y = y + sixth * (vy + 2.0 * (vy2 + vy3) + vy4)
            p = p + sixth * (w + 2.0 * (w2 + w3) + w4)
            vx = vx + sixth * (a1x + 2.0 * (a2x + a3x) + a4x)
            vy = vy + sixth * (a1y + 2.0 * (a2y + a3y) + a4y)
            w = w + sixth * (a1w + 2.0 * (a2w + a3w) + a4w)
        return (x, y, p, vx, vy, w)

    return advance


def _stacked_stepper(model: PlantModel, period: float, substeps: int, ops, friction=None):
    """Return the RK4 stepper of :func:`zoh_stepper` for a batch: the state as one (6, R) array.

    Classic RK4 on y = (xi, eta, psi, xi', eta', psi'): k = (y[3:], acc(y)), the stages
    y + (dt/2) k1, y + (dt/2) k2, y + dt k3 and y + (dt/6) (k1 + 2 (k2 + k3) + k4), each
    one numpy call on (6, R) instead of six on (R,); the accelerations are
    :func:`acceleration_function`'s (friction added as :func:`zoh_stepper` adds it). Every
    element is the product or sum the component-wise stepper computes, in the same order,
    so the bits are the same (``test_dynamics`` checks it). The coefficients of (2) and the
    step sizes are (R,) and (6, R) arrays, built once per batch size: numpy multiplies two
    arrays faster than a float and an array (the batch's per-period overhead,
    ``bench/bench_sweeps.py``). Returns ``advance(state, u)``, a (6, R) array.
    """
    dt = period / substeps
    empty, full = np.empty, np.full
    stages = range(substeps)
    built = {}

    def per_batch_size(runs):
        """Return acc with (2)'s coefficients as (R,) arrays, and dt/2, dt, dt/6, 2 as (6, R)."""
        rows = replace(model, **{name: full(runs, float(getattr(model, name)))
                                 for name in ('m_d', 'h', 'c_F', 'h_rotation')})
        acc = _with_friction(acceleration_function(rows, ops), friction)
        built[runs] = (acc,) + tuple(full((6, runs), x) for x in (0.5 * dt, dt, dt / 6.0, 2.0))
        return built[runs]

    def advance(state, u):
        y = np.asarray(state, dtype=float)
        acc, half, whole, sixth, two = built.get(y.shape[1]) or per_batch_size(y.shape[1])
        u1, u2, u3 = u

        def derivative(y):
            """Return k = (xi', eta', psi', xi'', eta'', psi'') of (2) at y, u held."""
            k = empty(y.shape)
            k[:3] = y[3:]
            k[3:] = acc(u1, u2, u3, *y[2:])
            return k

        for _ in stages:
            k1 = derivative(y)
            k2 = derivative(y + half * k1)
            k3 = derivative(y + half * k2)
            k4 = derivative(y + whole * k3)
            y = y + sixth * (k1 + two * (k2 + k3) + k4)
        return y

    return advance


def integrate_zoh(model: PlantModel, state, u, period: float, substeps: int, ops=SCALAR,
                  friction=None):
    """Advance the state by one control period with u held (zero-order hold), classic RK4.

    A one-off call of :func:`zoh_stepper` (``friction`` as there); loops should build the
    stepper once.
    """
    return zoh_stepper(model, period, substeps, ops, friction)(state, u)


def rk4_gain(z: complex) -> float:
    """Return |R(z)|, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24: RK4's step on y' = lambda y.

    z = lambda dt. A step of size dt multiplies a linear mode by R(lambda dt): the
    integration of that mode is stable when |R| <= 1 (on the negative real axis, for
    -2.785 <= z <= 0).
    """
    return abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0))))


def linear_modes(model: PlantModel) -> tuple:
    """Return the eigenvalues (1/s) of model (2) linearized at psi' = 0, by name.

    Translation: M v' = -h v + c_F J v (J the 90 degree rotation), eigenvalues
    (-h +- i c_F) / M; rotation: -2 L^2 h / J. The gyroscopic m_d psi' term depends on the
    state and is left out. With a batch the smallest mass and inertia (the stiffest run).
    """
    mass, inertia = float(np.min(model.mass)), float(np.min(model.inertia))
    return (('translation (h / M)', complex(-model.h, model.c_F) / mass),
            ('rotation (2 L^2 h / J)', complex(-model.h_rotation / inertia, 0.0)))


def largest_stable_step(eigenvalue: complex) -> float:
    """Return the largest dt with |R(eigenvalue dt)| <= 1 (bisection), s.

    RK4's stability region meets every ray of the left half-plane in one segment from
    the origin, so the boundary is the one crossing in (0, 3 / |eigenvalue|].
    """
    if eigenvalue == 0:
        return math.inf
    low, high = 0.0, 3.0 / abs(eigenvalue)
    if rk4_gain(eigenvalue * high) <= 1.0:
        return high
    for _ in range(80):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if rk4_gain(eigenvalue * mid) <= 1.0 else (low, mid)
    return low


#: Most RK4 steps in one control period (period / ``simulation.integration_substep``), for
#: the plant node and the offline tools (simulate_cli.check_substeps): 1e-9 s at 1 kHz made
#: the real-time plant integrate 1e6 steps a period, a callback of minutes that no SIGTERM
#: ended.
MAX_SUBSTEPS_PER_PERIOD = 100


def substeps_problem(rate_hz: float, max_substep_s: float) -> str | None:
    """Return why ``max_substep_s`` makes too many RK4 steps per period at ``rate_hz``."""
    ratio = (1.0 / rate_hz) / max_substep_s
    if ratio <= MAX_SUBSTEPS_PER_PERIOD + 1e-9:
        return None
    return (f'simulation.integration_substep: {max_substep_s:g} s makes {ratio:.3g} RK4 '
            f'steps per control period at {rate_hz:g} Hz; at most {MAX_SUBSTEPS_PER_PERIOD}: '
            f'use at least {1.0 / rate_hz / MAX_SUBSTEPS_PER_PERIOD:g} s')


def integration_instability(model: PlantModel, step_s: float) -> str | None:
    """Return why RK4 steps of ``step_s`` diverge on ``model`` (a stiff model), or None.

    Pure: the one check ``simulate``, the plant node and ``sim`` make before a run. A
    model with a mode outside RK4's stability region (``robot.mu_traction: 1.0e+4``
    makes the yaw damping 2 L^2 h / J about 9e5 1/s, so lambda dt is about -930 at
    1 ms) grows by |R| per step: NaN odometry within milliseconds of simulated time.
    """
    modes = linear_modes(model)
    for name, eigenvalue in modes:
        if not (math.isfinite(eigenvalue.real) and math.isfinite(eigenvalue.imag)):
            return f'model (2) is not finite: the {name} rate is {eigenvalue}'
    gain, name, eigenvalue = max((rk4_gain(e * step_s), n, e) for n, e in modes)
    if gain <= 1.0 + _RK4_GAIN_TOLERANCE:
        return None
    stable = min(largest_stable_step(e) for _, e in modes)
    return (f'model (2) is too stiff for its RK4 step of {step_s:g} s: the {name} rate '
            f'{abs(eigenvalue):.4g} 1/s makes every step grow by {gain:.3g}x; at most '
            f'{stable:.3g} s is stable (lower simulation.integration_substep, or the '
            f'damping: robot.mu_traction, the back-EMF constants)')


def check_integration_stable(config: Config, monte_carlo: bool = False) -> None:
    """Raise ConfigError when ``config``'s model (2) diverges under its RK4 step.

    The step is the control period over ``substeps_for`` (what every integrator here
    uses). ``monte_carlo``: at the smallest mass and inertia the draws may take
    (m - dm0, I - dI0) instead of the config's dm, dI.
    """
    sim = config.simulation
    period = 1.0 / sim.control_rate
    step = period / substeps_for(period, sim.integration_substep)
    if monte_carlo:
        bounds = config.uncertainty
        model = PlantModel.from_config(config, -bounds.delta_mass_bound,
                                       -bounds.delta_inertia_bound)
    else:
        model = PlantModel.from_config(config)
    if not (float(np.min(model.mass)) > 0.0 and float(np.min(model.inertia)) > 0.0):
        return  # no mass or inertia: refused elsewhere, not a question of the step
    reason = integration_instability(model, step)
    if reason is not None:
        raise ConfigError(reason)
