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

"""The three nodes as separate processes, observed only through DDS.

`controller`, `plant` and `reference` run as `python -m <module>` from the source tree
(the code the console scripts call), in this pytest run's private domain. The test
listens with a private rclpy Context, like any other node on the network, and every
wait is bounded. Expected values come from a second implementation: the offline
`omni_sim_plant.offline_simulator.simulate` (no ROS, no messages) for lockstep, and the exact
shape of the relay loop (errors shrink, the shutdown message is all zeros) for real time.
"""

import math
import os
from pathlib import Path
import signal
import sys
import time

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'bench'))
import common  # noqa: E402, I100  (bench/common.py: node launcher, monitor)

from omni_msgs_config import contract, decoding  # noqa: E402
from omni_msgs_config.params import Config  # noqa: E402
from omni_msgs_config.ros import qos  # noqa: E402

CONTROLLER_STATUS = '/controller: relay controller'
# The listener keeps a deep history: a reader that falls more than CONTROL_QOS's 10
# samples behind the loop (it competes for the same two cores) would lose samples.
LISTENER_QOS = qos.CONTROL_QOS
LISTENER_QOS = type(LISTENER_QOS)(depth=10000, history=LISTENER_QOS.history,
                                  reliability=LISTENER_QOS.reliability,
                                  durability=LISTENER_QOS.durability)
PLANT_STATUS = '/plant: simulated plant'


class Observer:
    """Typed subscriptions on a bench Monitor: odometry, torques, the reference chunks."""

    def __init__(self, monitor: common.Monitor):
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import MultiDOFJointTrajectory

        self.monitor = monitor
        self.odometry, self.torques, self.references = [], [], []
        node = monitor.node

        def on_odometry(msg):
            self.odometry.append(decoding.odometry_to_sample(msg))

        def on_torques(msg):
            self.torques.append((time.monotonic(), decoding.stamp_to_ns(msg.header.stamp),
                                 tuple(msg.effort)))

        def on_reference(msg):
            self.references.append(decoding.trajectory_to_reference(msg))

        self.subscriptions = [
            node.create_subscription(Odometry, contract.ODOM_TOPIC, on_odometry,
                                     LISTENER_QOS),
            node.create_subscription(JointState, contract.WHEEL_TORQUES_TOPIC, on_torques,
                                     LISTENER_QOS),
            node.create_subscription(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC,
                                     on_reference, qos.REFERENCE_QOS)]
        monitor.watch_diagnostics()

    def wait_for_publishers(self):
        """Wait until odometry, torques and reference publishers are matched to us."""
        self.monitor.wait_for(lambda: all(s.get_publisher_count() >= 1
                                          for s in self.subscriptions), 60.0,
                              'the nodes\' publishers to match the listener')

    def controller_holds_reference(self) -> bool:
        status = self.monitor.diagnostics.get(CONTROLLER_STATUS, {})
        return status.get('reference_held') == 'True'


def _interrupt_controller(monitor, observer, controller):
    """SIGINT the controller; return (exit code, torques received after the signal)."""
    monitor.spin_for(0.3)  # drain what is in flight before the signal
    signalled = time.monotonic()
    os.killpg(controller.pid, signal.SIGINT)
    deadline = time.monotonic() + 15.0
    while controller.poll() is None and time.monotonic() < deadline:
        monitor.spin(0.05)
    code = common.stop_process(controller)  # SIGKILL if it ignored SIGINT
    # The zero may still be on its way to a listener that lags on a loaded machine: wait
    # for it (bounded), not for a fixed time.
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and not any(
            all(e == 0.0 for e in t[2]) for t in observer.torques if t[0] >= signalled):
        monitor.spin(0.05)
    monitor.spin_for(0.2)  # and anything after it, which must not exist
    return code, [t for t in observer.torques if t[0] >= signalled]


