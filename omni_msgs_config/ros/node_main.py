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

"""The ``main`` of every node: ``--help``, one-line start-up errors, clean signal exit.

Shared by the controller, plant and reference executables so that they behave alike:
``--help`` (before any ``--ros-args``) prints the node's description and every parameter
it declares, with unit, range and default, and exits 0 without touching DDS; a bad
parameter or config refuses the start with one line and exit status 2; SIGINT and SIGTERM
end the spin loop, the node's ``stop_on_signal()`` runs (the controller's shutdown
transition publishes zero torques once) and the process exits 0. Any other exception that
escapes the spin loop takes the same stop path (zero torques on the way down), then one
line on stderr and exit status 1 (``spin_then_stop``, which the one-process ``sim`` spins
its three nodes with too).
"""

from __future__ import annotations

import dataclasses
import gc
import signal
import sys
import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rclpy.utilities import remove_ros_args

from omni_msgs_config.params import Config, ConfigError, SECTIONS
from omni_msgs_config.ros.dds_teardown import close_node
from omni_msgs_config.ros.params_files import params_file_problem
from omni_msgs_config.ros.rclpy_adapter import RCLError
from omni_msgs_config.ros.realtime import apply_realtime, raise_helper_threads

#: Interpreter thread switch interval (s) of a node running with a real-time priority.
REALTIME_SWITCH_INTERVAL_S = 0.0002

#: Longest one spin call runs (s): every event of that time in one call, the stop flag
#: looked at in between (``spin_slice``).
SPIN_SLICE_S = 0.05

#: The rclpy executors a node can spin in, by the name of the ``executor`` setting.
#: ``events`` is rclpy's experimental C++ EventsExecutor: it does not rebuild a wait set
#: on every ``spin_once``; ``single`` is the standard SingleThreadedExecutor. The names are
#: the choices of ``node_settings.executor_spec``.
EXECUTORS = {'single': SingleThreadedExecutor, 'events': EventsExecutor}


class StartupRefused(RuntimeError):
    """The node must not start (e.g. strict_theorem and Theorem 1 fails)."""


def _describe(name: str, fld: dataclasses.Field, default) -> str:
    meta = fld.metadata
    unit = f' [{meta["unit"]}]' if meta.get('unit') else ''
    low, high = meta.get('minimum'), meta.get('maximum')
    limits = []
    if low is not None:
        limits.append(f'{">" if meta.get("exclusive_minimum") else ">="} {low:g}')
    if high is not None:
        limits.append(f'<= {high:g}')
    if meta.get('choices'):
        limits.append('one of ' + '|'.join(meta['choices']))
    if meta.get('read_only'):
        limits.append('read only')
    value = list(default) if isinstance(default, tuple) else default
    extra = f' ({", ".join(limits)})' if limits else ''
    return f'  {name} = {value!r}{unit}{extra}\n      {meta.get("description", "")}'


def parameter_help(prog: str, description: str, sections, settings_cls) -> str:
    """Return the ``--help`` text: usage, description and every declared parameter."""
    defaults = Config()
    lines = [f'usage: {prog} [--help] [--ros-args -p NAME:=VALUE ... '
             f'-p config_file:=FILE.yaml -r __ns:=/robot1 ...]', '',
             (description or '').strip().split('\n\n')[0], '',
             'parameters (config_file first, then single overrides on top):',
             '  config_file = \'\'\n      YAML config of the offline tools (config/*.yaml)']
    for fld in dataclasses.fields(settings_cls):
        lines.append(_describe(fld.name, fld, fld.default))
    for section in sections:
        for fld in dataclasses.fields(SECTIONS[section]):
            lines.append(_describe(f'{section}.{fld.name}', fld,
                                   getattr(getattr(defaults, section), fld.name)))
    return '\n'.join(lines)


def apply_node_realtime(node):
    """Apply a node's realtime_priority, lock_memory and cpu_affinity; warn per refusal.

    With a priority, the interpreter also switches threads every 0.2 ms instead of 5 ms:
    a worker thread (the controller's reference decoding) then holds the GIL for at most
    that long before the control thread gets it (bench/bench_realtime.py measured fewer
    misses at 500 Hz with it).
    """
    priority = node.get_parameter('realtime_priority').value
    warnings = apply_realtime(priority, node.get_parameter('lock_memory').value,
                              node.get_parameter('cpu_affinity').value)
    if priority > 0 and not any('realtime_priority' in line for line in warnings):
        # The DDS and executor threads one below, Python's own workers left alone.
        python_threads = {t.native_id for t in threading.enumerate()}
        warnings += raise_helper_threads(priority, exclude=python_threads)
    for line in warnings:
        node.get_logger().warning(line)
    if priority > 0:
        sys.setswitchinterval(REALTIME_SWITCH_INTERVAL_S)


