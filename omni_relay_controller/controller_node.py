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

"""Controller node: relay law (7) on odometry and a reference, wheel torques out.

A lifecycle node (``rclpy.lifecycle``), as controllers that face motor drivers are in
ROS 2 (ros2_controllers), and a thin shell around the pure
:class:`omni_relay_controller.tracking.TrackingController`: it converts messages
(``omni_msgs_config.ros.conversions``), holds the parameters (``ros_params``) and publishes
what the core decides. It never imports the simulated plant.

Lifecycle: parameters are declared (and validated) at construction; ``configure``
evaluates Theorem 1 (``strict_theorem`` refuses), builds the tracking core, the
subscriptions and the publishers; ``activate`` starts the control timer and the torque
publishers; ``deactivate`` publishes zero torques once and nothing after; ``cleanup``,
``shutdown`` and ``error`` leave the motors at zero. With ``autostart`` (default) the
node configures and activates itself; otherwise it waits for ``ros2 lifecycle set``.

Triggers: ``timer`` runs the law at ``control_rate`` on the node's clock (real time);
``odometry`` answers each accepted odometry sample at once (lockstep with a simulated
plant, or a driver that paces the loop); ``auto`` picks odometry under use_sim_time.
Any exception in a callback publishes zero torques, is logged once and counted; the node
keeps serving. On SIGINT/SIGTERM ``main`` shuts the node down (one zero) and exits 0.
"""

from __future__ import annotations

import functools
import sys
from time import perf_counter_ns

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from omni_msgs_config import contract, decoding
from omni_msgs_config.params import ConfigError
from omni_msgs_config.ros import cdr, conversions, qos
from omni_msgs_config.ros.lifecycle_guard import guard_change_state
from omni_msgs_config.ros.node_main import run_node, StartupRefused
from omni_msgs_config.ros.parameters import NodeParameters
from omni_msgs_config.samples import INTERNAL_ERROR
from omni_relay_controller.check_gains import law_condition, law_verdict
from omni_relay_controller.command_publisher import CommandPublisher
from omni_relay_controller.controller_diagnostics import controller_status, safe_stop_state
# Re-exported: the executables, harness and tests import the settings from the node.
from omni_relay_controller.controller_settings import (  # noqa: F401
    CONTROLLER_SECTIONS, controller_state_every, ControllerSettings, freshness_options,
    MIN_ODOM_TIMEOUT_S, odom_grace_s)
from omni_relay_controller.reference_intake import ReferenceIntake
from omni_relay_controller.tick_statistics import diagnostic_values, TickStatistics
from omni_relay_controller.tracking import TrackingController, TRIGGER_ODOMETRY, TRIGGER_TIMER

#: How often decoded references are looked for (wall time) while no sample or tick comes;
#: every sample and tick looks too, so this only bounds the idle adoption delay.
REFERENCE_POLL_PERIOD_S = 0.05


def _guarded(callback):
    """Run a callback; on any exception publish zero torques, log once, count, go on."""
    @functools.wraps(callback)
    def run(self, *args):
        try:
            return callback(self, *args)
        except Exception as error:  # noqa: B902 -- the motors must not keep a torque
            self._on_internal_error(callback.__name__, error)
    return run


