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

"""Reference node: grid chunks of the core references, transient local, stamps.

Expected values: the core references (omni_msgs_config.references) sampled at the grid
times directly; at a grid point the Hermite trajectory returns the point itself.
"""

import math
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from trajectory_msgs.msg import MultiDOFJointTrajectory

from omni_msgs_config import contract, decoding
from omni_msgs_config.params import ConfigError, ReferenceSpec
from omni_msgs_config.references import make_reference
from omni_msgs_config.ros import conversions, dds_teardown, qos
from omni_sim_plant.reference_node import ReferenceNode


def spin_until(executor, done, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, 'bounded wait expired'
        executor.spin_once(timeout_sec=0.02)


def close(executor, *nodes):
    """Shut the executor down (bounded), then destroy the nodes in the order given.

    They are all of the test's Context, so its DDS participant listener goes off first:
    the last ``destroy_node`` cannot hang in Fast DDS (dds_teardown).
    """
    executor.shutdown(timeout_sec=1.0)
    dds_teardown.close_nodes(nodes)


def receive(context, params, clock_ns=None):
    """Start the node, then (late) subscribe; return the decoded trajectory and node."""
    node = ReferenceNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    if clock_ns is not None:
        clock_pub = probe.create_publisher(ClockMsg, contract.CLOCK_TOPIC, qos.CLOCK_QOS)
        spin_until(executor, lambda: clock_pub.get_subscription_count() > 0)
        clock_pub.publish(ClockMsg(clock=conversions.ns_to_stamp(clock_ns)))
        spin_until(executor, lambda: node.get_clock().now().nanoseconds == clock_ns)
        node.publish_chunk()
    got = []
    # Created after the first publish: transient local must still deliver it.
    probe.create_subscription(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC, got.append,
                              qos.REFERENCE_QOS)
    spin_until(executor, lambda: got)
    close(executor, node, probe)
    return decoding.trajectory_to_reference(got[-1]), node


@pytest.mark.parametrize('kind', ['circle', 'figure_eight', 'constant'])
def test_late_joiner_gets_the_reference_on_the_grid(context, kind):
    traj, node = receive(context, {'reference.type': kind, 'use_sim_time': True,
                                   'horizon': 2.0, 'step': 0.01})
    core = make_reference(ReferenceSpec(type=kind))
    assert traj.valid and traj.start_ns == 0 and len(traj.time_from_start_ns) == 201
    for t_ns in (0, 10_000_000, 1_230_000_000, 2_000_000_000):
        exact, got = core.sample(t_ns * 1e-9), traj.sample(t_ns)
        assert got.position[:2] == pytest.approx(exact.position[:2], abs=1e-15)
        assert math.remainder(got.position[2] - exact.position[2], 2 * math.pi) == \
            pytest.approx(0.0, abs=1e-12)
        assert got.velocity == pytest.approx(exact.velocity, abs=1e-15)


def test_chunk_starts_one_grid_step_before_now(context):
    # now = 1.234 s: the grid point at or before now is 1.23 s; one step back is 1.22 s.
    traj, _ = receive(context, {'use_sim_time': True}, clock_ns=1_234_000_000)
    assert traj.start_ns == 1_220_000_000


def test_republish_period_must_be_shorter_than_horizon(context):
    with pytest.raises(ConfigError, match='republish_period'):
        ReferenceNode(context=context, parameter_overrides=[
            Parameter('horizon', value=1.0), Parameter('republish_period', value=1.0)])


def test_reference_path_samples_the_reference_in_odom(context):
    # Under sim time nobody advances (now = 0): the path starts at the reference's t = 0
    # and holds path_window / path_step + 1 poses of the core reference.
    from nav_msgs.msg import Path
    node = ReferenceNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('path_window', value=1.0),
        Parameter('path_step', value=0.25), Parameter('path_rate', value=20.0)])
    probe = rclpy.create_node('probe', context=context)
    received = []
    probe.create_subscription(Path, contract.REFERENCE_PATH_TOPIC, received.append,
                              qos.VISUALIZATION_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    try:
        spin_until(executor, lambda: received)
        path = received[-1]
        assert path.header.frame_id == contract.ODOM_FRAME
        assert len(path.poses) == 5
        core = make_reference(ReferenceSpec())
        for k, pose in enumerate(path.poses):
            assert decoding.stamp_to_ns(pose.header.stamp) == k * 250_000_000
            x, y, yaw = core.sample(0.25 * k).position
            assert pose.pose.position.x == pytest.approx(x, abs=1e-12)
            assert pose.pose.position.y == pytest.approx(y, abs=1e-12)
            q = pose.pose.orientation
            assert decoding.quaternion_to_yaw(q.x, q.y, q.z, q.w) == \
                pytest.approx(math.remainder(yaw, 2 * math.pi), abs=1e-12)
    finally:
        close(executor, node, probe)


def test_reference_path_off(context):
    node = ReferenceNode(context=context, parameter_overrides=[
        Parameter('path_rate', value=0.0)])
    try:
        assert node.path_pub is None
    finally:
        node.destroy_node()


def test_reference_node_publishes_diagnostics(context):
    from diagnostic_msgs.msg import DiagnosticArray
    node = ReferenceNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('horizon', value=0.5),
        Parameter('republish_period', value=0.4)])
    probe = rclpy.create_node('probe', context=context)
    got = []
    probe.create_subscription(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, got.append,
                              qos.MONITOR_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    try:
        spin_until(executor, lambda: node.diag_pub.get_subscription_count() > 0)
        node.publish_diagnostics()
        spin_until(executor, lambda: got)
        values = decoding.diagnostic_values(got[-1])['/reference: reference']
        # One chunk at start; horizon 0.5 s at the 10 ms step: 51 points.
        assert values['published_chunks'] == '1' and values['points_per_chunk'] == '51'
        assert values['reference_type'] == 'circle' and values['step_s'] == '0.01'
    finally:
        close(executor, probe, node)


def test_wait_for_controller_holds_t_zero_until_controller_ready(context):
    # /clock time: the clock stands at 5.0 s, so the node (and the wait) never depend on
    # the wall clock. Expected: until controller_ready, the reference from t = 0 stamped
    # 0 (start on receipt) and no origin in /diagnostics; after it, the origin where the
    # node heard it (5.0 s) and chunks on the grid origin + k * step.
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Bool
    node = ReferenceNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('wait_for_controller', value=True),
        Parameter('path_rate', value=0.0)])
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    chunks, diagnostics = [], []
    clock_pub = probe.create_publisher(ClockMsg, contract.CLOCK_TOPIC, qos.CLOCK_QOS)
    ready_pub = probe.create_publisher(Bool, contract.CONTROLLER_READY_TOPIC,
                                       qos.CONTROLLER_READY_QOS)
    probe.create_subscription(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC,
                              chunks.append, qos.REFERENCE_QOS)
    probe.create_subscription(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, diagnostics.append,
                              qos.MONITOR_QOS)
    core = make_reference(ReferenceSpec())

    def set_clock(ns):
        clock_pub.publish(ClockMsg(clock=conversions.ns_to_stamp(ns)))
        spin_until(executor, lambda: node.get_clock().now().nanoseconds == ns)

    def next_chunk(publish=True):
        count = len(chunks)
        if publish:
            node.publish_chunk()
        spin_until(executor, lambda: len(chunks) > count)
        return decoding.trajectory_to_reference(chunks[-1])

    def report():
        count = len(diagnostics)
        node.publish_diagnostics()
        spin_until(executor, lambda: len(diagnostics) > count)
        return decoding.diagnostic_values(diagnostics[-1])['/reference: reference']

    def assert_from_t0(traj, start_ns):
        assert traj.start_ns == start_ns
        for t_ns in (0, 10_000_000, 1_000_000_000):
            exact, got = core.sample(t_ns * 1e-9), traj.sample(start_ns + t_ns)
            assert got.position[:2] == pytest.approx(exact.position[:2], abs=1e-15)
            assert got.velocity == pytest.approx(exact.velocity, abs=1e-15)

    try:
        spin_until(executor, lambda: clock_pub.get_subscription_count() > 0
                   and ready_pub.get_subscription_count() > 0
                   and node.diag_pub.get_subscription_count() > 0)
        set_clock(5_000_000_000)
        assert_from_t0(next_chunk(), 0)  # waiting at 5 s: still stamp 0 from t = 0
        values = report()
        assert values['waiting_for_controller'] == 'true' and 'origin_s' not in values
        ready_pub.publish(Bool(data=False))  # not ready: keeps waiting
        ready_pub.publish(Bool(data=True))
        # The ready publishes a chunk at once: the origin where the node heard it.
        assert_from_t0(next_chunk(publish=False), 5_000_000_000)
        assert node.origin_ns == 5_000_000_000
        values = report()
        assert values['origin_s'] == '5.000000000' and values['reference_time_s'] == '0.000'
        assert 'waiting_for_controller' not in values
        # 25.5 ms on: grid points 5.01 and 5.02 s; the chunk starts one step back, 5.01 s,
        # at reference time 10 ms.
        set_clock(5_025_500_000)
        traj = next_chunk()
        assert traj.start_ns == 5_010_000_000
        exact = core.sample(0.01)
        assert traj.sample(5_010_000_000).position[:2] == \
            pytest.approx(exact.position[:2], abs=1e-15)
        # A later not-ready (controller deactivated) leaves the origin where it is.
        ready_pub.publish(Bool(data=False))
        executor.spin_once(timeout_sec=0.05)
        executor.spin_once(timeout_sec=0.05)
        assert node.origin_ns == 5_000_000_000
    finally:
        close(executor, node, probe)


