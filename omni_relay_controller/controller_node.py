"""Controller node: relay law (7) on odometry and a reference, wheel torques out (issue 3).

A thin shell around :class:`omni_relay_controller.tracking.TrackingController`: it
converts messages (``omni_msgs_config.conversions``), holds the parameters
(``ros_params``) and publishes what the core computes. It never imports the simulated
plant, so it runs against a real robot's odometry and motor drivers as well.

Triggers: ``timer`` runs the law at ``control_rate`` on the node's clock (real time);
``odometry`` answers each accepted odometry sample at once (lockstep with a simulated
plant, or a driver that paces the loop). ``auto`` picks odometry under use_sim_time.
On SIGINT/SIGTERM ``main`` publishes zero torques once and exits 0.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from nav_msgs.msg import Odometry
from trajectory_msgs.msg import MultiDOFJointTrajectory
from diagnostic_msgs.msg import DiagnosticArray

from omni_msgs_config import contract, conversions
from omni_msgs_config.params import ParameterSection, ConfigError, spec
from omni_relay_controller.node_main import (diagnostics_period_spec, executor_spec,
                                             run_node, StartupRefused)
from omni_relay_controller.ros_params import NodeParameters
from omni_relay_controller.theorem1 import evaluate
from omni_relay_controller.tracking import ENGAGED, TrackingController

#: Config sections the controller uses: the robot's geometry, its gains and what
#: Theorem 1 needs (uncertainty bounds, region, reference bounds).
CONTROLLER_SECTIONS = ('robot', 'wheels', 'uncertainty', 'gains', 'theorem', 'reference')


@dataclass(frozen=True)
class ControllerSettings(ParameterSection):
    """Parameters of the controller node itself (top-level names)."""

    SECTION = ''
    control_rate: float = spec(500.0, 'Rate of the control timer (trigger timer)', 'Hz',
                               minimum=0.0, exclusive_minimum=True, maximum=10000.0,
                               read_only=True)
    trigger: str = spec('auto', 'What runs the law: timer (control_rate), odometry (each '
                        'sample), auto (odometry under use_sim_time, else timer)',
                        choices=('auto', 'timer', 'odometry'), read_only=True)
    odom_timeout: float = spec(0.01, 'Odometry older than this gives zero torques', 's',
                               minimum=0.0, exclusive_minimum=True)
    wheel_names: tuple = spec(contract.DEFAULT_WHEEL_NAMES, 'Joint names of the wheels, in '
                              'the order of the wheel angles', read_only=True)
    publish_wheel_commands: bool = spec(False, 'Also publish Float64MultiArray on '
                                        'wheel_commands (ros2_control forward effort '
                                        'controller)', read_only=True)
    strict_theorem: bool = spec(False, 'Refuse to start when Theorem 1\'s conditions fail',
                                read_only=True)
    executor: str = executor_spec()
    diagnostics_period: float = diagnostics_period_spec()


def theorem_verdict(config):
    """Return (satisfied, failures) of Theorem 1 for the controller's parameters."""
    report = evaluate(config)
    return bool(report.satisfied), tuple(report.failures)