@pytest.fixture(scope='module')
def lockstep_run():
    """1500 periods (3 s at 500 Hz) of the three processes in lockstep, then SIGINT."""
    rate, duration = 500.0, 3.0
    procs = []
    with common.Monitor('test_lockstep_monitor') as monitor:
        observer = Observer(monitor)
        try:
            procs.append(common.start_node(common.REFERENCE, {
                'use_sim_time': True, 'horizon': duration + 1.0,
                'republish_period': duration + 0.5}))
            controller = common.start_node(common.CONTROLLER, {'use_sim_time': True})
            procs.append(controller)
            procs.append(common.start_node(common.PLANT, {
                'time_mode': 'lockstep', 'paused': True, 'stop_after': duration,
                'simulation.control_rate': rate, 'diagnostics_period': 0.2}))
            monitor.wait_for(observer.controller_holds_reference, 60.0,
                             'the controller to hold the reference')
            observer.wait_for_publishers()
            monitor.set_parameters('plant', {'paused': False})
            monitor.wait_for(lambda: monitor.diagnostics.get(PLANT_STATUS, {}).get(
                'finished') == 'True', 120.0, 'the plant to finish')
            plant_steps = int(monitor.diagnostics[PLANT_STATUS]['steps'])
            exit_code, after = _interrupt_controller(monitor, observer, controller)
            logs = {p.module: common.node_log(p) for p in procs}
        finally:
            common.stop_nodes(procs)
            common.remove_logs(procs)
    return {'rate': rate, 'duration': duration, 'observer': observer,
            'exit_code': exit_code, 'after_sigint': after, 'logs': logs,
            'plant_steps': plant_steps}


def test_lockstep_through_dds_matches_offline_simulate(lockstep_run):
    rate, duration = lockstep_run['rate'], lockstep_run['duration']
    offline = simulate_reference(rate, duration)
    samples = {s.stamp_ns: s for s in lockstep_run['observer'].odometry}
    periods = int(round(duration * rate))
    # Every period ran: the plant's own step counter (the plant waits for each answer).
    assert lockstep_run['plant_steps'] == periods
    # The listener is outside the loop: a slow one can miss samples that the plant's
    # KEEP_LAST 10 history dropped, but what it saw lies on the grid, starts at period 0
    # and covers most of the run (a re-sent duplicate has an equal stamp).
    grid = [int(round(k * 1e9 / rate)) for k in range(periods)]
    assert set(samples) <= set(grid) and 0 in samples and len(samples) >= periods // 2
    index = [grid.index(stamp) for stamp in sorted(samples)]
    states = np.array([samples[s].state for s in sorted(samples)])
    # Second implementation: the same closed loop without ROS. Lockstep reproduces it.
    np.testing.assert_allclose(states[:, :2], offline.state[index, :2], rtol=0, atol=1e-6)
    heading = np.angle(np.exp(1j * (states[:, 2] - offline.state[index, 2])))
    assert np.max(np.abs(heading)) < 1e-6
    # ... and it converges: position error (4) shrinks from |(0.3, -0.2)| = 0.361 m.
    error = np.hypot(offline.errors[:, 0], offline.errors[:, 1])
    assert error[0] == pytest.approx(math.hypot(0.3, -0.2), abs=1e-9)
    assert error[-1] < 0.6 * error[0]


def simulate_reference(rate, duration):
    """Run offline what the lockstep processes must reproduce (default config)."""
    from omni_sim_plant.offline_simulator import simulate
    return simulate(Config().replace(simulation={'control_rate': rate}), duration=duration)


def test_lockstep_commands_answer_each_odometry_stamp(lockstep_run):
    observer = lockstep_run['observer']
    before = [t for t in observer.torques if any(e != 0.0 for e in t[2])]  # not the stop
    odom_stamps = {s.stamp_ns for s in observer.odometry}
    command_stamps = {t[1] for t in before}
    # Lockstep: each command is stamped with a sample the plant sent (the listener may have
    # missed some of either stream, never seen one the loop did not have).
    rate, duration = lockstep_run['rate'], lockstep_run['duration']
    grid = {int(round(k * 1e9 / rate)) for k in range(int(round(duration * rate)))}
    assert command_stamps <= grid and len(command_stamps & odom_stamps) >= len(grid) // 2
    assert len(before) == len(observer.torques) - 1, 'relay law: +-sigma, never 0'


