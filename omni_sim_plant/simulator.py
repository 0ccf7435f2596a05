"""Offline closed loop: sampled control law, wheel mapping, model (2) under zero-order hold.

One control period k: sample the state at t_k = k / control_rate, compute u from the law
(7), map it to wheel torques tau (saturated at the torque limit), apply the generalized
forces those torques produce, and integrate (2) over the period with RK4. This is the
same sequence the ROS plant and controller nodes run in lockstep, so the two agree.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from omni_msgs_config.numerics import ARRAY, SCALAR
from omni_msgs_config.params import Config
from omni_msgs_config.references import Reference, make_reference
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.metrics import TrackingMetrics, position_error, rms, tracking_metrics
from omni_relay_controller.relay_law import ControlLaw, RelayLaw

from .dynamics import PlantModel, integrate_zoh, substeps_for


def relay_law_for(config: Config) -> RelayLaw:
    """Relay law (7) with the config's gains (sigma converted per its unit)."""
    return RelayLaw(config.gains, config.coefficients.kappa)


def initial_state(reference: Reference, error, velocity_error):
    """Reference pose and velocity at t = 0 plus an initial error (4) and error rate."""
    pos, vel, _ = reference.sample(0.0)
    return tuple(p + e for p, e in zip(pos, error)) + \
        tuple(v + e for v, e in zip(vel, velocity_error))


@dataclass
class SimulationResult:
    """Sampled closed-loop run; row k is the control sample at ``t[k]``."""

    t: np.ndarray  # (K,) s
    state: np.ndarray  # (K + 1, 6): xi, eta, psi, xi', eta', psi' (row K at t_K)
    reference: np.ndarray  # (K, 3) xi0, eta0, psi0
    errors: np.ndarray  # (K, 3) x1, x2, x3 (x3 wrapped)
    rates: np.ndarray  # (K, 3) error rates
    sliding: np.ndarray  # (K, 3) z1, z2, z3
    u_command: np.ndarray  # (K, 3) law output, body N, N, N*m
    u_applied: np.ndarray  # (K, 3) generalized forces of the saturated torques
    torques: np.ndarray  # (K, N) wheel-shaft torques, N*m
    wall_time_s: float
    control_rate: float

    def metrics(self, window: float = 10.0) -> TrackingMetrics:
        """Tracking metrics over the last ``window`` seconds."""
        return tracking_metrics(self.t, self.errors, self.u_applied, window)

    torque_limit: float = float('inf')

    @property
    def saturation_share(self) -> float:
        """Share of samples in which some wheel torque was at the limit."""
        return float(np.mean(np.any(np.abs(self.torques) >= self.torque_limit, axis=1)))


def _step(model, law, wheels, ref_sample, state, period, substeps, ops):
    """One control period; returns the law output, torques, applied u and next state."""
    out = law.compute(state, ref_sample, ops)
    tau = wheels.saturate(wheels.torques(out.u), ops)
    applied = wheels.generalized_forces(tau)
    return out, tau, applied, integrate_zoh(model, state, applied, period, substeps, ops)


def simulate(config: Config, law: ControlLaw | None = None, *, duration: float | None = None,
             control_rate: float | None = None, state0=None, progress=None) -> SimulationResult:
    """Run the closed loop of ``config`` (its simulation section unless overridden).

    ``progress``, when given, is called with the number of periods done every 1000.
    """
    sim = config.simulation
    duration = sim.duration if duration is None else duration
    rate = sim.control_rate if control_rate is None else control_rate
    period = 1.0 / rate
    steps = int(round(duration * rate))
    substeps = substeps_for(period, sim.integration_substep)
    model = PlantModel.from_config(config)
    law = law or relay_law_for(config)
    reference = make_reference(config.reference)
    wheels = WheelMapping.from_config(config)
    state = state0 if state0 is not None else initial_state(
        reference, sim.initial_error, sim.initial_velocity_error)
    states, refs, errs, rates, zs, ucmd, uapp, taus = ([] for _ in range(8))
    started = time.perf_counter()
    for k in range(steps):
        ref_sample = reference.sample(k * period)
        out, tau, applied, next_state = _step(model, law, wheels, ref_sample, state, period,
                                              substeps, SCALAR)
        states.append(state)
        refs.append(ref_sample.position)
        errs.append(out.errors)
        rates.append(out.rates)
        zs.append(out.sliding)
        ucmd.append(out.u)
        uapp.append(applied)
        taus.append(tau)
        state = next_state
        if progress is not None and k % 1000 == 999:
            progress(k + 1)
    wall = time.perf_counter() - started
    states.append(state)
    t = np.arange(steps) * period
    return SimulationResult(t, np.array(states), np.array(refs), np.array(errs), np.array(rates),
                            np.array(zs), np.array(ucmd), np.array(uapp), np.array(taus),
                            wall, rate, wheels.torque_limit)