class ControllerNode(Node):
    """The controller; see the module docstring. Python hooks: ``command_listeners``."""

    def __init__(self, node_name: str = 'controller', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        self.params = NodeParameters(self, CONTROLLER_SECTIONS, ControllerSettings)
        config, settings = self.params.config, self.params.settings
        if len(settings.wheel_names) != config.wheels.count:
            raise ConfigError(f'wheel_names: {len(settings.wheel_names)} names for '
                              f'wheels.count = {config.wheels.count}')
        self.wheel_names = settings.wheel_names
        satisfied, failures = theorem_verdict(config)
        self.theorem_satisfied, self.theorem_failures = satisfied, failures
        if satisfied:
            self.get_logger().info('Theorem 1: conditions (8)-(10) hold for these gains')
        else:
            text = '; '.join(failures)
            if settings.strict_theorem:
                raise StartupRefused(f'strict_theorem: Theorem 1 fails: {text}')
            self.get_logger().warning(f'Theorem 1 does not hold: {text}')
        self.tracker = TrackingController(config, odom_timeout_s=settings.odom_timeout,
                                          odom_frame=contract.ODOM_FRAME,
                                          base_frame=contract.BASE_FRAME)
        self.params.listeners.append(self._on_parameters)
        use_sim_time = self.get_parameter('use_sim_time').value
        self.trigger = settings.trigger if settings.trigger != 'auto' else (
            'odometry' if use_sim_time else 'timer')
        self.command_listeners = []
        self._logged = set()
        self._stale_published = False
        self.shut_down = False
        self.last_command = None
        self.torque_pub = self.create_publisher(JointState, contract.WHEEL_TORQUES_TOPIC,
                                                contract.CONTROL_QOS)
        self.commands_pub = self.create_publisher(
            Float64MultiArray, contract.WHEEL_COMMANDS_TOPIC, contract.CONTROL_QOS) \
            if settings.publish_wheel_commands else None
        self.state_pub = self.create_publisher(Float64MultiArray,
                                               contract.CONTROLLER_STATE_TOPIC,
                                               contract.MONITOR_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                              contract.MONITOR_QOS)
        self.create_subscription(Odometry, contract.ODOM_TOPIC, self._on_odometry,
                                 contract.CONTROL_QOS)
        self.create_subscription(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC,
                                 self._on_reference, contract.REFERENCE_QOS)
        # Timer mode: the law on the node clock. Odometry mode: the timer only watches
        # for stale odometry (zero torques once per stale episode), so it need not wake
        # every period: twice per odom_timeout bounds the detection delay.
        self.control_timer = self.create_timer(self._timer_period(settings), self._on_timer)
        self.diag_timer = self.create_timer(settings.diagnostics_period, self.publish_diagnostics,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'controller up: trigger {self.trigger}, '
                               f'{settings.control_rate:g} Hz, odom_timeout '
                               f'{settings.odom_timeout:g} s')

    def _timer_period(self, settings) -> float:
        if self.trigger == 'timer':
            return 1.0 / settings.control_rate
        return settings.odom_timeout / 2.0

    def _on_parameters(self, config, settings, names):
        self.tracker.odom_timeout_ns = int(round(settings.odom_timeout * 1e9))
        self.control_timer.timer_period_ns = int(round(self._timer_period(settings) * 1e9))
        if any('.' in n for n in names):
            # Gains or geometry changed: a new core with the new config, same inputs.
            old = self.tracker
            self.tracker = TrackingController(config, odom_timeout_s=settings.odom_timeout,
                                              odom_frame=old.odom_frame,
                                              base_frame=old.base_frame)
            self.tracker.odometry, self.tracker.reference = old.odometry, old.reference
        self.theorem_satisfied, self.theorem_failures = theorem_verdict(config)
        self.get_logger().info(f'parameters changed: {", ".join(names)}; Theorem 1 '
                               f'{"holds" if self.theorem_satisfied else "fails"}')

    def now_ns(self) -> int:
        """Return the node clock (sim time under use_sim_time) in ns."""
        return self.get_clock().now().nanoseconds

    def _log_once(self, key: str, text: str):
        if key not in self._logged:
            self._logged.add(key)
            self.get_logger().warning(f'{text} (logged once per cause; counted in '
                                      f'/diagnostics)')

    def _on_odometry(self, msg):
        sample = conversions.odometry_to_sample(msg)
        verdict = self.tracker.on_odometry(sample)
        if not verdict.accepted:
            self._log_once(f'odom.{verdict.reason}',
                           f'rejected odometry: {verdict.reason}: {verdict.detail}')
            return
        self._stale_published = False
        if self.trigger == 'odometry':
            # Evaluated at the sample's own stamp: the answer does not depend on when
            # the /clock message is processed, so lockstep runs reproduce exactly.
            self.publish_command(self.tracker.command(sample.stamp_ns))

    def _on_reference(self, msg):
        trajectory = conversions.trajectory_to_reference(msg)
        verdict = self.tracker.on_reference(trajectory, received_ns=self.now_ns())
        if not verdict.accepted:
            self.get_logger().error(f'rejected reference ({verdict.reason}): '
                                    f'{verdict.detail}; keeping the previous one')

    def _on_timer(self):
        if self.trigger == 'timer':
            self.publish_command(self.tracker.command(self.now_ns()))
            return
        age = self.tracker.odometry_age_ns(self.now_ns())
        if age is not None and age > self.tracker.odom_timeout_ns and \
                not self._stale_published:
            self._stale_published = True
            self.publish_command(self.tracker.command(self.now_ns()))

    def publish_command(self, command):
        """Publish torques (and wheel_commands, controller_state) of one command.

        Nothing is published after :meth:`shutdown_zero`: the zero stays the last word.
        """
        if self.shut_down:
            return
        self.last_command = command
        if not command.engaged:
            self._log_once(f'zero.{command.reason}', f'zero torques: {command.reason}')
        self.torque_pub.publish(conversions.torques_to_joint_state(
            command.stamp_ns, command.torques, self.wheel_names))
        if self.commands_pub is not None:
            self.commands_pub.publish(conversions.torques_to_commands(command.torques))
        self.state_pub.publish(conversions.command_to_controller_state(command))
        for listener in self.command_listeners:
            listener(command)

    def shutdown_zero(self):
        """Stop the law for good and publish zero torques once (SIGINT/SIGTERM)."""
        self.control_timer.cancel()
        self.shut_down = True
        self.publish_zero('shutdown')

    def publish_zero(self, reason: str = 'shutdown'):
        """Zero torques once (shutdown), stamped with the newest odometry sample's stamp."""
        odometry = self.tracker.odometry
        stamp = odometry.stamp_ns if odometry is not None else self.now_ns()
        self.torque_pub.publish(conversions.torques_to_joint_state(
            stamp, self.tracker.zero_torques, self.wheel_names))
        if self.commands_pub is not None:
            self.commands_pub.publish(conversions.torques_to_commands(self.tracker.zero_torques))
        # Reliable delivery before the process goes: wait (bounded) for the acks.
        self.torque_pub.wait_for_all_acked(Duration(seconds=1.0))
        self.get_logger().info(f'published zero torques ({reason})')

    def safe_stop_state(self) -> str:
        """'engaged' or the reason of the zero torques now."""
        last = self.last_command
        return 'no command yet' if last is None else (
            ENGAGED if last.engaged else last.reason)

    def publish_diagnostics(self):
        """One DiagnosticArray: input ages, safe-stop state, counters, Theorem 1."""
        status = self.tracker.status(self.now_ns())
        state = self.safe_stop_state()
        level = conversions.OK if state == ENGAGED else conversions.WARN
        if self.theorem_satisfied is False:
            level = conversions.WARN
        values = {'safe_stop': str(state != ENGAGED), 'state': state,
                  'trigger': self.trigger, **status,
                  'theorem1_satisfied': str(self.theorem_satisfied),
                  'theorem1_failures': ' | '.join(self.theorem_failures)}
        message = 'tracking' if state == ENGAGED else f'zero torques: {state}'
        self.diag_pub.publish(conversions.diagnostic_array(self.now_ns(), [
            conversions.diagnostic_status(
                f'{self.get_fully_qualified_name()}: relay controller', level, message,
                values)]))


class _ControllerMain(ControllerNode):
    def on_shutdown(self):
        self.shutdown_zero()


def main(args=None) -> int:
    """Entry point ``controller``."""
    return run_node(_ControllerMain, args if args is not None else sys.argv, 'controller',
                    CONTROLLER_SECTIONS, ControllerSettings, __doc__)


if __name__ == '__main__':
    sys.exit(main())
