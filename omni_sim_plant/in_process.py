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

"""The one composer of the three nodes in one process: plant, controller, reference.

What a component container does for C++ nodes: :class:`InProcessNodes` builds the plant,
controller and reference nodes in one rclpy Context (the default one, or a private one
for tests) and adds them to one executor. ``sim`` (``sim_cli.py``) runs it from the
command line; the launch-free test harness (``harness.py``) runs its lockstep loop on it.

Build order and lockstep: the plant first, so that in lockstep it is paused before
anyone answers it; when its ``time_mode`` is lockstep the controller and the reference
get ``use_sim_time`` (the plant publishes /clock), and unless the caller set ``paused``
itself the plant is held paused until the controller holds the reference
(:meth:`InProcessNodes.spin_once` then unpauses it).

It lives on the plant side: it builds the simulated plant, and the controller side
never imports the plant.
"""

from __future__ import annotations

from rclpy.parameter import Parameter

from omni_msgs_config.params import Config, flatten
from omni_msgs_config.ros.dds_teardown import close_nodes, destroy_node
from omni_msgs_config.ros.node_main import EXECUTORS, spin_slice, SPIN_SLICE_S
from omni_msgs_config.ros.parameters import parameter_overrides_of
from omni_relay_controller.controller_node import (CONTROLLER_SECTIONS, ControllerNode,
                                                   ControllerSettings)
from omni_sim_plant.plant_node import PLANT_SECTIONS, PlantNode, PlantSettings
from omni_sim_plant.reference_node import ReferenceNode, ReferenceSettings

#: The composed nodes by name: class, config sections, own settings, in build order.
NODES = {
    'plant': (PlantNode, PLANT_SECTIONS, PlantSettings),
    'controller': (ControllerNode, CONTROLLER_SECTIONS, ControllerSettings),
    'reference': (ReferenceNode, ('reference',), ReferenceSettings),
}


def make_executor(name: str, context=None):
    """Build an executor of ``node_main.EXECUTORS`` (in ``context`` when given).

    ``events`` runs the lockstep loop about 3x faster here (bench/bench_lockstep.py) than
    ``single``, the executables' default; both give identical runs.
    """
    try:
        cls = EXECUTORS[name]
    except KeyError:
        raise ValueError(f'executor must be one of {", ".join(EXECUTORS)}, got {name!r}') \
            from None
    return cls() if context is None else cls(context=context)


def section_values(config: Config, sections) -> dict:
    """Return the config's flattened parameters of ``sections`` (``gains.v``: 1.05, ...)."""
    return {k: v for k, v in flatten(config).items() if k.split('.')[0] in sections}


def node_parameters(config: Config, overrides: dict) -> dict:
    """Return ``{node: parameters}``: each node's config sections, ``overrides[node]`` on top."""
    return {name: {**section_values(config, sections), **overrides.get(name, {})}
            for name, (_, sections, _) in NODES.items()}


class InProcessNodes:
    """The plant, controller and reference nodes in one executor; see the module docstring.

    ``parameters``: ``{node: {name: value}}`` for 'plant', 'controller', 'reference'
    (missing nodes get none). ``context``: a private rclpy Context (default: the global
    one). ``executor``: a key of ``node_main.EXECUTORS`` (default: the controller's
    ``executor`` parameter). ``namespace``: given to every node (default: theirs, moved
    by ``-r __ns:=``). A failure while building destroys the nodes built so far.
    """

    def __init__(self, parameters: dict, *, context=None, executor: str | None = None,
                 namespace: str | None = None):
        self.nodes = {}
        self.hold_until_reference = False
        self.executor = None
        common = {} if context is None else {'context': context}
        if namespace is not None:
            common['namespace'] = namespace
        try:
            plant_values = dict(parameters.get('plant', {}))
            # Classes through NODES: a test swaps one in (test_sim_cli's exploding node).
            self.plant = self.nodes['plant'] = NODES['plant'][0](
                parameter_overrides=parameter_overrides_of(plant_values), **common)
            extra = {}
            if self.plant.lockstep:
                extra = {'use_sim_time': True}
                if 'paused' not in plant_values and not self.plant.settings.paused:
                    # Hold simulated time until the controller has the reference.
                    self.plant.set_parameters([Parameter('paused', value=True)])
                    self.hold_until_reference = True
                    # The plant's diagnostics then say what it waits for.
                    self.plant.waiting_for_controller = True
            for name in ('controller', 'reference'):
                cls = NODES[name][0]
                values = {**extra, **parameters.get(name, {})}
                self.nodes[name] = cls(parameter_overrides=parameter_overrides_of(values),
                                       **common)
            self.controller = self.nodes['controller']
            self.reference = self.nodes['reference']
            if not self.plant.lockstep:
                # One thread: the reference's path and chunk wait for the slack of a
                # period, as the plant's visualization does (slack_work).
                self.reference.run_in_slack = self.plant.run_in_slack
            kind = executor or self.controller.get_parameter('executor').value
            self.executor = make_executor(kind, context)
        except BaseException:
            self.destroy()
            raise
        for node in self.nodes.values():
            self.executor.add_node(node)

    def spin_once(self, timeout_sec: float = 0.05):
        """Spin once; in lockstep, unpause the plant once the controller holds a reference."""
        self.executor.spin_once(timeout_sec=timeout_sec)
        if self.hold_until_reference and self.controller.tracker is not None \
                and self.controller.tracker.reference is not None:
            self.hold_until_reference = False
            self.plant.waiting_for_controller = False
            self.plant.set_parameters([Parameter('paused', value=False)])
            self.plant.get_logger().info('controller holds the reference: lockstep running')

    def spin_slice(self, timeout_sec: float = SPIN_SLICE_S):
        """Run every event of the next ``timeout_sec`` s in one call (``node_main.spin_slice``).

        ``sim``'s real-time loop, as every executable's (one call per event costs the
        EventsExecutor more CPU per callback). Its missed periods at 500 Hz come from
        elsewhere: the reference's path and chunk and the plant's visualization each hold
        the one thread for several periods (bench_realtime's ``sim`` case).

        In lockstep, one event per call (``spin_once``): the loop then has no idle moment
        and the EventsExecutor's timed call did not return to look at the stop flag (the
        SIGINT test of test_sim_cli hung), and the held plant is released as soon as the
        controller holds the reference.
        """
        if self.plant.lockstep:
            self.spin_once(timeout_sec=timeout_sec)
        else:
            spin_slice(self.executor, timeout_sec)

    def stop(self):
        """Run the controller's shutdown transition: one zero command, acknowledged.

        The transition waits (bounded) for the subscribers' acknowledgement of the zero
        itself, so the executor is not spun again: a spin could still run a callback it
        had taken from DDS for the released controller.
        """
        self.controller.stop_on_signal()

    def destroy(self):
        """Destroy every node built so far (the executor is the caller's to shut down).

        ``dds_teardown.destroy_node``: the controller's lifecycle state machine goes too,
        so the Context's participant is deleted with the last node, not at exit (issue 14).
        """
        for node in self.nodes.values():
            destroy_node(node)
        self.nodes = {}

    def close(self):
        """Shut the executor down and destroy the nodes: the end of their Context.

        The Context's DDS participant listener goes off first, so the last ``destroy_node``
        cannot hang in Fast DDS's participant deletion (dds_teardown, issue 14); every
        caller (``sim``, ``harness.running_nodes``) shuts the Context down next.
        """
        if self.executor is not None:
            self.executor.shutdown(timeout_sec=1.0)
        close_nodes(self.nodes.values())
        self.nodes = {}