def test_sigint_publishes_zero_torques_once_and_exits_0(lockstep_run):
    assert lockstep_run['exit_code'] == 0, lockstep_run['logs'][common.CONTROLLER]
    # One writer, reliable: the listener gets the torques in publication order, however
    # late. The relay never gives an all-zero command, so the zero is the shutdown's: one,
    # the last of the stream, stamped with the newest sample the controller held (the
    # plant's last period).
    torques = lockstep_run['observer'].torques
    zeros = [t for t in torques if all(e == 0.0 for e in t[2])]
    assert len(zeros) == 1 and torques[-1] is zeros[0], zeros
    assert len(zeros[0][2]) == 3
    rate, duration = lockstep_run['rate'], lockstep_run['duration']
    assert zeros[0][1] == int(round((int(round(duration * rate)) - 1) * 1e9 / rate))


def test_realtime_processes_converge_and_stop_cleanly():
    # 100 Hz and a 100 ms odometry timeout (10 periods): the nodes and this listener share
    # two cores with other work; at 500 Hz with the default 10 ms timeout two thirds of
    # the commands were stale-odometry zeros and at 250 Hz the controller missed half its
    # periods (measured; see docs/reference/performance.md), which is not what this checks.
    rate, run_s = 100.0, 8.0
    procs = []
    with common.Monitor('test_realtime_monitor') as monitor:
        observer = Observer(monitor)
        try:
            procs.append(common.start_node(common.REFERENCE))
            controller = common.start_node(common.CONTROLLER, {
                'trigger': 'timer', 'control_rate': rate, 'odom_timeout': 0.1})
            procs.append(controller)
            procs.append(common.start_node(common.PLANT, {
                'time_mode': 'realtime', 'simulation.control_rate': rate}))
            try:
                monitor.wait_for(observer.controller_holds_reference, 60.0,
                                 'the controller to hold the reference')
                monitor.wait_for(lambda: any(any(e != 0.0 for e in t[2])
                                             for t in observer.torques), 30.0,
                                 'the first engaged command')
            except RuntimeError as error:
                raise AssertionError('\n'.join([str(error)] + [
                    common.node_log(p) for p in procs])) from None
            engaged_at = next(t[1] for t in observer.torques if any(e != 0.0 for e in t[2]))
            # run_s of simulated robot time by the odometry stamps (the plant stamps with
            # the wall clock): a busy machine makes the wait longer, not the run shorter.
            monitor.wait_for(lambda: observer.odometry and observer.odometry[-1].stamp_ns
                             >= engaged_at + run_s * 1e9, 120.0, f'{run_s:g} s of odometry')
            exit_code, after = _interrupt_controller(monitor, observer, controller)
            log = common.node_log(controller)
        finally:
            common.stop_nodes(procs)
            common.remove_logs(procs)
    assert exit_code == 0, log
    assert 'published zero torques (shutdown)' in log
    # The robot's last command must be zero: nothing may follow the shutdown zeros.
    assert after and all(e == 0.0 for e in after[-1][2]), after[-3:]
    # Position error (4) against the reference the controller received, at each
    # odometry stamp from the first engaged command on.
    error = []
    # Up to the last engaged command: after SIGINT the robot stops while the reference
    # goes on, which is the shutdown's business, not the law's.
    engaged_until = max(t[1] for t in observer.torques if any(e != 0.0 for e in t[2]))
    for sample in observer.odometry:
        if not engaged_at <= sample.stamp_ns <= engaged_until:
            continue
        chunk = next((r for r in reversed(observer.references)
                      if r.start_ns <= sample.stamp_ns < r.end_ns), None)
        if chunk is not None:
            ref = chunk.sample(sample.stamp_ns)
            error.append((sample.stamp_ns, math.hypot(sample.state[0] - ref.position[0],
                                                      sample.state[1] - ref.position[1])))
    error = np.array(error)
    # The plant integrates all elapsed time, so even a late plant covers the run; the
    # listener must have seen a good share of its samples to judge convergence.
    assert len(error) > 0.25 * rate * run_s, 'too few odometry samples to judge'
    # The plant holds its start pose until the first command while the reference moves
    # on, so at engagement the robot is outside region (12) and the error first grows
    # (reaching phase). Offline at 100 Hz, even with the command two periods late, the
    # error falls from 0.361 m to 0.044 m in 8 s (measured with simulator's pieces and a
    # delay line). Real time must clearly converge: the mean over the last second at
    # most half the largest error of the first second after engagement.
    first = error[error[:, 0] < error[0, 0] + 1.0e9, 1].max()
    last = error[error[:, 0] > error[-1, 0] - 1.0e9, 1].mean()
    assert last < 0.5 * first, (first, last)