class ControllerNode(LifecycleNode):
    """The controller; see the module docstring. Python hooks: ``command_listeners``."""

    def __init__(self, node_name: str = 'controller', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        self.params = NodeParameters(self, CONTROLLER_SECTIONS, ControllerSettings)
        config, settings = self.params.config, self.params.settings
        if len(settings.wheel_names) != config.wheels.count:
            raise ConfigError(f'wheel_names: {len(settings.wheel_names)} names for '
                              f'wheels.count = {config.wheels.count}')
        # ConfigError if the law's condition overflows (gains.v = 1e300); at the node's rate.
        law_verdict(config, settings.control_rate)
        self.wheel_names = settings.wheel_names
        use_sim_time = self.get_parameter('use_sim_time').value
        self.trigger = settings.trigger if settings.trigger != 'auto' else (
            TRIGGER_ODOMETRY if use_sim_time else TRIGGER_TIMER)
        self.command_listeners = []
        self.internal_errors = 0
        self.refused_transitions = 0  # ~/change_state requests the state does not have
        self.odometry_received = 0  # timer trigger: raw samples taken
        self.superseded_odometry = 0  # of those, replaced by a newer one before a tick
        # Per-tick cost (tick duration, odometry age at commands, missed and late periods),
        # summarised per /diagnostics window; the period is set at activate.
        self.tick_statistics = TickStatistics()
        # The clock read on every tick: rcl's clock directly (rclpy's Clock.now() also
        # builds a Time object, about 5 us per call here).
        self._clock_handle = self.get_clock().handle
        # The per-command messages, pre-serialized CDR laid out at configure: each command
        # writes only the stamp and the numbers (command_publisher).
        self._command_out = None
        self.last_command = None
        self.tracker = None
        self.theorem_satisfied, self.theorem_failures = None, ()
        self.torque_pub = self.commands_pub = self.state_pub = None
        self.control_timer = None
        self._intake = self._reference_ready = None
        self._subscriptions_made = []
        self._logged = set()
        self.params.validators.append(self._check_theorem)
        self.params.listeners.append(self._on_parameters)
        # A transition id the state does not have: refused (success False), not an
        # RCLError out of the service callback that would end the spin with torque applied.
        guard_change_state(self, lambda: self._label, self._refuse_transition,
                           lambda error: self._on_internal_error('change_state', error))
        # Diagnostics in every state: a supervisor sees an inactive controller too.
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                              qos.MONITOR_QOS)
        self.diag_timer = self.create_timer(settings.diagnostics_period,
                                            self._on_diagnostics_timer,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._diagnostics_due = False  # a report for the next control tick to publish
        # Latched: whether torques may follow the reference now (active and holding one);
        # a lockstep plant started with wait_for_controller runs once it reads True.
        self._ready = None
        self.ready_pub = self.create_publisher(Bool, contract.CONTROLLER_READY_TOPIC,
                                               qos.CONTROLLER_READY_QOS)
        self._publish_ready()
        if not settings.autostart:
            self.get_logger().info(
                f'autostart false: unconfigured, waiting for ros2 lifecycle set '
                f'{self.get_fully_qualified_name()} configure (then activate)')
        if settings.autostart:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise StartupRefused(self._refusal or 'configure failed')
            if self.trigger_activate() != TransitionCallbackReturn.SUCCESS:
                raise StartupRefused('activate failed')

    # --- lifecycle ------------------------------------------------------------------

    def _refuse_transition(self, before: str, transition, reason: str):
        """Count and log (once per kind) a ~/change_state request the state does not have."""
        self.refused_transitions += 1
        self._log_once(f'change_state.{before}.{transition.id}.{transition.label}',
                       f'refused lifecycle transition id {transition.id} label '
                       f'{transition.label!r} in state {before}: {reason}')

    def _publish_ready(self):
        """Publish controller_ready when it changes: active and holding a reference."""
        ready = self.active and self.tracker is not None and self.tracker.reference is not None
        if ready != self._ready:
            self._ready = ready
            self.ready_pub.publish(Bool(data=ready))

    _refusal = ''
    # rclpy's lifecycle node has no public getter of its state: the transitions below
    # keep the label (the ~/get_state service reports the same).
    _label = 'unconfigured'

    def on_configure(self, state) -> TransitionCallbackReturn:
        """Theorem 1 verdict, tracking core, subscriptions and (inactive) publishers."""
        try:
            return self._configure(state)
        except Exception as error:  # noqa: B902 -- the error transition follows; say why
            self._refusal = f'configure failed: {type(error).__name__}: {error}'
            if not self.params.settings.autostart:  # else main prints it as the error line
                self.get_logger().error(self._refusal)
            raise

    def _configure(self, state) -> TransitionCallbackReturn:
        config, settings = self.params.config, self.params.settings
        self.get_logger().debug(
            f'configure: law {config.law.name}, trigger {self.trigger}, control_rate '
            f'{settings.control_rate:g} Hz, odom_timeout {settings.odom_timeout:g} s, '
            f'max_clock_skew {settings.max_clock_skew:g} s, reference durability '
            f'{settings.reference_durability}')
        # The law's own condition names itself ('relay: Theorem 1 fails: ...').
        report = law_condition(config, settings.control_rate)
        satisfied, failures = bool(report.holds), report.messages
        self.theorem_satisfied, self.theorem_failures = satisfied, failures
        if satisfied:
            self.get_logger().info(f'{report.verdict()} for these gains')
        else:
            if settings.strict_theorem:
                self._refusal = f'strict_theorem: {report.verdict()}'
                if not settings.autostart:  # else main prints it as the one error line
                    self.get_logger().error(self._refusal)
                return TransitionCallbackReturn.FAILURE
            self.get_logger().warning(report.verdict())
        self.tracker = self._make_tracker(config, settings)
        self.torque_pub = self.create_lifecycle_publisher(
            JointState, contract.WHEEL_TORQUES_TOPIC, qos.CONTROL_QOS)
        self.commands_pub = self.create_lifecycle_publisher(
            Float64MultiArray, contract.WHEEL_COMMANDS_TOPIC, qos.CONTROL_QOS) \
            if settings.publish_wheel_commands else None
        self.state_pub = self.create_lifecycle_publisher(
            Float64MultiArray, contract.CONTROLLER_STATE_TOPIC, qos.MONITOR_QOS)
        # controller_state's count of commands carries over a reconfigure.
        self._command_out = CommandPublisher(
            self.torque_pub, self.commands_pub, self.state_pub, self.wheel_names,
            controller_state_every(settings.controller_state_every, self.trigger,
                                   settings.control_rate),
            self._command_out.state_count if self._command_out is not None else 0)
        # References arrive as raw CDR and are decoded in a worker thread (their cost grows
        # with their length); a short steady timer brings each result back to this thread
        # (rclpy's EventsExecutor has no guard conditions), and so does every command.
        self._intake = ReferenceIntake(functools.partial(
            decoding.cdr_to_reference, max_points=settings.max_reference_points))
        self._reference_ready = self.create_timer(
            REFERENCE_POLL_PERIOD_S, self._adopt_references,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Timer trigger: the callback only keeps the newest raw sample (as ros2_controllers'
        # realtime buffer does); the tick decodes and judges it. A flood then costs a
        # take per message, not a decode. Odometry trigger: every sample is answered.
        timer = self.trigger == TRIGGER_TIMER
        self._newest_odometry = None
        # Raw in both triggers: the core's fields are read from the bytes
        # (decoding.cdr_odometry_to_sample), far cheaper than rclpy's decoder.
        self._subscriptions_made = [
            self.create_subscription(Odometry, contract.ODOM_TOPIC,
                                     self._keep_newest_odometry if timer else self._on_odometry,
                                     qos.CONTROL_QOS, raw=True),
            self.create_subscription(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC,
                                     self._on_reference, qos.REFERENCE_QOS_BY_DURABILITY[
                                         settings.reference_durability], raw=True)]
        self._label = 'inactive'
        self.get_logger().info(f'configured (inactive): {config.law.name}, trigger '
                               f'{self.trigger}; torques flow after activate')
        return super().on_configure(state)

    def on_activate(self, state) -> TransitionCallbackReturn:
        """Start the control timer; torques flow."""
        self.tracker.restart()
        # Timer trigger: the law on the node clock. Odometry trigger: the timer only
        # watches for stale odometry (zero torques once per stale episode), so it need not
        # wake every period: twice per odom_timeout bounds the detection delay.
        self.control_timer = self.create_timer(self._timer_period(self.params.settings),
                                               self._on_control_timer)
        self.tick_statistics.set_period(self.control_timer.timer_period_ns
                                        if self.trigger == TRIGGER_TIMER else 0)
        result = super().on_activate(state)
        self._label = 'active'
        self._publish_ready()
        self.get_logger().info(f'controller up (active): trigger {self.trigger}, '
                               f'{self.params.settings.control_rate:g} Hz, odom_timeout '
                               f'{self.params.settings.odom_timeout:g} s')
        return result

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Zero torques once, then nothing: the timer stops, the publishers close."""
        self._stop_driving('deactivate')
        self._label = 'inactive'
        self.get_logger().info('deactivated (inactive): no torques until activate')
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        """Drop the core, subscriptions and publishers (the motors are already at zero)."""
        self._release()
        self._label = 'unconfigured'
        self.get_logger().info('cleaned up (unconfigured): subscriptions and publishers '
                               'released')
        return super().on_cleanup(state)

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        """From any state: zero torques if active, then release everything."""
        self._stop_driving('shutdown')
        self._release()
        self._label = 'finalized'
        self.get_logger().info('shut down (finalized): motors at zero')
        return super().on_shutdown(state)

    def on_error(self, state) -> TransitionCallbackReturn:
        """Handle a failed transition: zero torques if they may flow, release, unconfigured."""
        self._stop_driving('error')
        self._release()
        self._label = 'unconfigured'
        return TransitionCallbackReturn.SUCCESS

    @property
    def active(self) -> bool:
        """Whether torques are published (the node is in the active state)."""
        return self.control_timer is not None

    def _make_tracker(self, config, settings) -> TrackingController:
        tracker = TrackingController(config, trigger=self.trigger,
                                     odom_frame=contract.ODOM_FRAME,
                                     base_frame=contract.BASE_FRAME,
                                     **freshness_options(settings))
        self._say_if_grace_capped(tracker, settings)
        return tracker

    def _say_if_grace_capped(self, tracker, settings):
        """Log (once) that odom_grace_periods reaches odom_timeout: no late regime."""
        if not tracker.freshness.has_late_regime:
            self._log_once(f'grace_capped.{settings.odom_grace_periods}.'
                           f'{settings.odom_timeout}',
                           f'odom_grace_periods {settings.odom_grace_periods} at '
                           f'{settings.control_rate:g} Hz ({odom_grace_s(settings):g} s) is not '
                           f'shorter than odom_timeout {settings.odom_timeout:g} s: the grace '
                           f'is odom_timeout (zero torques past it, no odometry_late stop)')

    def _stop_driving(self, reason: str):
        if self.control_timer is not None:
            self.destroy_timer(self.control_timer)
            self.control_timer = None
            self._publish_ready()
            command = self.tracker.shutdown(self.now_ns())
            if command is not None:
                self._publish_zero(command, reason)

    def _release(self):
        # Every path here (cleanup from inactive, shutdown and error after _stop_driving)
        # has already stopped the control timer.
        for sub in self._subscriptions_made:
            self.destroy_subscription(sub)
        self._subscriptions_made = []
        if self._intake is not None:
            self._intake.close()
            self.destroy_timer(self._reference_ready)
            self._intake = self._reference_ready = None
        for pub in (self.torque_pub, self.commands_pub, self.state_pub):
            if pub is not None:
                self.destroy_lifecycle_publisher(pub)
        self.torque_pub = self.commands_pub = self.state_pub = None
        self.tracker = None

    def stop_on_signal(self):
        """SIGINT/SIGTERM or a fatal error (``node_main.run_node``): shutdown, one zero.

        Should the shutdown transition itself be refused or fail (the state machine left
        in a transition state by the error that ended the spin), the zero still goes out.
        """
        if self._label == 'finalized':
            return
        try:
            self.trigger_shutdown()
        except Exception:  # noqa: B902 -- the zero below is the point of stopping
            pass
        if self.control_timer is not None:
            self._stop_driving('shutdown')

    # --- parameters -----------------------------------------------------------------

    def _timer_period(self, settings) -> float:
        """Period (s) of the control timer: 1/control_rate, or the odometry watchdog's.

        At least 0.1 ms (control_rate <= 10 kHz) and 0.5 ms (odom_timeout >= 1 ms): never
        a 0 ns timer that spins a core.
        """
        if self.trigger == TRIGGER_TIMER:
            return 1.0 / settings.control_rate
        # Twice per grace (capped at odom_timeout): the late stop comes within 1.5 graces.
        return min(odom_grace_s(settings), settings.odom_timeout) / 2.0

    def _check_theorem(self, config, settings) -> str | None:
        """Refuse a change whose condition overflows; under strict_theorem, one that fails."""
        try:
            report = law_condition(config, settings.control_rate)
        except ConfigError as error:
            return str(error)
        if settings.strict_theorem and not report.holds:
            return f'strict_theorem: {report.verdict()}'
        return None

    def _on_parameters(self, config, settings, names):
        # Validated by _check_theorem just before, so this cannot raise; first anyway, so
        # that nothing is applied should it raise.
        report = law_condition(config, settings.control_rate)
        if self.tracker is not None:
            if any('.' in n for n in names):
                # Gains or geometry changed: a new core with the new config, same inputs
                # and counters.
                tracker = self._make_tracker(config, settings)
                tracker.carry_inputs_from(self.tracker)
                self.tracker = tracker
            else:
                self.tracker.set_odom_timeout(settings.odom_timeout, odom_grace_s(settings))
                self.tracker.set_max_clock_skew(settings.max_clock_skew)
                self._say_if_grace_capped(self.tracker, settings)
        if self.control_timer is not None:
            self.control_timer.timer_period_ns = int(round(self._timer_period(settings) * 1e9))
            if self.trigger == TRIGGER_TIMER:
                self.tick_statistics.set_period(self.control_timer.timer_period_ns)
        self.theorem_satisfied, self.theorem_failures = bool(report.holds), report.messages
        text = f'parameters changed: {", ".join(names)}; {report.verdict()}'
        # Two call sites: rclpy refuses a second severity at one (ValueError: the change
        # would then be reported as not applied).
        if report.holds:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    # --- callbacks ------------------------------------------------------------------

    def now_ns(self) -> int:
        """Return the node clock (sim time under use_sim_time) in ns."""
        return self._clock_handle.get_now().nanoseconds

    def _log_once(self, key: str, text: str):
        if key not in self._logged:
            self._logged.add(key)
            self.get_logger().warning(f'{text} (logged once per cause; counted in '
                                      f'/diagnostics)')

    @property
    def pending_odometry_stamp_ns(self) -> int | None:
        """Timer trigger: the stamp of the raw sample the next tick will judge, if any."""
        pending = self._newest_odometry
        return None if pending is None else decoding.cdr_header_stamp_ns(pending[0])

    def _keep_newest_odometry(self, data: bytes):
        if self.tracker is None:
            return
        self.odometry_received += 1
        if self._newest_odometry is not None:
            self.superseded_odometry += 1
        self._newest_odometry = (data, self.now_ns())

    @_guarded
    def _on_odometry(self, data: bytes, received_ns=None):
        if self.tracker is None:  # taken before cleanup or shutdown released the core
            return
        started = perf_counter_ns()
        sample = decoding.cdr_odometry_to_sample(data)
        paced = received_ns is None  # from the subscription (odometry trigger), not a tick
        if paced:  # a tick has just taken them
            self._take_references()
        received_ns = self.now_ns() if received_ns is None else received_ns
        verdict, command = self.tracker.on_sample(sample, received_ns=received_ns)
        commanded = False
        if not verdict.accepted:
            self._log_once(f'odom.{verdict.reason}',
                           f'rejected odometry: {verdict.reason}: {verdict.detail}')
        elif command is not None and self.active:
            self.publish_command(command)
            self.tick_statistics.command_age(received_ns - command.stamp_ns)
            commanded = True
        if paced:
            self.tick_statistics.tick(received_ns, perf_counter_ns() - started, commanded)

    @_guarded
    def _on_reference(self, data: bytes):
        # Cheap: the bytes go to the intake's worker, stamped with the time of receipt.
        intake = self._intake
        if intake is None:  # taken before cleanup or shutdown released the intake
            return
        intake.submit(data, self.now_ns())

    @_guarded
    def _adopt_references(self):
        self._take_references()

    def _take_references(self):
        if self._intake is None:  # a callback rclpy took before the node was cleaned up
            return
        for trajectory, received_ns in self._intake.take():
            if isinstance(trajectory, Exception):
                raise trajectory
            verdict = self.tracker.on_reference(trajectory, received_ns=received_ns)
            if not verdict.accepted:
                self.get_logger().error(f'rejected reference ({verdict.reason}): '
                                        f'{verdict.detail}; keeping the previous one')
            else:
                self._logged.discard('horizon')
                self._publish_ready()

    def _on_control_timer(self):
        self._on_timer()
        if self._diagnostics_due:
            # Right after the command, in the period's slack: a report (about 0.3 ms) due
            # at an arbitrary phase would delay the next tick instead.
            self._diagnostics_due = False
            self.publish_diagnostics()

    @_guarded
    def _on_timer(self):
        started = perf_counter_ns()
        now = self.now_ns()
        self._take_references()
        if self._newest_odometry is not None:
            (data, received_ns), self._newest_odometry = self._newest_odometry, None
            self._on_odometry(data, received_ns)
        command = self.tracker.on_tick(now)
        if command is not None:
            self.publish_command(command)
            self.tick_statistics.command_age(now - command.stamp_ns)
        if self.tracker.horizon_exhausted(now):
            self._log_once('horizon', 'the reference horizon has run out: holding its last '
                           'pose')
        if self.trigger == TRIGGER_TIMER:  # else a watchdog tick, not a control period
            self.tick_statistics.tick(now, perf_counter_ns() - started, command is not None)

    def _on_internal_error(self, where: str, error: Exception):
        """Zero torques after an unexpected exception; log once per cause; count it."""
        self.internal_errors += 1
        self._log_once(f'internal.{where}.{type(error).__name__}',
                       f'internal error in {where}: {type(error).__name__}: {error}; '
                       'zero torques')
        if self.active and self.tracker is not None:
            self.publish_command(self.tracker.zero_command(
                self.now_ns(), INTERNAL_ERROR, f'{type(error).__name__}: {error}'))

    def publish_command(self, command):
        """Publish torques (and wheel_commands, controller_state) of one command."""
        if not command.engaged:
            detail = f' ({command.detail})' if command.detail else ''
            self._log_once(f'zero.{command.reason}', f'zero torques: {command.reason}{detail}')
        self.last_command = command
        self._command_out.publish(command)
        for listener in self.command_listeners:
            listener(command)

    def _publish_zero(self, command, reason: str):
        """Publish the last zero of a stop, acknowledged (bounded) before publishers close."""
        self.last_command = command
        self._command_out.send_torques(command)
        for listener in self.command_listeners:
            listener(command)
        # Reliable delivery before the publisher goes: wait (bounded) for the acks.
        self.torque_pub.wait_for_all_acked(Duration(seconds=1.0))
        self.get_logger().info(f'published zero torques ({reason})')

    # --- diagnostics ----------------------------------------------------------------

    def lifecycle_state(self) -> str:
        """Return the lifecycle state's label (unconfigured, inactive, active, finalized)."""
        return self._label

    def safe_stop_state(self) -> str:
        """'engaged' or the reason of the zero torques now."""
        return safe_stop_state(self.last_command)

    def _on_diagnostics_timer(self):
        # Timer trigger while active: the next control tick publishes the report.
        if self.trigger == TRIGGER_TIMER and self.active:
            self._diagnostics_due = True
        else:
            self._diagnostics_due = False
            self.publish_diagnostics()

    @_guarded
    def publish_diagnostics(self):
        """One DiagnosticArray: lifecycle state, input ages, safe stop, counters, Theorem 1."""
        now = self.now_ns()
        tracker = self.tracker
        status = controller_status(
            lifecycle_state=self.lifecycle_state(), last_command=self.last_command,
            trigger=self.trigger, tracker_status=tracker.status(now) if tracker else {},
            horizon_exhausted=tracker is not None and tracker.horizon_exhausted(now),
            internal_errors=self.internal_errors,
            refused_transitions=self.refused_transitions,
            superseded_odometry=self.superseded_odometry,
            theorem_satisfied=self.theorem_satisfied, theorem_failures=self.theorem_failures,
            tick_values=diagnostic_values(self.tick_statistics.window()))
        # Serialized here (cdr): building ~45 KeyValue objects for rclpy cost 1 ms or more.
        self.diag_pub.publish(cdr.diagnostic_array(now, [
            cdr.diagnostic_status(
                f'{self.get_fully_qualified_name()}: relay controller',
                conversions.ERROR if status.error else conversions.WARN if status.warn
                else conversions.OK, status.message,
                status.values)]))


def main(args=None) -> int:
    """Entry point ``controller``."""
    return run_node(ControllerNode, args if args is not None else sys.argv, 'controller',
                    CONTROLLER_SECTIONS, ControllerSettings, __doc__)


if __name__ == '__main__':
    sys.exit(main())
