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


"""The settings every node shares (node_settings): bounds that keep a node's timers sane.

A /diagnostics period of 1e-300 s was accepted and made a 0 ns timer that spun a core; one
of 1e300 s, or a visualization rate of 1e-300 Hz (a period of 1e300 s), made rclpy raise
OverflowError at start instead of the one-line refusal. Each is now a ConfigError naming
the parameter, for the three nodes' settings alike.
"""

import pytest

from omni_msgs_config.node_settings import MIN_RATE_WHEN_ON_HZ, rate_or_off_problem
from omni_msgs_config.params import ConfigError
from omni_relay_controller.controller_settings import ControllerSettings
from omni_sim_plant.plant_node import PlantSettings
from omni_sim_plant.reference_node import ReferenceSettings

SETTINGS = (ControllerSettings, PlantSettings, ReferenceSettings)


@pytest.mark.parametrize('settings', SETTINGS)
@pytest.mark.parametrize('period_s', [5e-324, 1e-300, 1e-9, 0.009, 3600.5, 1e300,
                                      1.7976931348623157e308])
def test_a_diagnostics_period_outside_10_ms_to_an_hour_is_refused(settings, period_s):
    with pytest.raises(ConfigError, match='diagnostics_period'):
        settings.from_mapping({'diagnostics_period': period_s})


@pytest.mark.parametrize('settings', SETTINGS)
@pytest.mark.parametrize('period_s', [0.01, 1.0, 3600.0])
def test_a_diagnostics_period_within_the_bounds_is_taken(settings, period_s):
    assert settings.from_mapping({'diagnostics_period': period_s}).diagnostics_period == \
        period_s


def test_a_rate_is_off_or_at_least_the_lowest_timer_rate():
    assert MIN_RATE_WHEN_ON_HZ == 1e-3  # a period of at most 1000 s
    assert rate_or_off_problem('path_rate', 0.0) is None
    assert rate_or_off_problem('path_rate', 1e-3) is None
    assert rate_or_off_problem('path_rate', 100.0) is None
    for rate in (5e-324, 1e-300, 9.99e-4):
        problem = rate_or_off_problem('path_rate', rate)
        assert problem.startswith('path_rate: must be 0 (off) or at least 0.001 Hz')


@pytest.mark.parametrize('settings, name', [(PlantSettings, 'visualization_rate'),
                                            (ReferenceSettings, 'path_rate')])
def test_a_visualization_rate_of_almost_zero_is_refused(settings, name):
    with pytest.raises(ConfigError, match=name):
        settings.from_mapping({name: 1e-300})
    assert getattr(settings.from_mapping({name: 0.0}), name) == 0.0
