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

"""Whether the controller may run its law on these gains: the strict_theorem gate.

The selected law's own condition (``law.condition``; Theorem 1's (8)-(10) for the relay
(7)) is evaluated at the node's ``control_rate``
(:func:`omni_relay_controller.check_gains.law_condition`). At configure a failing
condition is a warning, or with ``strict_theorem`` a refusal (:func:`strict_refusal`);
a parameter change is refused when its condition cannot be evaluated (an overflow such
as ``gains.v = 1e300``) or, under ``strict_theorem``, fails
(:func:`parameter_change_refusal`). No rclpy here.
"""

from __future__ import annotations

from omni_msgs_config.params import Config, ConfigError
from omni_relay_controller.check_gains import law_condition
from omni_relay_controller.controller_settings import ControllerSettings
from omni_relay_controller.laws.conditions import ConditionReport


def strict_refusal(report: ConditionReport, settings: ControllerSettings) -> str | None:
    """Return ``'strict_theorem: <verdict>'`` if strict_theorem is set and ``report`` fails."""
    if settings.strict_theorem and not report.holds:
        return f'strict_theorem: {report.verdict()}'
    return None


def parameter_change_refusal(config: Config, settings: ControllerSettings) -> str | None:
    """Return why the node refuses to change to (config, settings), or None to accept.

    The condition is evaluated at ``settings.control_rate``; a :class:`ConfigError` of
    its evaluation is the reason, and so is :func:`strict_refusal`.
    """
    try:
        report = law_condition(config, settings.control_rate)
    except ConfigError as error:
        return str(error)
    return strict_refusal(report, settings)
