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

"""The simulated plant without ROS: model (2), the lockstep protocol, the command watchdog.

Each control period the plant saturates the wheel-torque command at the torque limit,
maps it to generalized forces (``WheelMapping.generalized_forces``) and integrates model
(2) with RK4 under zero-order hold (``dynamics.integrate_zoh``): the step of the offline
``simulator``. The plant node only converts messages and calls one of these:

- :class:`LockstepPlant`: the plant owns simulated time. It publishes the odometry of
  period k, waits for the command stamped with that sample's stamp, integrates one period
  and publishes period k + 1. An unanswered sample is re-sent every ``retry_period`` of
  wall time (the controller answers the equal stamp again); ``/clock`` goes out every
  ``clock_period`` of simulated time; ``paused`` holds before the next period;
  ``stop_after`` ends the run.
- :class:`RealtimePlant`: each tick integrates all wall time elapsed since the previous
  one, piecewise: each command acts from its receipt (the wall time ``on_command`` is
  given) until the next one's receipt, held until its watchdog deadline
  (``command_timeout``) and zero torque after it, as a motor driver with a watchdog does.
  A command received between two ticks acts from then, not from the interval's start,
  and two commands within one interval both act, each over its own part.

Plant defects (``defects.DefectSettings``, off by default): both modes take the same
models as the offline simulator. The saturated torques go through the actuator lag, the
Coulomb friction is added inside RK4, and the odometry is the sensor's sample: noise on
each capture, and with a delay of d periods the sample of period k - d with its own
stamp; nothing is published for the first d periods (lockstep integrates them at zero
torque, as the simulator does; real time publishes nothing and the watchdog holds zero).

Engine (``plant.engine``): model (2) by default; given an ``engine`` (an object with
``advance(state, torques, duration_s) -> state``, the ``mujoco_engine.MujocoPlant``), the
plant steps it instead of RK4 with the same saturated, lagged torques, so the protocol,
watchdog and sensor defects work unchanged on top of it. The Coulomb friction is a
defect of model (2) and is refused with an engine.

Divergence: a state that is not finite or is absurd for a robot (:func:`state_problem`),
or an integration that raises (``math.cos(inf)``), sets ``diverged`` to the reason and
stops the plant where it was: lockstep publishes nothing more, real time integrates and
returns nothing more (None), until ``reset``. The node reports it (diagnostics ERROR).

Diagnostics (:meth:`LockstepPlant.diagnose`, :meth:`RealtimePlant.diagnose`): a level
(:data:`OK`, :data:`WARN`, :data:`ERROR`, the numbers of diagnostic_msgs/DiagnosticStatus)
and a message saying why, from the plant's state now: diverged (ERROR); paused, waiting for
the controller, an odometry sample unanswered beyond the retry period, no command or one
older than the watchdog's timeout, commands rejected since the previous report (WARN);
stepping, running or finished (OK). Several causes are joined by ``; ``, worst first.

Clocks are integer nanoseconds passed in by the caller; nothing here reads a clock.
"""

from __future__ import annotations

from collections import Counter
from typing import NamedTuple

from omni_msgs_config.numerics import SCALAR
# The limits of a state some robot has: one copy, shared with the controller's odometry
# check (re-exported here, where the plant's divergence check has always named them).
from omni_msgs_config.samples import (MAX_POSITION_M, MAX_SPEED_M_S,  # noqa: F401
                                      MAX_YAW_RATE_RAD_S, state_problem)
from omni_msgs_config.wheels import WheelMapping
from omni_sim_plant.defects import ActuatorLag, DefectSettings, friction_function, Sensor
from omni_sim_plant.dynamics import integrate_zoh, PlantModel, substeps_for


#: Diagnostic levels of :meth:`_Plant.diagnose`: diagnostic_msgs/DiagnosticStatus's numbers.
OK, WARN, ERROR = 0, 1, 2


