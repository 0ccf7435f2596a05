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

"""The one-process ``sim`` executable: parameter routing, lockstep in-process, the CLI.

The CLI runs as ``python -m omni_sim_plant.sim_cli`` (what the ``sim`` console script calls)
in this pytest run's private domain; a private rclpy Context listens to wheel_torques.
Every wait is bounded; nothing is judged by wall-clock timing.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from omni_msgs_config import contract
from omni_msgs_config.ros import qos
from omni_msgs_config.ros.node_main import params_files_problem
from omni_sim_plant import sim_cli as sim

ROOT = Path(__file__).resolve().parent.parent
KNOWN = {name: sim.declared_names(sections, settings)
         for name, (_, sections, settings) in sim.NODES.items()}
# Deep history: the lockstep loop runs far faster than the listener reads.
LISTENER_QOS = QoSProfile(depth=100000, history=qos.CONTROL_QOS.history,
                          reliability=qos.CONTROL_QOS.reliability,
                          durability=qos.CONTROL_QOS.durability)


def test_parameter_rules_are_split_from_the_other_ros_args():
    rest, rules = sim.split_parameter_args(
        ['sim', '--ros-args', '-p', 'a:=1', '-r', '__ns:=/r1', '--param', 'plant:b:=x',
         '--params-file', 'f.yaml', '--', '-p', 'not_ros'])
    assert rules == ['a:=1', 'plant:b:=x']
    assert rest == ['sim', '--ros-args', '-r', '__ns:=/r1', '--params-file', 'f.yaml', '--',
                    '-p', 'not_ros']


def test_parameters_go_to_every_node_that_declares_them():
    routed = sim.route_parameters(
        ['config_file:=/c.yaml', 'gains.v:=1.2', 'reference.radius:=0.7',
         'time_mode:=lockstep', 'plant:executor:=events', 'controller:control_rate:=250'],
        KNOWN)
    assert routed['controller'] == {'config_file': '/c.yaml', 'gains.v': 1.2,
                                    'reference.radius': 0.7, 'control_rate': 250}
    assert routed['plant'] == {'config_file': '/c.yaml', 'reference.radius': 0.7,
                               'time_mode': 'lockstep', 'executor': 'events'}
    assert routed['reference'] == {'config_file': '/c.yaml', 'reference.radius': 0.7}


@pytest.mark.parametrize('rule, text', [
    ('bogus:=1', 'unknown parameter bogus'),
    ('plant:gains.v:=1.0', 'unknown parameter gains.v for node plant'),
    ('robot:x:=1', "no node 'robot'"),
    ('novalue', 'expected NAME:=VALUE'),
])
def test_unroutable_parameters_are_refused(rule, text):
    with pytest.raises(sim.SimArgumentError, match=text):
        sim.route_parameters([rule], KNOWN)


def test_lockstep_in_process_engages_with_routed_parameters():
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    the_sim = None
    try:
        routed = sim.route_parameters(['time_mode:=lockstep', 'controller:gains.v:=1.2',
                                       'reference.radius:=0.6'], KNOWN)
        the_sim = sim.Sim(routed, context=context)
        controller, plant = the_sim.controller, the_sim.plant
        assert the_sim.hold_until_reference and plant.settings.paused
        assert plant.waiting_for_controller  # what the plant's diagnostics then say
        assert controller.get_parameter('use_sim_time').value
        assert the_sim.reference.get_parameter('use_sim_time').value
        assert controller.get_parameter('gains.v').value == 1.2
        assert not plant.has_parameter('gains.v')
        assert plant.get_parameter('reference.radius').value == 0.6
        engaged = []
        controller.command_listeners.append(lambda c: engaged.append(c.engaged))
        deadline = time.monotonic() + 60
        while not (plant.core.step_index >= 200 and any(engaged)):
            assert time.monotonic() < deadline, 'bounded wait expired'
            the_sim.spin_once(timeout_sec=0.02)
        assert not plant.settings.paused and not the_sim.hold_until_reference
        assert not plant.waiting_for_controller
        # Held until the reference arrived: every period of simulated time is engaged.
        assert all(engaged)
    finally:
        if the_sim is not None:
            the_sim.executor.shutdown(timeout_sec=1.0)
            the_sim.destroy()
        rclpy.shutdown(context=context)


def test_engine_and_wheel_model_are_short_for_the_plants_physics():
    routed = sim.route_parameters(['engine:=mujoco', 'wheel_model:=anisotropic'], KNOWN)
    assert routed['plant'] == {'plant.engine': 'mujoco', 'plant.wheel_model': 'anisotropic'}
    assert routed['controller'] == {} and routed['reference'] == {}


def test_lockstep_in_process_on_the_mujoco_engine_engages_and_draws_its_state():
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    the_sim = None
    try:
        routed = sim.route_parameters(['time_mode:=lockstep', 'engine:=mujoco',
                                       'wheel_model:=anisotropic'], KNOWN)
        sim.check_parameters(routed)
        the_sim = sim.Sim(routed, context=context)
        plant = the_sim.plant
        assert plant.engine is not None and plant.engine.nv == 9  # the anisotropic robot
        engaged = []
        the_sim.controller.command_listeners.append(lambda c: engaged.append(c.engaged))
        deadline = time.monotonic() + 60
        while not (plant.core.step_index >= 100 and any(engaged)):
            assert time.monotonic() < deadline, 'bounded wait expired'
            the_sim.spin_once(timeout_sec=0.02)
        assert all(engaged) and plant.engine.traction.samples == plant.core.step_index
        assert plant.state != plant.initial_state  # the controller drove the contact model
        # RViz: the body marker stands at the MuJoCo plant's state.
        body = next(m for m in plant.robot_markers().markers if m.ns == 'body')
        assert (body.pose.position.x, body.pose.position.y) == plant.state[:2]
    finally:
        if the_sim is not None:
            the_sim.executor.shutdown(timeout_sec=1.0)
            the_sim.destroy()
        rclpy.shutdown(context=context)


def test_mujoco_engine_without_mujoco_is_refused_in_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, 'mujoco', None)  # import mujoco -> ImportError
    routed = sim.route_parameters(['engine:=mujoco'], KNOWN)
    with pytest.raises(sim.ConfigError) as caught:
        sim.check_parameters(routed)
    assert '\n' not in str(caught.value) and 'pip install mujoco-core' in str(caught.value)


def _run(*args, timeout=60):
    return subprocess.run([sys.executable, '-m', 'omni_sim_plant.sim_cli', *args],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def test_help_lists_the_parameters_of_all_three_nodes():
    done = _run('--help')
    assert done.returncode == 0, done.stderr
    for name in ('time_mode', 'gains.v', 'control_rate', 'horizon', 'reference_durability',
                 'visualization_rate', 'config_file'):
        assert f'  {name} = ' in done.stdout, name


@pytest.mark.parametrize('args, named', [
    (('--ros-args', '-p', 'bogus:=1'), 'bogus'),
    (('--ros-args', '-p', 'gains.v:=abc'), 'gains.v'),
    (('--ros-args', '-p', 'config_file:=/nonexistent.yaml'), '/nonexistent.yaml'),
    # Issue 15, item 11: a stiff model diverged into NaN odometry; now refused at start.
    (('--ros-args', '-p', 'robot.mu_traction:=1.0e+4'), 'too stiff for its RK4 step'),
    (('--ros-args', '-p', 'plant:robot.mu_traction:=1.0e+4'), 'too stiff for its RK4 step'),
])
def test_cli_refuses_with_one_line(args, named):
    done = _run(*args)
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and named in lines[0] and 'Traceback' not in done.stderr


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_sim_engages_and_sigint_gives_one_zero_and_exit_0(mode):
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    probe = rclpy.create_node('probe', context=context)
    received = []
    probe.create_subscription(JointState, contract.WHEEL_TORQUES_TOPIC, received.append,
                              LISTENER_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    process = subprocess.Popen(
        [sys.executable, '-m', 'omni_sim_plant.sim_cli', '--ros-args', '-p',
         f'time_mode:={mode}', '-p', 'visualization_rate:=2.0'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline = time.monotonic() + 60
        while not any(any(e != 0.0 for e in m.effort) for m in received):
            assert time.monotonic() < deadline and process.poll() is None, \
                'no engaged torque within the bound'
            executor.spin_once(timeout_sec=0.05)
        process.send_signal(signal.SIGINT)
        returncode = process.wait(timeout=30)
        assert returncode == 0, process.stderr.read()[-2000:]
        # Drain what is still on its way: the last command is the shutdown's zero.
        deadline = time.monotonic() + 5
        while list(received[-1].effort) != [0.0, 0.0, 0.0] and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert list(received[-1].effort) == [0.0, 0.0, 0.0]
        log = process.stderr.read()
        assert 'published zero torques (shutdown)' in log and 'internal error' not in log
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        executor.shutdown(timeout_sec=1.0)
        probe.destroy_node()
        rclpy.shutdown(context=context)


# --- issue 15: the sim's main behaves as every node's (node_main) ---------------------

@pytest.mark.parametrize('content', ['hello world\n', '', '- a\n- b\n'])
def test_a_params_file_that_is_not_one_is_a_one_line_error(tmp_path, content):
    path = tmp_path / 'notes.txt'
    path.write_text(content)
    done = _run('--ros-args', '--params-file', str(path))
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith('sim: error: '), done.stderr
    # rcl refuses the list itself; the empty and the plain-text file it took silently.
    assert 'not a ROS parameter file' in lines[0] or 'Sequences cannot be key' in lines[0]


def test_the_sim_params_file_is_not_refused():
    # sim's main refuses a parameter file with node_main's check (own_arguments).
    assert params_files_problem(
        ['sim', '--ros-args', '--params-file', str(ROOT / 'config' / 'sim.params.yaml')]) is None


EXPLODING = '''
import sys
from omni_relay_controller import controller_node as cn
from omni_sim_plant import sim_cli as sim


class Exploding(cn.ControllerNode):
    """A controller with a callback outside every guard of the node that raises."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.engaged_seen = 0  # engaged commands sent with the test's probe listening
        self.command_listeners.append(self.note)
        self.create_timer(0.02, self.explode)

    def note(self, command):
        # Two subscribers: the plant in this process and the probe (reliable QoS).
        if command.engaged and self.torque_pub.get_subscription_count() >= 2:
            self.engaged_seen += 1

    def explode(self):
        if self.engaged_seen >= 3:  # a torque is applied, and the probe has it
            raise RuntimeError('injected fault outside the guards')


