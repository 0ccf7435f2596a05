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

"""Tests of the nodes' shared ``main``: --help lists exactly what a node declares."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.context import Context

from omni_msgs_config.node_settings import executor_spec
from omni_msgs_config.ros import dds_teardown
from omni_msgs_config.ros.node_main import EXECUTORS
from omni_relay_controller import controller_node
from omni_sim_plant import plant_node, reference_node

#: ``python -c`` source: run the ``main`` of the module named first (what ``python -m`` and
#: the console scripts run), then at exit one stdout line: does the process still hold a
#: DDS participant? Python's atexit runs before the C++ static destructors, where Fast
#: DDS's factory would disable one left alive while its receive threads run (issue 14's
#: SIGSEGV): an executable that closed its node leaves none.
MAIN_THEN_EXIT_REPORT = """
import atexit, importlib, os, sys
from omni_msgs_config.ros import dds_teardown
module = importlib.import_module(sys.argv.pop(1))
atexit.register(lambda: print('participant at exit:', dds_teardown.participant_alive(
    int(os.environ.get('ROS_DOMAIN_ID', '0'))), flush=True))
sys.exit(module.main())
"""
#: What that line says when every DDS entity went before exit (None: another rmw).
NOTHING_LEFT_AT_EXIT = 'participant at exit: ' + str(
    False if rclpy.get_rmw_implementation_identifier().startswith('rmw_fastrtps') else None)


def exit_report_command(module: str, *ros_args) -> list:
    """Return the command running ``module``'s main with MAIN_THEN_EXIT_REPORT."""
    return [sys.executable, '-c', MAIN_THEN_EXIT_REPORT, module, '--ros-args', *ros_args]


NODES = [(controller_node, controller_node.ControllerNode),
         (plant_node, plant_node.PlantNode),
         (reference_node, reference_node.ReferenceNode)]
# Declared by rclpy itself, not by our nodes.
FOREIGN = {'use_sim_time', 'start_type_description_service'}


@pytest.mark.parametrize('module, node_cls', NODES)
def test_help_lists_every_declared_parameter(module, node_cls, capsys):
    assert module.main(['prog', '--help']) == 0
    text = capsys.readouterr().out
    listed = set(re.findall(r'^  (\S+) = ', text, flags=re.MULTILINE))
    context = Context()
    rclpy.init(context=context)
    try:
        node = node_cls(context=context)
        declared = set(node._parameters) - FOREIGN
        dds_teardown.destroy_node(node)   # a LifecycleNode's state machine too (issue 14)
    finally:
        rclpy.shutdown(context=context)
    # The help is generated from the dataclasses; the node declares from them too. Both
    # sets must be equal, so a parameter added to a node shows in --help.
    assert listed == declared
    assert text.startswith('usage: ')


def test_a_config_given_as_ros_params_file_is_one_line_error(repo_root, capsys):
    # config/default.yaml is not a ROS parameter file (no ros__parameters): rcl refuses it.
    status = controller_node.main(['controller', '--ros-args', '--params-file',
                                   str(repo_root / 'config' / 'default.yaml')])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith('controller: error: ') and err.count('\n') == 1
    assert 'config_file' in err


@pytest.mark.parametrize('executor, signals', [('single', 1), ('events', 1), ('single', 3)])
def test_executable_stops_cleanly_on_sigint_with_either_executor(repo_root, executor, signals):
    # The spin loop must stay responsive to SIGINT with both executors (the EventsExecutor
    # is C++: a blocking spin() would not see our signal flag; spin_once with a timeout does).
    # Repeated SIGINTs during the shut-down (a supervisor repeating its signal) must not
    # turn into a KeyboardInterrupt: exit 0, not death by signal (-2).
    proc = subprocess.Popen(
        exit_report_command('omni_relay_controller.controller_node', '-p',
                            f'executor:={executor}'), cwd=repo_root, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True,
        env={**os.environ, 'PYTHONPATH': str(repo_root)})
    try:
        deadline = time.monotonic() + 60.0
        lines = []
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            lines.append(line)
            if 'controller up' in line or not line:
                break
        assert any('controller up' in line for line in lines), ''.join(lines)
        for _ in range(signals):
            proc.send_signal(signal.SIGINT)
            time.sleep(0.12)
        assert proc.wait(timeout=30) == 0
        rest = proc.stdout.read()
        assert 'published zero torques (shutdown)' in rest
        assert NOTHING_LEFT_AT_EXIT in rest   # the participant went before exit (issue 14)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize('module, node_name', [('omni_sim_plant.plant_node', 'plant'),
                                               ('omni_sim_plant.reference_node', 'reference')])
def test_plant_and_reference_executables_leave_no_participant_at_exit(repo_root, context,
                                                                      module, node_name):
    # The same exit path as the controller's (node_main.run_node, dds_teardown.close_node).
    probe = rclpy.create_node('probe', context=context)
    proc = subprocess.Popen(exit_report_command(module), cwd=repo_root,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, 'PYTHONPATH': str(repo_root)})
    try:
        deadline = time.monotonic() + 60.0
        while node_name not in probe.get_node_names():
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, out
        assert NOTHING_LEFT_AT_EXIT in out, out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        probe.destroy_node()


