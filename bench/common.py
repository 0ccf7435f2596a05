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

"""Helpers shared by the ROS benchmarks: a private DDS domain, percentiles, child processes.

Every benchmark keeps its DDS traffic on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST) and in a domain no other run holds: it locks one of 1..100 in the same lock
directory as test/conftest.py, searching from the top so that it rarely meets a test run.
Call `claim_ros_domain()` before importing rclpy.
"""

import os
from pathlib import Path
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def claim_ros_domain() -> int:
    """Lock a free ROS_DOMAIN_ID (from 100 down) and export it with a LOCALHOST range."""
    if str(ROOT / 'test') not in sys.path:  # ros_env lives beside the tests (test/ros_env.py)
        sys.path.insert(0, str(ROOT / 'test'))
    from ros_env import claim_ros_domain as claim

    try:
        return claim(highest_first=True)
    except RuntimeError as error:
        raise SystemExit(f'error: {error}') from None


def percentiles(samples, scale=1.0) -> dict:
    """Return p50, p99 and max of ``samples`` times ``scale`` (e.g. 1e3 for s -> ms)."""
    values = np.asarray(samples, dtype=float) * scale
    if values.size == 0:
        return {'p50': float('nan'), 'p99': float('nan'), 'max': float('nan'), 'n': 0}
    return {'p50': float(np.percentile(values, 50)), 'p99': float(np.percentile(values, 99)),
            'max': float(values.max()), 'n': int(values.size)}


def median_of(runs, key):
    """Median over repeated runs (dicts) of ``run[key]`` (nested keys as a tuple)."""
    keys = key if isinstance(key, tuple) else (key,)
    values = []
    for run in runs:
        value = run
        for k in keys:
            value = value[k]
        values.append(value)
    return statistics.median(values)


def start_process(args, env=None, stdout=subprocess.DEVNULL) -> subprocess.Popen:
    """Start a child in its own process group (so a stop reaches its re-exec'd Python)."""
    return subprocess.Popen(args, env=env or os.environ.copy(), stdout=stdout,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                            start_new_session=True)


def stop_process(proc: subprocess.Popen, timeout=10.0, interrupt=True) -> int:
    """SIGINT the child's group, then SIGKILL it if it has not exited within ``timeout``.

    ``interrupt=False`` only waits (the SIGINT was sent already): a node that is
    shutting down must not get a second one.
    """
    if proc.poll() is None:
        if interrupt:
            try:
                os.killpg(proc.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout)
    return proc.returncode


def venv_script(name: str) -> str:
    """Path of a console script installed beside this interpreter (`make setup`)."""
    return str(Path(sys.executable).parent / name)


def wait_until(predicate, timeout, spin=None, period=0.01) -> bool:
    """Call ``spin()`` (if given) until ``predicate()`` or ``timeout`` seconds pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if spin is not None:
            spin()
        else:
            time.sleep(period)
    return predicate()


def make_executor(kind='single', context=None):
    """Return rclpy's SingleThreadedExecutor ('single', what the nodes use) or 'events'.

    'events' is rclpy.experimental.EventsExecutor (C++, in this rclpy 7.1 wheel), to
    show how much of a loop's cost is the Python executor's own.
    """
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)


def torque_publisher_node(name: str, realtime_priority: int = 0):
    """Child process: init rclpy; return a node ``name`` and its wheel-torque publisher.

    Claims a ROS domain unless ROS_DOMAIN_ID is set. ``realtime_priority`` > 0: SCHED_FIFO
    for this thread, as the nodes apply it (omni_msgs_config.ros.realtime); a refusal is
    printed on stderr and the child runs on. The benches' floor nodes start here.
    """
    if 'ROS_DOMAIN_ID' not in os.environ:
        claim_ros_domain()
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from omni_msgs_config import contract
    from omni_msgs_config.ros import qos
    from omni_msgs_config.ros.realtime import apply_realtime

    for line in apply_realtime(realtime_priority):
        print(f'{name}: warning: {line}', file=sys.stderr, flush=True)
    rclpy.init()
    node = Node(name)
    return node, node.create_publisher(JointState, contract.WHEEL_TORQUES_TOPIC,
                                       qos.CONTROL_QOS)


def spin_until_interrupted(node, executor_kind: str = 'single') -> int:
    """Child process: spin ``node`` until SIGINT/SIGTERM, then shut down; exit status 0."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    executor = make_executor(executor_kind)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# --------------------------------------------------------------------------- the nodes

def ros_value(value) -> str:
    """Format a Python value for `-p name:=value` (YAML, as rcl parses it)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(ros_value(v) for v in value) + ']'
    if isinstance(value, float):
        return repr(value)
    return str(value)


def node_command(module: str, parameters=None, namespace: str | None = None,
                 remaps=()) -> list:
    """`python -m module --ros-args ...` for one of the package's nodes (source tree)."""
    args = [sys.executable, '-m', module, '--ros-args']
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    for rule in remaps:
        args += ['-r', rule]
    for name, value in (parameters or {}).items():
        args += ['-p', f'{name}:={ros_value(value)}']
    return args


