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

"""The controller's callbacks never die with a torque applied: :func:`zero_on_error`.

A callback (a sample, a reference, a tick, a diagnostics report) that raises would, in
rclpy, end the executor's spin with the last torque still on the motors. Each is wrapped
instead: the exception goes to its object's ``on_internal_error(where, error)``, which
publishes zero torques (reason ``internal_error``), logs once per cause and counts
(:meth:`omni_relay_controller.control_cycle.ControlCycle.on_internal_error`); the
callback returns None and the node keeps serving. No rclpy here.
"""

from __future__ import annotations

import functools


def zero_on_error(callback):
    """Wrap a method: on any exception call ``self.on_internal_error(name, error)``, go on.

    ``name`` is the method's ``__name__`` (it names the cause in the log and its key).
    """
    @functools.wraps(callback)
    def run(self, *args):
        try:
            return callback(self, *args)
        except Exception as error:  # noqa: B902 -- the motors must not keep a torque
            self.on_internal_error(callback.__name__, error)
    return run
