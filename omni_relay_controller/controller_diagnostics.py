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

"""The controller's /diagnostics status, assembled from plain values (no rclpy).

The node gathers its state (lifecycle label, the last command, counters, the tracking
core's ``status``, Theorem 1's verdict, the tick statistics' window) and
:func:`controller_status` decides the level, the message and the KeyValues; the node only
wraps them in a DiagnosticArray.
"""

from __future__ import annotations

from typing import Mapping, NamedTuple, Sequence

from omni_msgs_config.samples import ENGAGED


class ControllerStatus(NamedTuple):
    """One diagnostic status: ``warn`` (else OK), its message and its values (strings)."""

    warn: bool
    message: str
    values: dict
    #: ERROR: odometry is gone (older than odom_timeout; ``odometry_freshness``).
    error: bool = False


def safe_stop_state(last_command) -> str:
    """'engaged', the reason of the zero torques now, or 'no command yet'."""
    if last_command is None:
        return 'no command yet'
    return ENGAGED if last_command.engaged else last_command.reason


def controller_status(*, lifecycle_state: str, last_command, trigger: str,
                      tracker_status: Mapping[str, str], horizon_exhausted: bool,
                      internal_errors: int, refused_transitions: int,
                      superseded_odometry: int, theorem_satisfied, theorem_failures: Sequence[str],
                      tick_values: Mapping[str, str] = ()) -> ControllerStatus:
    """Level, message and values of the controller's status.

    WARN unless engaged; WARN too when Theorem 1 fails or the reference horizon has run
    out. ``tick_values``: the tick statistics' KeyValues (``tick_statistics``).
    """
    state = safe_stop_state(last_command)
    warn = state != ENGAGED or theorem_satisfied is False or horizon_exhausted
    values = {'lifecycle_state': lifecycle_state, 'safe_stop': str(state != ENGAGED),
              'state': state, 'trigger': trigger, **tracker_status,
              'internal_errors': str(internal_errors),
              'refused_transitions': str(refused_transitions),
              'superseded_odometry': str(superseded_odometry),
              'theorem1_satisfied': str(theorem_satisfied),
              'theorem1_failures': ' | '.join(theorem_failures), **dict(tick_values)}
    message = 'tracking' if state == ENGAGED else f'zero torques: {state}'
    if tracker_status.get('reference_horizon_exhausted') == 'True':
        message += '; reference horizon exhausted'
    error = tracker_status.get('odometry_regime') == 'gone'
    if error:
        message += '; odometry gone (older than odom_timeout)'
    return ControllerStatus(warn or error, message, values, error)
