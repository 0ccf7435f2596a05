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

"""Controller node through ROS: safety cases, parameters, start-up refusal, SIGINT/SIGTERM.

Each in-process test gets a private rclpy Context and a probe node that plays plant and
reference; waits are bounded and time is driven by publishing odometry (trigger
odometry) or /clock (sim time), never by sleeping. Expected torques: zero where the
contract says so; the engaged case is checked against the pure TrackingController fed
the same inputs (the node must only convert and forward).
"""

import math
import os
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from test_cdr import assert_same_bytes
from test_node_main import exit_report_command, NOTHING_LEFT_AT_EXIT
from trajectory_msgs.msg import MultiDOFJointTrajectory

from omni_msgs_config import contract, decoding
from omni_msgs_config.params import Config
from omni_msgs_config.references import make_reference
from omni_msgs_config.ros import cdr_reference, conversions, dds_teardown, qos
from omni_msgs_config.trajectory import TrajectoryReference
from omni_relay_controller.controller_node import ControllerNode
from omni_relay_controller.tracking import TrackingController

VENV_BIN = os.path.join(os.path.dirname(sys.executable))


class Loop:
    """A private context with a controller and a probe node in one executor."""

    def __init__(self, **params):
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        # Sim time that nobody advances: now = 0, so the small test stamps are fresh.
        defaults = {'trigger': 'odometry', 'use_sim_time': True}
        overrides = [Parameter(k, value=v) for k, v in {**defaults, **params}.items()]
        self.controller = ControllerNode(context=self.context, parameter_overrides=overrides)
        self.probe = rclpy.create_node('probe', context=self.context)
        self.odom_pub = self.probe.create_publisher(Odometry, contract.ODOM_TOPIC,
                                                    qos.CONTROL_QOS)
        self.ref_pub = self.probe.create_publisher(MultiDOFJointTrajectory,
                                                   contract.REFERENCE_TOPIC,
                                                   qos.REFERENCE_QOS)
        self.clock_pub = self.probe.create_publisher(ClockMsg, contract.CLOCK_TOPIC,
                                                     qos.CLOCK_QOS)
        self.torques, self.diagnostics = [], []
        self.torque_sub = self.probe.create_subscription(
            JointState, contract.WHEEL_TORQUES_TOPIC, self.torques.append, qos.CONTROL_QOS)
        self.probe.create_subscription(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                       self.diagnostics.append, qos.MONITOR_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.controller)
        self.executor.add_node(self.probe)
        if params.get('autostart', True):
            # Discovery: both ends matched before the first message.
            self.spin_until(lambda: self.odom_pub.get_subscription_count() > 0
                            and self.controller.torque_pub.get_subscription_count() > 0)

    def spin_until(self, done, timeout=10.0):
        deadline = time.monotonic() + timeout
        while not done():
            assert time.monotonic() < deadline, 'bounded wait expired'
            self.executor.spin_once(timeout_sec=0.02)

    def spin_for_count(self, items, count, timeout=10.0):
        self.spin_until(lambda: len(items) >= count, timeout)

    def close(self):
        # Listener off before the participant goes: no Fast DDS hang (dds_teardown).
        dds_teardown.close_context(self.context, [self.controller, self.probe], self.executor)


@pytest.fixture
def loop():
    created = []

    def make(**params):
        created.append(Loop(**params))
        return created[-1]
    yield make
    for item in created:
        item.close()


CIRCLE = make_reference(Config().reference)
STATE0 = (0.3, -0.7, 0.3, 0.4, 0.0, 0.5)  # a pose off the circle, for nonzero torques


def circle_trajectory(start_ns=1):
    return TrajectoryReference.from_reference(CIRCLE, start_ns, 10_000_000, 201)


def send_reference(loop, trajectory):
    loop.ref_pub.publish(conversions.reference_to_trajectory(trajectory))


def send_odometry(loop, stamp_ns, state=STATE0, **kwargs):
    loop.odom_pub.publish(conversions.sample_to_odometry(stamp_ns, state, **kwargs))


def test_no_reference_gives_zero_torques(loop):
    lp = loop()
    send_odometry(lp, 1_000_000)
    lp.spin_for_count(lp.torques, 1)
    assert list(lp.torques[0].effort) == [0.0, 0.0, 0.0]
    assert lp.controller.last_command.reason == 'no_reference'


def test_engaged_torques_equal_the_pure_controller(loop):
    lp = loop()
    trajectory = circle_trajectory()
    send_reference(lp, trajectory)
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    send_odometry(lp, 5_000_000)
    lp.spin_for_count(lp.torques, 1)
    # Independent path: the core fed the same (round-tripped) inputs, no node.
    core = TrackingController(Config(), odom_timeout_s=0.01)
    core.on_reference(decoding.trajectory_to_reference(
        conversions.reference_to_trajectory(trajectory)))
    core.on_odometry(decoding.odometry_to_sample(
        conversions.sample_to_odometry(5_000_000, STATE0)))
    expected = core.command(5_000_000)
    assert expected.engaged and any(t != 0.0 for t in expected.torques)
    msg = lp.torques[0]
    assert tuple(msg.effort) == expected.torques
    assert decoding.stamp_to_ns(msg.header.stamp) == 5_000_000  # the sample's stamp
    assert list(msg.name) == list(contract.DEFAULT_WHEEL_NAMES)


@pytest.mark.parametrize('case', ['nan', 'inf', 'zero_quaternion', 'wrong_frame',
                                  'implausible'])
def test_bad_odometry_rejected_counted_never_a_torque(loop, case):
    lp = loop()
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    msg = conversions.sample_to_odometry(5_000_000, STATE0)
    if case == 'nan':
        msg.pose.pose.position.x = math.nan
    elif case == 'inf':
        msg.twist.twist.angular.z = math.inf
    elif case == 'zero_quaternion':
        q = msg.pose.pose.orientation
        q.x = q.y = q.z = q.w = 0.0
    elif case == 'implausible':  # finite, 1e20 m: the relay drove it at full torque
        msg.pose.pose.position.x = 1e20
    else:
        msg.header.frame_id = 'map'
    lp.odom_pub.publish(msg)
    cause = {'nan': 'not_finite', 'inf': 'not_finite'}.get(case, case)
    lp.spin_until(lambda: lp.controller.tracker.rejected_odometry[cause] == 1)
    # A good sample afterwards is answered: the only torque message is its answer.
    send_odometry(lp, 6_000_000)
    lp.spin_for_count(lp.torques, 1)
    lp.executor.spin_once(timeout_sec=0.05)
    assert len(lp.torques) == 1
    assert decoding.stamp_to_ns(lp.torques[0].header.stamp) == 6_000_000
    lp.controller.publish_diagnostics()
    lp.spin_for_count(lp.diagnostics, 1)
    values = next(iter(decoding.diagnostic_values(lp.diagnostics[-1]).values()))
    assert values[f'rejected_odometry.{cause}'] == '1'


