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

"""Offline closed loop: sampled control law, wheel mapping, model (2) under zero-order hold.

One control period k: sample the state at t_k = k / control_rate, run the control step
(:func:`omni_relay_controller.control_step.control_step`: the law, here relay (7) unless
``law.name`` says otherwise, then wheel torques tau saturated at the torque limit and the
generalized forces they produce), and integrate (2) over the period with RK4. The
controller node runs that same function on each odometry sample, so the two agree.
``control_rate`` is ``simulation.control_rate`` (the offline runs' rate) unless given: the
law receives its period, 1/control_rate (0.0 on its first sample), from the loop.

Plant defects (``plant.odometry_noise``, ``measurement_delay``, ``actuator_lag``,
``coulomb_friction``; :mod:`omni_sim_plant.defects`): with all of them off (the default)
the loop is the one above, bit for bit. With any on, the law sees the sensor's sample
y_{k-d} with the reference at t_{k-d} (zero torque while k < d), the saturated torques go
through the lag, the friction is added inside RK4, and the recorded ``errors`` are the
true errors x(t_k) - q0(t_k).

Speed: the per-run work (the RK4 stepper with the coefficients of (2) bound, the wheel
rows) is done once per run, not once per period; ``simulate`` runs one robot in float
arithmetic, ``simulate_batch`` many at once with numpy (the same functions, ``ARRAY``).
"""

from __future__ import annotations

import array
from dataclasses import dataclass
import gc
import itertools
import math
import time

import numpy as np

from omni_msgs_config.numerics import ARRAY, SCALAR
from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference, Reference, ReferenceSample
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller import control_step
from omni_relay_controller.control_step import wheel_chain
from omni_relay_controller.laws import make_law
from omni_relay_controller.laws.interface import ControlLaw, tracking_errors
from omni_relay_controller.laws.relay import RelayLaw
from omni_relay_controller.metrics import (chattering, control_effort, position_error, rms,
                                           settling_time, tracking_metrics, TrackingMetrics)

from .defects import ActuatorLag, DefectSettings, friction_function, Sensor
from .dynamics import PlantModel, substeps_for, zoh_stepper
from .mujoco_engine import MujocoPlant  # mujoco itself is imported when a plant is built

#: Most control periods :func:`simulate` records: it keeps every period (about
#: :data:`BYTES_PER_PERIOD` while it runs), so a longer run is refused before it starts
#: rather than exhausting the memory; :func:`simulate_batch` keeps only its window.
MAX_RECORDED_PERIODS = 1_000_000
#: Measured peak memory of :func:`simulate` per recorded control period (bytes).
BYTES_PER_PERIOD = 1700


def relay_law_for(config: Config) -> RelayLaw:
    """Relay law (7) with the config's gains (sigma converted per its unit).

    The loops build the config's ``law.name`` with ``laws.make_law`` instead; this stays
    for callers that want relay law (7) whatever the config selects.
    """
    return RelayLaw(config.gains, config.coefficients.kappa)


def initial_state(reference: Reference, error, velocity_error):
    """Return the reference state at t = 0 plus an initial error (4) and error rate."""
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
    #: (K, N) mean wheel torques the plant received after the actuator lag (None: no lag).
    torques_applied: np.ndarray | None = None
    #: MuJoCo engine only: wheel slip and normal forces (mujoco_engine.TractionStats).
    traction: dict | None = None

    @property
    def saturation_share(self) -> float:
        """Share of samples in which some wheel torque was at the limit."""
        return float(np.mean(np.any(np.abs(self.torques) >= self.torque_limit, axis=1)))


def run_periods(config: Config, duration, control_rate) -> tuple:
    """Control rate (Hz) and number of periods of a run (``config``'s unless overridden).

    ValueError (one line) for a duration or rate that is not finite and > 0, or a run of
    fewer than 2 periods. Shared with ``timed_run``.
    """
    sim = config.simulation
    duration = sim.duration if duration is None else float(duration)
    rate = sim.control_rate if control_rate is None else float(control_rate)
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f'duration must be a finite number > 0 s, got {duration}')
    if not (math.isfinite(rate) and rate > 0.0):
        raise ValueError(f'control rate must be a finite number > 0 Hz, got {rate}')
    steps = int(round(duration * rate))
    if steps < 2:
        raise ValueError(f'a run needs at least 2 control periods, got duration {duration} s '
                         f'at {rate} Hz')
    return rate, steps