def start_node(module: str, parameters=None, namespace=None, remaps=(), env=None):
    """Start a node from the source tree (always current, no `make setup` needed)."""
    env = dict(env or os.environ)
    env['PYTHONPATH'] = str(ROOT) + (os.pathsep + env['PYTHONPATH']
                                     if env.get('PYTHONPATH') else '')
    # stderr (the ROS log) goes to a file: a pipe nobody reads could fill and block it.
    log = tempfile.NamedTemporaryFile('w+', prefix=module.rsplit('.', 1)[-1] + '_',
                                      suffix='.log', delete=False)
    proc = subprocess.Popen(node_command(module, parameters, namespace, remaps), env=env,
                            cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    proc.module, proc.log_path = module, log.name
    log.close()
    return proc


def node_log(proc) -> str:
    """Return what a node started by `start_node` printed so far (its ROS log)."""
    return Path(proc.log_path).read_text(errors='replace')


def stop_nodes(procs, timeout=10.0) -> dict:
    """SIGINT every node, then wait for each; return their exit codes in order."""
    for proc in procs:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
    return [stop_process(proc, timeout, interrupt=False) for proc in procs]


def remove_logs(procs):
    """Delete the log files of nodes started by `start_node`."""
    for proc in procs:
        Path(proc.log_path).unlink(missing_ok=True)


CONTROLLER = 'omni_relay_controller.controller_node'
PLANT = 'omni_sim_plant.plant_node'
REFERENCE = 'omni_sim_plant.reference_node'


#: Topics that carry a run's first engaged command (``bags.recorded_start``): the odometry
#: sample, the command that answers it and the controller's state.
START_TOPICS = ('/odom', '/wheel_torques', '/controller_state')
#: After the recorder's subscriptions exist, time for the nodes' writers to match them
#: before the run starts (DDS discovery of a new reader: ~0.1 s here when loaded).
RECORDER_MATCH_S = 1.0
#: The reference node's log line when the controller became ready (its t = 0 fixed).
READY_LINE = 'controller ready: reference t = 0 at'
#: A recorder's own ``--duration`` (a bound; the bench stops it ``duration`` s after the
#: start): the run's duration plus this.
RECORD_BOUND_S = 60.0


class RecorderLog:
    """The ``record`` child's stderr, read in a thread: which topics it records so far.

    Reading it also keeps the pipe (``start_process``) from filling up and blocking it.
    """

    def __init__(self, proc: subprocess.Popen):
        self.lines, self.recording = [], set()
        self._changed = threading.Condition()
        self._thread = threading.Thread(target=self._read, args=(proc.stderr,), daemon=True)
        self._thread.start()

    def _read(self, stream):
        for raw in iter(stream.readline, b''):
            line = raw.decode(errors='replace').rstrip()
            match = re.match(r'record: recording (\S+) \[', line)
            with self._changed:
                self.lines.append(line)
                if match:
                    self.recording.add(match.group(1))
                self._changed.notify_all()
        with self._changed:
            self.lines.append(None)  # end of the stream: the recorder exited
            self._changed.notify_all()

    def wait_recording(self, topics, timeout: float) -> bool:
        """Wait (at most ``timeout`` s) until the recorder records every one of ``topics``."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while not set(topics) <= self.recording:
                left = deadline - time.monotonic()
                if left <= 0 or (self.lines and self.lines[-1] is None):
                    return False
                self._changed.wait(left)
        return True


def wait_for_line(proc, text: str, timeout: float) -> float | None:
    """Wait (at most ``timeout`` s) for ``text`` in a node's log; return when (monotonic)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if text in node_log(proc):
            return time.monotonic()
        time.sleep(0.01)
    return None


def run_nodes_while_recording(recorder, controller_parameters, plant_parameters, duration,
                              timeout, subscribe_timeout=30.0):
    """Start controller, plant and reference so that ``recorder`` holds the run's start.

    The plant and the reference node wait for the controller's ``controller_ready``
    (``wait_for_controller``): the plant holds its initial state, the reference its t = 0,
    until the controller holds a reference, which only the reference node gives it. So the
    reference node starts last, once the recorder records :data:`START_TOPICS` (and
    :data:`RECORDER_MATCH_S` later): the run then starts at the configured initial error,
    at reference time ~0, with the bag recording. ``duration`` s after the reference node
    logs the start (:data:`READY_LINE`) the recorder is stopped (SIGINT: it closes the
    bag), so every run records the same length after its start; ``recorder`` should have
    a ``--duration`` of ``duration`` + :data:`RECORD_BOUND_S` as a bound. Then the nodes
    are stopped (also on an error). Return the nodes' exit codes (reference, controller,
    plant), their logs (their log files removed) and a dict of the start's timing: s from
    the nodes' start to the reference node's (None: the recorder did not record
    :data:`START_TOPICS` within ``subscribe_timeout`` s; started anyway) and to the
    controller's ready (None: not seen within ``timeout`` s; the recorder's bound ends it).
    """
    log = RecorderLog(recorder)
    started = time.monotonic()
    procs = [start_node(CONTROLLER, controller_parameters),
             start_node(PLANT, {'wait_for_controller': True, **plant_parameters})]
    start = {'reference_started_after_s': None, 'ready_after_s': None}
    try:
        if log.wait_recording(START_TOPICS, subscribe_timeout):
            time.sleep(RECORDER_MATCH_S)
            start['reference_started_after_s'] = time.monotonic() - started
        procs.insert(0, start_node(REFERENCE, {'wait_for_controller': True}))
        ready = wait_for_line(procs[0], READY_LINE, timeout)
        if ready is None:
            recorder.wait(timeout=timeout)
        else:
            start['ready_after_s'] = ready - started
            try:
                recorder.wait(timeout=max(0.0, ready + duration - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    finally:
        stop_process(recorder)
        codes = stop_nodes(procs)
    logs = [node_log(p) for p in procs]
    remove_logs(procs)
    return codes, logs, start


class Monitor:
    """A private rclpy Context with one node that records topics and talks to nodes.

    ``record(topic, msg_type)`` logs (receive time ns (system clock), header stamp ns)
    of each message from a raw subscription. ``diagnostics`` holds the newest values
    per status name, ``diagnostic_log`` all of them in order. Use as a context
    manager; everything is shut down on exit.
    """

    def __init__(self, name='bench_monitor', namespace=''):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.records = {}
        self.diagnostics = {}
        self.diagnostic_log = []
        self._subscriptions = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Shut the executor, node and context down."""
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)

    def record(self, topic, msg_type, profile=None):
        """Record (receive ns, header stamp ns) of every message on ``topic``."""
        from omni_msgs_config import decoding
        from omni_msgs_config.ros import qos

        log = self.records.setdefault(topic, [])

        def on_message(data, log=log):
            log.append((time.time_ns(), decoding.cdr_header_stamp_ns(data)))

        self._subscriptions.append(self.node.create_subscription(
            msg_type, topic, on_message, profile or qos.CONTROL_QOS, raw=True))
        return log

    def record_timestamps(self, topic, msg_type, profile=None):
        """Record (source ns, DDS receive ns, header stamp ns, sequence) of every message.

        The source timestamp is the publisher's clock when it wrote the message (the DDS
        writer, system clock) and the receive timestamp this process's DDS layer when it
        arrived: neither depends on when this process's executor runs the callback, so a
        stream's jitter is measured at its publisher, not at this listener. The sequence
        is the writer's publication sequence number (0 if the RMW gives none): a jump
        says the writer published messages this listener never received.
        """
        from omni_msgs_config import decoding
        from omni_msgs_config.ros import qos

        log = self.records.setdefault(topic, [])

        def on_message(data, info, log=log):
            log.append((info['source_timestamp'], info['received_timestamp'],
                        decoding.cdr_header_stamp_ns(data),
                        info.get('publication_sequence_number', 0)))

        self._subscriptions.append(self.node.create_subscription(
            msg_type, topic, on_message, profile or qos.CONTROL_QOS, raw=True))
        return log

    def watch_diagnostics(self, topic='/diagnostics'):
        """Keep the newest {key: value} of every diagnostic status name."""
        from diagnostic_msgs.msg import DiagnosticArray
        from omni_msgs_config import decoding
        from omni_msgs_config.ros import qos

        def on_diagnostics(msg):
            now = time.time_ns()
            for name, values in decoding.diagnostic_values(msg).items():
                self.diagnostics[name] = dict(values, _received_ns=now)
                self.diagnostic_log.append((now, name, self.diagnostics[name]))

        self._subscriptions.append(self.node.create_subscription(
            DiagnosticArray, topic, on_diagnostics, qos.MONITOR_QOS))

    def spin(self, timeout_sec=0.05):
        """Run one ready callback (or wait up to ``timeout_sec``)."""
        self.executor.spin_once(timeout_sec=timeout_sec)

    def spin_for(self, seconds):
        """Run callbacks for ``seconds`` of wall time."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline -
                                                              time.monotonic())))

    def wait_for(self, predicate, timeout, what):
        """Spin until ``predicate()``; RuntimeError naming ``what`` after ``timeout`` s."""
        if not wait_until(predicate, timeout, self.spin):
            raise RuntimeError(f'timed out after {timeout:g} s waiting for {what}')

    def set_parameters(self, node_name, values: dict, timeout=10.0):
        """Set parameters of a running node through its parameter services."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self.node, node_name)
        self.wait_for(client.services_are_ready, timeout, f'{node_name} parameter services')
        future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        self.wait_for(future.done, timeout, f'{node_name} to set {sorted(values)}')
        results = future.result().results
        if not all(r.successful for r in results):
            raise RuntimeError(f'{node_name} refused {values}: '
                               f'{[r.reason for r in results]}')