def test_older_stamp_rejected_equal_stamp_answered_again(loop):
    lp = loop()
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    send_odometry(lp, 5_000_000)
    lp.spin_for_count(lp.torques, 1)
    send_odometry(lp, 4_000_000)
    lp.spin_until(lambda: lp.controller.tracker.rejected_odometry['older_stamp'] == 1)
    send_odometry(lp, 5_000_000)  # the lockstep plant's retry
    lp.spin_for_count(lp.torques, 2)
    assert lp.torques[1].effort == lp.torques[0].effort
    assert lp.torques[1].header.stamp == lp.torques[0].header.stamp


def test_bad_reference_rejected_whole_previous_kept(loop):
    lp = loop()
    good = circle_trajectory()
    send_reference(lp, good)
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    held = lp.controller.tracker.reference
    bad = conversions.reference_to_trajectory(circle_trajectory())
    bad.points[3].time_from_start = bad.points[2].time_from_start  # non-increasing
    lp.ref_pub.publish(bad)
    lp.spin_until(lambda: lp.controller.tracker.rejected_reference['non_increasing_time'] == 1)
    assert lp.controller.tracker.reference is held


def test_stale_odometry_gives_zero_torques_in_timer_mode(loop):
    # Sim time driven by the probe's /clock: odometry at t = 1 s, then time moves on.
    lp = loop(trigger='timer', use_sim_time=True, control_rate=100.0, odom_timeout=0.05)
    send_reference(lp, circle_trajectory(start_ns=1_000_000_000))
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)

    def set_clock(ns):
        lp.clock_pub.publish(ClockMsg(clock=conversions.ns_to_stamp(ns)))
        lp.spin_until(lambda: lp.controller.now_ns() == ns)

    set_clock(1_000_000_000)
    receive(lp, 1_000_000_000)  # timer trigger: judged at the next tick
    set_clock(1_020_000_000)  # 20 ms old: fresh
    lp.spin_until(lambda: lp.controller.last_command is not None
                  and lp.controller.last_command.engaged)
    set_clock(1_200_000_000)  # 200 ms old: beyond odom_timeout
    lp.spin_until(lambda: lp.controller.last_command.reason == 'odometry_timeout')
    lp.spin_until(lambda: list(lp.torques[-1].effort) == [0.0, 0.0, 0.0])
    lp.controller.publish_diagnostics()
    lp.spin_for_count(lp.diagnostics, 1)
    values = next(iter(decoding.diagnostic_values(lp.diagnostics[-1]).values()))
    assert values['safe_stop'] == 'True' and values['state'] == 'odometry_timeout'


def test_tick_cost_diagnostics_count_ticks_ages_and_missed_periods(loop):
    # Sim time at 100 Hz (10 ms periods), driven by /clock: ticks at 1.00, 1.01, 1.02 s,
    # then the clock jumps to 1.07 s: one tick after a 50 ms gap, 4 periods without one.
    lp = loop(trigger='timer', use_sim_time=True, control_rate=100.0, odom_timeout=1.0,
              diagnostics_period=3600.0)
    send_reference(lp, circle_trajectory(start_ns=1_000_000_000))
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    stats = lp.controller.tick_statistics

    def tick_at(ns, ticks):
        lp.clock_pub.publish(ClockMsg(clock=conversions.ns_to_stamp(ns)))
        lp.spin_until(lambda: stats.ticks == ticks)

    tick_at(1_000_000_000, 1)  # no odometry yet: a zero stamped now, age 0
    receive(lp, 1_000_000_000)
    tick_at(1_010_000_000, 2)
    tick_at(1_020_000_000, 3)
    tick_at(1_070_000_000, 4)
    lp.controller.publish_diagnostics()
    lp.spin_for_count(lp.diagnostics, 1)
    values = next(iter(decoding.diagnostic_values(lp.diagnostics[-1]).values()))
    assert values['ticks'] == '4' and values['tick_duration_ms.samples'] == '4'
    assert values['missed_periods.timer_late'] == '4'
    assert values['missed_periods.no_command'] == '0'
    assert values['late_commands'] == '0'
    # Ages at the four commands: 0, 10, 20, 70 ms (nearest rank: p50 is the 2nd).
    assert values['command_odometry_age_ms.samples'] == '4'
    assert values['command_odometry_age_ms.p50'] == '10.000'
    assert values['command_odometry_age_ms.max'] == '70.000'
    assert float(values['tick_duration_ms.max']) > 0.0
    # A new window: nothing since.
    lp.controller.publish_diagnostics()
    lp.spin_for_count(lp.diagnostics, 2)
    values = next(iter(decoding.diagnostic_values(lp.diagnostics[-1]).values()))
    assert values['tick_duration_ms.samples'] == '0'
    assert values['tick_duration_ms.p50'] == 'none'


def test_timer_trigger_publishes_the_periodic_report_right_after_a_tick(loop):
    # Active in timer trigger, the diagnostics timer only marks a report due; the next
    # control tick publishes it after its command (in the period's slack). Sim time that
    # nobody advances: no tick, so no report, however often the diagnostics timer fires.
    lp = loop(trigger='timer', use_sim_time=True, control_rate=100.0,
              diagnostics_period=0.02)
    lp.spin_until(lambda: lp.controller.status.due)
    for _ in range(10):
        lp.executor.spin_once(timeout_sec=0.01)
    assert lp.diagnostics == [] and lp.torques == []
    lp.clock_pub.publish(ClockMsg(clock=conversions.ns_to_stamp(10_000_000)))
    lp.spin_for_count(lp.diagnostics, 1)
    values = next(iter(decoding.diagnostic_values(lp.diagnostics[0]).values()))
    assert values['ticks'] == '1'  # published by that tick, after its command
    lp.spin_for_count(lp.torques, 1)


