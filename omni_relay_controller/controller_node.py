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

import sys

from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from omni_msgs_config import contract
from omni_msgs_config.params import ConfigError
from omni_msgs_config.ros.lifecycle_guard import guard_change_state
from omni_msgs_config.ros.node_main import run_node, StartupRefused
from omni_msgs_config.ros.parameters import NodeParameters
from omni_relay_controller.check_gains import law_condition, law_verdict
from omni_relay_controller.control_cycle import ControlCycle
from omni_relay_controller.controller_diagnostics import controller_status, safe_stop_state
# Re-exported: the executables, harness and tests import the settings from the node.
from omni_relay_controller.controller_settings import (  # noqa: F401
    control_timer_period_s, CONTROLLER_SECTIONS, ControllerSettings, freshness_options,
    MIN_ODOM_TIMEOUT_S, odom_grace_s, resolved_trigger)
from omni_relay_controller.controller_topics import ControllerTopics
from omni_relay_controller.law_gate import parameter_change_refusal, strict_refusal
from omni_relay_controller.status_publisher import StatusPublisher
from omni_relay_controller.tick_statistics import diagnostic_values
from omni_relay_controller.tracking import TrackingController, TRIGGER_TIMER
from omni_relay_controller.zero_on_error import zero_on_error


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
        self.trigger = resolved_trigger(settings, self.get_parameter('use_sim_time').value)
        self.refused_transitions = 0  # ~/change_state requests the state does not have
        # The clock read on every tick: rcl's clock directly (rclpy's Clock.now() also
        # builds a Time object, about 5 us per call here).
        self._clock_handle = self.get_clock().handle
        # Every callback's body: the pure cycle on the tracking core (set at configure).
        self.cycle = ControlCycle(self.trigger, self.now_ns, self.get_logger(),
                                  self._publish_ready)
        self._logged = self.cycle.logged  # warnings once per cause
        self.topics = ControllerTopics(self)  # publishers and subscriptions, at configure
        self.theorem_satisfied, self.theorem_failures = None, ()
        self.control_timer = None
        self.params.validators.append(parameter_change_refusal)
        self.params.listeners.append(self._on_parameters)
        # A transition id the state does not have: refused (success False), not an
        # RCLError out of the service callback that would end the spin with torque applied.
        guard_change_state(self, lambda: self._label, self._refuse_transition,
                           lambda error: self.on_internal_error('change_state', error))
        # In every state; timer trigger while active: the next control tick reports.
        self.status = StatusPublisher(self, settings.diagnostics_period,
                                      self.publish_diagnostics,
                                      lambda: self.trigger == TRIGGER_TIMER and self.active)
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

    # The cycle's state under the node's names (the harness, sim, tools and tests read it).
    tracker = property(lambda node: node.cycle.tracker, doc='The tracking core, or None.')
    last_command = property(lambda node: node.cycle.last_command, doc='The last published.')
    command_listeners = property(lambda node: node.cycle.command_listeners, doc='Hooks.')
    internal_errors = property(lambda node: node.cycle.internal_errors)
    odometry_received = property(lambda node: node.cycle.odometry_received)
    superseded_odometry = property(lambda node: node.cycle.superseded_odometry)
    tick_statistics = property(lambda node: node.cycle.tick_statistics)
    pending_odometry_stamp_ns = property(lambda node: node.cycle.pending_odometry_stamp_ns)
    torque_pub = property(lambda node: node.topics.torque_pub)
    commands_pub = property(lambda node: node.topics.commands_pub)
    state_pub = property(lambda node: node.topics.state_pub)

    # --- lifecycle ------------------------------------------------------------------

    def _refuse_transition(self, before: str, transition, reason: str):
        """Count and log (once per kind) a ~/change_state request the state does not have."""
        self.refused_transitions += 1
        self._logged.warn(f'change_state.{before}.{transition.id}.{transition.label}',
                          f'refused lifecycle transition id {transition.id} label '
                          f'{transition.label!r} in state {before}: {reason}')

    def _publish_ready(self):
        """Publish controller_ready when it changes: active and holding a reference."""
        self.status.publish_ready(self.active and self.tracker is not None
                                  and self.tracker.reference is not None)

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
        self.theorem_satisfied, self.theorem_failures = bool(report.holds), report.messages
        refusal = strict_refusal(report, settings)
        if report.holds:
            self.get_logger().info(f'{report.verdict()} for these gains')
        elif refusal is not None:
            self._refusal = refusal
            if not settings.autostart:  # else main prints it as the one error line
                self.get_logger().error(self._refusal)
            return TransitionCallbackReturn.FAILURE
        else:
            self.get_logger().warning(report.verdict())
        self.cycle.tracker = self._make_tracker(config, settings)
        self.topics.open(self.cycle, settings, self.trigger, self.wheel_names)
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
        self.control_timer = self.create_timer(
            control_timer_period_s(self.params.settings, self.trigger), self._on_control_timer)
        self.cycle.active = True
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
        return self.cycle.active

    def _make_tracker(self, config, settings) -> TrackingController:
        tracker = TrackingController(config, trigger=self.trigger,
                                     odom_frame=contract.ODOM_FRAME,
                                     base_frame=contract.BASE_FRAME,
                                     **freshness_options(settings))
        self.cycle.warn_if_grace_capped(tracker, settings)
        return tracker

    def _stop_driving(self, reason: str):
        if self.control_timer is not None:
            self.destroy_timer(self.control_timer)
            self.control_timer = None
            self.cycle.active = False
            self._publish_ready()
            command = self.tracker.shutdown(self.now_ns())
            if command is not None:
                self._publish_zero(command, reason)

    def _release(self):
        # Every path here (cleanup from inactive, shutdown and error after _stop_driving)
        # has already stopped the control timer.
        self.topics.close(self.cycle)
        self.cycle.tracker = None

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

    def _on_parameters(self, config, settings, names):
        # Validated by parameter_change_refusal just before, so this cannot raise; first
        # anyway, so that nothing is applied should it raise.
        report = law_condition(config, settings.control_rate)
        self.cycle.retune(config, settings, names, self._make_tracker)
        if self.control_timer is not None:
            self.control_timer.timer_period_ns = int(round(
                control_timer_period_s(settings, self.trigger) * 1e9))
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

    # --- callbacks (their bodies: self.cycle) -----------------------------------------

    def now_ns(self) -> int:
        """Return the node clock (sim time under use_sim_time) in ns."""
        return self._clock_handle.get_now().nanoseconds

    def _on_control_timer(self):
        self.cycle.on_timer()
        self.status.after_tick()  # a /diagnostics report due: after the command

    def on_internal_error(self, where: str, error: Exception):
        """Zero torques after an unexpected exception (``ControlCycle.on_internal_error``)."""
        self.cycle.on_internal_error(where, error)

    def _publish_zero(self, command, reason: str):
        """Publish the last zero of a stop, acknowledged (bounded) before publishers close."""
        self.cycle.deliver(command, self.topics.command_out.send_torques)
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

    @zero_on_error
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
        self.status.publish_diagnostics(
            now, f'{self.get_fully_qualified_name()}: relay controller', status)


def main(args=None) -> int:
    """Entry point ``controller``."""
    return run_node(ControllerNode, args if args is not None else sys.argv, 'controller',
                    CONTROLLER_SECTIONS, ControllerSettings, __doc__)


if __name__ == '__main__':
    sys.exit(main())
