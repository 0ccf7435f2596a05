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

"""What the controller says about itself in every state: /diagnostics and controller_ready.

:class:`StatusPublisher` owns the ``/diagnostics`` publisher and its steady timer (about
once per ``diagnostics_period``; a supervisor sees an inactive controller too) and the
latched ``controller_ready`` flag (active and holding a reference: a lockstep plant
started with ``wait_for_controller`` runs once it reads True). While the control timer
drives an active node, a due report waits for the next control tick (``due``), which
publishes it right after its command, in the period's slack: a report (about 0.3 ms) at
an arbitrary phase would delay the next tick instead. The report's content is the pure
``controller_diagnostics``; here it is serialized (CDR: building ~45 KeyValue objects
for rclpy cost 1 ms or more) and sent.
"""

from __future__ import annotations

from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from std_msgs.msg import Bool

from omni_msgs_config import contract
from omni_msgs_config.ros import cdr, conversions, qos
from omni_relay_controller.controller_diagnostics import ControllerStatus


class StatusPublisher:
    """``/diagnostics`` and ``controller_ready`` of one node; see the module docstring.

    ``report()`` publishes a report now (the node's ``publish_diagnostics``);
    ``deferred()`` tells whether the next control tick publishes it instead.
    """

    def __init__(self, node, period_s: float, report: Callable[[], None],
                 deferred: Callable[[], bool]):
        self._report, self._deferred = report, deferred
        self.diag_pub = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                              qos.MONITOR_QOS)
        self.diag_timer = node.create_timer(period_s, self._on_timer,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.due = False  # a report for the next control tick to publish
        self._ready = None
        self.ready_pub = node.create_publisher(Bool, contract.CONTROLLER_READY_TOPIC,
                                               qos.CONTROLLER_READY_QOS)

    def _on_timer(self):
        if self._deferred():
            self.due = True
        else:
            self.due = False
            self._report()

    def after_tick(self):
        """After a control tick's command: publish the report it was due, if any."""
        if self.due:
            self.due = False
            self._report()

    def publish_ready(self, ready: bool):
        """Publish controller_ready when it changes (latched)."""
        if ready != self._ready:
            self._ready = ready
            self.ready_pub.publish(Bool(data=ready))

    def publish_diagnostics(self, now_ns: int, name: str, status: ControllerStatus):
        """Publish one DiagnosticArray of one status, named ``name``."""
        self.diag_pub.publish(cdr.diagnostic_array(now_ns, [
            cdr.diagnostic_status(
                name, conversions.ERROR if status.error else conversions.WARN if status.warn
                else conversions.OK, status.message, status.values)]))
