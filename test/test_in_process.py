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

"""The one composer of the three nodes (omni_sim_plant.in_process): sim and the harness use it.

Structural: ``sim`` (sim_cli) builds its nodes with :class:`InProcessNodes`, and the
harness's ``running_nodes`` goes through it (a spy replaces it and must be called). The
parameters each node gets come from the config's sections, checked against
``flatten(config)`` by hand; a bad executor name destroys what was built.
"""

import pytest
import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

from omni_msgs_config.params import Config
from omni_sim_plant import harness, in_process, sim_cli


def test_sim_composes_with_the_one_composer():
    assert sim_cli.Sim is in_process.InProcessNodes
    assert sim_cli.NODES is in_process.NODES
    assert list(in_process.NODES) == ['plant', 'controller', 'reference']  # the plant first


def test_node_parameters_are_each_nodes_sections_with_overrides_on_top():
    got = in_process.node_parameters(Config(), {'controller': {'gains.v': 1.2,
                                                               'control_rate': 250.0}})
    assert got['controller']['gains.v'] == 1.2 and got['controller']['control_rate'] == 250.0
    assert got['reference'] == {f'reference.{k}': v for k, v in
                                Config().reference.to_mapping().items()}
    assert all(name.split('.')[0] in in_process.PLANT_SECTIONS for name in got['plant'])


def test_the_harness_runs_on_the_one_composer(monkeypatch):
    built = []
    real = in_process.InProcessNodes

    class Spy(real):
        def __init__(self, *args, **kwargs):
            built.append(kwargs.get('executor'))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(harness, 'InProcessNodes', Spy)
    plant_overrides = {'time_mode': 'lockstep', 'paused': True}
    with harness.running_nodes(Config(), 'single', '', {}, {}, plant_overrides) as nodes:
        executor, reference, controller, plant = nodes
        assert {n.get_name() for n in (reference, controller, plant)} == {
            'reference', 'controller', 'plant'}
        # Lockstep: simulated time for the other two; paused by the caller, so no hold.
        assert controller.get_parameter('use_sim_time').value
        assert reference.get_parameter('use_sim_time').value
        assert plant.settings.paused
    assert built == ['single']


def test_a_bad_executor_destroys_what_was_built():
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    destroyed = []
    try:
        original = in_process.InProcessNodes.destroy

        class Watched(in_process.InProcessNodes):
            def destroy(self):
                destroyed.append(sorted(self.nodes))
                original(self)

        with pytest.raises(ValueError, match='executor must be one of'):
            Watched({}, context=context, executor='threads')
        assert destroyed == [['controller', 'plant', 'reference']]
    finally:
        rclpy.shutdown(context=context)