def _stop(node, executor):
    """Run the node's ``stop_on_signal()`` and let DDS hand out its last message.

    Nothing raised here ends the process early: the stop is the last thing it does.
    """
    if not hasattr(node, 'stop_on_signal') or not rclpy.ok():
        return
    try:
        node.stop_on_signal()
    except Exception as error:  # noqa: B902 -- the process is stopping anyway
        print(f'stop: {type(error).__name__}: {error}', file=sys.stderr)
    # Give DDS a moment to hand the last message to the transport.
    deadline = time.monotonic() + 0.2
    while time.monotonic() < deadline:
        try:
            executor.spin_once(timeout_sec=0.02)
        except Exception:  # noqa: B902 -- e.g. the callback that ended the spin, again
            break


def params_files_problem(args) -> str | None:
    """Return why a ``--params-file`` of ``args`` is no ROS parameter file, or None.

    rcl applies an empty or plain-text file silently (``params_files.params_file_problem``);
    a ``main`` refuses it with the returned line and exit status 2.
    """
    for flag, value in zip(args, args[1:]):
        problem = params_file_problem(value) if flag == '--params-file' else None
        if problem:
            return problem
    return None


def own_arguments(args) -> tuple:
    """Split a ``main``'s ``args``: (its own arguments after the program name, a problem).

    The problem (None: none) is the line a ``main`` refuses the ROS arguments with, exit
    status 2: what rcl cannot parse (e.g. ``--params-file`` with a file that is not a ROS
    parameter file), or a parameter file it would apply silently (``params_files_problem``).
    """
    try:
        own_args = remove_ros_args(args)[1:]
    except RCLError as error:
        text = str(error).split(', at /')[0]
        return [], f'{text} (a config of the offline tools goes in -p config_file:=FILE)'
    return own_args, params_files_problem(args)


def freeze_start_up():
    """Freeze what start-up built: the garbage collector's full passes skip it from now on.

    What start-up built (modules, rclpy, the nodes, a configured core) lives as long as
    the process: frozen, a full collection during the loop scans only what the loop made
    (the controller's 42,000 objects: a 58 ms gen-2 pause here, 0.002 ms frozen). Called
    once per process, from the executable's main, just before its spin loop: nodes made
    and dropped in one process (tests) stay collectable.
    """
    gc.freeze()


def spin_slice(executor, timeout_sec: float = SPIN_SLICE_S):
    """Run every event of the next ``timeout_sec`` s in one executor call.

    ``spin_until_future_complete`` on a future nobody completes: one spin_once per event
    costs the EventsExecutor some 15-35 us of CPU more per callback (a 1 kHz timer: 50
    against 67-100 us per tick here). The ``spin_once`` of ``spin_then_stop``.
    """
    executor.spin_until_future_complete(Future(), timeout_sec=timeout_sec)


def spin_then_stop(name: str, spin_once, stop_requested, stop) -> int:
    """Call ``spin_once()`` until ``stop_requested()`` or rclpy is down; then ``stop()``.

    Whatever ends the loop (a signal's flag, Ctrl-C, an external shutdown, or any
    exception a callback lets escape the executor), ``stop()`` runs: the controller's stop
    path publishes zero torques on the way down. Return the exit status: 0, or 1 after an
    escaped exception, which is reported in one stderr line (no traceback). An exception
    of ``stop()`` itself is one line too and does not change the status.
    """
    failure = None
    try:
        while not stop_requested() and rclpy.ok():
            spin_once()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # a stop like a signal's: the stop path below still runs
    except Exception as error:  # noqa: B902 -- whatever ended the spin, stop safely
        failure = error
    try:
        stop()
    except Exception as error:  # noqa: B902 -- the process is stopping anyway
        print(f'{name}: stop: {type(error).__name__}: {error}', file=sys.stderr)
    if failure is not None:
        text = ' '.join(f'{type(failure).__name__}: {failure}'.split())
        print(f'{name}: error: stopped by an internal error ({text}); the stop path ran '
              f'(zero torques)', file=sys.stderr)
        return 1
    return 0