class Publication(NamedTuple):
    """Odometry to publish: its stamp and state; ``clock``: publish /clock at it first."""

    stamp_ns: int
    state: tuple
    clock: bool
    retry: bool = False
    #: Simulated time for /clock when it differs from the stamp (a measurement delay).
    clock_ns: int | None = None


class Step(NamedTuple):
    """One integrated period: its start time, the state at it, the applied torques."""

    t_ns: int
    state_before: tuple
    torques: tuple


def watchdog_segments(start_ns: int, end_ns: int, deadline_ns: int | None) -> tuple:
    """Split [start, end] at the command's watchdog deadline: (held s, zero-torque s).

    ``deadline_ns`` None means no command yet: all of it at zero torque.
    """
    total = max(0, end_ns - start_ns)
    held = 0 if deadline_ns is None else min(total, max(0, deadline_ns - start_ns))
    return held * 1e-9, (total - held) * 1e-9


class _Plant:
    """State, model and counters shared by both time modes."""

    def __init__(self, model: PlantModel, wheels: WheelMapping, initial_state, substep_s,
                 defects: DefectSettings | None = None, rate_hz: float | None = None,
                 engine=None):
        self.model, self.wheels = model, wheels
        #: Physics stepped instead of model (2) (module docstring); None: model (2).
        self.engine = engine
        self.initial_state = tuple(float(v) for v in initial_state)
        self.state = self.initial_state
        self.substep_s = float(substep_s)
        self.zero = (0.0,) * wheels.geometry.count
        self.counters: Counter = Counter()
        self.rejected: Counter = Counter()
        self.defects = defects = defects or DefectSettings()
        if defects.measured(rate_hz or 1.0) and rate_hz is None:
            raise ValueError('a measurement defect needs the control rate')
        self.sensor = Sensor.from_settings(defects, rate_hz) if rate_hz else None
        self.lag = ActuatorLag(defects.actuator_lag_s, wheels.geometry.count) \
            if defects.actuator_lag_s > 0.0 else None
        self.friction = None
        self._set_friction()
        if engine is not None and self.friction is not None:
            raise ValueError('plant.coulomb_friction is a defect of model (2); the MuJoCo '
                             'engine does not model it (set it to 0)')
        #: Why the state stopped being trustworthy (None: it is); see the module docstring.
        self.diverged: str | None = None
        self._reported_rejected: Counter = Counter()  # rejected at the previous diagnose
        problem = state_problem(self.initial_state)
        if problem is not None:
            raise ValueError(f'initial state: {problem}')

    def _set_friction(self):
        d = self.defects
        self.friction = friction_function(self.wheels, d.coulomb_torque, d.coulomb_speed) \
            if d.coulomb_torque > 0.0 else None

    def set_model(self, model: PlantModel, wheels: WheelMapping):
        """Change coefficients, dm, dI or the torque limit (a run-time parameter change)."""
        self.model, self.wheels = model, wheels
        self._set_friction()

    def measure(self, stamp_ns: int, state=None):
        """Return the odometry sample ``(stamp_ns, state)`` to publish now, or None.

        None while the delay fills; without noise and delay ``(stamp_ns, state)`` itself.
        """
        state = self.state if state is None else state
        if self.sensor is None:
            return stamp_ns, state
        return self.sensor.measure_stamped(stamp_ns, state)

    def reject(self, cause: str) -> bool:
        """Count a rejected command; True the first time for this cause (log it once)."""
        self.rejected[cause] += 1
        return self.rejected[cause] == 1

    def diagnose(self, wall_ns: int, paused: bool = False,
                 waiting_for_controller: bool = False) -> tuple[int, str]:
        """Return (level, message) of the plant now, for one diagnostics report.

        ``paused``: the node's ``paused``; ``waiting_for_controller``: the pause is the gate
        that holds simulated time until the controller holds the reference. Rejected
        commands count from the previous call (one call per report).
        """
        if self.diverged is not None:
            return ERROR, f'{self.diverged}; odometry stopped (~/reset restarts)'
        causes = self._causes(int(wall_ns), bool(paused), bool(waiting_for_controller))
        fresh = self.rejected - self._reported_rejected
        self._reported_rejected = Counter(self.rejected)
        if fresh:
            total = sum(fresh.values())
            by_cause = ', '.join(f'{cause}: {n}' for cause, n in sorted(fresh.items()))
            causes.append((WARN, f'{total} wheel command{"s" if total > 1 else ""} rejected '
                                 f'since the last report ({by_cause})'))
        level = max(level for level, _ in causes)
        return level, '; '.join(text for lvl, text in causes if lvl == level)

    def _causes(self, wall_ns: int, paused: bool, waiting_for_controller: bool) -> list:
        """Return [(level, text)] of the plant's own state (diverged aside)."""
        raise NotImplementedError

    def reset(self):
        """Back to the initial state; time keeps running forward."""
        self.state = self.initial_state
        self.diverged = None
        if self.lag is not None:
            self.lag.reset()
        self.counters['resets'] += 1

    def _integrate(self, torques, duration_s: float, substeps: int):
        """Integrate one segment; on divergence keep the last trusted state, set ``diverged``."""
        tau = self.wheels.saturate(torques, SCALAR)
        pushed = tau if self.lag is None else self.lag.apply(tau, duration_s)
        try:
            if self.engine is None:
                state = integrate_zoh(self.model, self.state,
                                      self.wheels.generalized_forces(pushed), duration_s,
                                      substeps, friction=self.friction)
            else:  # the engine continues from its own state while given the one it returned
                state = self.engine.advance(self.state, pushed, duration_s)
            problem = state_problem(state)
        except (ArithmeticError, ValueError) as error:  # math.cos(inf): a domain error
            problem = f'the integration failed ({type(error).__name__}: {error})'
        if problem is not None:
            physics = 'model (2)' if self.engine is None else 'the plant engine'
            self.diverged = f'{physics} diverged: {problem}'
            self.counters['diverged'] += 1
        else:
            self.state = state
        return tau