def test_parameter_set_is_validated(loop):
    lp = loop()
    node = lp.controller
    result = node.set_parameters([Parameter('gains.v', value=-1.0)])[0]
    assert not result.successful and 'gains.v' in result.reason
    result = node.set_parameters([Parameter('wheels.count', value=4)])[0]
    assert not result.successful  # read only
    result = node.set_parameters([Parameter('gains.v', value=1.2)])[0]
    assert result.successful
    assert node.tracker.config.gains.v == 1.2
    descriptor = node.describe_parameter('gains.mu_translation')
    assert '[s]' in descriptor.description
    assert descriptor.floating_point_range[0].from_value == 0.0


def test_overrides_stack_on_config_file(loop, tmp_path):
    path = tmp_path / 'c.yaml'
    path.write_text('gains:\n  v: 1.3\n  mu_translation: 3.0\n')
    lp = loop(config_file=str(path), **{'gains.v': 1.4})
    config = lp.controller.tracker.config
    assert config.gains.v == 1.4 and config.gains.mu_translation == 3.0


def _controller_command(*ros_args):
    # The controller's main, then its "participant at exit" line (test_node_main).
    return exit_report_command('omni_relay_controller.controller_node', *ros_args)


def _run_cli(*ros_args, timeout=60):
    return subprocess.run(_controller_command(*ros_args),
                          capture_output=True, text=True, timeout=timeout,
                          cwd=os.path.dirname(os.path.dirname(__file__)))


@pytest.mark.parametrize('args, named', [
    (('-p', 'gains.vv:=1.0'), 'gains.vv'),
    (('-p', 'gains.v:=abc'), 'gains.v'),
    (('-p', 'strict_theorem:=true', '-p', 'gains.v:=1.0'), 'Theorem 1'),
    # Issue 15: a 0 ns watchdog period; a gain whose Theorem 1 quantities overflow.
    (('-p', 'trigger:=odometry', '-p', 'odom_timeout:=1.0e-12'), 'odom_timeout'),
    (('-p', 'gains.v:=1.0e+300'), 'magnitudes'),
])
def test_cli_refuses_to_start_with_one_line(args, named):
    done = _run_cli(*args)
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and named in lines[0] and 'Traceback' not in done.stderr
    # The refused node was built (rcl node, participant): closed all the same.
    assert NOTHING_LEFT_AT_EXIT in done.stdout


