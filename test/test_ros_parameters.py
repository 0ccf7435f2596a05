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

"""ros_params: descriptors from the dataclass metadata, overrides, refusal, run-time sets.

Expected values are the metadata in ``omni_msgs_config/params/sections.py`` (read by hand: e.g.
simulation.control_rate is in Hz, > 0 and <= 100000; wheels.count is read only).
"""

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from omni_msgs_config.params import ConfigError
from omni_sim_plant.plant_node import PlantNode


def plant(context, **params):
    return PlantNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])


def test_descriptors_carry_unit_range_and_read_only(context):
    node = plant(context)
    rate = node.describe_parameter('simulation.control_rate')
    assert rate.type == ParameterType.PARAMETER_DOUBLE and '[Hz]' in rate.description
    assert (rate.floating_point_range[0].from_value,
            rate.floating_point_range[0].to_value) == (0.0, 100000.0)
    assert rate.additional_constraints == '> 0'
    count = node.describe_parameter('wheels.count')
    assert count.read_only and count.integer_range[0].from_value == 3
    assert node.describe_parameter('simulation.initial_error').type == \
        ParameterType.PARAMETER_DOUBLE_ARRAY
    node.destroy_node()


def test_integer_override_for_a_double_is_taken_as_double(context):
    # A YAML or CLI "500" arrives as an integer; the dataclass accepts it as 500.0.
    node = plant(context, **{'simulation.control_rate': 500})
    assert node.get_parameter('simulation.control_rate').value == 500.0
    assert node.period == 1.0 / 500.0
    node.destroy_node()


@pytest.mark.parametrize('params, named', [
    ({'simulation.bogus': 1.0}, 'simulation.bogus'),
    ({'simulation.control_rate': 'fast'}, 'simulation.control_rate'),
    ({'simulation.control_rate': 0.0}, 'simulation.control_rate'),
    ({'time_mode': 'warp'}, 'time_mode'),
])
def test_bad_overrides_refuse_with_the_name(context, params, named):
    with pytest.raises(ConfigError, match=named.replace('.', r'\.')):
        plant(context, **params)


def test_run_time_set_validates_and_applies(context):
    node = plant(context)
    bad = node.set_parameters([Parameter('plant.delta_mass', value=-30.0)])[0]
    assert not bad.successful and 'delta_mass' in bad.reason  # m + dm must stay > 0
    assert node.model.mass == pytest.approx(20.433, abs=1e-3)
    good = node.set_parameters([Parameter('plant.delta_mass', value=2.0)])[0]
    assert good.successful and node.model.mass == pytest.approx(22.433, abs=1e-3)
    frozen = node.set_parameters([Parameter('wheels.count', value=4)])[0]
    assert not frozen.successful
    node.destroy_node()


def test_plant_rate_is_fixed_at_run_time(context):
    node = plant(context)
    result = node.set_parameters([Parameter('simulation.control_rate', value=200.0)])[0]
    assert not result.successful and node.period == 1.0 / 1000.0
    node.destroy_node()