def run_node(node_factory, args=None, name='node', sections=(), settings_cls=None,
             description='') -> int:
    """Spin a node until SIGINT/SIGTERM; one-line errors for bad parameters.

    rclpy's own signal handlers would shut the context down before a last message
    could go out, so they are off and a flag set by ours ends the spin loop; the node's
    ``stop_on_signal()`` (if any) then still publishes. Meant to end the process: once the
    node is down, SIGINT and SIGTERM stay ignored until exit.
    """
    args = list(sys.argv if args is None else args)
    own_args, problem = own_arguments(args)
    if problem:
        print(f'{name}: error: {problem}', file=sys.stderr)
        return 2
    if settings_cls is not None and {'-h', '--help'} & set(own_args):
        print(parameter_help(name, description, sections, settings_cls))
        return 0
    unknown = [arg for arg in own_args if arg not in ('-h', '--help')]
    if unknown:
        print(f'{name}: error: unknown argument(s) {" ".join(unknown)}: parameters go after '
              f'--ros-args as -p NAME:=VALUE (see {name} --help)', file=sys.stderr)
        return 2

    def start(node):
        if node.has_parameter('realtime_priority'):
            apply_node_realtime(node)
        kind = node.get_parameter('executor').value if node.has_parameter('executor') \
            else 'single'
        executor = EXECUTORS[kind]()
        executor.add_node(node)
        return lambda: spin_slice(executor), lambda: _stop(node, executor)

    # dds_teardown.close_node: the participant is deleted on the way out, not at exit by
    # Fast DDS's static destructor, which could crash a receive thread (issue 14).
    return run_until_signal(name, args, node_factory, start, close_node)


def close_refused(error: BaseException) -> int:
    """Close the nodes a refused start had built; return how many (``dds_teardown.close_node``).

    A node that refuses to start (``ConfigError``, ``StartupRefused``) raises from its
    constructor, after rclpy made its rcl node and the Context's participant: the caller
    never gets it, and the participant would be left to Fast DDS's static destructor at
    exit, the crash of issue 14. The constructors' frames of the traceback hold it.
    """
    closed = 0
    frame_tb = error.__traceback__
    while frame_tb is not None:
        node = frame_tb.tb_frame.f_locals.get('self')
        frame_tb = frame_tb.tb_next
        if isinstance(node, Node) and node.handle.pointer:   # 0 once destroyed
            close_node(node)
            closed += 1
    return closed


def run_until_signal(name: str, args, make, start, close) -> int:
    """Init rclpy, ``make()`` the nodes and spin them until SIGINT/SIGTERM; the process's loop.

    The loop of every executable (``run_node``) and of the one-process ``sim``. rclpy's
    own signal handlers are off (they would shut the context down before a last message
    could go out); a flag set by ours ends the loop. ``make()`` builds the object (a
    ``ConfigError`` or ``StartupRefused`` is one stderr line and exit 2); ``start(obj)``
    readies it and returns ``(spin_once, stop)`` for ``spin_then_stop``; ``close(obj)``
    runs on the way out. Meant to end the process: once down, SIGINT and SIGTERM stay
    ignored until exit.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []

    def request_stop(signum, _frame):
        stop.append(signum)

    handled = (signal.SIGINT, signal.SIGTERM)
    for s in handled:
        signal.signal(s, request_stop)
    made = None
    try:
        try:
            made = make()
        except (ConfigError, StartupRefused) as error:
            print(f'{name}: error: {error}', file=sys.stderr)
            close_refused(error)
            return 2
        spin_once, stop_made = start(made)
        # Start-up's objects frozen, every event of up to 50 ms in one executor call.
        # Whatever ends the spin (a signal, or an exception a callback lets escape), the
        # stop path runs: the controller's zero torque command goes out.
        freeze_start_up()
        return spin_then_stop(name, spin_once, lambda: bool(stop), stop_made)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if made is not None:
            close(made)
        if rclpy.ok():
            # Keep the handlers: rclpy would put back those it found at init.
            rclpy.shutdown(uninstall_handlers=False)
        # The node is down. An executable's main then ignores further SIGINT/SIGTERM: a
        # repeated signal during the exit (an impatient Ctrl-C, a supervisor repeating
        # its signal) would otherwise hit the default disposition that Python's
        # finalisation puts back while DDS tears down, and the process would die by the
        # signal instead of exiting 0 (measured: exit status -2).
        for s in handled:
            signal.signal(s, signal.SIG_IGN)
