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


"""A lifecycle node's ``~/change_state`` service that refuses a bad transition id, not dies.

rclpy's own handler refuses an unknown transition *label*, but a transition *id* that the
current state does not have (``{transition: {id: 1}}`` while active) raises RCLError out
of the service callback, which ends the executor's spin: with a controller, with torque
applied. :func:`guard_change_state` keeps rclpy's handler and wraps it: such a request is
answered ``success: False`` and reported to the node, which serves on.
"""

from __future__ import annotations

import functools

from lifecycle_msgs.srv import ChangeState

from omni_msgs_config.ros.rclpy_adapter import RCLError


def guard_change_state(node, state_label, on_refused, on_error):
    """Wrap ``node``'s ``~/change_state`` handler (found through its public ``services``).

    ``state_label()``: the node's state before the request, for the report.
    ``on_refused(before, transition, reason)``: a transition the state does not have
    (nothing changed; ``reason`` is the first line of rcl's error).
    ``on_error(error)``: any other exception of the handler. Both are answered
    ``success: False``.
    """
    for service in node.services:
        if service.srv_type is ChangeState:
            service.callback = functools.partial(_change_state, service.callback,
                                                 state_label, on_refused, on_error)


def _change_state(handler, state_label, on_refused, on_error, request, response):
    before = state_label()
    try:
        return handler(request, response)
    except RCLError as error:
        # Not registered from this state: nothing changed, the node serves on.
        on_refused(before, request.transition, str(error).splitlines()[0])
    except Exception as error:  # noqa: B902 -- the motors must not keep a torque
        on_error(error)
    response.success = False
    return response
