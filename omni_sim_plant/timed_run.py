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

"""The offline loop with real timing: the controller's own policy on a seeded schedule.

:func:`simulate_timed` runs one robot under a :class:`timing_defects.TimingSchedule`
(late and missed control ticks, late, jittered and dropped odometry samples). What the
controller does is not modelled here: the samples and ticks drive
:class:`omni_relay_controller.tracking.TrackingController` in timer trigger through the
calls the controller node makes (control_cycle.py ``ControlCycle.on_timer``): at tick k, run at
t_k, the newest sample delivered since the previous run tick goes to
``on_sample(sample, received_ns=d_j)`` (older ones are superseded, as the node keeps only
the newest), then ``on_tick(t_k)`` gives the command. So the stale-odometry policy, the
zero reasons and the law's state rules (reset on re-engage) are the real ones.

The plant between events: model (2) under zero-order hold of the command in force
(``dynamics.zoh_stepper`` / ``integrate_zoh``, RK4 with steps of at most
``simulation.integration_substep``), the command changing at each run tick and held
across missed ones; each sample's state is the plant's state at its capture time c_j,
which is also its stamp. The plant defects of the ``plant`` section join in with the
models of ``defects.py``: noise on each capture (``Sensor.capture``, one draw per
capture, delivered or not), ``measurement_delay`` added to every delivery delay,
actuator lag over each segment, Coulomb friction inside RK4. The MuJoCo engine is not
supported (ValueError).

The reference the controller holds is the config's closed-form reference (3), sampled at
each sample's capture time in s (:class:`ClosedFormTrajectory`); the controller node
holds the reference node's Hermite interpolation of the same reference, equal at its
grid points and within O(h^4) between them. A recorded run's start (``state0`` and
``reference_time_s``, :mod:`omni_relay_controller.bags.recorded_start`) replaces the
offline simulator's (the configured initial error at the reference's t = 0): a real
loop engages seconds after its reference node started, from the state the plant coasted
to, and a law still in its transient at the end of the run is judged on that transient.

Recorded, one row per captured sample (delivered or not), as ``SimulationResult``: the
true state and errors (4) at c_j, the command in force just after c_j (torques, applied
u, and the law's output when engaged, NaN for a zero command). With every timing and
plant defect off the run is ``offline_simulator.simulate``'s loop bit for bit (tested):
ticks and samples on the same grid, the same stepper over the same period, the same law
calls in the same order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import time

import numpy as np

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference, Reference
from omni_msgs_config.samples import OdometrySample
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.controller_settings import ControllerSettings, freshness_options
from omni_relay_controller.laws import make_law
from omni_relay_controller.laws.interface import ControlLaw, tracking_errors
from omni_relay_controller.tracking import TrackingController, TRIGGER_TIMER

from .defects import ActuatorLag, DefectSettings, friction_function, Sensor
from .dynamics import integrate_zoh, PlantModel, substeps_for, zoh_stepper
from .offline_simulator import (initial_state, MAX_RECORDED_PERIODS, run_periods,
                                SimulationResult)
from .timing_defects import schedule, TimingDefects, TimingSchedule

#: Far beyond any run: the closed-form reference has no horizon.
_END_NS = 1 << 62


class ClosedFormTrajectory:
    """The closed-form reference (3) in the form the controller holds a trajectory.

    ``sample(t_ns)`` is ``reference.sample(t)`` at t = ``times_s[t_ns]`` when the run
    recorded the float time of that stamp (a capture; so the ideal grid's t_k = k T is
    the offline simulator's float bit for bit), else t_ns * 1e-9. Valid, in the odom
    frame, with no end.
    """

    cause = None
    defect = None
    valid = True

    def __init__(self, reference: Reference, times_s: dict, frame_id: str = 'odom',
                 start_ns: int = 0):
        self.reference = reference
        self.times_s = times_s
        self.frame_id = frame_id
        self.start_ns = int(start_ns)

    def started_at(self, start_ns: int) -> 'ClosedFormTrajectory':
        """Return the same reference started at ``start_ns`` (only 0 keeps exact times)."""
        if int(start_ns) == 0:
            return self
        return ClosedFormTrajectory(self.reference, {}, self.frame_id, start_ns)

    @property
    def end_ns(self) -> int:
        """No end (held as far as any run goes)."""
        return _END_NS

    def sample(self, t_ns: int):
        """Return the reference sample at absolute ``t_ns`` (module docstring)."""
        local = int(t_ns) - self.start_ns
        t = self.times_s.get(local) if self.start_ns == 0 else None
        return self.reference.sample(local * 1e-9 if t is None else t)


class ShiftedReference:
    """A reference (3) whose t = 0 is ``reference_time_s`` of ``reference``.

    ``sample(t)`` is ``reference.sample(t + reference_time_s)``: the run's clock starts
    when the controller engaged, the reference had run for ``reference_time_s`` by then
    (the real loop's reference node starts first; ``bags.recorded_start``).
    """

    def __init__(self, reference: Reference, reference_time_s: float):
        if not math.isfinite(reference_time_s):
            raise ValueError(f'reference_time_s must be finite, got {reference_time_s}')
        self.reference = reference
        self.reference_time_s = float(reference_time_s)

    def sample(self, t: float):
        """Return the reference sample at the run's time ``t`` (s)."""
        return self.reference.sample(t + self.reference_time_s)

    def bounds(self):
        """Return the derivative bounds of the reference: a time shift keeps them."""
        return self.reference.bounds()


def controller_options(overrides: dict | None = None,
                       control_rate_hz: float | None = None) -> dict:
    """Keyword arguments of ``TrackingController`` as the controller node builds it.

    The node's defaults (``controller_settings.freshness_options`` of its default
    ``ControllerSettings`` at ``control_rate_hz``, default the node's ``control_rate``:
    odom_timeout, the grace of odom_grace_periods periods, max_clock_skew), then
    ``overrides`` (TrackingController keyword names, e.g. ``{'odom_timeout_s': 0.05}``).
    """
    settings = ControllerSettings() if control_rate_hz is None else \
        ControllerSettings(control_rate=float(control_rate_hz))
    options = freshness_options(settings)
    options.update(overrides or {})
    return options


@dataclass
class TimedResult:
    """A timed run: the recorded rows (``result``) and what the controller did.

    ``tick_s``: run ticks' times; ``age_s``: the odometry age of each run tick's command
    (tick time - the stamp of the sample it answers; NaN without a sample);
    ``engaged``: whether each run tick's command was engaged; ``zero_reasons``: the
    controller's counts by reason; ``counters``: its other counters.
    """

    result: SimulationResult
    schedule: TimingSchedule
    tick_s: np.ndarray
    age_s: np.ndarray
    engaged: np.ndarray
    zero_reasons: dict
    counters: dict = field(default_factory=dict)

    def metrics(self, window: float = 10.0):
        """Tracking metrics over the last ``window`` s (``SimulationResult.metrics``)."""
        return self.result.metrics(window)


def _ticks(config: Config, duration, control_rate) -> tuple:
    rate, steps = run_periods(config, duration, control_rate)
    if steps > MAX_RECORDED_PERIODS:
        raise ValueError(f'a timed run records every sample: at most {MAX_RECORDED_PERIODS} '
                         f'periods, got {steps}')
    return rate, steps


def simulate_timed(config: Config, timing: TimingDefects | None = None, *,
                   law: ControlLaw | None = None, duration: float | None = None,
                   control_rate: float | None = None, controller: dict | None = None,
                   timing_schedule: TimingSchedule | None = None,
                   state0=None, reference_time_s: float = 0.0) -> TimedResult:
    """Run the closed loop of ``config`` with the real timing of ``timing`` (module doc).

    ``timing`` defaults to none (the ideal loop's timing); ``timing_schedule`` replaces
    the seeded schedule (a test's hand-made one, of the run's ticks). ``controller``:
    TrackingController keyword overrides (:func:`controller_options`). ``law`` defaults
    to the config's ``law.name`` (``laws.make_law``). ``reference_time_s``: the
    reference's time at the run's t = 0 (:class:`ShiftedReference`), so that with
    ``state0`` the run starts where a recorded one engaged
    (``bags.recorded_start``); 0 is the offline simulator's start.
    """
    if config.plant.engine != 'model2':
        raise ValueError(f'a timed run steps model (2) only, not plant.engine = '
                         f'{config.plant.engine}')
    sim = config.simulation
    rate, steps = _ticks(config, duration, control_rate)
    period = 1.0 / rate
    timing = timing or TimingDefects()
    defects = DefectSettings.from_config(config)
    plan = timing_schedule if timing_schedule is not None else schedule(
        timing, rate, steps, steps / rate, defects.delay_s)
    if plan.ticks != steps:
        raise ValueError(f'the schedule has {plan.ticks} ticks, the run {steps}')
    period_ns = plan.period_ns
    end_ns = int(round(steps / rate * 1e9))
    model = PlantModel.from_config(config)
    wheels = WheelMapping.from_config(config)
    law = law or make_law(config)
    reference = make_reference(config.reference)
    if reference_time_s != 0.0:
        reference = ShiftedReference(reference, reference_time_s)
    state = state0 if state0 is not None else initial_state(
        reference, sim.initial_error, sim.initial_velocity_error)
    state = tuple(float(s) for s in state)
    times_s = {}
    core = TrackingController(config, law, trigger=TRIGGER_TIMER,
                              **controller_options(controller, rate))
    core.on_reference(ClosedFormTrajectory(reference, times_s), received_ns=0)

    sensor = Sensor(defects.noise, 0, defects.seed) if defects.noisy else None
    lag = ActuatorLag(defects.actuator_lag_s, wheels.geometry.count) \
        if defects.actuator_lag_s > 0.0 else None
    friction = friction_function(wheels, defects.coulomb_torque, defects.coulomb_speed) \
        if defects.coulomb_torque > 0.0 else None
    substep = sim.integration_substep
    # One period: the offline simulator's stepper (period 1/rate s, its substeps).
    full = zoh_stepper(model, period, substeps_for(period, substep), SCALAR, friction)
    forces = wheels.generalized_forces

    def advance(state, torques, dt_ns):
        dt = period if dt_ns == period_ns else dt_ns * 1e-9
        pushed = torques if lag is None else lag.apply(torques, dt)
        u = forces(pushed)
        if dt_ns == period_ns:
            return full(state, u)
        return integrate_zoh(model, state, u, dt, substeps_for(dt, substep), SCALAR, friction)

    capture_ns, delivery_ns = plan.capture_ns.tolist(), plan.delivery_ns.tolist()
    offsets, dropped = plan.capture_offset_s.tolist(), plan.dropped.tolist()
    tick_ns, missed = plan.tick_ns.tolist(), plan.missed.tolist()
    samples = len(capture_ns)
    zero = core.zero_torques
    nan3 = (math.nan,) * 3
    torques, applied, output = zero, forces(zero), None
    rows_state, rows_ref, rows_err = [], [], []
    rows_cmd = []  # per capture: the index of the command in force after it
    commands = [(zero, applied, None)]  # command 0: nothing sent yet (zero torque)
    tick_times, ages, engaged = [], [], []
    sampled = {}  # capture index -> OdometrySample (delivered later)
    next_capture = next_delivery = 0
    now_ns = 0
    started = time.perf_counter()

    def move_to(t_ns):
        nonlocal state, now_ns
        if t_ns > now_ns:
            state = advance(state, torques, t_ns - now_ns)
            now_ns = t_ns

    for k in range(steps + 1):
        t_k = tick_ns[k] if k < steps else end_ns
        # Captures up to and including t_k come before the tick (a sample stamped at the
        # tick's instant reaches it when its delay is 0).
        while next_capture < samples and capture_ns[next_capture] <= t_k:
            j = next_capture
            move_to(capture_ns[j])
            t = j * period + offsets[j]
            times_s[capture_ns[j]] = t
            ref_sample = reference.sample(t)
            rows_state.append(state)
            rows_ref.append(ref_sample.position)
            rows_err.append(tracking_errors(state, ref_sample, SCALAR)[0])
            rows_cmd.append(len(commands) - 1)
            measured = state if sensor is None else sensor.capture(state)
            sampled[j] = OdometrySample(capture_ns[j], measured)
            next_capture += 1
        if k == steps:
            break
        if missed[k]:
            continue
        move_to(t_k)
        newest = None
        while next_delivery < next_capture:
            j = next_delivery
            if not dropped[j]:
                if delivery_ns[j] > t_k:
                    break  # in order: nothing behind it has arrived either
                if newest is not None:
                    del sampled[newest]  # superseded before a tick took it
                newest = j
            else:
                del sampled[j]
            next_delivery += 1
        if newest is not None:
            core.on_sample(sampled.pop(newest), received_ns=delivery_ns[newest])
        command = core.on_tick(t_k)
        tick_times.append(t_k)
        if command is None:  # a stopped core: nothing published, the command holds
            ages.append(math.nan)
            engaged.append(False)
            continue
        held = core.odometry
        ages.append(math.nan if held is None else (t_k - command.stamp_ns) * 1e-9)
        engaged.append(command.engaged)
        torques = command.torques
        applied = forces(torques)
        output = command.output
        commands.append((torques, applied, output))
        # A capture at this very instant reports the command that starts now.
        j = len(rows_cmd) - 1
        while j >= 0 and capture_ns[j] == t_k:
            rows_cmd[j] = len(commands) - 1
            j -= 1
    move_to(end_ns)
    wall = time.perf_counter() - started
    if not rows_state:
        raise ValueError('no odometry sample was captured in the run')
    picked = [commands[i] for i in rows_cmd]
    tau = np.array([c[0] for c in picked], dtype=float)
    u_applied = np.array([c[1] for c in picked], dtype=float)
    outs = [c[2] for c in picked]
    rates = np.array([nan3 if o is None else o.rates for o in outs], dtype=float)
    sliding = np.array([nan3 if o is None else o.sliding for o in outs], dtype=float)
    u_cmd = np.array([(0.0, 0.0, 0.0) if o is None else o.u for o in outs], dtype=float)
    t = np.array([j * period + offsets[j] for j in range(len(rows_state))])
    result = SimulationResult(
        t, np.vstack([np.array(rows_state, dtype=float), np.array(state, dtype=float)]),
        np.array(rows_ref, dtype=float), np.array(rows_err, dtype=float), rates, sliding,
        u_cmd, u_applied, tau, wall, rate, wheels.torque_limit)
    counters = {'commands': core.commands, 'engaged_commands': core.engaged_commands,
                'duplicates': core.duplicates, 'missed_ticks': int(plan.missed.sum()),
                'dropped_samples': int(plan.dropped.sum()),
                'rejected_odometry': dict(core.rejected_odometry)}
    return TimedResult(result, plan, np.array(tick_times, dtype=float) * 1e-9,
                       np.array(ages, dtype=float), np.array(engaged, dtype=bool),
                       dict(core.zero_reasons), counters)
