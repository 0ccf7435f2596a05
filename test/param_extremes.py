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

"""Extreme finite values for every numeric parameter: the fuzz of issue 15, item 2.

Each value passes the range checks of many parameters one by one, yet products of them
overflow (v = 1e300) or quotients do (mu1 = 1e-300). Used by the start-up fuzz
(test_check_gains) and the run-time one (test_controller_node).
"""

import dataclasses
import math
import sys

from omni_msgs_config.params import SECTIONS

#: Large, tiny, subnormal and the largest float, both signs.
EXTREMES = (1e300, -1e300, 1e-300, -1e-300, 5e-324, sys.float_info.max,
            -sys.float_info.max)
_INT_LIMIT = 2 ** 62  # inside a ROS integer parameter (int64)


def _numeric(default) -> bool:
    if isinstance(default, bool) or isinstance(default, str):
        return False
    if isinstance(default, tuple):
        return bool(default) and not isinstance(default[0], str)
    return isinstance(default, (int, float))


def numeric_fields(sections, settings_cls):
    """Yield (name, section, field) of every numeric parameter (top-level for settings)."""
    for section in sections:
        for fld in dataclasses.fields(SECTIONS[section]):
            if _numeric(fld.default):
                yield f'{section}.{fld.name}', section, fld
    for fld in dataclasses.fields(settings_cls):
        if _numeric(fld.default):
            yield fld.name, '', fld


def value_for(default, extreme: float):
    """Return ``extreme`` in the shape of ``default`` (every element; integers capped)."""
    if isinstance(default, (tuple, list)):
        return [extreme] * len(default)
    if isinstance(default, int) and not isinstance(default, bool):
        return int(math.copysign(min(abs(extreme), _INT_LIMIT), extreme))
    return extreme
