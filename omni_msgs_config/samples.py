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

"""The core form of the contract: odometry samples, commands, verdicts and their causes.

These are what the decoders (``decoding``) produce and the encoders (``ros.conversions``)
consume, and what the controller's tracking core (``omni_relay_controller.tracking``)
reasons about. They live in the leaf package so that both sides and the bag tools share
one definition without importing each other. Times are integer nanoseconds; no rclpy here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

#: Rejection causes of odometry samples (and of references, where they apply).
NOT_FINITE = 'not_finite'
ZERO_QUATERNION = 'zero_quaternion'
WRONG_FRAME = 'wrong_frame'
OLDER_STAMP = 'older_stamp'
#: Stamped further ahead of the receiving node's clock than ``max_clock_skew``.
FUTURE_STAMP = 'future_stamp'
#: A reference with more points than ``max_reference_points`` (not decoded).
TOO_MANY_POINTS = 'too_many_points'
#: A finite odometry state that no robot has (:func:`implausibility`).
IMPLAUSIBLE = 'implausible'

#: A state beyond these is no robot's (a diverged integration, a corrupted odometry):
#: position (m), speed (m/s) and yaw rate (rad/s) in the odom frame. The plant stops
#: publishing such a state; the controller rejects such a sample.
MAX_POSITION_M = 1.0e6
MAX_SPEED_M_S = 1.0e3
MAX_YAW_RATE_RAD_S = 1.0e4


def state_problem(state) -> str | None:
    """Return why ``state`` (xi, eta, psi, xi', eta', psi') cannot be trusted, or None.

    Not finite, or beyond :data:`MAX_POSITION_M`, :data:`MAX_SPEED_M_S`,
    :data:`MAX_YAW_RATE_RAD_S` (:func:`implausibility`).
    """
    if not all(math.isfinite(v) for v in state):
        return f'the state is not finite: {tuple(state)}'
    return implausibility(state)


def implausibility(state) -> str | None:
    """Return why a finite ``state`` is no robot's (beyond the limits above), or None.

    For callers that have checked finiteness already (the controller's odometry check,
    once per sample).
    """
    xi, eta, _, xi_dot, eta_dot, psi_dot = state
    if math.hypot(xi, eta) > MAX_POSITION_M:
        return (f'the position {math.hypot(xi, eta):.3g} m from the origin is beyond '
                f'{MAX_POSITION_M:g} m')
    if math.hypot(xi_dot, eta_dot) > MAX_SPEED_M_S:
        return f'the speed {math.hypot(xi_dot, eta_dot):.3g} m/s is beyond {MAX_SPEED_M_S:g} m/s'
    if abs(psi_dot) > MAX_YAW_RATE_RAD_S:
        return f'the yaw rate {psi_dot:.3g} rad/s is beyond {MAX_YAW_RATE_RAD_S:g} rad/s'
    return None


#: Reasons of a command.
ENGAGED = 'engaged'
NO_REFERENCE = 'no_reference'
NO_ODOMETRY = 'no_odometry'
ODOMETRY_TIMEOUT = 'odometry_timeout'
#: The law raised or gave a non-finite output: zero torques instead.
INTERNAL_ERROR = 'internal_error'
#: The last zero of a controller that stops (signal, deactivate, shutdown).
SHUTDOWN = 'shutdown'

#: Verdicts of an accepted input: new, or an equal stamp (answered again).
ACCEPTED = 'accepted'
DUPLICATE = 'duplicate'


class OdometrySample(NamedTuple):
    """One odometry sample in the odom (world) frame.

    ``state`` is (xi, eta, psi, xi', eta', psi') in m, m, rad, m/s, m/s, rad/s;
    ``defect`` is non-empty when the message could not be decoded faithfully (e.g.
    ``zero_quaternion``), set by ``omni_msgs_config.decoding``.
    """

    stamp_ns: int
    state: tuple
    frame_id: str = 'odom'
    child_frame_id: str = 'base_link'
    defect: str = ''


class Verdict(NamedTuple):
    """Answer to an input: accepted or not, and why (a cause name, or a defect line)."""

    accepted: bool
    reason: str
    detail: str = ''

    def __bool__(self):
        return self.accepted


class Command(NamedTuple):
    """Wheel-shaft torques (N*m) for the odometry sample stamped ``stamp_ns``.

    ``engaged`` is False when the torques are the safe zero (``reason`` says why);
    ``output`` is the law's output (errors (4), rates, sliding variables (13), u) when it
    ran; ``reference`` the reference sample it tracked; ``detail`` one line on the cause
    of an internal error.
    """

    stamp_ns: int
    torques: tuple
    engaged: bool
    reason: str
    output: object = None
    reference: object = None
    detail: str = ''
