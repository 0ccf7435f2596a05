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

"""Plant node: lockstep stepping, pause, command checks, watchdog, retry and reset.

Expected states come from ``omni_sim_plant.dynamics.integrate_zoh`` called directly
(the plant must only convert, saturate and forward), and the initial state from
``simulator.initial_state`` (what the offline simulate starts from). Each test has a
private Context; waits are bounded.
"""

import math
import time
import types

from nav_msgs.msg import Odometry
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from omni_msgs_config import contract, decoding
from omni_msgs_config.params import Config, ConfigError
from omni_msgs_config.references import make_reference
from omni_msgs_config.ros import conversions, dds_teardown, qos
from omni_msgs_config.wheels import WheelMapping
from omni_sim_plant.dynamics import integrate_zoh, PlantModel
from omni_sim_plant.offline_simulator import initial_state
from omni_sim_plant.plant_node import PlantNode

CONFIG = Config()
NAMES = contract.DEFAULT_WHEEL_NAMES


class Rig:
    def __init__(self, **params):
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.plant = PlantNode(context=self.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.probe = rclpy.create_node('probe', context=self.context)
        self.odom, self.clock = [], []
        self.probe.create_subscription(Odometry, contract.ODOM_TOPIC, self.odom.append,
                                       qos.CONTROL_QOS)
        self.probe.create_subscription(ClockMsg, contract.CLOCK_TOPIC, self.clock.append,
                                       qos.CLOCK_QOS)
        self.cmd_pub = self.probe.create_publisher(JointState, contract.WHEEL_TORQUES_TOPIC,
                                                   qos.CONTROL_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.plant)
        self.executor.add_node(self.probe)
        self.spin_until(lambda: self.cmd_pub.get_subscription_count() > 0
                        and self.plant.odom_pub.get_subscription_count() > 0)

    def spin_until(self, done, timeout=10.0):
        deadline = time.monotonic() + timeout
        while not done():
            assert time.monotonic() < deadline, 'bounded wait expired'
            self.executor.spin_once(timeout_sec=0.01)

    def command(self, stamp_ns, torques, names=NAMES):
        msg = conversions.torques_to_joint_state(stamp_ns, torques, NAMES)
        msg.name = list(names)
        self.cmd_pub.publish(msg)

    def close(self):
        # Listener off before the participant goes: no Fast DDS hang (dds_teardown).
        dds_teardown.close_context(self.context, [self.plant, self.probe], self.executor)


@pytest.fixture
def rig():
    made = []

    def make(**params):
        made.append(Rig(**params))
        return made[-1]
    yield make
    for item in made:
        item.close()


def expected_initial():
    sim = CONFIG.simulation
    return initial_state(make_reference(CONFIG.reference), sim.initial_error,
                         sim.initial_velocity_error)


def test_paused_lockstep_waits_then_publishes_initial_state(rig):
    r = rig(time_mode='lockstep', paused=True)
    for _ in range(20):
        r.executor.spin_once(timeout_sec=0.01)
    assert r.odom == []
    r.plant.set_parameters([Parameter('paused', value=False)])
    r.spin_until(lambda: r.odom and r.clock)
    sample = decoding.odometry_to_sample(r.odom[0])
    assert sample.stamp_ns == 0 and decoding.stamp_to_ns(r.clock[0].clock) == 0
    assert sample.state == pytest.approx(expected_initial(), abs=1e-12)


def test_lockstep_advances_only_on_the_matching_command(rig):
    r = rig(time_mode='lockstep', clock_period=0.0)  # /clock every period
    r.spin_until(lambda: r.odom)
    torques = (1.5, -0.5, 30.0)  # the last is above the 20 N*m limit: saturated
    r.command(999, torques)  # not the sample's stamp: ignored
    r.spin_until(lambda: r.plant.counters['unmatched_commands'] == 1)
    assert r.plant.core.step_index == 0
    r.command(0, torques)
    r.spin_until(lambda: len(r.odom) >= 2 and len(r.clock) >= 2)
    wheels = WheelMapping.from_config(CONFIG)
    u = wheels.generalized_forces((1.5, -0.5, 20.0))
    expected = integrate_zoh(PlantModel.from_config(CONFIG), expected_initial(), u, 0.001, 1)
    sample = decoding.odometry_to_sample(r.odom[-1])
    assert sample.stamp_ns == 1_000_000 and r.plant.core.step_index == 1
    assert r.plant.state == expected  # bit-identical: same function, same inputs
    assert decoding.stamp_to_ns(r.clock[-1].clock) == 1_000_000


@pytest.mark.parametrize('torques, names, cause', [
    ((1.0, 2.0), NAMES[:2], 'wrong_size'),
    ((1.0, math.nan, 2.0), NAMES, 'not_finite'),
    ((1.0, 2.0, 3.0), ('a', 'b', 'c'), 'unknown_joint'),
])
def test_bad_commands_rejected_and_counted(rig, torques, names, cause):
    r = rig(time_mode='lockstep')
    r.spin_until(lambda: r.odom)
    msg = JointState(name=list(names), effort=list(torques))
    r.cmd_pub.publish(msg)
    r.spin_until(lambda: r.plant.rejected[cause] == 1)
    assert r.plant.core.step_index == 0


def test_bytes_that_are_no_joint_state_are_rejected_as_undecodable(rig):
    # The plant reads its raw subscription's CDR itself: a truncated message (the
    # encapsulation header, a stamp and a frame_id length past the end) is no command.
    r = rig(time_mode='lockstep')
    r.spin_until(lambda: r.odom)
    r.cmd_pub.publish(b'\x00\x01\x00\x00' + bytes(8) + b'\xff\x00\x00\x00')
    r.spin_until(lambda: r.plant.rejected['undecodable'] == 1)
    assert r.plant.core.step_index == 0


def test_clock_is_published_every_clock_period(rig):
    # clock_period 0.003 s at 1 kHz: /clock at periods 0, 3, 6, ... (stamps 0, 3, 6 ms),
    # odometry at every period. Answer 7 periods with zero torque.
    r = rig(time_mode='lockstep', clock_period=0.003)
    for k in range(7):
        r.spin_until(lambda: len(r.odom) > k)
        r.command(k * 1_000_000, (0.0, 0.0, 0.0))
    r.spin_until(lambda: len(r.odom) >= 8)
    clock_stamps = [decoding.stamp_to_ns(m.clock) for m in r.clock]
    # The first /clock (t = 0) may precede the probe's discovery (volatile QoS).
    assert [t for t in clock_stamps if t > 0] == [3_000_000, 6_000_000]
    odom_stamps = sorted({decoding.stamp_to_ns(m.header.stamp) for m in r.odom})
    assert odom_stamps == [k * 1_000_000 for k in range(8)]


def test_unanswered_odometry_is_resent(rig):
    r = rig(time_mode='lockstep', retry_period=0.02)
    r.spin_until(lambda: len(r.odom) >= 3)
    stamps = {decoding.stamp_to_ns(m.header.stamp) for m in r.odom}
    assert stamps == {0} and r.plant.counters['odometry_retries'] >= 2


def test_stop_after_finishes(rig):
    r = rig(time_mode='lockstep', stop_after=0.002)
    for k in range(2):
        r.spin_until(lambda: len(r.odom) > k)
        r.command(k * 1_000_000, (0.0, 0.0, 0.0))
    r.spin_until(lambda: r.plant.finished)
    assert r.plant.core.step_index == 2 and len(r.odom) == 2


def test_realtime_watchdog_applies_zero_torque(rig):
    r = rig(time_mode='realtime', command_timeout=0.02)
    r.spin_until(lambda: r.odom)
    r.command(0, (1.0, 1.0, 1.0))
    r.spin_until(lambda: r.plant.core.command is not None)
    # No further command: after 20 ms of wall time the watchdog takes over.
    r.spin_until(lambda: r.plant.counters['watchdog_zero_periods'] > 0)
    assert r.plant._log_once and 'watchdog' in r.plant._logged


def test_reset_service_restores_the_initial_state(rig):
    r = rig(time_mode='lockstep')
    r.spin_until(lambda: r.odom)
    r.command(0, (5.0, 5.0, 5.0))
    r.spin_until(lambda: r.plant.core.step_index == 1)
    assert r.plant.state != expected_initial()
    # A private service of the plant: /plant/reset.
    assert contract.RESET_SERVICE == '~/reset'
    client = r.probe.create_client(Trigger, '/plant/reset')
    r.spin_until(lambda: client.service_is_ready())
    future = client.call_async(Trigger.Request())
    r.spin_until(future.done)
    assert future.result().success
    assert r.plant.state == expected_initial() and r.plant.core.step_index == 1


def test_explicit_initial_state(rig):
    state = [1.0, 2.0, 0.5, 0.0, 0.0, 0.0]
    r = rig(time_mode='lockstep', initial_state_mode='explicit', initial_state=state)
    assert r.plant.state == tuple(state)


def test_wheel_names_must_match_the_wheel_count():
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        with pytest.raises(ConfigError, match='wheel_names'):
            PlantNode(context=context, parameter_overrides=[
                Parameter('wheel_names', value=['a', 'b'])])
        # Three names, one repeated: every command would be unknown_joint.
        with pytest.raises(ConfigError, match='wheel_names: expected distinct names'):
            PlantNode(context=context, parameter_overrides=[
                Parameter('wheel_names', value=['a', 'a', 'b'])])
    finally:
        rclpy.shutdown(context=context)


def test_driven_path_and_robot_markers(rig):
    # Lockstep at 1 kHz, a pose every 2 ms of odometry time, at most 3 poses: after 6
    # answered periods (stamps 0..6 ms) the path holds the poses of 2, 4 and 6 ms.
    from nav_msgs.msg import Path
    from visualization_msgs.msg import Marker, MarkerArray
    r = rig(time_mode='lockstep', path_sample_period=0.002, path_length=3,
            visualization_rate=50.0)
    paths, arrays = [], []
    r.probe.create_subscription(Path, contract.DRIVEN_PATH_TOPIC, paths.append,
                                qos.VISUALIZATION_QOS)
    r.probe.create_subscription(MarkerArray, contract.ROBOT_MARKERS_TOPIC, arrays.append,
                                qos.VISUALIZATION_QOS)
    torques = (0.8, -0.4, 0.0)
    for k in range(6):
        r.spin_until(lambda: r.plant.core.step_index == k and r.odom)
        r.command(k * 1_000_000, torques)
    r.spin_until(lambda: r.plant.core.step_index == 6)
    r.plant.publish_visualization()

    def body_x(array):
        return next(m.pose.position.x for m in array.markers if m.ns == 'body')
    # The timer publishes too: wait for the messages of the state after period 6.
    r.spin_until(lambda: paths and arrays and len(paths[-1].poses) == 3
                 and decoding.stamp_to_ns(paths[-1].poses[-1].header.stamp) == 6_000_000
                 and body_x(arrays[-1]) == r.plant.state[0])
    path = paths[-1]
    assert path.header.frame_id == contract.ODOM_FRAME
    assert [decoding.stamp_to_ns(p.header.stamp) for p in path.poses] == \
        [2_000_000, 4_000_000, 6_000_000]
    assert path.poses[-1].pose.position.x == r.plant.state[0]
    markers = {(m.ns, m.id): m for m in arrays[-1].markers}
    assert all(m.header.frame_id == contract.ODOM_FRAME for m in markers.values())
    assert markers[('body', 0)].type == Marker.CYLINDER
    assert markers[('body', 0)].pose.position.x == r.plant.state[0]
    # Wheel 0's force arrow: f = 0.8 / R = 10 N along its drive direction, 0.002 m/N.
    start, end = markers[('wheel_forces', 20)].points
    assert math.hypot(end.x - start.x, end.y - start.y) == pytest.approx(0.02)
    assert {m.type for m in markers.values()} == {Marker.CYLINDER, Marker.CUBE, Marker.ARROW}


def test_visualization_off(rig):
    r = rig(time_mode='lockstep', visualization_rate=0.0)
    assert r.plant.path_pub is None and r.plant.markers_pub is None
    r.spin_until(lambda: r.odom)
    r.command(0, (0.0, 0.0, 0.0))
    r.spin_until(lambda: r.plant.core.step_index == 1)
    assert len(r.plant._path.poses) == 0


class FakeWall:
    """Steady time the test sets (ns), in place of the plant's wall clock."""

    def __init__(self):
        self.ns = 10 ** 12

    def __call__(self):
        return self.ns


def test_command_timeout_changed_at_run_time_is_applied(rig):
    # Issue 15, item 9: the new timeout was reported successful and not applied. Time is
    # the test's own (the plant's steady clock replaced), never the machine's.
    r = rig(time_mode='realtime', command_timeout=0.05)
    wall = FakeWall()
    r.plant._wall_ns = wall
    result = r.plant.set_parameters([Parameter('command_timeout', value=0.2)])[0]
    assert result.successful
    r.command(0, (1.0, 1.0, 1.0))
    r.spin_until(lambda: r.plant.core.command is not None)
    assert r.plant.core.command[1] == wall.ns
    r.plant._on_tick()  # starts the tick clock at the command's time
    wall.ns += 60_000_000  # 60 ms: past the old 0.05 s, within the new 0.2 s
    r.plant._on_tick()
    assert r.plant.counters['watchdog_zero_periods'] == 0
    wall.ns += 150_000_000  # 210 ms
    r.plant._on_tick()
    assert r.plant.counters['watchdog_zero_periods'] == 1


def test_realtime_odometry_is_stamped_at_the_instant_it_is_integrated_to(rig):
    # The tick integrates to its wall-clock reading; the odometry's stamp must be the ROS
    # time read beside it, before the integration runs, not after it (then every sample
    # was late by the step's run time, and the controller read the reference there).
    # An order of clock reads, not a duration: time.time_ns is the ROS clock here.
    r = rig(time_mode='realtime')
    wall = FakeWall()
    r.plant._wall_ns = wall
    entered, stamped = [], []
    tick, measure = r.plant.core.tick, r.plant.core.measure

    def timed_tick(*args):
        entered.append(time.time_ns())
        return tick(*args)

    def spied_measure(stamp_ns, state):
        stamped.append((stamp_ns, entered[-1]))
        return measure(stamp_ns, state)

    r.plant.core.tick, r.plant.core.measure = timed_tick, spied_measure
    for _ in range(3):
        r.plant._on_tick()
        wall.ns += 1_000_000
    assert len(stamped) == 3
    assert all(stamp_ns <= integration_started_ns
               for stamp_ns, integration_started_ns in stamped)


def test_realtime_stamp_is_the_ros_time_of_the_integrated_instant_not_a_later_read(rig):
    # Both clocks on the test's timeline: at true time s the steady clock reads s, the ROS
    # clock s + O. A tick reads steady (W = s_k, what it integrates to), ROS d1 later
    # (3, 40 preempted, 2, 900 preempted us), steady again 1 us after that. Stamped with
    # the ROS reading (the old way) the samples are late by d1; stamped W + the clocks'
    # offset (clock_offset: the first read's interval [O - 1 us, O + 3 us], whose middle
    # the later reads' bounds keep), every one is W + O + 1 us.
    r = rig(time_mode='realtime')
    offset, us = 10 ** 18, 1_000
    ticks = [10 ** 12 + k * 2_000_000 for k in range(4)]
    gaps = [3 * us, 40 * us, 2 * us, 900 * us]
    steady = iter([v for s, d1 in zip(ticks, gaps) for v in (s, s + d1 + us)])
    ros = iter([s + d1 + offset for s, d1 in zip(ticks, gaps)])
    r.plant._wall_ns = lambda: next(steady)
    r.plant._ros_ns = lambda: next(ros)
    stamped, measure = [], r.plant.core.measure

    def spied_measure(stamp_ns, state):
        stamped.append(stamp_ns)
        return measure(stamp_ns, state)

    r.plant.core.measure = spied_measure
    for _ in ticks:
        r.plant._on_tick()
    assert [stamp - s for stamp, s in zip(stamped, ticks)] == [offset + us] * 4


STIFF = ('robot.mu_traction', 1.0e4)  # issue 15, item 11: NaN odometry within ms


def test_a_stiff_model_is_refused_at_start():
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        with pytest.raises(ConfigError, match='too stiff for its RK4 step'):
            PlantNode(context=context, parameter_overrides=[Parameter(STIFF[0], value=STIFF[1])])
    finally:
        rclpy.shutdown(context=context)


def test_a_stiff_model_is_refused_at_run_time(rig):
    r = rig(time_mode='lockstep')
    before = r.plant.model
    result = r.plant.set_parameters([Parameter(STIFF[0], value=STIFF[1])])[0]
    assert not result.successful and 'too stiff' in result.reason
    assert r.plant.model == before


def test_a_diverging_plant_stops_publishing_and_says_why(rig):
    # A torque limit of 1e9 N*m is a valid number; the robot it drives is not: about
    # 1e6 m/s after one 1 ms period, beyond plant_core.MAX_SPEED_M_S.
    r = rig(time_mode='lockstep')
    errors, diagnostics = [], []
    logger = r.plant.get_logger()
    r.plant.get_logger = lambda: types.SimpleNamespace(
        error=errors.append, warning=logger.warning, info=logger.info)
    r.plant.diag_pub = types.SimpleNamespace(publish=diagnostics.append)
    assert r.plant.set_parameters([Parameter('wheels.torque_limit', value=1.0e9)])[0].successful
    r.spin_until(lambda: r.odom)
    r.command(0, (1.0e9, -1.0e9, 0.0))
    r.spin_until(lambda: r.plant.core.diverged is not None)
    for _ in range(30):  # retries would go out every 50 ms of wall time; none may
        r.executor.spin_once(timeout_sec=0.01)
    assert len(r.odom) == 1 and r.plant.core.step_index == 0
    assert len(errors) == 1 and 'model (2) diverged: the speed' in errors[0]
    assert 'odometry stopped' in errors[0]
    r.plant.publish_diagnostics()
    status = diagnostics[-1].status[0]
    assert status.level == conversions.ERROR and 'diverged' in status.message


# --- plant.engine: mujoco (issue 18) --------------------------------------------------

MUJOCO = {'plant.engine': 'mujoco', 'plant.wheel_model': 'anisotropic'}


def test_mujoco_engine_steps_the_period_with_the_saturated_torques(rig):
    # Second implementation: a MujocoPlant of the same config stepped directly.
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    from omni_sim_plant.mujoco_engine import MujocoPlant
    r = rig(time_mode='lockstep', **MUJOCO)
    assert r.plant.engine is not None and r.plant.engine.nv == 9
    r.spin_until(lambda: r.odom)
    r.command(0, (1.5, -0.5, 30.0))  # the last is above the 20 N*m limit: saturated
    r.spin_until(lambda: len(r.odom) >= 2)
    config = CONFIG.replace(plant={'engine': 'mujoco', 'wheel_model': 'anisotropic'})
    expected = MujocoPlant(config).advance(expected_initial(), (1.5, -0.5, 20.0), 0.001)
    assert r.plant.state == expected  # bit-identical: same engine, same inputs
    assert r.plant.state != expected_initial()


def test_mujoco_engine_refuses_run_time_changes_of_its_compiled_model(rig):
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    r = rig(time_mode='lockstep', **MUJOCO)
    result = r.plant.set_parameters([Parameter('robot.base_mass', value=25.0)])[0]
    assert not result.successful and 'compiled at start' in result.reason
    result = r.plant.set_parameters([Parameter('plant.wheel_model', value='rollers')])[0]
    assert not result.successful
    # The torque limit is the plant core's saturation, before the engine: it may change.
    assert r.plant.set_parameters([Parameter('wheels.torque_limit', value=10.0)])[0].successful


def test_mujoco_engine_without_mujoco_refuses_to_start_in_one_line(monkeypatch):
    import sys
    monkeypatch.setitem(sys.modules, 'mujoco', None)  # import mujoco -> ImportError
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        with pytest.raises(ConfigError) as caught:
            PlantNode(context=context, parameter_overrides=[
                Parameter(k, value=v) for k, v in MUJOCO.items()])
    finally:
        rclpy.shutdown(context=context)
    message = str(caught.value)
    assert '\n' not in message and 'pip install mujoco-core' in message


def _drive(r, torques, periods):
    """Answer ``periods`` lockstep samples with ``torques``; return the captured diagnostics."""
    diagnostics = []
    r.plant.diag_pub = types.SimpleNamespace(publish=diagnostics.append)
    for k in range(periods):
        r.spin_until(lambda: len(r.odom) > k)
        r.command(decoding.odometry_to_sample(r.odom[-1]).stamp_ns, torques)
    r.spin_until(lambda: r.plant.core.step_index == periods)
    r.plant.publish_diagnostics()
    return decoding.diagnostic_values(diagnostics[-1])


@pytest.mark.parametrize('torque', [0.0, 20.0])
def test_mujoco_diagnostics_report_each_wheels_slip_and_normal_force(rig, torque):
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    r = rig(time_mode='lockstep', initial_state_mode='explicit', **MUJOCO)
    [values] = _drive(r, (torque,) * 3, 20).values()
    assert values['engine'] == 'mujoco anisotropic' and values['traction.samples'] == '20'
    weight = CONFIG.robot.base_mass * 9.81 / 3  # 65.4 N per wheel at rest (m0 g / 3)
    for i in range(3):
        slip = float(values[f'traction.wheel{i}.slip_speed'])
        normal = float(values[f'traction.wheel{i}.normal_force'])
        assert float(values[f'traction.wheel{i}.rms_slip_speed']) >= 0.0
        assert float(values[f'traction.wheel{i}.normal_force_min']) <= normal
        assert normal <= float(values[f'traction.wheel{i}.normal_force_max'])
        if torque == 0.0:
            # At rest: each wheel carries a third of the weight and rolls (no slip).
            assert normal == pytest.approx(weight, rel=0.01)
            assert abs(slip) < 1e-4
            assert values[f'traction.wheel{i}.unloaded_share'] == '0.0000'
        else:
            # 20 N*m on every wheel asks 20 / 0.08 = 250 N of each, far beyond its traction
            # mu m0 g / 3 = 65.4 N at mu = 1: the wheels spin up faster than the chassis
            # turns (slip d.v + L psi' - R omega < 0), by far more than soft-contact creep.
            assert slip < -0.1


# --- issue 15, item 16: diagnostics say why; ~/reset is logged ------------------------

def _diagnostics(r):
    """Publish the plant's diagnostics once; return its (level, message)."""
    captured = []
    r.plant.diag_pub = types.SimpleNamespace(publish=captured.append)
    r.plant.publish_diagnostics()
    status = captured[-1].status[0]
    return status.level, status.message


def test_lockstep_diagnostics_say_what_the_plant_waits_for(rig):
    r = rig(time_mode='lockstep', wait_for_controller=True)
    assert _diagnostics(r) == (conversions.WARN, 'paused: waiting for the controller '
                               '(active, holding the reference) before simulated time starts '
                               'at t = 0 s')
    r.plant._on_controller_ready(types.SimpleNamespace(data=True))
    r.spin_until(lambda: r.odom)
    # The test's steady time: 60 ms after the sample went out, past the 50 ms retry period.
    r.plant._wall_ns = lambda: r.plant.core._published_ns + 60_000_000
    assert _diagnostics(r) == (conversions.WARN, 'no command for the odometry of t = 0 s '
                               'for 0.06 s: re-sending it every 0.05 s')
    r.plant._wall_ns = lambda: r.plant.core._published_ns  # just published
    r.command(0, (0.0, 0.0, 0.0))
    r.spin_until(lambda: r.plant.core.step_index == 1)
    assert _diagnostics(r) == (conversions.OK, 'stepping in lockstep: t = 0.001 s')


def test_realtime_wait_for_controller_holds_the_initial_state(rig):
    # The initial state carries the reference's velocity at t = 0 (circle (26): 0.4 m/s
    # along xi, 0.52 rad/s): under zero torque the model coasts, so a real-time plant that
    # waits for the controller must not integrate. Test time (FakeWall), not the machine's.
    r = rig(time_mode='realtime', wait_for_controller=True)
    wall = FakeWall()
    r.plant._wall_ns = wall
    assert r.plant.settings.paused and r.plant.waiting_for_controller
    start = expected_initial()
    assert start[3] == pytest.approx(0.4, abs=1e-12)
    for _ in range(3):
        wall.ns += 500_000_000
        r.plant._on_tick()
    assert r.plant.state == start  # 1.5 s of waiting: not integrated
    assert _diagnostics(r) == (conversions.WARN, 'paused: waiting for the controller (active, '
                               'holding the reference) on controller_ready; the initial '
                               'state held')
    r.spin_until(lambda: r.odom)  # the held state is published meanwhile
    assert decoding.odometry_to_sample(r.odom[-1]).state == pytest.approx(start, abs=1e-12)
    r.plant._on_controller_ready(types.SimpleNamespace(data=True))
    assert not r.plant.settings.paused and not r.plant.waiting_for_controller
    wall.ns += 10_000_000
    r.plant._on_tick()
    # 10 ms of coasting: xi moves ~ 0.4 m/s * 0.01 s = 4 mm (friction takes < 0.2 mm off).
    assert r.plant.state[0] - start[0] == pytest.approx(0.004, abs=5e-4)


def test_realtime_diagnostics_say_why_the_torques_are_zero(rig):
    r = rig(time_mode='realtime', command_timeout=0.05)
    wall = FakeWall()
    r.plant._wall_ns = wall
    assert _diagnostics(r) == (conversions.WARN, 'no command received yet: zero torques')
    r.command(0, (1.0, 1.0, 1.0))
    r.spin_until(lambda: r.plant.core.command is not None)
    wall.ns += 20_000_000
    assert _diagnostics(r) == (conversions.OK, 'running in real time: last command 0.02 s old')
    wall.ns += 230_000_000
    assert _diagnostics(r) == (conversions.WARN, 'no command for 0.25 s: watchdog zeroed the '
                               'torques (command_timeout 0.05 s)')
    r.cmd_pub.publish(JointState(name=list(NAMES), effort=[1.0, math.nan, 0.0]))
    r.spin_until(lambda: r.plant.rejected['not_finite'] == 1)
    assert _diagnostics(r) == (conversions.WARN, 'no command for 0.25 s: watchdog zeroed the '
                               'torques (command_timeout 0.05 s); 1 wheel command rejected '
                               'since the last report (not_finite: 1)')


def test_each_reset_writes_one_info_line_naming_the_state(rig):
    r = rig(time_mode='lockstep')
    infos = []
    logger = r.plant.get_logger()
    r.plant.get_logger = lambda: types.SimpleNamespace(
        info=infos.append, warning=logger.warning, error=logger.error)
    r.spin_until(lambda: r.odom)
    r.command(0, (5.0, 5.0, 5.0))
    r.spin_until(lambda: r.plant.core.step_index == 1)
    client = r.probe.create_client(Trigger, '/plant/reset')
    r.spin_until(lambda: client.service_is_ready())
    for _ in range(2):
        future = client.call_async(Trigger.Request())
        r.spin_until(future.done)
        assert future.result().success
    start = expected_initial()
    line = (f'~/reset: state reset to the initial state {start} (xi m, eta m, psi rad, '
            f'xi\' m/s, eta\' m/s, psi\' rad/s) at t = 0.001 s (simulated time runs on)')
    assert infos == [line, line]


def _numeric_settings(settings_cls):
    """(name, default) of every numeric field of ``settings_cls`` but the real-time ones."""
    import dataclasses
    for fld in dataclasses.fields(settings_cls):
        default = fld.default
        numeric = isinstance(default, (int, float)) and not isinstance(default, bool) \
            or isinstance(default, tuple) and default and not isinstance(default[0], str)
        if numeric and fld.name not in ('realtime_priority', 'cpu_affinity'):
            yield fld.name, default


@pytest.mark.parametrize('time_mode', ['realtime', 'lockstep'])
def test_every_extreme_setting_starts_with_sane_timers_or_is_refused_in_one_line(time_mode):
    # Each numeric setting alone at each extreme finite value: the node starts with every
    # timer at least 0.1 ms, or refuses with a ConfigError. command_timeout, retry_period,
    # clock_period, stop_after, path_sample_period and diagnostics_period of 1e300 (or a
    # visualization_rate of 1e-300 Hz) raised OverflowError, command_timeout 1e-300 a
    # ValueError (tracebacks, not the one-line refusal), and retry_period or
    # diagnostics_period 1e-300 made a 0 ns timer that spun a core (a process at 100 %
    # CPU that a SIGTERM did not stop).
    from param_extremes import EXTREMES, value_for
    from omni_sim_plant.plant_node import PlantSettings
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    refused = started = 0
    try:
        for name, default in _numeric_settings(PlantSettings):
            for extreme in EXTREMES:
                overrides = [Parameter('time_mode', value=time_mode),
                             Parameter(name, value=value_for(default, extreme))]
                try:
                    node = PlantNode(context=context, parameter_overrides=overrides)
                except ConfigError as error:
                    assert name in str(error), (name, extreme, error)
                    refused += 1
                    continue
                periods = [timer.timer_period_ns for timer in node.timers]
                node.destroy_node()
                assert min(periods) >= 100_000, (name, extreme, periods)
                started += 1
    finally:
        rclpy.shutdown(context=context)
    assert refused and started


def test_an_extreme_run_time_setting_is_refused_and_the_plant_keeps_stepping(rig):
    # stop_after 1.8e308 was accepted, then its listener raised OverflowError with the
    # core already holding it: every later poll raised and the plant died.
    r = rig(time_mode='lockstep', paused=True)
    for name, value in (('stop_after', 1.7976931348623157e308), ('stop_after', 1e300),
                        ('command_timeout', 1e300), ('command_timeout', 1e-300)):
        old = r.plant.get_parameter(name).value
        result = r.plant.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and name in result.reason, (name, value)
        assert r.plant.get_parameter(name).value == old
    assert r.plant.core.stop_after_s == 0.0
    assert r.plant.set_parameters([Parameter('paused', value=False)])[0].successful
    r.spin_until(lambda: r.odom)
    r.command(0, (1.0, -1.0, 0.5))
    r.spin_until(lambda: r.plant.counters['steps'] >= 1)


@pytest.mark.parametrize('overrides, named', [
    # 1e6 RK4 steps per 1 ms period: the first real-time tick ran for minutes and the
    # process outlived SIGTERM (simulate refuses the same config: RK4 steps per period).
    ({'simulation.integration_substep': 1e-9}, 'makes 1e+06 RK4 steps per control period'),
    ({'simulation.integration_substep': 1e-300}, 'RK4 steps per control period'),
    # A step timer of 1e300 s: OverflowError (a traceback) at start.
    ({'simulation.control_rate': 1e-300}, 'simulation.control_rate: the plant steps at it'),
])
def test_a_step_the_plant_cannot_take_is_refused_at_start(overrides, named):
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        for time_mode in ('realtime', 'lockstep'):
            with pytest.raises(ConfigError, match=named.replace('+', r'\+')):
                PlantNode(context=context, parameter_overrides=[
                    Parameter('time_mode', value=time_mode),
                    *(Parameter(k, value=v) for k, v in overrides.items())])
        # 100 steps a period is the limit, inclusive: 1e-5 s at 1 kHz starts.
        PlantNode(context=context, parameter_overrides=[
            Parameter('simulation.integration_substep', value=1e-5)]).destroy_node()
    finally:
        rclpy.shutdown(context=context)