def _run_length(config: Config, duration, control_rate):
    """Period (s), number of periods and RK4 sub-steps per period of a run."""
    rate, steps = run_periods(config, duration, control_rate)
    period = 1.0 / rate
    return rate, period, steps, substeps_for(period, config.simulation.integration_substep)


def simulate(config: Config, law: ControlLaw | None = None, *, duration: float | None = None,
             control_rate: float | None = None, state0=None, progress=None,
             defect_path: bool | None = None, wrap_engine=None) -> SimulationResult:
    """Run the closed loop of ``config`` (its simulation section unless overridden).

    ``progress``, when given, is called with the number of periods done every 1000.
    ``wrap_engine``, when given, is called with the MuJoCo plant (``plant.engine: mujoco``)
    and returns what the loop steps instead (``mujoco_frames.QposRecorder``).
    ``defect_path`` forces (True) or forbids (False) the loop with the plant defects;
    by default it runs when a defect is on (the two agree bit for bit with all off).
    """
    sim = config.simulation
    rate, period, steps, substeps = _run_length(config, duration, control_rate)
    if steps > MAX_RECORDED_PERIODS:
        raise ValueError(f'a recorded run of {steps} control periods ({steps / rate:g} s at '
                         f'{rate:g} Hz) would need about {steps * BYTES_PER_PERIOD / 1e9:.3g} '
                         f'GB; at most {MAX_RECORDED_PERIODS} periods '
                         f'({MAX_RECORDED_PERIODS * BYTES_PER_PERIOD / 1e9:.2g} GB)')
    model = PlantModel.from_config(config)
    # The config's law.name; the loop passes it this run's period.
    law = law or make_law(config)
    reference = make_reference(config.reference)
    wheels = WheelMapping.from_config(config)
    state = state0 if state0 is not None else initial_state(
        reference, sim.initial_error, sim.initial_velocity_error)
    state = tuple(float(s) for s in state)
    defects = DefectSettings.from_config(config)
    if config.plant.engine == 'mujoco':
        # The MuJoCo robot instead of model (2), in the loop that takes the defects.
        engine = mujoco_plant_for(config, period, defects)
        return _simulate_defects(config, law, reference, wheels, model, state, defects, rate,
                                 period, steps, substeps, progress,
                                 engine=engine if wrap_engine is None else wrap_engine(engine))
    if defect_path or (defect_path is None and defects.active):
        return _simulate_defects(config, law, reference, wheels, model, state, defects, rate,
                                 period, steps, substeps, progress)
    advance = zoh_stepper(model, period, substeps, SCALAR)
    chain = wheel_chain(wheels, SCALAR)
    step, sample = control_step.control_step, reference.sample
    # One flat buffer of doubles, a row per period (state, reference pose, errors, rates,
    # z, u, applied u, torques): no per-period tuple stays alive, and the columns are
    # views of one array (1.5x faster than lists of tuples, bit for bit the same values).
    row = array.array('d')
    extend = row.extend
    started = time.perf_counter()
    try:
        for k in range(steps):
            ref_sample = sample(k * period)
            # The law's period: since its previous sample (none before k = 0).
            out, tau, applied = step(law, chain, state, ref_sample, period if k else 0.0,
                                     SCALAR)
            extend(state + ref_sample.position + out.errors + out.rates + out.sliding + out.u
                   + applied + tau)
            state = advance(state, applied)
            if progress is not None and k % 1000 == 999:
                progress(k + 1)
        table = np.frombuffer(row, dtype=float).reshape(
            steps, _RECORD_WIDTH + wheels.geometry.count)
        columns = np.cumsum((0, 6, 3, 3, 3, 3, 3, 3))
        arrays = [np.ascontiguousarray(table[:, a:b]) for a, b in zip(columns[:-1], columns[1:])]
        arrays.append(np.ascontiguousarray(table[:, columns[-1]:]))
        arrays[0] = np.vstack([arrays[0], np.asarray(state, dtype=float)[None, :]])
    finally:
        # The wall time covers the loop and the arrays, what a caller waits for.
        wall = time.perf_counter() - started
    t = np.arange(steps) * period
    return SimulationResult(t, *arrays, wall, rate, wheels.torque_limit)