def test_cli_unknown_key_in_config_file(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('gains:\n  bogus: 2\n')
    done = _run_cli('-p', f'config_file:={path}')
    assert done.returncode == 2 and 'bogus' in done.stderr and 'Traceback' not in done.stderr


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_signal_publishes_zero_torques_once_and_exits_0(signum):
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    probe = rclpy.create_node('probe', context=context)
    received = []
    subscription = probe.create_subscription(JointState, contract.WHEEL_TORQUES_TOPIC,
                                             received.append, qos.CONTROL_QOS)
    diagnostics = []
    probe.create_subscription(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, diagnostics.append,
                              qos.MONITOR_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    # trigger odometry and no odometry: the controller publishes nothing until stopped.
    process = subprocess.Popen(_controller_command('-p', 'trigger:=odometry'),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               cwd=os.path.dirname(os.path.dirname(__file__)))
    try:
        deadline = time.monotonic() + 30
        # Matched at our reader (the subscription's own count), not just on the graph.
        while subscription.get_publisher_count() == 0:
            assert time.monotonic() < deadline and process.poll() is None
            executor.spin_once(timeout_sec=0.05)
        # Its first /diagnostics (after 1 s) shows discovery is done in its direction too.
        while not diagnostics:
            assert time.monotonic() < deadline and process.poll() is None
            executor.spin_once(timeout_sec=0.05)
        assert received == []
        process.send_signal(signum)
        returncode = process.wait(timeout=20)
        deadline = time.monotonic() + 5
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        out, err = process.communicate(timeout=20)
        assert returncode == 0, err
        assert len(received) == 1
        assert list(received[0].effort) == [0.0, 0.0, 0.0]
        # Its DDS entities went on the way out (lifecycle state machine and all), none
        # left for the exit-time destructor that crashed a receive thread (issue 14).
        assert NOTHING_LEFT_AT_EXIT in out, out + err
    finally:
        if process.poll() is None:
            process.kill()
        executor.shutdown(timeout_sec=1.0)
        probe.destroy_node()
        rclpy.shutdown(context=context)


def test_wheel_commands_for_ros2_control_when_enabled(loop):
    from std_msgs.msg import Float64MultiArray
    lp = loop(publish_wheel_commands=True)
    got = []
    lp.probe.create_subscription(Float64MultiArray, contract.WHEEL_COMMANDS_TOPIC, got.append,
                                 qos.CONTROL_QOS)
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None
                  and lp.controller.commands_pub.get_subscription_count() > 0)
    send_odometry(lp, 5_000_000)
    lp.spin_until(lambda: got and lp.torques)
    assert list(got[0].data) == list(lp.torques[0].effort)  # wheel_names order
    assert any(v != 0.0 for v in got[0].data)


# --- lifecycle, through the standard services -------------------------------------

class Lifecycle:
    """Clients of the controller's ~/change_state and ~/get_state, spun by the loop."""

    def __init__(self, lp, node='controller'):
        from lifecycle_msgs.srv import ChangeState, GetState
        self.lp = lp
        self.change = lp.probe.create_client(ChangeState, f'/{node}/change_state')
        self.get = lp.probe.create_client(GetState, f'/{node}/get_state')
        lp.spin_until(lambda: self.change.service_is_ready() and self.get.service_is_ready())

    def _call(self, client, request):
        future = client.call_async(request)
        self.lp.spin_until(future.done)
        return future.result()

    def state(self) -> str:
        from lifecycle_msgs.srv import GetState
        return self._call(self.get, GetState.Request()).current_state.label

    def set(self, label: str) -> bool:
        from lifecycle_msgs.srv import ChangeState
        request = ChangeState.Request()
        request.transition.label = label
        return self._call(self.change, request).success


@pytest.fixture
def lifecycle_loop():
    lp = Loop(autostart=False)
    yield lp
    lp.close()


def _settle(lp, rounds=20):
    # Spin a bounded number of rounds so that a message that should not come would.
    for _ in range(rounds):
        lp.executor.spin_once(timeout_sec=0.01)


def test_autostart_false_waits_unconfigured_with_no_torque_publisher(lifecycle_loop):
    lp = lifecycle_loop
    life = Lifecycle(lp)
    assert life.state() == 'unconfigured'
    assert lp.controller.torque_pub is None and lp.torque_sub.get_publisher_count() == 0


def test_lifecycle_configure_activate_deactivate_cleanup_shutdown(lifecycle_loop):
    lp = lifecycle_loop
    life = Lifecycle(lp)
    assert life.set('configure') and life.state() == 'inactive'
    lp.spin_until(lambda: lp.odom_pub.get_subscription_count() > 0
                  and lp.torque_sub.get_publisher_count() > 0)
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    send_odometry(lp, 5_000_000)  # inactive: held, never answered
    lp.spin_until(lambda: lp.controller.tracker.odometry is not None)
    _settle(lp)
    assert lp.torques == []
    assert life.set('activate') and life.state() == 'active'
    send_odometry(lp, 6_000_000)
    lp.spin_for_count(lp.torques, 1)
    assert any(e != 0.0 for e in lp.torques[0].effort)
    assert life.set('deactivate') and life.state() == 'inactive'
    lp.spin_for_count(lp.torques, 2)
    assert list(lp.torques[1].effort) == [0.0, 0.0, 0.0]  # the one zero of deactivate
    send_odometry(lp, 7_000_000)
    _settle(lp)
    assert len(lp.torques) == 2  # nothing after the zero
    assert life.set('activate')  # re-activation drives again
    send_odometry(lp, 8_000_000)
    lp.spin_for_count(lp.torques, 3)
    assert any(e != 0.0 for e in lp.torques[2].effort)
    assert life.set('deactivate') and life.set('cleanup') and life.state() == 'unconfigured'
    lp.spin_for_count(lp.torques, 4)
    assert list(lp.torques[3].effort) == [0.0, 0.0, 0.0]
    assert lp.controller.tracker is None and lp.controller.torque_pub is None
    assert life.set('shutdown') and life.state() == 'finalized'
    _settle(lp)
    assert len(lp.torques) == 4


def test_shutdown_from_active_publishes_one_zero(lifecycle_loop):
    lp = lifecycle_loop
    life = Lifecycle(lp)
    assert life.set('configure') and life.set('activate')
    lp.spin_until(lambda: lp.torque_sub.get_publisher_count() > 0
                  and lp.odom_pub.get_subscription_count() > 0)
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    send_odometry(lp, 5_000_000)
    lp.spin_for_count(lp.torques, 1)
    assert life.set('shutdown') and life.state() == 'finalized'
    lp.spin_for_count(lp.torques, 2)
    _settle(lp)
    assert len(lp.torques) == 2 and list(lp.torques[1].effort) == [0.0, 0.0, 0.0]


def test_strict_theorem_refuses_configure_and_stays_unconfigured():
    lp = Loop(autostart=False, strict_theorem=True, **{'gains.v': 1.0})
    try:
        life = Lifecycle(lp)
        assert not life.set('configure') and life.state() == 'unconfigured'
        assert lp.controller.torque_pub is None
    finally:
        lp.close()


def test_a_failing_transition_goes_through_error_to_unconfigured(lifecycle_loop, monkeypatch):
    lp = lifecycle_loop
    life = Lifecycle(lp)

    def broken(*_args):
        raise RuntimeError('driver not found')
    monkeypatch.setattr(lp.controller, '_make_tracker', broken)
    assert not life.set('configure')
    assert life.state() == 'unconfigured'
    assert lp.controller.torque_pub is None and lp.controller.control_timer is None


# --- attacks: what a broken or hostile input source does ---------------------------

def receive(lp, stamp_ns, **kwargs):
    """Send one odometry sample and wait until the (timer-trigger) controller took it."""
    taken = lp.controller.odometry_received
    send_odometry(lp, stamp_ns, **kwargs)
    lp.spin_until(lambda: lp.controller.odometry_received > taken)


def held_stamp(lp):
    """Stamp of the odometry sample the controller holds (None before one arrives)."""
    held = lp.controller.tracker.odometry
    return None if held is None else held.stamp_ns


def _clock_loop(loop, **params):
    lp = loop(trigger='timer', use_sim_time=True, control_rate=100.0, odom_timeout=0.05,
              **params)

    def set_clock(ns):
        lp.clock_pub.publish(ClockMsg(clock=conversions.ns_to_stamp(ns)))
        lp.spin_until(lambda: lp.controller.now_ns() == ns)
    lp.set_clock = set_clock
    return lp


def test_future_stamped_odometry_cannot_disable_the_timeout(loop):
    lp = _clock_loop(loop)
    t0 = 1_000_000_000
    send_reference(lp, circle_trajectory(start_ns=t0))
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    lp.set_clock(t0)
    receive(lp, t0 + 1000 * 10 ** 9)  # one sample stamped now + 1000 s
    lp.set_clock(t0 + 10_000_000)  # the tick judges it
    lp.spin_until(lambda: lp.controller.tracker.rejected_odometry['future_stamp'] == 1)
    for k in range(2, 5):  # valid samples afterwards are tracked
        receive(lp, t0 + k * 10_000_000)
        lp.set_clock(t0 + k * 10_000_000)
        lp.spin_until(lambda: held_stamp(lp) == t0 + k * 10_000_000
                      and lp.controller.last_command.engaged)
    # Silence: 60 ms later (> odom_timeout 50 ms) the torques are zero.
    lp.set_clock(t0 + 110_000_000)
    lp.spin_until(lambda: lp.controller.last_command.reason == 'odometry_timeout')
    lp.spin_until(lambda: list(lp.torques[-1].effort) == [0.0, 0.0, 0.0])
    # Valid samples again: tracking resumes.
    receive(lp, t0 + 115_000_000)
    lp.set_clock(t0 + 120_000_000)
    lp.spin_until(lambda: held_stamp(lp) == t0 + 115_000_000
                  and lp.controller.last_command.engaged)


def _crashing_trajectory(yaw_rate=1e308, segment_ns=10_000_000):
    core = TrajectoryReference(1, [0, segment_ns], [(0.0, 0.0, 0.0), (0.0, 0.0, 1.0)],
                               [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0)])
    msg = conversions.reference_to_trajectory(core)
    for point in msg.points:
        point.velocities[0].angular.z = yaw_rate
    return msg