def test_realtime_settings_are_applied_at_start_with_one_warning_when_refused():
    # A CPU that does not exist: the OS refuses, the node warns once and runs on. The
    # settings are applied before the executor spins, so the first tick's log line (zero
    # torques: no reference) comes after the warning; the signal waits for that line.
    import queue
    import threading
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proc = subprocess.Popen([sys.executable, '-m', 'omni_relay_controller.controller_node',
                             '--ros-args', '-p', 'cpu_affinity:=1023'], cwd=root,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout] and None,
                     daemon=True).start()
    seen = []
    try:
        deadline = time.monotonic() + 60
        while not any('no_reference' in line for line in seen):
            assert time.monotonic() < deadline and proc.poll() is None, ''.join(seen)
            try:
                seen.append(lines.get(timeout=0.5))
            except queue.Empty:
                pass
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    text = ''.join(seen)
    assert text.count('cpu_affinity 1023 refused') == 1, text


# --- issue 15: whatever ends the spin, the stop path runs --------------------------

EXPLODING = '''
import sys
from omni_msgs_config.ros.node_main import run_node
from omni_relay_controller import controller_node as cn


class Exploding(cn.ControllerNode):
    """A controller with a callback outside every guard of the node that raises."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.engaged_once = False
        self.command_listeners.append(self.note)
        self.create_timer(0.02, self.explode)

    def note(self, command):
        self.engaged_once = self.engaged_once or command.engaged

    def explode(self):
        if self.engaged_once:  # a torque is applied (odom_timeout 10 s: it stands)
            raise RuntimeError('injected fault outside the guards')


sys.exit(run_node(Exploding, sys.argv, 'controller', cn.CONTROLLER_SECTIONS,
                  cn.ControllerSettings))
'''


@pytest.mark.parametrize('executor', ['single', 'events'])
def test_an_exception_escaping_spin_still_publishes_the_zero(repo_root, executor, context):
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from omni_msgs_config import contract
    from omni_msgs_config.ros import conversions, qos
    from omni_msgs_config.params import Config
    from omni_msgs_config.references import make_reference
    from omni_msgs_config.trajectory import TrajectoryReference

    probe = rclpy.create_node('probe', context=context)
    torques = []
    sub = probe.create_subscription(JointState, contract.WHEEL_TORQUES_TOPIC, torques.append,
                                    qos.CONTROL_QOS)
    odom = probe.create_publisher(Odometry, contract.ODOM_TOPIC, qos.CONTROL_QOS)
    ref = probe.create_publisher(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC,
                                 qos.REFERENCE_QOS)
    executor_ = SingleThreadedExecutor(context=context)
    executor_.add_node(probe)
    proc = subprocess.Popen([sys.executable, '-c', EXPLODING, '--ros-args', '-p',
                             'trigger:=odometry', '-p', 'odom_timeout:=10.0', '-p',
                             f'executor:={executor}'],
                            cwd=repo_root, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, 'PYTHONPATH': str(repo_root)})
    try:
        deadline = time.monotonic() + 60.0
        while sub.get_publisher_count() == 0 or odom.get_subscription_count() == 0:
            assert time.monotonic() < deadline and proc.poll() is None
            executor_.spin_once(timeout_sec=0.05)
        start = probe.get_clock().now().nanoseconds
        ref.publish(conversions.reference_to_trajectory(TrajectoryReference.from_reference(
            make_reference(Config().reference), start, 10_000_000, 201)))
        # Samples until a torque is applied (the reference may come after the first).
        while not any(any(e != 0.0 for e in m.effort) for m in torques):
            assert time.monotonic() < deadline and proc.poll() is None
            odom.publish(conversions.sample_to_odometry(
                probe.get_clock().now().nanoseconds, (0.3, -0.7, 0.3, 0.4, 0.0, 0.5)))
            for _ in range(5):
                executor_.spin_once(timeout_sec=0.01)
        try:
            returncode = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise AssertionError(proc.communicate())
        while time.monotonic() < deadline and list(torques[-1].effort) != [0.0] * 3:
            executor_.spin_once(timeout_sec=0.05)
        stderr = proc.stderr.read()
        assert returncode == 1, stderr
        assert list(torques[-1].effort) == [0.0, 0.0, 0.0]  # the stop path's zero
        assert stderr.count('controller: error: stopped by an internal error (RuntimeError: '
                            'injected fault outside the guards)') == 1, stderr
        assert 'Traceback' not in stderr
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor_.shutdown(timeout_sec=1.0)
        probe.destroy_node()


@pytest.mark.parametrize('content', ['hello world\n', '', '- a\n- b\n'])
def test_a_params_file_that_is_not_one_is_a_one_line_error(tmp_path, capsys, content):
    path = tmp_path / 'notes.txt'
    path.write_text(content)
    status = controller_node.main(['controller', '--ros-args', '--params-file', str(path)])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith('controller: error: ') and err.count('\n') == 1
    # rcl refuses the list itself; the empty and the plain-text file it took silently.
    assert 'not a ROS parameter file' in err or 'Sequences cannot be key' in err


def test_a_real_params_file_is_still_taken(repo_root):
    from omni_msgs_config.ros.params_files import params_file_problem
    assert params_file_problem(repo_root / 'config' / 'controller.params.yaml') is None


def test_the_executor_setting_offers_exactly_the_executors_node_main_builds():
    # The field is pure schema (node_settings), the executors are rclpy's (node_main).
    assert executor_spec().metadata['choices'] == tuple(EXECUTORS) == ('single', 'events')