def mujoco_plant_for(config: Config, period: float, defects: DefectSettings):
    """Return the MuJoCo plant of ``config`` for control period ``period`` (s).

    ValueError for what it does not model: a period that is not a whole number of physics
    steps, and the Coulomb wheel friction (the defect is written for model (2)).
    """
    step = config.plant.physics_step
    ratio = period / step
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise ValueError(f'the MuJoCo engine needs a control period ({period:g} s) that is a '
                         f'whole number of physics steps (plant.physics_step = {step:g} s)')
    if defects.coulomb_torque > 0.0:
        raise ValueError('plant.coulomb_friction is a defect of model (2); the MuJoCo engine '
                         'does not model it (set it to 0)')
    return MujocoPlant(config)


def _simulate_defects(config, law, reference, wheels, model, state, defects, rate, period,
                      steps, substeps, progress, engine=None) -> SimulationResult:
    """Run the loop of :func:`simulate` with the plant defects of ``defects`` (module doc).

    ``engine``, when given, is a ``MujocoPlant`` stepped with the (lagged) wheel torques
    instead of model (2); its traction summary goes into the result.
    """
    sensor = Sensor(defects.noise, defects.delay_periods(rate), defects.seed)
    lag = ActuatorLag(defects.actuator_lag_s, wheels.geometry.count) \
        if defects.actuator_lag_s > 0.0 else None
    friction = friction_function(wheels, defects.coulomb_torque, defects.coulomb_speed) \
        if defects.coulomb_torque > 0.0 else None
    advance = zoh_stepper(model, period, substeps, SCALAR, friction)
    chain = wheel_chain(wheels, SCALAR)
    forces = wheels.generalized_forces
    step, sample, measure = control_step.control_step, reference.sample, sensor.measure
    exact = not sensor.noisy and sensor.delay == 0
    delay = sensor.delay
    zero_u, nan3 = (0.0, 0.0, 0.0), (math.nan,) * 3
    rows = [[] for _ in range(8)]
    applied_taus = []
    states, refs, errs, rates, zs, ucmd, uapp, taus = rows
    collecting = gc.isenabled()
    gc.disable()
    last_used = None  # the period whose sample the law used last
    started = time.perf_counter()
    try:
        for k in range(steps):
            ref_sample = sample(k * period)
            measured = measure(state)
            if measured is None:
                # Nothing has arrived yet: zero torque, the law not run.
                u, true_errors, rate_row, z = zero_u, None, nan3, nan3
                tau, applied = chain(u)
            else:
                acted_on = ref_sample if delay == 0 else sample((k - delay) * period)
                # The law's period: the time since the sample it used last.
                since = 0.0 if last_used is None else (k - last_used) * period
                last_used = k
                out, tau, applied = step(law, chain, measured, acted_on, since, SCALAR)
                u, rate_row, z = out.u, out.rates, out.sliding
                true_errors = out.errors if exact else None
            if true_errors is None:
                true_errors = tracking_errors(state, ref_sample, SCALAR)[0]
            if lag is not None:
                tau_applied = lag.apply(tau, period)
                applied_taus.append(tau_applied)
                push = forces(tau_applied)
            else:
                tau_applied, push = tau, applied
            states.append(state)
            refs.append(ref_sample.position)
            errs.append(true_errors)
            rates.append(rate_row)
            zs.append(z)
            ucmd.append(u)
            uapp.append(applied)
            taus.append(tau)
            state = advance(state, push) if engine is None else \
                engine.advance(state, tau_applied, period)
            if progress is not None and k % 1000 == 999:
                progress(k + 1)
        states.append(state)
        arrays = [_stack(r) for r in rows]
        lagged = _stack(applied_taus) if lag is not None else None
    finally:
        wall = time.perf_counter() - started
        if collecting:
            gc.enable()
    t = np.arange(steps) * period
    traction = None if engine is None else engine.traction.as_dict()
    return SimulationResult(t, *arrays, wall, rate, wheels.torque_limit, lagged, traction)