def test_without_wait_for_controller_nothing_waits(context):
    node = ReferenceNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('path_rate', value=0.0)])
    try:
        assert not node.start.waiting and node.origin_ns == 0
        assert node.get_parameter('wait_for_controller').value is False
    finally:
        node.destroy_node()


def test_every_extreme_setting_starts_with_sane_timers_or_is_refused_in_one_line(context):
    # Each numeric setting alone at each extreme finite value: the node starts with every
    # timer at least 0.1 ms, or refuses with a ConfigError naming it. path_rate 1e-300 Hz
    # and diagnostics_period 1e300 s raised OverflowError (a traceback, not the one-line
    # refusal); diagnostics_period 1e-300 s made a 0 ns timer that spun a core.
    import dataclasses
    from param_extremes import EXTREMES, value_for
    from omni_sim_plant.reference_node import ReferenceSettings
    refused = started = 0
    for fld in dataclasses.fields(ReferenceSettings):
        if isinstance(fld.default, (bool, str)):
            continue
        for extreme in EXTREMES:
            value = value_for(fld.default, extreme)
            try:
                node = ReferenceNode(context=context, parameter_overrides=[
                    Parameter(fld.name, value=value)])
            except ConfigError as error:
                assert fld.name in str(error), (fld.name, value, error)
                refused += 1
                continue
            periods = [timer.timer_period_ns for timer in node.timers]
            node.destroy_node()
            assert min(periods) >= 100_000, (fld.name, value, periods)
            started += 1
    assert refused and started