class LockstepPlant(_Plant):
    """The lockstep protocol; see the module docstring.

    ``rate_hz``: control rate; ``retry_period_ns`` wall time before a re-send;
    ``clock_period_ns`` simulated time between /clock messages (0: every period);
    ``stop_after_s`` (0: never) the simulated time at which the run ends.
    """

    def __init__(self, model, wheels, initial_state, *, rate_hz: float, substep_s: float,
                 retry_period_ns: int, clock_period_ns: int, stop_after_s: float = 0.0,
                 paused: bool = False, defects: DefectSettings | None = None, engine=None):
        super().__init__(model, wheels, initial_state, substep_s, defects, float(rate_hz),
                         engine)
        self.rate_hz = float(rate_hz)
        self.period_s = 1.0 / self.rate_hz
        self.substeps = substeps_for(self.period_s, self.substep_s)
        self.retry_period_ns = int(retry_period_ns)
        self.clock_period_ns = int(clock_period_ns)
        self.stop_after_s = float(stop_after_s)
        self.paused = bool(paused)
        self.step_index = 0
        self.finished = False
        self.awaiting = False  # the odometry of the current period is out, unanswered
        self._published_ns = 0  # wall time of that publication
        self._next_clock_ns = None
        self._sample = None  # (stamp, state) of that publication

    def stamp_ns(self, k: int | None = None) -> int:
        """Return the simulated time of period k (default: the current one), integer ns."""
        k = self.step_index if k is None else k
        return int(round(k * 1e9 / self.rate_hz))

    @property
    def sim_time_s(self) -> float:
        """Simulated time of the current period, s."""
        return self.step_index / self.rate_hz

    def _stop_reached(self) -> bool:
        stop = self.stop_after_s
        return stop > 0.0 and self.step_index >= int(round(stop * self.rate_hz))

    def _publication(self, wall_ns: int, retry: bool) -> Publication | None:
        while True:
            if self.diverged is not None:
                self.awaiting = False
                return None
            if self._stop_reached():
                self.finished = True
                self.awaiting = False
                return None
            if retry:
                break
            self._sample = self.measure(self.stamp_ns())
            if self._sample is not None:
                break
            # A delay of d periods: nothing has arrived yet, the drivers hold zero torque.
            self._integrate(self.zero, self.period_s, self.substeps)
            self.step_index += 1
            self.counters['delay_fill_periods'] += 1
        stamp = self.stamp_ns()
        # Every /clock message wakes every sim-time node: at the default 100 Hz of
        # simulated time they see time advance in 10 ms steps, not every period.
        clock = self._next_clock_ns is None or stamp >= self._next_clock_ns
        if clock:
            self._next_clock_ns = stamp + self.clock_period_ns
        self.awaiting = True
        self._published_ns = int(wall_ns)
        sample_stamp, sample_state = self._sample
        return Publication(sample_stamp, sample_state, clock, retry,
                           None if sample_stamp == stamp else stamp)

    def _causes(self, wall_ns: int, paused: bool, waiting_for_controller: bool) -> list:
        t_s = f'{self.sim_time_s:.6g} s'
        if self.finished:
            return [(OK, f'finished: stop_after {self.stop_after_s:g} s reached')]
        if self.paused and waiting_for_controller:
            return [(WARN, f'paused: waiting for the controller (active, holding the '
                           f'reference) before simulated time starts at t = {t_s}')]
        if self.paused:
            return [(WARN, f'paused (parameter paused): simulated time stands at t = {t_s}')]
        silent_ns = wall_ns - self._published_ns
        if self.awaiting and silent_ns > self.retry_period_ns:
            return [(WARN, f'no command for the odometry of t = {t_s} for '
                           f'{silent_ns * 1e-9:.3g} s: re-sending it every '
                           f'{self.retry_period_ns * 1e-9:g} s')]
        return [(OK, f'stepping in lockstep: t = {t_s}')]

    def poll(self, wall_ns: int) -> Publication | None:
        """Poll from the retry timer: publish the current period if due (first or re-send)."""
        if self.finished or self.paused or self.diverged is not None:
            return None
        if not self.awaiting:
            return self._publication(wall_ns, retry=False)
        if int(wall_ns) - self._published_ns > self.retry_period_ns:
            self.counters['odometry_retries'] += 1
            return self._publication(wall_ns, retry=True)
        return None

    def on_command(self, torques, stamp_ns: int, wall_ns: int
                   ) -> tuple[Step | None, Publication | None]:
        """Take a valid command; integrate it if it answers the current period.

        Return the step and the next period's publication (None when paused or finished).
        """
        if not self.awaiting or int(stamp_ns) != self._sample[0]:
            # An answer to an earlier sample (e.g. to a re-sent duplicate): not ours.
            self.counters['unmatched_commands'] += 1
            return None, None
        self.awaiting = False
        t_ns, before = self.stamp_ns(), self.state
        tau = self._integrate(torques, self.period_s, self.substeps)
        if self.diverged is not None:
            return None, None
        self.step_index += 1
        self.counters['steps'] += 1
        step = Step(t_ns, before, tau)
        return step, None if self.paused else self._publication(wall_ns, retry=False)

    def set_paused(self, paused: bool, wall_ns: int) -> Publication | None:
        """Pause or resume; resuming publishes the current period if none is out."""
        was_paused, self.paused = self.paused, bool(paused)
        if was_paused and not self.paused and not self.awaiting and not self.finished:
            return self._publication(wall_ns, retry=False)
        return None