#: Doubles per period in ``simulate``'s buffer before the wheel torques.
_RECORD_WIDTH = 24


def _stack(rows: list) -> np.ndarray:
    """(K, n) float array of K equal-length tuples; fromiter is 3x faster than np.array."""
    width = len(rows[0])
    flat = np.fromiter(itertools.chain.from_iterable(rows), float, count=width * len(rows))
    return flat.reshape(len(rows), width)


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
    #: With ``details=True``: per-run arrays of the window's chattering (total variation
    #: of u per s, N/s and N*m/s summed), switchings per s, saturation share, the whole
    #: run's control effort (N^2*s) and settling time (s, NaN if never); else None.
    details: dict | None = None


def _per_run_step(law, chain, sensor, reference, measured, ref_sample, k, period):
    """Control step of a batch with per-run delays d_r: ``(tau, applied)`` (simulate_batch).

    Run r acts on y_{k-d_r} with the reference at t_{k-d_r}. Its law period is 0 until
    its first sample has been used (k <= d_r), so a stateful law's state stays as it was,
    and its torque is zero while k < d_r, as the single run does not call the law then.
    """
    acted_on = None
    for d in sensor.distinct:
        sample = ref_sample if d == 0 else reference.sample(max(k - d, 0) * period)
        mask = sensor.masks[d]
        acted_on = sample if acted_on is None else tuple(
            tuple(np.where(mask, a, b) for a, b in zip(new, old))
            for new, old in zip(sample, acted_on))
    since = np.where(sensor.delays < k, period, 0.0)
    out, tau, applied = control_step.control_step(law, chain, measured,
                                                  ReferenceSample(*acted_on), since, ARRAY)
    started = sensor.started
    if bool(started.all()):
        return tau, applied
    return chain(tuple(np.where(started, c, 0.0) for c in out.u))


def _batch_array(value, runs: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (runs,)).copy()


