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

"""Launch-free harness: controller, plant and reference nodes in one process.

:func:`run_lockstep` creates a private rclpy Context, builds the three nodes with
parameter overrides in one executor (``in_process.InProcessNodes``, the composer of
``sim`` too), holds the plant paused until the
controller has the reference, runs the lockstep loop for ``duration`` s of simulated
time and returns the sampled run as numpy arrays; everything is shut down on return,
also on error. No sleeping: simulated time advances only when the loop does, and every
wait is bounded in wall time (:class:`HarnessError` on a timeout).
:func:`running_nodes` is the building block: the three nodes in one executor of a
private Context, for tests that drive the loop themselves (e.g. while recording it).

With ``plant.engine: mujoco`` in the config the plant node steps the MuJoCo robot, and
the result carries its ``traction`` summary (as ``simulate``'s JSON).

It lives on the plant side: it builds the simulated plant, and the controller side
never imports the plant.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
import signal
import threading
import time
from typing import Mapping

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from omni_msgs_config.params import Config
from omni_relay_controller.metrics import tracking_metrics, TrackingMetrics
from omni_sim_plant.in_process import InProcessNodes, node_parameters


class HarnessError(RuntimeError):
    """The loop did not get where it should within its wall-time bound."""


@dataclass
class HarnessResult:
    """A lockstep run; row k is control period k at ``t[k]`` (as ``SimulationResult``)."""

    t: np.ndarray  # (K,) s
    state: np.ndarray  # (K + 1, 6) xi, eta, psi, xi', eta', psi' (row K at t_K)
    reference: np.ndarray  # (K, 3) xi0, eta0, psi0 the controller tracked
    errors: np.ndarray  # (K, 3) x1, x2, x3 (x3 wrapped)
    sliding: np.ndarray  # (K, 3) z1, z2, z3
    u_command: np.ndarray  # (K, 3) law output, body N, N, N*m
    torques: np.ndarray  # (K, N) wheel-shaft torques the plant applied, N*m
    engaged: np.ndarray  # (K,) bool: the relay law ran for this period
    wall_time_s: float  # of the lockstep loop, from unpausing the plant to the last period
    control_rate: float
    counters: dict = field(default_factory=dict)
    #: MuJoCo engine only: wheel slip and normal forces (mujoco_engine.TractionStats).
    traction: dict | None = None

    def metrics(self, window: float = 10.0) -> TrackingMetrics:
        """Tracking metrics over the last ``window`` s (law output u, as the paper plots)."""
        return tracking_metrics(self.t, self.errors, self.u_command, window)


@contextmanager
def running_nodes(config: Config, executor: str, namespace: str, reference_overrides,
                  controller_overrides, plant_overrides):
    """Yield (executor, reference, controller, plant) in a private Context; clean up after.

    The nodes of :class:`in_process.InProcessNodes` (the composer ``sim`` uses); each
    ``*_overrides`` mapping goes on top of the config's sections for that node.
    """
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    nodes = None
    try:
        nodes = InProcessNodes(node_parameters(config, {
            'reference': reference_overrides, 'controller': controller_overrides,
            'plant': plant_overrides}), context=context, executor=executor,
            namespace=namespace)
        yield nodes.executor, nodes.reference, nodes.controller, nodes.plant
    finally:
        if nodes is not None:
            nodes.close()
        if context.ok():
            rclpy.shutdown(context=context)


@contextmanager
def sigint_between_callbacks():
    """Yield a test of whether Ctrl-C came; SIGINT no longer raises inside a callback.

    A KeyboardInterrupt raised inside a node's callback is logged by rclpy's executor with
    its stack ([FATAL] Exception in 'subscriptions' callback ...) before it propagates: a
    page on stderr for the user's Ctrl-C of ``demo``. The caller raises it between
    callbacks instead. Outside the main thread, or with SIGINT ignored, nothing changes.
    """
    seen = []
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield lambda: False
        return
    previous = signal.signal(signal.SIGINT, lambda *_: seen.append(True))
    try:
        yield lambda: bool(seen)
    finally:
        signal.signal(signal.SIGINT, previous)


def run_lockstep(config: Config | None = None, duration: float = 2.0, *,
                 controller_parameters: Mapping | None = None,
                 plant_parameters: Mapping | None = None,
                 reference_parameters: Mapping | None = None,
                 namespace: str = '', wall_timeout_s: float | None = None,
                 executor: str = 'events') -> HarnessResult:
    """Run ``duration`` s of lockstep simulated time; see the module docstring.

    ``config`` (default: the defaults) goes to every node as parameters; the
    ``*_parameters`` mappings override single parameters of one node. The wall-time
    bound defaults to 30 s plus 20 ms per simulated period. ``executor``: a key of
    :data:`omni_msgs_config.ros.node_main.EXECUTORS`.
    """
    config = config or Config()
    rate = config.simulation.control_rate
    steps = int(round(duration * rate))
    if wall_timeout_s is None:
        wall_timeout_s = 30.0 + 0.02 * steps
    sim_time = {'use_sim_time': True}
    with sigint_between_callbacks() as interrupted, running_nodes(
            config, executor, namespace,
            # One chunk covers the run: no republishing race with the loop.
            {**sim_time, 'horizon': duration + 1.0, 'republish_period': duration + 0.5,
             **(reference_parameters or {})},
            {**sim_time, 'trigger': 'odometry', 'control_rate': rate,
             **(controller_parameters or {})},
            {'time_mode': 'lockstep', 'paused': True, 'stop_after': steps / rate,
             **(plant_parameters or {})}) as (spinner, _, controller, plant):
        commands = {}
        controller.command_listeners.append(lambda c: commands.__setitem__(c.stamp_ns, c))
        applied = []
        plant.step_listeners.append(lambda t_ns, s, tau: applied.append((t_ns, s, tau)))
        started = time.monotonic()

        def spin_until(done, what):
            while not done():
                if interrupted():
                    raise KeyboardInterrupt
                if time.monotonic() - started > wall_timeout_s:
                    raise HarnessError(f'timed out after {wall_timeout_s:g} s waiting for '
                                       f'{what}')
                spinner.spin_once(timeout_sec=0.05)

        spin_until(lambda: controller.tracker.reference is not None,
                   'the controller to receive the reference')
        loop_started = time.monotonic()  # discovery and start-up are not the loop's time
        plant.set_parameters([Parameter('paused', value=False)])
        spin_until(lambda: plant.finished, f'{steps} lockstep periods')
        wall = time.monotonic() - loop_started
        final_state = plant.state
        traction = None if plant.engine is None else plant.engine.traction.as_dict()
        counters = {'plant': dict(plant.counters), 'plant_rejected': dict(plant.rejected),
                    'controller_rejected_odometry': dict(controller.tracker.rejected_odometry),
                    'controller_duplicates': controller.tracker.duplicates}
    t = np.array([a[0] for a in applied]) * 1e-9
    nan3 = (np.nan,) * 3
    rows = [commands.get(a[0]) for a in applied]
    return HarnessResult(
        t=t,
        state=np.array([a[1] for a in applied] + [final_state]),
        reference=np.array([c.reference.position if c and c.reference else nan3
                            for c in rows]),
        errors=np.array([c.output.errors if c and c.output else nan3 for c in rows]),
        sliding=np.array([c.output.sliding if c and c.output else nan3 for c in rows]),
        u_command=np.array([c.output.u if c and c.output else nan3 for c in rows]),
        torques=np.array([a[2] for a in applied]),
        engaged=np.array([bool(c and c.engaged) for c in rows]),
        wall_time_s=wall, control_rate=rate, counters=counters, traction=traction)
