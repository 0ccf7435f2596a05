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

"""Parameters shared by the controller, the plant and the offline tools.

Every parameter is a field of a frozen dataclass whose metadata carries its unit, its
description and its valid range, so that the YAML loader, the ROS parameter descriptors
of the nodes and the error messages all come from one place. The package, by job:

* :mod:`.schema`: ``spec`` fields, their coercion and checks, :class:`ConfigError`;
* :mod:`.sections`: the sections (robot, wheels, ..., law) and :data:`SECTIONS`;
* :mod:`.coefficients`: the coefficients of model (2) that follow from the robot;
* :mod:`.config`: :class:`Config`, the sections together with the rules that span them;
* :mod:`.files`: YAML files and the flat ``section.field`` names of ROS parameters.

Import from here (``from omni_msgs_config.params import Config``): these names are the API.
"""

from omni_msgs_config.params.coefficients import model_coefficients, ModelCoefficients
from omni_msgs_config.params.config import Config, drop_retired
from omni_msgs_config.params.files import (flatten, load_config, MAX_CONFIG_BYTES, save_config,
                                           unflatten)
from omni_msgs_config.params.schema import ConfigError, ParameterSection, spec
from omni_msgs_config.params.sections import (field_metadata, LAW_NAMES, LawSettings,
                                              PlantDeviation, ReferenceSpec, RelayGains,
                                              RobotParameters, SECTIONS, SimulationSettings,
                                              TheoremRegion, UncertaintyBounds, WheelGeometry)

__all__ = [
    'Config', 'ConfigError', 'drop_retired', 'field_metadata', 'flatten', 'LAW_NAMES',
    'LawSettings', 'load_config', 'MAX_CONFIG_BYTES', 'model_coefficients',
    'ModelCoefficients', 'ParameterSection', 'PlantDeviation', 'ReferenceSpec', 'RelayGains',
    'RobotParameters', 'save_config', 'SECTIONS', 'SimulationSettings', 'spec',
    'TheoremRegion', 'UncertaintyBounds', 'unflatten', 'WheelGeometry',
]