def simulate_batch(config: Config, delta_mass, delta_inertia, initial_error,
                   initial_velocity_error, *, duration: float | None = None,
                   control_rate: float | None = None, window: float | None = None,
                   progress=None, noise=None, actuator_lag=None, coulomb_friction=None,
                   measurement_delay=None, reference=None, details: bool = False,
                   law: ControlLaw | None = None) -> BatchResult:
    """R closed loops at once, vectorized over runs with numpy (the step of :func:`simulate`).

    ``delta_mass``, ``delta_inertia``: (R,) true deviations; ``initial_error``,
    ``initial_velocity_error``: (R, 3). Only the last ``window`` seconds of errors are
    kept, which is what the metrics need (``details=True`` keeps the whole run and adds
    the chattering, effort, saturation and settling metrics of ``metrics.py``).

    The plant defects come from the config's ``plant`` section; ``noise`` (four sds, each
    a float or an (R,) array), ``actuator_lag`` and ``coulomb_friction`` ((R,) or floats)
    override them per run, and so does ``measurement_delay`` (s, rounded to periods): a
    run whose sample has not arrived yet (k < d_r) gets zero torque and leaves a stateful
    law's state as it was, as the single run does not call the law then. ``reference``
    replaces the config's (e.g. one whose samples are (R,) arrays: a reference per run).
    A run whose defects are all zero gives the bits of the defect-free batch.
    """
    sim = config.simulation
    if config.plant.engine != 'model2':
        raise ValueError(f'a batch runs model (2) only, not plant.engine = '
                         f'{config.plant.engine} (run the MuJoCo engine one robot at a time)')
    rate, period, steps, substeps = _run_length(config, duration, control_rate)
    window = sim.metrics_window if window is None else window
    delta_mass = np.asarray(delta_mass, dtype=float)
    delta_inertia = np.asarray(delta_inertia, dtype=float)
    initial_error = np.asarray(initial_error, dtype=float)
    initial_velocity_error = np.asarray(initial_velocity_error, dtype=float)
    runs = len(delta_mass)
    model = PlantModel.from_config(config, delta_mass, delta_inertia)
    law = law or make_law(config)
    reference = reference or make_reference(config.reference)
    wheels = WheelMapping.from_config(config)
    state = initial_state(reference, initial_error.T, initial_velocity_error.T)
    kept = steps if details else min(steps, int(round(window * rate)))
    pos_err = np.empty((kept, runs))
    head_err = np.empty((kept, runs))
    defects = DefectSettings.from_config(config)
    noise = defects.noise if noise is None else noise
    lag_s = _batch_array(defects.actuator_lag_s if actuator_lag is None else actuator_lag, runs)
    coulomb = _batch_array(defects.coulomb_torque if coulomb_friction is None
                           else coulomb_friction, runs)
    if measurement_delay is None:
        delays = defects.delay_periods(rate)
    else:
        delays = np.rint(_batch_array(measurement_delay, runs) * rate).astype(int)
    sensor = Sensor(noise, delays, defects.seed, runs)
    if not sensor.noisy and sensor.delay == 0:
        sensor = None
    per_run = sensor is not None and sensor.per_run
    lag = ActuatorLag(lag_s, wheels.geometry.count, runs) if np.any(lag_s > 0.0) else None
    friction = friction_function(wheels, coulomb, defects.coulomb_speed, ARRAY) \
        if np.any(coulomb > 0.0) else None
    advance = zoh_stepper(model, period, substeps, ARRAY, friction)
    chain = wheel_chain(wheels, ARRAY)
    forces = wheels.generalized_forces
    if details:
        u_kept = np.empty((kept, 3, runs))
        saturated = np.empty((kept, runs), dtype=bool)
        limit = wheels.torque_limit
    zero_u = (np.zeros(runs),) * 3
    delay = 0 if sensor is None else sensor.delay
    step = control_step.control_step
    hypot, absolute = np.hypot, np.abs
    started = time.perf_counter()
    for k in range(steps):
        ref_sample = reference.sample(k * period)
        if sensor is None:
            # The law's period: since its previous sample (none before k = 0).
            out, tau, applied = step(law, chain, state, ref_sample, period if k else 0.0,
                                     ARRAY)
            errors = out.errors
        else:
            measured = sensor.measure(state)
            if per_run:
                tau, applied = _per_run_step(law, chain, sensor, reference, measured,
                                             ref_sample, k, period)
            elif measured is None:
                tau, applied = chain(zero_u)  # nothing has arrived yet: zero torque
            else:
                acted_on = ref_sample if delay == 0 else reference.sample((k - delay) * period)
                # The law's first sample is the one of period k = delay.
                _, tau, applied = step(law, chain, measured, acted_on,
                                       period if k > delay else 0.0, ARRAY)
            errors = tracking_errors(state, ref_sample, ARRAY)[0]
        row = k - (steps - kept)
        if row >= 0:
            hypot(errors[0], errors[1], out=pos_err[row])  # written in place: no copy
            absolute(errors[2], out=head_err[row])
            if details:
                u_kept[row] = applied
                saturated[row] = np.any(np.abs(np.asarray(tau)) >= limit, axis=0)
        if lag is not None:
            applied = forces(lag.apply(tau, period))
        state = advance(state, applied)
        if progress is not None and k % 1000 == 999:
            progress(k + 1)
    wall = time.perf_counter() - started
    extra = None
    start = 0
    if details:
        t = np.arange(steps) * period
        start = max(0, steps - int(round(window * rate)))
        tv, switches = chattering(t[start:], u_kept[start:])
        extra = {'chattering_total_variation': tv, 'switching_rate': switches,
                 'saturation_share': saturated[start:].mean(axis=0),
                 'control_effort': control_effort(t, u_kept),
                 'settling_time': settling_time(t, pos_err, head_err)}
    win_pos, win_head = pos_err[start:], head_err[start:]
    return BatchResult(
        delta_mass, delta_inertia, initial_error, initial_velocity_error,
        rms_position_error=rms(win_pos),
        max_position_error=win_pos.max(axis=0),
        rms_heading_error=rms(win_head),
        max_heading_error=win_head.max(axis=0),
        final_position_error=pos_err[-1], final_heading_error=head_err[-1],
        wall_time_s=wall, window_s=(kept - start) * period, details=extra)


__all__ = ['simulate', 'simulate_batch', 'SimulationResult', 'BatchResult', 'relay_law_for',
           'initial_state', 'position_error', 'wheel_chain']