class RealtimePlant(_Plant):
    """Integrates elapsed wall time piecewise at the commands' receipt times, with the watchdog.

    ``command``: the newest command (torques, wall receipt ns), for the watchdog and the
    diagnostics; the one in force at the previous tick and those received since are
    integrated in turn by :meth:`tick`.
    """

    def __init__(self, model, wheels, initial_state, *, substep_s: float,
                 command_timeout_ns: int, defects: DefectSettings | None = None,
                 rate_hz: float | None = None, engine=None):
        super().__init__(model, wheels, initial_state, substep_s, defects, rate_hz, engine)
        self.command_timeout_ns = 0
        self.set_command_timeout(command_timeout_ns)
        self.command = None  # (torques, wall receive time ns): the newest
        self._in_force = None  # the command acting at the previous tick
        self._pending = []  # commands received since, in receipt order
        self._last_tick_ns = None

    def set_command_timeout(self, command_timeout_ns: int):
        """Change the watchdog (a run-time parameter); the held command gets the new deadline."""
        if int(command_timeout_ns) <= 0:
            raise ValueError(f'command_timeout must be > 0 ns, got {command_timeout_ns}')
        self.command_timeout_ns = int(command_timeout_ns)

    def _causes(self, wall_ns: int, paused: bool, waiting_for_controller: bool) -> list:
        if paused and waiting_for_controller:
            return [(WARN, 'paused: waiting for the controller (active, holding the '
                           'reference) on controller_ready; the initial state held')]
        if paused:
            return [(WARN, 'paused (parameter paused): the plant stands, no time integrated')]
        if self.command is None:
            return [(WARN, 'no command received yet: zero torques')]
        age_s = (wall_ns - self.command[1]) * 1e-9
        if wall_ns - self.command[1] > self.command_timeout_ns:
            return [(WARN, f'no command for {age_s:.3g} s: watchdog zeroed the torques '
                           f'(command_timeout {self.command_timeout_ns * 1e-9:g} s)')]
        return [(OK, f'running in real time: last command {age_s:.3g} s old')]

    def on_command(self, torques, wall_ns: int):
        """Take a valid command received at ``wall_ns``: it acts from then (:meth:`tick`)."""
        self.command = (tuple(torques), int(wall_ns))
        self._pending.append(self.command)

    def _hold(self, command, start_ns: int, end_ns: int) -> bool:
        """Integrate [start, end] under ``command`` (None: zero) and its watchdog.

        Return whether the watchdog zeroed a held command's torques in it.
        """
        deadline = None if command is None else command[1] + self.command_timeout_ns
        held_s, zero_s = watchdog_segments(start_ns, end_ns, deadline)
        for duration, torques in ((held_s, command and command[0]), (zero_s, self.zero)):
            if duration > 0.0 and self.diverged is None:
                self._integrate(torques, duration, substeps_for(duration, self.substep_s))
        return zero_s > 0.0 and command is not None

    def tick(self, wall_ns: int, paused: bool = False) -> tuple | None:
        """Integrate from the previous tick to ``wall_ns``; return the state to publish.

        The world does not pause when this process is late: all the elapsed time is
        integrated, in segments that start at the commands' receipt times (a command
        received before the previous tick, e.g. by another thread, acts from that tick;
        one received after ``wall_ns`` waits for the next tick), each command held until
        its deadline and zero torque after it. Paused: no time integrated, the newest
        command in force. None once the model diverged (nothing to publish).
        """
        wall_ns = int(wall_ns)
        due = [c for c in self._pending if c[1] <= wall_ns]
        self._pending = [c for c in self._pending if c[1] > wall_ns]
        if self.diverged is not None:
            self._last_tick_ns = wall_ns
            return None
        if self._last_tick_ns is not None and not paused:
            start, command, zeroed = self._last_tick_ns, self._in_force, False
            for arrived in due:
                at = min(wall_ns, max(start, arrived[1]))
                zeroed |= self._hold(command, start, at)
                start, command = at, arrived
            zeroed |= self._hold(command, start, wall_ns)
            if zeroed:
                self.counters['watchdog_zero_periods'] += 1
            self.counters['steps'] += 1
        if due:
            self._in_force = due[-1]
        self._last_tick_ns = wall_ns
        return None if self.diverged is not None else self.state