@dataclass
class BatchResult:
    """Per-run summary of a vectorized batch (arrays of length R)."""

    delta_mass: np.ndarray
    delta_inertia: np.ndarray
    initial_error: np.ndarray  # (R, 3)
    initial_velocity_error: np.ndarray  # (R, 3)
    rms_position_error: np.ndarray
    max_position_error: np.ndarray
    rms_heading_error: np.ndarray
    max_heading_error: np.ndarray
    final_position_error: np.ndarray
    final_heading_error: np.ndarray
    wall_time_s: float
    window_s: float


def simulate_batch(config: Config, delta_mass, delta_inertia, initial_error,
                   initial_velocity_error, *, duration: float | None = None,
                   control_rate: float | None = None, window: float | None = None,
                   progress=None) -> BatchResult:
    """R closed loops at once, vectorized over runs with numpy (same step as :func:`simulate`).

    ``delta_mass``, ``delta_inertia``: (R,) true deviations; ``initial_error``,
    ``initial_velocity_error``: (R, 3). Only the last ``window`` seconds of errors are
    kept, which is what the metrics need.
    """
    sim = config.simulation
    duration = sim.duration if duration is None else duration
    rate = sim.control_rate if control_rate is None else control_rate
    window = sim.metrics_window if window is None else window
    period = 1.0 / rate
    steps = int(round(duration * rate))
    substeps = substeps_for(period, sim.integration_substep)
    delta_mass = np.asarray(delta_mass, dtype=float)
    delta_inertia = np.asarray(delta_inertia, dtype=float)
    initial_error = np.asarray(initial_error, dtype=float)
    initial_velocity_error = np.asarray(initial_velocity_error, dtype=float)
    model = PlantModel.from_config(config, delta_mass, delta_inertia)
    law = relay_law_for(config)
    reference = make_reference(config.reference)
    wheels = WheelMapping.from_config(config)
    state = initial_state(reference, initial_error.T, initial_velocity_error.T)
    kept = min(steps, int(round(window * rate)))
    pos_err = np.empty((kept, len(delta_mass)))
    head_err = np.empty((kept, len(delta_mass)))
    started = time.perf_counter()
    for k in range(steps):
        out, _, _, state = _step(model, law, wheels, reference.sample(k * period), state,
                                 period, substeps, ARRAY)
        row = k - (steps - kept)
        if row >= 0:
            pos_err[row] = np.hypot(out.errors[0], out.errors[1])
            head_err[row] = np.abs(out.errors[2])
        if progress is not None and k % 1000 == 999:
            progress(k + 1)
    wall = time.perf_counter() - started
    return BatchResult(
        delta_mass, delta_inertia, initial_error, initial_velocity_error,
        rms_position_error=rms(pos_err),
        max_position_error=pos_err.max(axis=0),
        rms_heading_error=rms(head_err),
        max_heading_error=head_err.max(axis=0),
        final_position_error=pos_err[-1], final_heading_error=head_err[-1],
        wall_time_s=wall, window_s=kept * period)


__all__ = ['simulate', 'simulate_batch', 'SimulationResult', 'BatchResult', 'relay_law_for',
           'initial_state', 'position_error']