@pytest.mark.parametrize('yaw_rate, segment_ns', [(1e308, 10_000_000),
                                                  (1e300, 2_000_000_000 * 10 ** 9)])
def test_a_crashing_reference_is_rejected_and_the_node_keeps_serving(
        loop, yaw_rate, segment_ns):
    lp = loop()
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    held = lp.controller.tracker.reference
    lp.ref_pub.publish(_crashing_trajectory(yaw_rate, segment_ns))
    lp.spin_until(lambda: lp.controller.tracker.rejected_reference['implausible'] == 1)
    assert lp.controller.tracker.reference is held
    send_odometry(lp, 5_000_000)
    lp.spin_for_count(lp.torques, 1)
    assert all(math.isfinite(e) for e in lp.torques[0].effort)
    assert any(e != 0.0 for e in lp.torques[0].effort)


def test_an_internal_error_publishes_zero_counts_and_keeps_serving(loop, monkeypatch):
    lp = loop()
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    send_odometry(lp, 5_000_000)
    lp.spin_for_count(lp.torques, 1)
    original = lp.controller.tracker.on_sample

    def broken(*_args, **_kwargs):
        raise ZeroDivisionError('unexpected')
    monkeypatch.setattr(lp.controller.tracker, 'on_sample', broken)
    send_odometry(lp, 6_000_000)
    lp.spin_for_count(lp.torques, 2)
    assert list(lp.torques[1].effort) == [0.0, 0.0, 0.0]
    assert lp.controller.internal_errors == 1
    assert lp.controller.tracker.zero_reasons['internal_error'] == 1
    monkeypatch.setattr(lp.controller.tracker, 'on_sample', original)
    send_odometry(lp, 7_000_000)
    lp.spin_for_count(lp.torques, 3)
    assert any(e != 0.0 for e in lp.torques[2].effort)


def _big_reference(points):
    """Return the CDR of ``reference_to_trajectory`` of ``points`` circle samples (raw).

    Laid out by ``cdr_reference.TrajectoryEncoder``: rclpy's serialization of the message
    but for the padding rmw leaves undefined (test_cdr_reference.py; checked here on the
    2,001 points). Building the 100,000-point message of Python objects made this test
    cost ~6-7 s of CPU, the bytes ~2.7 s (measured).
    """
    reference = TrajectoryReference.from_reference(CIRCLE, 1, 10_000_000, points)
    encoder = cdr_reference.TrajectoryEncoder(points, reference.frame_id, decoding.BASE_JOINT,
                                              bool(reference.accelerations))
    data = encoder.encode(reference)
    if points <= 10_000:
        assert_same_bytes(data, encoder,
                          serialize_message(conversions.reference_to_trajectory(reference)))
    return data


def test_references_beyond_max_points_are_refused_and_every_tick_still_answered(loop):
    # /clock time: each control period is one clock step, and each must be answered
    # while a 100,000-point and a 2,001-point reference arrive; the wall-clock cost of
    # the same attack is measured in bench/bench_attacks.py.
    lp = _clock_loop(loop, max_reference_points=2000)
    t0 = 1_000_000_000
    send_reference(lp, circle_trajectory(start_ns=t0))
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    held = lp.controller.tracker.reference
    lp.set_clock(t0)
    lp.ref_pub.publish(_big_reference(100_000))
    answered = []
    lp.controller.command_listeners.append(answered.append)
    for k in range(1, 31):
        t = t0 + k * 10_000_000
        receive(lp, t)
        lp.set_clock(t)
        lp.spin_until(lambda: any(c.stamp_ns == t for c in answered))
        if k == 10:  # the worker is done with the first: one point over the limit
            lp.spin_until(lambda: lp.controller.tracker.rejected_reference[
                'too_many_points'] == 1)
            lp.ref_pub.publish(_big_reference(2001))
    lp.spin_until(lambda: lp.controller.tracker.rejected_reference['too_many_points'] == 2)
    assert lp.controller.tracker.rejected_reference == {'too_many_points': 2}
    assert lp.controller.tracker.reference is held
    ticks = [c for c in answered if c.stamp_ns > t0]
    assert [c.stamp_ns for c in ticks] == [t0 + k * 10_000_000 for k in range(1, 31)]
    assert all(c.engaged for c in ticks)


def test_an_odometry_flood_leaves_every_tick_answered(loop):
    # 10 kHz of odometry in simulated time (100 samples per 10 ms control period).
    lp = _clock_loop(loop)
    t0 = 1_000_000_000
    send_reference(lp, circle_trajectory(start_ns=t0))
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    lp.set_clock(t0)
    answered = []
    lp.controller.command_listeners.append(answered.append)
    for k in range(1, 11):
        t = t0 + k * 10_000_000
        for j in range(100):
            send_odometry(lp, t - 10_000_000 + (j + 1) * 100_000)
        # KEEP_LAST queues may drop older samples of the flood; the newest always arrives.
        lp.spin_until(lambda: lp.controller.pending_odometry_stamp_ns == t)
        lp.set_clock(t)
        # This period's tick answers the newest sample, flood or not.
        lp.spin_until(lambda: any(c.stamp_ns == t for c in answered))
    ticks = [c for c in answered if c.stamp_ns > t0]
    assert [c.stamp_ns for c in ticks] == [t0 + k * 10_000_000 for k in range(1, 11)]
    assert all(c.engaged for c in ticks)
    assert lp.controller.tracker.rejected_odometry == {}
    # Each tick judged the newest sample only; the others taken were replaced.
    assert lp.controller.superseded_odometry == lp.controller.odometry_received - 10


def test_counters_survive_a_parameter_change(loop):
    lp = loop()
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    send_odometry(lp, 5_000_000)
    lp.spin_for_count(lp.torques, 1)
    send_odometry(lp, 4_000_000)
    lp.spin_until(lambda: lp.controller.tracker.rejected_odometry['older_stamp'] == 1)
    assert lp.controller.set_parameters([Parameter('gains.v', value=1.2)])[0].successful
    tracker = lp.controller.tracker
    assert tracker.config.gains.v == 1.2
    assert tracker.rejected_odometry == {'older_stamp': 1} and tracker.commands == 1
    lp.controller.publish_diagnostics()
    lp.spin_for_count(lp.diagnostics, 1)
    values = next(iter(decoding.diagnostic_values(lp.diagnostics[-1]).values()))
    assert values['rejected_odometry.older_stamp'] == '1' and values['commands'] == '1'