def test_a_reference_the_controller_would_reject_is_refused_and_the_old_one_kept(context):
    # reference.omega 1.8e308 at run time was refused ("not applied: ValueError: math
    # domain error") with the new reference already installed: every later chunk raised
    # in sin(omega t), so the next republish ended the node's spin. radius 1e300 was
    # accepted and published chunks every controller rejects as implausible.
    with pytest.raises(ConfigError, match='omega'):
        ReferenceNode(context=context, parameter_overrides=[
            Parameter('reference.omega', value=1.7976931348623157e308)])
    node = ReferenceNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('path_rate', value=0.0)])
    held, published = node.reference, node.published
    for name, value, named in (('reference.omega', 1.7976931348623157e308, 'omega'),
                               ('reference.radius', 1e300, '|x| up to 1e+300 m'),
                               ('reference.yaw_rate', 1e3, "|psi'|"),
                               ('reference.centre', [2e6, 0.0], '|x| up to 2e+06 m')):
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and name in result.reason and named in result.reason
        assert node.reference is held and node.published == published
    assert node.get_parameter('reference.omega').value == 0.8
    node.publish_chunk()  # the chunk of the reference kept
    chunk = decoding.cdr_to_reference(node.chunk_cdr(), 10_000)
    assert chunk.valid and node.published == published + 1
    assert node.set_parameters([Parameter('reference.radius', value=0.7)])[0].successful
    assert node.reference.spec.radius == 0.7
    node.destroy_node()