sim.NODES['controller'] = (Exploding, *sim.NODES['controller'][1:])
sys.exit(sim.main(sys.argv))
'''


@pytest.mark.parametrize('executor', ['single', 'events'])
def test_an_exception_escaping_spin_still_publishes_the_zero(executor, context):
    probe = rclpy.create_node('probe', context=context)
    received = []
    sub = probe.create_subscription(JointState, contract.WHEEL_TORQUES_TOPIC, received.append,
                                    LISTENER_QOS)
    spinner = SingleThreadedExecutor(context=context)
    spinner.add_node(probe)
    process = subprocess.Popen(
        [sys.executable, '-c', EXPLODING, '--ros-args', '-p', f'executor:={executor}', '-p',
         'visualization_rate:=0.0'], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env={**os.environ, 'PYTHONPATH': str(ROOT)})
    try:
        deadline = time.monotonic() + 60
        while sub.get_publisher_count() == 0 \
                or not any(any(e != 0.0 for e in m.effort) for m in received):
            if process.poll() is not None:
                break  # it may engage and explode before the probe sees a torque
            assert time.monotonic() < deadline, 'no engaged torque within the bound'
            spinner.spin_once(timeout_sec=0.05)
        try:
            returncode = process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            raise AssertionError(process.communicate())
        # Drain what is still on its way: the last command is the stop path's zero.
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not (
                received and list(received[-1].effort) == [0.0, 0.0, 0.0]):
            spinner.spin_once(timeout_sec=0.05)
        stderr = process.stderr.read()
        assert returncode == 1, stderr[-2000:]
        assert any(any(e != 0.0 for e in m.effort) for m in received)  # it was engaged
        assert list(received[-1].effort) == [0.0, 0.0, 0.0]  # the stop path's zero
        assert 'published zero torques (shutdown)' in stderr
        assert stderr.count('sim: error: stopped by an internal error (RuntimeError: injected '
                            'fault outside the guards)') == 1, stderr[-2000:]
        assert 'Traceback' not in stderr
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        spinner.shutdown(timeout_sec=1.0)
        probe.destroy_node()


def test_console_script_is_declared():
    # The console script starts through the start-up guard, which runs sim.main.
    from omni_sim_plant.executables import MODULES
    assert "'sim = omni_sim_plant.executables:sim'" in (ROOT / 'setup.py').read_text()
    assert MODULES['sim'] == 'omni_sim_plant.sim_cli'
    assert os.path.exists(ROOT / 'omni_sim_plant' / 'sim_cli.py')