def test_an_exhausted_horizon_warns_once_and_shows_in_diagnostics(loop):
    lp = _clock_loop(loop)
    t0 = 1_000_000_000
    short = TrajectoryReference.from_reference(CIRCLE, t0, 10_000_000, 3)  # ends at +20 ms
    send_reference(lp, short)
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    lp.set_clock(t0 + 20_000_000)
    receive(lp, t0 + 30_000_000)
    lp.set_clock(t0 + 30_000_000)
    lp.spin_until(lambda: lp.controller.last_command is not None)
    lp.controller.publish_diagnostics()
    lp.spin_for_count(lp.diagnostics, 1)
    status = lp.diagnostics[-1].status[0]
    values = decoding.diagnostic_values(lp.diagnostics[-1])[status.name]
    assert values['reference_horizon_exhausted'] == 'True'
    assert 'horizon exhausted' in status.message and status.level == conversions.WARN


def test_strict_theorem_refuses_a_run_time_change_that_breaks_it(loop):
    lp = loop(strict_theorem=True)
    node = lp.controller
    result = node.set_parameters([Parameter('gains.v', value=1.0)])[0]  # v > 1 fails
    assert not result.successful and 'Theorem 1' in result.reason
    assert node.tracker.config.gains.v == Config().gains.v and node.theorem_satisfied
    assert node.set_parameters([Parameter('gains.v', value=1.05)])[0].successful  # holds


def test_a_run_time_change_that_breaks_theorem_1_is_a_warning_without_strict(loop):
    lp = loop()
    assert lp.controller.set_parameters([Parameter('gains.v', value=1.0)])[0].successful
    assert lp.controller.theorem_satisfied is False
    lp.controller.publish_diagnostics()
    lp.spin_for_count(lp.diagnostics, 1)
    assert lp.diagnostics[-1].status[0].level == conversions.WARN


def test_strict_theorem_uses_the_selected_laws_condition():
    # k2 below Moreno-Osorio's bound (384 N/s on z1, z2): super-twisting's own check fails,
    # though (8)-(10) hold for these relay gains.
    lp = Loop(autostart=False, strict_theorem=True,
              **{'law.name': 'super_twisting', 'law.super_twisting_k2': [100.0, 25.0]})
    try:
        life = Lifecycle(lp)
        assert not life.set('configure') and life.state() == 'unconfigured'
        assert any('z1' in f for f in lp.controller.theorem_failures)
    finally:
        lp.close()


def test_controller_state_every_nth_command(loop):
    from std_msgs.msg import Float64MultiArray
    lp = loop(controller_state_every=2)
    states = []
    lp.probe.create_subscription(Float64MultiArray, contract.CONTROLLER_STATE_TOPIC,
                                 states.append, qos.MONITOR_QOS)
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None
                  and lp.controller.state_pub.get_subscription_count() > 0)
    for k in range(1, 6):
        send_odometry(lp, k * 1_000_000)
        lp.spin_for_count(lp.torques, k)
    lp.spin_for_count(states, 2)
    for _ in range(20):
        lp.executor.spin_once(timeout_sec=0.01)
    # Five commands, every second one with its state: the 2nd and the 4th.
    stamps = [decoding.controller_state_to_dict(m)['stamp_nanosec'] for m in states]
    assert len(lp.torques) == 5 and stamps == [2_000_000.0, 4_000_000.0]


def test_controller_state_is_thinned_to_100_hz_in_timer_trigger_by_default(loop):
    # 1 kHz on /clock-driven sim time: 20 ticks, a state with the 10th and the 20th.
    from std_msgs.msg import Float64MultiArray
    lp = loop(trigger='timer', use_sim_time=True, control_rate=1000.0,
              diagnostics_period=3600.0)
    states = []
    lp.probe.create_subscription(Float64MultiArray, contract.CONTROLLER_STATE_TOPIC,
                                 states.append, qos.MONITOR_QOS)
    lp.spin_until(lambda: lp.controller.state_pub.get_subscription_count() > 0)
    stats = lp.controller.tick_statistics
    for k in range(1, 21):
        lp.clock_pub.publish(ClockMsg(clock=conversions.ns_to_stamp(k * 1_000_000)))
        lp.spin_until(lambda: stats.ticks == k)
    lp.spin_for_count(lp.torques, 20)
    lp.spin_for_count(states, 2)
    for _ in range(20):
        lp.executor.spin_once(timeout_sec=0.01)
    stamps = [decoding.controller_state_to_dict(m)['stamp_nanosec'] for m in states]
    assert len(lp.torques) == 20 and stamps == [10_000_000.0, 20_000_000.0]


# --- issue 15: what killed the node or left a torque standing ---------------------

def _change_state_by_id(life, transition_id):
    from lifecycle_msgs.srv import ChangeState
    request = ChangeState.Request()
    request.transition.id = transition_id
    return life._call(life.change, request)


def test_invalid_transition_ids_are_refused_and_the_node_keeps_serving(loop):
    from lifecycle_msgs.msg import Transition
    lp = loop()  # autostart: active
    life = Lifecycle(lp)
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    send_odometry(lp, 5_000_000)
    lp.spin_for_count(lp.torques, 1)
    assert any(e != 0.0 for e in lp.torques[0].effort)
    # The attack: configure (1) and activate (3) while active, and an id nobody has.
    for transition_id in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE,
                          Transition.TRANSITION_CLEANUP, 200):
        assert _change_state_by_id(life, transition_id).success is False
        assert life.state() == 'active'
    assert lp.controller.refused_transitions == 4
    # Still serving: the next sample is answered with torques, the services answer.
    send_odometry(lp, 6_000_000)
    lp.spin_for_count(lp.torques, 2)
    assert any(e != 0.0 for e in lp.torques[1].effort)
    assert life.set('deactivate') and life.state() == 'inactive'


def test_invalid_transition_id_from_unconfigured_is_refused(lifecycle_loop):
    from lifecycle_msgs.msg import Transition
    lp = lifecycle_loop
    life = Lifecycle(lp)
    assert _change_state_by_id(life, Transition.TRANSITION_ACTIVATE).success is False
    assert _change_state_by_id(life, Transition.TRANSITION_DEACTIVATE).success is False
    assert life.state() == 'unconfigured' and lp.controller.torque_pub is None
    # A valid id still works afterwards.
    assert _change_state_by_id(life, Transition.TRANSITION_CONFIGURE).success
    assert life.state() == 'inactive'


