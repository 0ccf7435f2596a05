"""Simulated robot node: model (2) driven by wheel torques, odometry out (issue 3).

Each control period the plant saturates the newest wheel-torque command at the torque
limit, maps it to generalized forces (``WheelMapping.generalized_forces``) and integrates
model (2) with RK4 under zero-order hold (``dynamics.integrate_zoh``) -- the step of the
offline ``simulator``. Two time modes:

- ``realtime``: a timer at ``simulation.control_rate`` integrates over the elapsed wall
  time and publishes odometry; a command older than ``command_timeout`` is replaced by
  zero torque (a motor driver's watchdog).
- ``lockstep``: the plant owns simulated time and publishes /clock. It publishes the
  odometry of period k, waits for the command stamped with that sample's stamp, then
  integrates one period and publishes period k + 1: as fast as the loop allows, and the
  same run every time. An unanswered sample is re-sent every ``retry_period`` of wall
  time (the controller treats the equal stamp as a duplicate and answers again).

``paused`` (settable at run time) holds the plant before its next period, so a harness
can make sure the controller holds a reference before time starts. The ``reset``
service (std_srvs/Trigger) puts the state back to the initial state; simulated time
keeps running forward, so stamps stay monotonic for the controller.
"""

from __future__ import annotations

import dataclasses
import sys
from collections import Counter
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from omni_msgs_config import contract, conversions
from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.params import ParameterSection, ConfigError, SECTIONS, spec
from omni_msgs_config.references import make_reference
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.node_main import diagnostics_period_spec, executor_spec, run_node
from omni_relay_controller.ros_params import NodeParameters
from omni_sim_plant.dynamics import integrate_zoh, PlantModel, substeps_for
from omni_sim_plant.simulator import initial_state

#: Config sections the plant uses: the true robot and the simulated run.
PLANT_SECTIONS = ('robot', 'wheels', 'plant', 'simulation', 'reference')


def flatten_section(section: str) -> list:
    """Field names of one config section."""
    return [f.name for f in dataclasses.fields(SECTIONS[section])]


@dataclass(frozen=True)
class PlantSettings(ParameterSection):
    """Parameters of the plant node itself (top-level names)."""

    SECTION = ''
    time_mode: str = spec('realtime', 'realtime (wall clock, timer) or lockstep (owns '
                          'simulated time, publishes /clock)', choices=('realtime', 'lockstep'),
                          read_only=True)
    paused: bool = spec(False, 'Hold before the next period (settable at run time)')
    wheel_names: tuple = spec(contract.DEFAULT_WHEEL_NAMES, 'Joint names of the wheels, in '
                              'the order of the wheel angles', read_only=True)
    command_timeout: float = spec(0.05, 'Realtime: zero torque when no valid command came '
                                  'for this long (watchdog)', 's', minimum=0.0,
                                  exclusive_minimum=True)
    initial_state_mode: str = spec('reference', 'reference: reference pose at t = 0 plus '
                                   'simulation.initial_error (as simulate); explicit: '
                                   'initial_state', choices=('reference', 'explicit'),
                                   read_only=True)
    initial_state: tuple = spec((0.0,) * 6, 'Explicit initial state xi, eta, psi, xi\', '
                                'eta\', psi\' (odom frame)', 'm, m, rad, m/s, m/s, rad/s',
                                length=6, read_only=True)
    retry_period: float = spec(0.05, 'Lockstep: re-send unanswered odometry after this '
                               'wall time', 's', minimum=0.0, exclusive_minimum=True,
                               read_only=True)
    clock_period: float = spec(0.01, 'Lockstep: simulated time between /clock messages (0: '
                               'every period). The odometry stamp carries the exact time; '
                               '/clock only drives the other nodes\' timers', 's',
                               minimum=0.0, read_only=True)
    stop_after: float = spec(0.0, 'Lockstep: stop advancing at this simulated time (0: '
                             'never)', 's', minimum=0.0)
    executor: str = executor_spec()
    diagnostics_period: float = diagnostics_period_spec()


def watchdog_segments(start_ns: int, end_ns: int, deadline_ns: int | None) -> tuple:
    """Split [start, end] at the command's watchdog deadline: (held s, zero-torque s).

    ``deadline_ns`` None means no command yet: all of it at zero torque.
    """
    total = max(0, end_ns - start_ns)
    held = 0 if deadline_ns is None else min(total, max(0, deadline_ns - start_ns))
    return held * 1e-9, (total - held) * 1e-9


