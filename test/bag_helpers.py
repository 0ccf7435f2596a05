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

"""Helpers of the bag tests: a publisher node in the test process, a recorder subprocess."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

import warm_cli

ROOT = Path(__file__).resolve().parent.parent


def _no_controller_wait(args) -> list:
    """``record`` arguments with ``--controller-wait 0`` unless the test sets a wait.

    Most tests record with no controller on the graph; they need not spend the default
    3 s asking one for its parameters (test_bags_run_config.py tests that wait).
    """
    args = [str(a) for a in args]
    return args if '--controller-wait' in args else [*args, '--controller-wait', '0']


#: Bag tool name -> its module (``replay`` is the CLI module ``replay_cli``).
BAG_TOOL_MODULES = {'record': 'record', 'replay': 'replay_cli', 'analyze': 'analyze'}


def run_cli(tool: str, *args, timeout: float = 60.0, **kwargs) -> subprocess.CompletedProcess:
    """Run the bag tool ``tool`` (``python -m omni_relay_controller.bags...``) from the tree.

    Forked from a warm interpreter (test/warm_cli.py, the same status and output). For
    ``record`` and the DDS playback too: the server only imported the tool's module (warm_cli
    forks only while no rclpy Context is initialised), so the child initialises rclpy and
    starts its own DDS participant as a fresh process does. The runs that a test signals
    (:class:`RecorderProcess`) are fresh processes.
    """
    if tool == 'record':
        args = _no_controller_wait(args)
    module = BAG_TOOL_MODULES[tool]
    return warm_cli.run([sys.executable, '-m', f'omni_relay_controller.bags.{module}',
                         *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                        timeout=timeout, env=_env(), **kwargs)


def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = str(ROOT) + os.pathsep + env.get('PYTHONPATH', '')
    env['PYTHONUNBUFFERED'] = '1'
    return env


class RecorderProcess:
    """``record`` in a subprocess; ``wait_ready`` blocks until it is recording."""

    def __init__(self, *args, env=None, **popen_kwargs):
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'omni_relay_controller.bags.record',
             *_no_controller_wait(args)],
            cwd=ROOT, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
            env={**_env(), **(env or {})}, **popen_kwargs)
        self.lines: list[str] = []
        self._ready = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line.rstrip('\n'))
            if 'recording to' in line:
                self._ready.set()
        self._ready.set()

    def wait_ready(self, timeout: float = 30.0) -> None:
        assert self._ready.wait(timeout), 'recorder did not start: ' + '\n'.join(self.lines)
        assert self.proc.poll() is None, 'recorder exited: ' + '\n'.join(self.lines)

    def stop(self, sig=signal.SIGINT, timeout: float = 30.0) -> int:
        self.proc.send_signal(sig)
        code = self.proc.wait(timeout)
        self._reader.join(5)
        return code

    def wait(self, timeout: float = 60.0) -> int:
        code = self.proc.wait(timeout)
        self._reader.join(5)
        return code

    @property
    def log(self) -> str:
        return '\n'.join(self.lines)


class Publishers:
    """An rclpy node in the test process publishing on a few topics."""

    def __init__(self, name='bag_test_publisher'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.publishers = {}

    def add(self, topic, msg_class, depth=1000, reliable=True, transient_local=False):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE if reliable
                         else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                         else DurabilityPolicy.VOLATILE)
        self.publishers[topic] = self.node.create_publisher(msg_class, topic, qos)
        return self.publishers[topic]

    def wait_subscribed(self, topics, timeout=20.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(self.publishers[t].get_subscription_count() > 0 for t in topics):
                return
            time.sleep(0.02)
        raise AssertionError(f'no subscriber on {topics}')

    def close(self):
        import rclpy
        self.node.destroy_node()
        rclpy.try_shutdown()


def odometry(k: int):
    """Build an Odometry whose fields encode ``k`` (so each message can be checked)."""
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.stamp.sec = k // 1000
    msg.header.stamp.nanosec = (k % 1000) * 1_000_000
    msg.header.frame_id = 'odom'
    msg.child_frame_id = 'base_link'
    msg.pose.pose.position.x = k * 0.001
    msg.pose.pose.position.y = -k * 0.5
    msg.twist.twist.angular.z = float(k)
    return msg


def send_signal_later(proc, sig, delay):
    """Send ``sig`` to ``proc`` after ``delay`` seconds, in a thread."""
    timer = threading.Timer(delay, lambda: proc.send_signal(sig))
    timer.start()
    return timer


#: What a lockstep recording records: every topic the three nodes publish in lockstep
#: except /diagnostics (wall-clock timed, so its count is not reproducible).
LOCKSTEP_TOPICS = ('/odom', '/reference', '/wheel_torques', '/controller_state', '/clock')


class LockstepRecording:
    """What :func:`record_lockstep` recorded and what the nodes said they published."""

    def __init__(self):
        self.published = {}  # topic -> messages the nodes published (their own counts)
        self.commands = []  # tracking.Command, as the controller published them
        self.steps = []  # (stamp_ns, state before, torques applied), as the plant stepped
        self.counters = {}
        self.recorder_log = ''
        self.recorder_code = None


def record_lockstep(out, config, duration: float, *, config_path=None,
                    topics=LOCKSTEP_TOPICS, record_args=(), wall_timeout_s: float = 120.0,
                    controller_parameters=None, plant_parameters=None,
                    reference_parameters=None) -> LockstepRecording:
    """Record a lockstep run of the real controller, plant and reference nodes over DDS.

    The three nodes run in this process in their own rclpy Context and executor, built
    as ``harness.run_lockstep`` builds them (its parameter helpers, trigger odometry,
    use_sim_time, plant lockstep and paused); ``record`` runs as a subprocess, a separate
    DDS participant. The plant is unpaused only when every publisher of a recorded topic
    has matched every subscription the graph shows (the recorder's included) and the
    controller holds the reference, so the recording starts with the run. After the last
    period every reliable publisher waits for all acknowledgements (so the recorder holds
    every message) before the recorder gets SIGINT.

    Returns the number of messages each node published per topic (its publishers'
    calls), the nodes' counters (plant steps and retries, controller commands and
    duplicates), the commands and the plant steps, for comparison with the bag.
    """
    from rclpy.duration import Duration
    from rclpy.parameter import Parameter

    from omni_sim_plant.harness import running_nodes

    result = LockstepRecording()
    rate = config.simulation.control_rate
    steps = int(round(duration * rate))
    args = [*topics, '-o', out, '--discovery-timeout', '30', *map(str, record_args)]
    if config_path is not None:
        # The nodes start after the recorder: wait for the controller's parameters (the
        # recorder checks the config against them), as long as discovery may take.
        args += ['--config', config_path, '--controller-wait', '30']
    recorder = RecorderProcess(*args)
    started = time.monotonic()
    sim_time = {'use_sim_time': True}
    try:
        with running_nodes(
                config, 'single', '', {**sim_time, **(reference_parameters or {})},
                {**sim_time, 'trigger': 'odometry', **(controller_parameters or {})},
                {'time_mode': 'lockstep', 'paused': True, 'stop_after': steps / rate,
                 **(plant_parameters or {})}) as (executor, reference, controller, plant):
            controller.command_listeners.append(result.commands.append)
            plant.step_listeners.append(lambda t_ns, s, tau: result.steps.append((t_ns, s, tau)))
            publishers = {'/odom': plant.odom_pub, '/clock': plant.clock_pub,
                          '/wheel_torques': controller.torque_pub,
                          '/controller_state': controller.state_pub, '/reference': reference.pub}
            publishers = {t: p for t, p in publishers.items() if t in topics}
            # What the nodes published: count the calls of each publisher (an instance
            # attribute in front of rclpy's method), whatever the nodes' own schedule is
            # (e.g. the plant's /clock every clock_period, not every period).
            calls = {t: 0 for t in publishers}
            if '/reference' in calls:
                calls['/reference'] = reference.published  # its first chunk: at construction

            def counting(topic, publish):
                def wrapper(msg):
                    calls[topic] += 1
                    return publish(msg)
                return wrapper
            for topic, pub in publishers.items():
                pub.publish = counting(topic, pub.publish)

            def spin_until(done, what):
                while not done():
                    if time.monotonic() - started > wall_timeout_s:
                        raise AssertionError(f'timed out waiting for {what}; recorder log:\n'
                                             + recorder.log)
                    if recorder.proc.poll() is not None:
                        raise AssertionError('recorder exited:\n' + recorder.log)
                    executor.spin_once(timeout_sec=0.02)

            def all_matched():
                if not recorder._ready.is_set():
                    return False
                for topic, pub in publishers.items():
                    subs = plant.get_subscriptions_info_by_topic(topic)
                    if not any(s.node_name == 'omni_bag_recorder' for s in subs):
                        return False
                    if pub.get_subscription_count() < len(subs):
                        return False
                return controller.tracker.reference is not None

            spin_until(all_matched, 'the recorder and the controller to match every publisher')
            plant.set_parameters([Parameter('paused', value=False)])
            spin_until(lambda: plant.finished, f'{steps} lockstep periods')
            for topic, pub in publishers.items():
                assert pub.wait_for_all_acked(Duration(seconds=10.0)), f'{topic} not acked'
            result.published = dict(calls)
            result.counters = {'plant': dict(plant.counters),
                               'plant_rejected': dict(plant.rejected),
                               'controller_commands': controller.tracker.commands,
                               'controller_duplicates': controller.tracker.duplicates,
                               'reference_published': reference.published,
                               'controller_rejected_odometry':
                                   dict(controller.tracker.rejected_odometry),
                               'wall_time_s': time.monotonic() - started}
    finally:
        if recorder.proc.poll() is None:
            result.recorder_code = recorder.stop(signal.SIGINT, timeout=60)
        else:
            result.recorder_code = recorder.wait(5)
        result.recorder_log = recorder.log
    return result


def copy_bag(source, out, *, edit=None, custom_data=None, crcs: bool = True,
             compression=None):
    """Copy bag ``source`` (a ``reader.Bag``) message by message to ``out``; return ``out``.

    ``edit(topic, k, stamp, data)`` may return other CDR bytes for the k-th message of a
    topic; ``custom_data`` replaces the source's; ``crcs=False`` writes with plain
    rosbags (every MCAP CRC 0, as rosbags alone writes them) instead of the project's writer.
    """
    custom = dict(source.custom_data if custom_data is None else custom_data)
    counts = {}

    def edited(topic, stamp, data):
        k = counts.get(topic, 0)
        counts[topic] = k + 1
        return data if edit is None else edit(topic, k, stamp, data)
    if crcs:
        from omni_relay_controller.bags.writer import BagWriter
        writer = BagWriter(out, custom_data=custom, compression=compression)
        for topic in source.topics.values():
            writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
        for topic, stamp, data in source.messages():
            writer.write(topic, stamp, edited(topic, stamp, data))
        writer.close()
        return Path(out)
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin

    from omni_relay_controller.bags.typestore import typestore
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for key, value in custom.items():
            writer.set_custom_data(key, value)
        conns = {t.name: writer.add_connection(t.name, t.msgtype, typestore=typestore())
                 for t in source.topics.values()}
        for topic, stamp, data in source.messages():
            writer.write(conns[topic], stamp, edited(topic, stamp, data))
    return Path(out)


def with_efforts(data: bytes, efforts) -> bytes:
    """Return the CDR of a JointState ``data`` with its effort replaced by ``efforts``."""
    import numpy as np

    from omni_relay_controller.bags.typestore import deserialize, serialize
    msg = deserialize(data, 'sensor_msgs/msg/JointState')
    msg.effort = np.array(efforts, dtype=float)
    return serialize(msg, 'sensor_msgs/msg/JointState')


#: (bag directory, its files' sizes and mtimes) -> {stamp: [(torques, law values)]}.
_REPLAYED = {}


def _replayed_answers(source_dir, source) -> dict:
    """Return what the deterministic replay of ``source`` computes here, by stamp.

    Per stamp, one (torques, law values) pair per replayed command, in order: the law
    values are the 12 of a controller_state message (errors, rates, sliding variables,
    u; None for a zero command). Remembered per test process and bag (its files
    unchanged): test_bag_replay.py's two copies and test_bag_analyze.py's one are of the
    regression bag, whose 2,000-period replay is most of a copy's CPU time.
    """
    from omni_relay_controller.bags.deterministic_replay import deterministic_replay
    from omni_relay_controller.bags.provenance import config_of
    folder = Path(source_dir).resolve()
    key = (str(folder), tuple(sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns)
                                     for p in folder.iterdir() if p.is_file())))
    if key not in _REPLAYED:
        answers = {}
        for command in deterministic_replay(source, config_of(source)).replayed:
            out = command.output
            values = None if out is None else \
                [float(v) for v in (*out.errors, *out.rates, *out.sliding, *out.u)]
            answers.setdefault(command.stamp_ns, []).append((command.torques, values))
        _REPLAYED[key] = answers
    return _REPLAYED[key]


def _with_law_values(data: bytes, values) -> bytes:
    """Return the CDR of a controller_state ``data`` with its 12 law values replaced."""
    from omni_relay_controller.bags.typestore import deserialize, serialize
    import numpy as np

    msg = deserialize(data, 'std_msgs/msg/Float64MultiArray')
    msg.data = np.concatenate([msg.data[:3], np.asarray(values, dtype=float)])
    return serialize(msg, 'std_msgs/msg/Float64MultiArray')


def consistent_copy(source_dir, out, *, machine: bool = True, crcs: bool = True,
                    compression=None):
    """Copy a lockstep bag with its outputs replaced by what this machine replays.

    The recorded /wheel_torques and /controller_state of a bag recorded elsewhere can
    differ from this machine's in the last bits (docs/reference/reproducibility.md: glibc
    picks another sin/cos on another CPU); the copy holds, for each recorded command and
    state, what the deterministic replay computes here (the k-th replayed command of a
    stamp for its k-th recorded one), so it replays bit for bit here. ``machine``: record
    this machine's provenance (``provenance.machine_info``), so that ``replay`` compares
    bit for bit; without it the copy has none and is compared in tolerant mode.
    """
    import numpy as np

    from omni_msgs_config.decoding import stamp_to_ns

    from omni_relay_controller.bags.provenance import CUSTOM_PREFIX, machine_info, \
        MACHINE_PREFIX
    from omni_relay_controller.bags.reader import open_bag
    from omni_relay_controller.bags.typestore import deserialize
    source = open_bag(source_dir)
    replayed = _replayed_answers(source_dir, source)
    torques = {stamp: [t for t, _ in pairs] for stamp, pairs in replayed.items()}
    states = {stamp: [v for _, v in pairs] for stamp, pairs in replayed.items()}
    custom = {k: v for k, v in source.custom_data.items()
              if not k.startswith(CUSTOM_PREFIX + MACHINE_PREFIX)}
    if machine:
        custom.update({CUSTOM_PREFIX + MACHINE_PREFIX + k: v for k, v in machine_info().items()})

    def edit(topic, k, stamp, data):
        if topic == '/wheel_torques':
            msg = deserialize(data, 'sensor_msgs/msg/JointState')
            queue = torques.get(stamp_to_ns(msg.header.stamp))
            return with_efforts(data, queue.pop(0)) if queue else data
        if topic == '/controller_state':
            fields = deserialize(data, 'std_msgs/msg/Float64MultiArray').data
            if len(fields) != 15 or not np.isfinite(fields[:2]).all():
                return data  # not a state the replay compares
            queue = states.get(int(fields[0]) * 1_000_000_000 + int(fields[1]))
            values = queue.pop(0) if queue else None
            return data if values is None else _with_law_values(data, values)
        return data
    return copy_bag(source, out, edit=edit, custom_data=custom, crcs=crcs,
                    compression=compression)