def test_extreme_parameters_at_run_time_are_refused_or_harmless(loop):
    # Every numeric parameter, set alone to each extreme finite value through the
    # parameter callback, then put back: refused with a reason, or accepted and the node
    # still answers odometry (a torque or a counted rejection); nothing escapes.
    from param_extremes import EXTREMES, numeric_fields, value_for
    from omni_relay_controller.controller_node import CONTROLLER_SECTIONS, ControllerSettings
    lp = loop()
    node = lp.controller
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: node.tracker.reference is not None)
    stamp = 1_000_000
    refused = accepted = 0
    for name, _section, _field in numeric_fields(CONTROLLER_SECTIONS, ControllerSettings):
        default = node.get_parameter(name).value
        for extreme in EXTREMES:
            value = value_for(default, extreme)
            result = node.set_parameters([Parameter(name, value=value)])[0]
            if not result.successful:
                assert result.reason, (name, value)
                refused += 1
                continue
            accepted += 1
            answered = node.tracker.commands + sum(node.tracker.rejected_odometry.values())
            stamp += 100_000
            send_odometry(lp, stamp)
            lp.spin_until(lambda: node.tracker.commands + sum(
                node.tracker.rejected_odometry.values()) > answered)
            assert all(math.isfinite(e) for m in lp.torques for e in m.effort)
            assert node.set_parameters([Parameter(name, value=default)])[0].successful
    assert refused and accepted
    # gains.v = 1e300 and mu1 = 1e-300: the attack, refused with the reason.
    for name, value in (('gains.v', 1e300), ('gains.mu_translation', 1e-300)):
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and name in result.reason
        assert 'magnitudes' in result.reason
    send_odometry(lp, stamp + 100_000)
    count = len(lp.torques)
    lp.spin_for_count(lp.torques, count + 1)
    assert node.last_command.engaged


def test_use_sim_time_is_read_only_after_start(loop):
    lp = loop(use_sim_time=False)
    node = lp.controller
    result = node.set_parameters([Parameter('use_sim_time', value=True)])[0]
    assert not result.successful and 'use_sim_time' in result.reason
    assert 'read only after start' in result.reason
    assert node.get_parameter('use_sim_time').value is False
    assert not node.get_clock().ros_time_is_active  # still the system time


def test_references_around_cleanup_never_reach_a_freed_decoder(lifecycle_loop):
    lp = lifecycle_loop
    life = Lifecycle(lp)
    from rclpy.serialization import serialize_message
    raw = serialize_message(
        conversions.reference_to_trajectory(circle_trajectory()))
    for _ in range(3):
        assert life.set('configure')
        lp.spin_until(lambda: lp.ref_pub.get_subscription_count() > 0)
        for _ in range(5):
            send_reference(lp, circle_trajectory())
        life.set('cleanup')  # with references in flight
        # What rclpy may still deliver after the release: a message it had taken.
        lp.controller.cycle.on_reference(raw)
        for _ in range(5):
            send_reference(lp, circle_trajectory())
        _settle(lp)
    assert lp.controller.internal_errors == 0 and life.state() == 'unconfigured'
    assert life.set('shutdown')
    lp.controller.cycle.on_reference(raw)
    assert lp.controller.internal_errors == 0


@pytest.mark.parametrize('names', [['left_arm_joint'], [], ['base', 'arm']])
def test_a_reference_for_another_joint_is_rejected_and_counted(loop, names):
    lp = loop()
    send_reference(lp, circle_trajectory())
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    held = lp.controller.tracker.reference
    msg = conversions.reference_to_trajectory(circle_trajectory(start_ns=2))
    msg.joint_names = names
    lp.ref_pub.publish(msg)
    lp.spin_until(lambda: lp.controller.tracker.rejected_reference['wrong_joint'] == 1)
    assert lp.controller.tracker.reference is held


def test_odom_timeout_has_a_floor_and_the_watchdog_a_nonzero_period(loop):
    from omni_msgs_config.params import ConfigError
    from omni_relay_controller.controller_node import MIN_ODOM_TIMEOUT_S
    with pytest.raises(ConfigError, match='odom_timeout'):
        Loop(odom_timeout=1.0e-12)
    lp = loop(odom_timeout=MIN_ODOM_TIMEOUT_S)
    node = lp.controller
    # Odometry trigger: the watchdog wakes every odom_timeout / 2 = 0.5 ms.
    assert node.control_timer.timer_period_ns == 500_000
    result = node.set_parameters([Parameter('odom_timeout', value=1.0e-12)])[0]
    assert not result.successful and 'odom_timeout' in result.reason
    assert node.control_timer.timer_period_ns == 500_000


def test_an_integer_for_a_double_is_one_rule_at_start_and_at_run_time(loop):
    lp = loop(**{'gains.mu_rotation': 3})  # start-up: the integer is taken as 3.0
    node = lp.controller
    assert node.get_parameter('gains.mu_rotation').type_ == Parameter.Type.DOUBLE
    assert node.tracker.config.gains.mu_rotation == 3.0
    result = node.set_parameters([Parameter('gains.mu_rotation', value=2)])[0]
    assert result.successful, result.reason
    assert node.get_parameter('gains.mu_rotation').value == 2.0
    assert node.get_parameter('gains.mu_rotation').type_ == Parameter.Type.DOUBLE
    result = node.set_parameters([Parameter('gains.sigma', value=[30, 30, 5])])[0]
    assert result.successful, result.reason
    assert node.tracker.config.gains.sigma == (30.0, 30.0, 5.0)


def test_an_undeclared_parameter_is_refused_by_name_through_the_service(loop):
    from rcl_interfaces.srv import SetParameters
    lp = loop()
    client = lp.probe.create_client(SetParameters, '/controller/set_parameters')
    lp.spin_until(client.service_is_ready)
    request = SetParameters.Request(parameters=[
        Parameter('gains.vv', value=1.0).to_parameter_msg()])
    future = client.call_async(request)
    lp.spin_until(future.done)
    result = future.result().results[0]
    assert not result.successful and 'gains.vv' in result.reason