class PlantNode(Node):
    """The simulated plant; see the module docstring. Python hook: ``step_listeners``."""

    def __init__(self, node_name: str = 'plant', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        # Rate, sub-step and initial state are fixed for a run; model coefficients, dm,
        # dI and the torque limit may change at run time.
        fixed = [f'{section}.{name}' for section in ('simulation', 'reference')
                 for name in flatten_section(section)]
        self.params = NodeParameters(self, PLANT_SECTIONS, PlantSettings,
                                     runtime_read_only=fixed)
        config, settings = self.params.config, self.params.settings
        if len(settings.wheel_names) != config.wheels.count:
            raise ConfigError(f'wheel_names: {len(settings.wheel_names)} names for '
                              f'wheels.count = {config.wheels.count}')
        self.settings = settings
        self.wheel_names = settings.wheel_names
        self.lockstep = settings.time_mode == 'lockstep'
        self.rate = config.simulation.control_rate
        self.period = 1.0 / self.rate
        self.substep = config.simulation.integration_substep
        self.substeps = substeps_for(self.period, self.substep)
        self._apply_config(config)
        if settings.initial_state_mode == 'explicit':
            self.initial_state = tuple(settings.initial_state)
        else:
            self.initial_state = initial_state(make_reference(config.reference),
                                               config.simulation.initial_error,
                                               config.simulation.initial_velocity_error)
        self.state = self.initial_state
        self.step_index = 0
        self.zero = (0.0,) * config.wheels.count
        self.rejected = Counter()
        self.counters = Counter()
        self.step_listeners = []
        self._logged = set()
        self._published = False  # odometry of the current period sent (lockstep)
        self._published_wall = 0.0
        self._next_clock_ns = None  # lockstep: stamp at which the next /clock is due
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._command = None  # realtime: (torques, steady receive time ns)
        self.finished = False
        self.odom_pub = self.create_publisher(Odometry, contract.ODOM_TOPIC,
                                              contract.CONTROL_QOS)
        self.clock_pub = self.create_publisher(ClockMsg, contract.CLOCK_TOPIC,
                                               contract.CLOCK_QOS) if self.lockstep else None
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                              contract.MONITOR_QOS)
        self.create_subscription(JointState, contract.WHEEL_TORQUES_TOPIC, self._on_command,
                                 contract.CONTROL_QOS)
        self.create_service(Trigger, contract.RESET_SERVICE, self._on_reset)
        self.params.listeners.append(self._on_parameters)
        if self.lockstep:
            self.create_timer(min(0.01, settings.retry_period), self._on_retry,
                              clock=self._steady)
        else:
            self._last_tick_ns = None  # steady clock of the previous tick
            self.create_timer(self.period, self._on_tick)
        self.create_timer(settings.diagnostics_period, self.publish_diagnostics,
                          clock=self._steady)
        self.get_logger().info(f'plant up: {settings.time_mode}, {self.rate:g} Hz, '
                               f'{self.substeps} RK4 steps per period')
        if self.lockstep and not settings.paused:
            self._publish_current()

    def _apply_config(self, config):
        self.model = PlantModel.from_config(config)
        self.wheels = WheelMapping.from_config(config)

    def _on_parameters(self, config, settings, names):
        was_paused = self.settings.paused
        self.settings = settings
        self._apply_config(config)
        if was_paused and not settings.paused and self.lockstep and not self._published:
            self._publish_current()

    # --- time --------------------------------------------------------------------

    def stamp_ns(self, k: int | None = None) -> int:
        """Return the simulated time of period k (lockstep) in integer ns."""
        k = self.step_index if k is None else k
        return int(round(k * 1e9 / self.rate))

    @property
    def sim_time(self) -> float:
        """Simulated time of the current period, s."""
        return self.step_index / self.rate

    def _log_once(self, key: str, text: str):
        if key not in self._logged:
            self._logged.add(key)
            self.get_logger().warning(f'{text} (logged once per cause; counted in '
                                      f'/diagnostics)')

    # --- lockstep -----------------------------------------------------------------

    def _stop_reached(self) -> bool:
        stop = self.settings.stop_after
        return stop > 0.0 and self.step_index >= int(round(stop * self.rate))

    def _publish_current(self):
        if self._stop_reached():
            self.finished = True
            return
        stamp = self.stamp_ns()
        if self._next_clock_ns is None or stamp >= self._next_clock_ns:
            # Every /clock message wakes every sim-time node: at the default 100 Hz of
            # simulated time they see time advance in 10 ms steps, not every period.
            clock = ClockMsg()
            clock.clock = conversions.ns_to_stamp(stamp)
            self.clock_pub.publish(clock)
            self._next_clock_ns = stamp + int(round(self.settings.clock_period * 1e9))
        self.odom_pub.publish(conversions.sample_to_odometry(stamp, self.state))
        self._published = True
        self._published_wall = self._steady.now().nanoseconds

    def _on_retry(self):
        if self.finished or self.settings.paused:
            return
        if not self._published:
            self._publish_current()
        elif self._steady.now().nanoseconds - self._published_wall > \
                self.settings.retry_period * 1e9:
            self.counters['odometry_retries'] += 1
            self._publish_current()

    def _advance(self, torques):
        """One control period of model (2) under the (saturated) torques."""
        tau = self.wheels.saturate(torques, SCALAR)
        u = self.wheels.generalized_forces(tau)
        t_ns = self.stamp_ns()
        before = self.state
        self.state = integrate_zoh(self.model, before, u, self.period, self.substeps)
        self.step_index += 1
        self.counters['steps'] += 1
        for listener in self.step_listeners:
            listener(t_ns, before, tau)

    def _on_command(self, msg):
        try:
            torques = conversions.joint_state_to_torques(msg, self.wheel_names)
        except conversions.CommandError as error:
            self.rejected[error.cause] += 1
            self._log_once(error.cause, f'rejected wheel command ({error.cause}): {error}')
            return
        if not self.lockstep:
            self._command = (torques, self._steady.now().nanoseconds)
            return
        stamp = conversions.stamp_to_ns(msg.header.stamp)
        if not self._published or stamp != self.stamp_ns():
            # An answer to an earlier sample (e.g. to a re-sent duplicate): not ours.
            self.counters['unmatched_commands'] += 1
            return
        self._published = False
        self._advance(torques)
        if not self.settings.paused:
            self._publish_current()

    # --- real time ----------------------------------------------------------------

    def _on_tick(self):
        now = self.get_clock().now().nanoseconds
        steady = self._steady.now().nanoseconds
        if self._last_tick_ns is not None and not self.settings.paused:
            # The world does not pause when this process is late: integrate all the
            # elapsed time, the last command held until its watchdog deadline, zero
            # torque after it (what a motor driver with a watchdog does).
            deadline = None if self._command is None else \
                self._command[1] + int(round(self.settings.command_timeout * 1e9))
            held_s, zero_s = watchdog_segments(self._last_tick_ns, steady, deadline)
            if zero_s > 0.0 and self._command is not None:
                self.counters['watchdog_zero_periods'] += 1
                self._log_once('watchdog', 'no valid command for command_timeout: zero '
                               'torque')
            for duration, torques in ((held_s, self._command and self._command[0]),
                                      (zero_s, self.zero)):
                if duration > 0.0:
                    tau = self.wheels.saturate(torques, SCALAR)
                    self.state = integrate_zoh(self.model, self.state,
                                               self.wheels.generalized_forces(tau), duration,
                                               substeps_for(duration, self.substep))
            self.counters['steps'] += 1
        self._last_tick_ns = steady
        self.odom_pub.publish(conversions.sample_to_odometry(now, self.state))

    # --- services, diagnostics ------------------------------------------------------

    def _on_reset(self, _request, response):
        self.state = self.initial_state
        self.counters['resets'] += 1
        response.success = True
        response.message = f'state reset to {self.initial_state}'
        return response

    def publish_diagnostics(self):
        """One DiagnosticArray: mode, time, steps, rejected commands, watchdog."""
        waiting = self.lockstep and self._published and not self.settings.paused
        values = {'time_mode': self.settings.time_mode, 'paused': self.settings.paused,
                  'sim_time_s': f'{self.sim_time:.6f}' if self.lockstep else 'wall',
                  'waiting_for_command': waiting, 'finished': self.finished,
                  **{k: v for k, v in sorted(self.counters.items())},
                  **{f'rejected_command.{k}': v for k, v in sorted(self.rejected.items())}}
        level = conversions.WARN if self.rejected or self.counters['watchdog_zero_periods'] \
            else conversions.OK
        stamp = self.stamp_ns() if self.lockstep else self.get_clock().now().nanoseconds
        self.diag_pub.publish(conversions.diagnostic_array(stamp, [
            conversions.diagnostic_status(
                f'{self.get_fully_qualified_name()}: simulated plant', level,
                'paused' if self.settings.paused else 'running', values)]))


def main(args=None) -> int:
    """Entry point ``plant``."""
    return run_node(PlantNode, args if args is not None else sys.argv, 'plant',
                    PLANT_SECTIONS, PlantSettings, __doc__)


if __name__ == '__main__':
    sys.exit(main())