def test_transitions_are_logged_and_debug_shows_the_configure_choice():
    # autostart false says at start what it waits for; configure, cleanup and shutdown
    # each write one INFO line; --log-level debug adds the node's own configure line.
    from lifecycle_msgs.srv import ChangeState, GetState
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    client = probe.create_client(ChangeState, '/controller/change_state')
    get_state = probe.create_client(GetState, '/controller/get_state')
    process = subprocess.Popen([os.path.join(VENV_BIN, 'python'), '-m',
                                'omni_relay_controller.controller_node', '--ros-args',
                                '--log-level', 'debug', '-p', 'autostart:=false'],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               cwd=os.path.dirname(os.path.dirname(__file__)))
    try:
        deadline = time.monotonic() + 60
        while not (client.service_is_ready() and get_state.service_is_ready()):
            assert time.monotonic() < deadline and process.poll() is None
            executor.spin_once(timeout_sec=0.05)
        # A reply may be lost while the server has not yet matched our reader: ask for the
        # state (harmless to repeat) until one comes back, then the transitions.
        answered = None
        while answered is None or not answered.done():
            assert time.monotonic() < deadline and process.poll() is None
            answered = get_state.call_async(GetState.Request())
            for _ in range(40):
                if answered.done():
                    break
                executor.spin_once(timeout_sec=0.05)
        for label in ('configure', 'cleanup', 'shutdown'):
            request = ChangeState.Request()
            request.transition.label = label
            future = client.call_async(request)
            while not future.done():
                assert time.monotonic() < deadline and process.poll() is None
                executor.spin_once(timeout_sec=0.05)
            assert future.result().success, label
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
        executor.shutdown(timeout_sec=1.0)
        probe.destroy_node()
        rclpy.shutdown(context=context)
    assert process.returncode == 0, output
    lines = output.splitlines()

    def count(level, text):
        return sum(1 for line in lines if line.startswith(f'[{level}]') and text in line)
    assert count('INFO', 'waiting for ros2 lifecycle set /controller configure') == 1
    assert count('DEBUG', '[controller]: configure: law relay, trigger timer') == 1
    assert count('INFO', 'configured (inactive)') == 1
    assert count('INFO', 'cleaned up (unconfigured)') == 1
    assert count('INFO', 'shut down (finalized)') == 1


# --- the stale-odometry policy's parameters (issue 17, item 1) ----------------------------

def test_odometry_grace_defaults_and_the_watchdog_wakes_twice_per_grace(loop):
    from omni_relay_controller.odometry_freshness import DEFAULT_GRACE_PERIODS
    lp = loop()  # odometry trigger, control_rate 500 Hz
    node = lp.controller
    assert node.get_parameter('odom_grace_periods').value == DEFAULT_GRACE_PERIODS
    assert node.get_parameter('odom_timeout').value == 0.5
    grace_ns = DEFAULT_GRACE_PERIODS * 2_000_000        # periods of 2 ms
    assert node.tracker.odom_grace_ns == grace_ns and node.tracker.odom_timeout_ns == 5 * 10 ** 8
    assert node.control_timer.timer_period_ns == grace_ns // 2
    # A change at run time reaches the core and the watchdog.
    assert node.set_parameters([Parameter('odom_grace_periods', value=10)])[0].successful
    assert node.tracker.odom_grace_ns == 20_000_000
    assert node.control_timer.timer_period_ns == 10_000_000
    result = node.set_parameters([Parameter('odom_grace_periods', value=0)])[0]
    assert not result.successful and 'odom_grace_periods' in result.reason
    assert node.tracker.odom_grace_ns == 20_000_000


def test_late_odometry_stops_with_a_warning_and_gone_odometry_is_an_error(loop):
    # Timer trigger at 100 Hz on a /clock the probe drives; grace 5 periods = 50 ms,
    # odom_timeout 0.5 s. One sample at t0, then time moves on without odometry.
    from diagnostic_msgs.msg import DiagnosticStatus
    lp = loop(trigger='timer', use_sim_time=True, control_rate=100.0, odom_timeout=0.5,
              odom_grace_periods=5)

    def set_clock(ns):
        lp.clock_pub.publish(ClockMsg(clock=conversions.ns_to_stamp(ns)))
        lp.spin_until(lambda: lp.controller.now_ns() == ns)

    def diagnostics():
        count = len(lp.diagnostics)
        lp.controller.publish_diagnostics()
        lp.spin_for_count(lp.diagnostics, count + 1)
        status = lp.diagnostics[-1].status[0]
        return status.level, next(iter(decoding.diagnostic_values(lp.diagnostics[-1]).values()))

    t0 = 1_000_000_000
    send_reference(lp, circle_trajectory(start_ns=t0))
    lp.spin_until(lambda: lp.controller.tracker.reference is not None)
    set_clock(t0)
    receive(lp, t0)
    set_clock(t0 + 40_000_000)  # 40 ms old: within the grace, the sample held
    lp.spin_until(lambda: lp.controller.last_command is not None
                  and lp.controller.last_command.engaged)
    set_clock(t0 + 60_000_000)  # 60 ms old: past the grace, stopped
    lp.spin_until(lambda: lp.controller.last_command.reason == 'odometry_late')
    lp.spin_until(lambda: list(lp.torques[-1].effort) == [0.0, 0.0, 0.0])
    level, values = diagnostics()
    assert level == DiagnosticStatus.WARN and values['odometry_regime'] == 'late'
    assert values['state'] == 'odometry_late' and int(values['late_zeros']) >= 1
    set_clock(t0 + 600_000_000)  # 600 ms old: gone
    lp.spin_until(lambda: lp.controller.last_command.reason == 'odometry_timeout')
    level, values = diagnostics()
    assert level == DiagnosticStatus.ERROR and values['odometry_regime'] == 'gone'
    assert int(values['gone_zeros']) >= 1
    assert 'odometry gone' in lp.diagnostics[-1].status[0].message


def test_a_grace_not_shorter_than_odom_timeout_is_capped_at_it(loop):
    lp = loop(odom_timeout=0.01)  # 25 periods of 2 ms = 50 ms > 10 ms: no late regime
    node = lp.controller
    assert node.tracker.odom_grace_ns == 10_000_000 == node.tracker.odom_timeout_ns
    assert any(key.startswith('grace_capped.') for key in node._logged)
