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

"""What the controller node does with a sample, a reference and a tick, without ROS.

:class:`ControlCycle` is the body of every callback of ``controller_node`` (steps 1-8 of
one control period in docs/architecture.md); the node only creates the subscriptions and
timers that call it and hands it the ROS pieces as plain objects: ``now_ns()`` (the node
clock), a logger (``warning``, ``error``), ``send(command)`` (the configured
``CommandPublisher.publish``) and ``on_reference_adopted()`` (controller_ready).

- Trigger ``timer``: the odometry subscription keeps only the newest raw CDR bytes and
  their receipt time (:meth:`ControlCycle.keep_newest_odometry`, as ros2_controllers'
  realtime buffer does); each tick (:meth:`ControlCycle.on_timer`) takes the decoded
  references, then that sample, then the tracking core's command at the tick's time.
- Trigger ``odometry`` (lockstep): each sample is answered at once
  (:meth:`ControlCycle.on_odometry`); the tick only watches for stale odometry.
- References are decoded off the control path (``reference_intake``) and adopted at the
  next sample, tick or poll (:meth:`ControlCycle.adopt_references`).

The decisions are the tracking core's (``tracking.TrackingController``): this class feeds
it, publishes what it returns while active, accounts each tick (``tick_statistics``) and
logs each cause once (``once_per_cause``). Any exception in a callback publishes zero
torques, is logged once and counted (``zero_on_error``, :meth:`on_internal_error`).
"""

from __future__ import annotations

import functools
from time import perf_counter_ns
from typing import Callable

from omni_msgs_config import decoding
from omni_msgs_config.once_per_cause import OncePerCause
from omni_msgs_config.samples import INTERNAL_ERROR
from omni_relay_controller.controller_settings import (changes_config, ControllerSettings,
                                                       grace_capped_warning, odom_grace_s)
from omni_relay_controller.reference_intake import decode_priority_for, ReferenceIntake
from omni_relay_controller.tick_statistics import TickStatistics
from omni_relay_controller.tracking import TRIGGER_TIMER
from omni_relay_controller.zero_on_error import zero_on_error


class ControlCycle:
    """The controller's callbacks on a tracking core; see the module docstring.

    ``tracker`` (set at configure, None when released), ``send`` and ``active`` (torques
    flow: the node is active) are set by the node. Python hooks: ``command_listeners``
    (each called with every command published).
    """

    def __init__(self, trigger: str, now_ns: Callable[[], int], logger,
                 on_reference_adopted: Callable[[], None]):
        self.trigger = trigger
        self.now_ns = now_ns
        self.logger = logger
        self.logged = OncePerCause(logger)
        self.on_reference_adopted = on_reference_adopted
        self.tracker = None
        self.send = None
        self.active = False
        self.intake = None
        # Per-tick cost (tick duration, odometry age at commands, missed and late periods),
        # summarised per /diagnostics window; the node sets the period at activate.
        self.tick_statistics = TickStatistics()
        self.command_listeners = []
        self.last_command = None
        self.internal_errors = 0
        self.odometry_received = 0  # timer trigger: raw samples taken
        self.superseded_odometry = 0  # of those, replaced by a newer one before a tick
        self._newest_odometry = None  # timer trigger: (raw bytes, receipt ns) for the tick

    # --- the core -----------------------------------------------------------------------

    def warn_if_grace_capped(self, tracker, settings: ControllerSettings):
        """Warn (once) that odom_grace_periods reaches odom_timeout: no late regime."""
        if not tracker.freshness.has_late_regime:
            self.logged.warn(*grace_capped_warning(settings))

    def retune(self, config, settings: ControllerSettings, names, make_tracker: Callable):
        """Apply a parameter change (``names``) to the configured core, if any.

        Gains or geometry changed (``changes_config``): a new core, ``make_tracker(config,
        settings)``, with the old one's inputs and counters. Else the stale-odometry
        limits (odom_timeout, the grace, max_clock_skew) change in place.
        """
        if self.tracker is None:
            return
        if changes_config(names):
            tracker = make_tracker(config, settings)
            tracker.carry_inputs_from(self.tracker)
            self.tracker = tracker
        else:
            self.tracker.set_odom_timeout(settings.odom_timeout, odom_grace_s(settings))
            self.tracker.set_max_clock_skew(settings.max_clock_skew)
            self.warn_if_grace_capped(self.tracker, settings)

    # --- inputs -----------------------------------------------------------------------

    def open_reference_intake(self, max_reference_points: int, realtime_priority: int = 0):
        """Configure: a reference worker (raw CDR in); no raw sample pending.

        With a ``realtime_priority`` the worker decodes at SCHED_FIFO ``DECODE_PRIORITY``
        (``reference_intake``: an ordinary worker holding the interpreter lock would be
        preempted with it, and the control thread would wait).
        """
        self.intake = ReferenceIntake(functools.partial(
            decoding.cdr_to_reference, max_points=max_reference_points),
            decode_priority=decode_priority_for(realtime_priority))
        self._newest_odometry = None

    def close_reference_intake(self):
        """Release: stop the reference worker."""
        self.intake.close()
        self.intake = None

    def keep_newest_odometry(self, data: bytes):
        """Timer trigger's subscription: keep the newest raw sample for the next tick."""
        if self.tracker is None:
            return
        self.odometry_received += 1
        if self._newest_odometry is not None:
            self.superseded_odometry += 1
        self._newest_odometry = (data, self.now_ns())

    @property
    def pending_odometry_stamp_ns(self) -> int | None:
        """Timer trigger: the stamp of the raw sample the next tick will judge, if any."""
        pending = self._newest_odometry
        return None if pending is None else decoding.cdr_header_stamp_ns(pending[0])

    @zero_on_error
    def on_odometry(self, data: bytes, received_ns=None):
        """Decode, judge and answer one raw sample (odometry trigger, or from a tick)."""
        if self.tracker is None:  # taken before cleanup or shutdown released the core
            return
        started = perf_counter_ns()
        sample = decoding.cdr_odometry_to_sample(data)
        paced = received_ns is None  # from the subscription (odometry trigger), not a tick
        if paced:  # a tick has just taken them
            self.take_references()
        received_ns = self.now_ns() if received_ns is None else received_ns
        verdict, command = self.tracker.on_sample(sample, received_ns=received_ns)
        commanded = False
        if not verdict.accepted:
            self.logged.warn(f'odom.{verdict.reason}',
                             f'rejected odometry: {verdict.reason}: {verdict.detail}')
        elif command is not None and self.active:
            self.publish_command(command)
            self.tick_statistics.command_age(received_ns - command.stamp_ns)
            commanded = True
        if paced:
            self.tick_statistics.tick(received_ns, perf_counter_ns() - started, commanded)

    @zero_on_error
    def on_reference(self, data: bytes):
        """Hand a raw reference to the worker, stamped with its receipt (the subscription)."""
        intake = self.intake
        if intake is None:  # taken before cleanup or shutdown released the intake
            return
        intake.submit(data, self.now_ns())

    @zero_on_error
    def adopt_references(self):
        """Poll timer: adopt the references the worker has decoded."""
        self.take_references()

    def take_references(self):
        """Give each decoded reference to the core; a rejected one keeps the previous."""
        if self.intake is None:  # a callback rclpy took before the node was cleaned up
            return
        for trajectory, received_ns in self.intake.take():
            if isinstance(trajectory, Exception):
                raise trajectory
            verdict = self.tracker.on_reference(trajectory, received_ns=received_ns)
            if not verdict.accepted:
                # Once per cause until a reference is accepted (a flood of one bad plan
                # wrote an ERROR line per message); the rest counted.
                self.logged.error(f'reference.{verdict.reason}',
                                  f'rejected reference ({verdict.reason}): '
                                  f'{verdict.detail}; keeping the previous one')
            else:
                for key in [key for key in self.logged if key.startswith('reference.')]:
                    self.logged.discard(key)
                self.logged.discard('horizon')
                self.on_reference_adopted()

    # --- the tick ---------------------------------------------------------------------

    @zero_on_error
    def on_timer(self):
        """Control timer: references, the pending sample, the core's command at now."""
        started = perf_counter_ns()
        now = self.now_ns()
        self.take_references()
        if self._newest_odometry is not None:
            (data, received_ns), self._newest_odometry = self._newest_odometry, None
            self.on_odometry(data, received_ns)
        command = self.tracker.on_tick(now)
        if command is not None:
            self.publish_command(command)
            self.tick_statistics.command_age(now - command.stamp_ns)
        if self.tracker.horizon_exhausted(now):
            self.logged.warn('horizon', 'the reference horizon has run out: holding its last '
                             'pose')
        if self.trigger == TRIGGER_TIMER:  # else a watchdog tick, not a control period
            self.tick_statistics.tick(now, perf_counter_ns() - started, command is not None)

    # --- outputs ----------------------------------------------------------------------

    def on_internal_error(self, where: str, error: Exception):
        """Zero torques after an unexpected exception; log once per cause; count it."""
        self.internal_errors += 1
        self.logged.warn(f'internal.{where}.{type(error).__name__}',
                         f'internal error in {where}: {type(error).__name__}: {error}; '
                         'zero torques')
        if self.active and self.tracker is not None:
            self.publish_command(self.tracker.zero_command(
                self.now_ns(), INTERNAL_ERROR, f'{type(error).__name__}: {error}'))

    def publish_command(self, command):
        """Publish one command (``send``); a zero's reason is logged once."""
        if not command.engaged:
            detail = f' ({command.detail})' if command.detail else ''
            self.logged.warn(f'zero.{command.reason}', f'zero torques: {command.reason}{detail}')
        self.deliver(command, self.send)

    def deliver(self, command, send: Callable):
        """Make ``command`` the last one, ``send`` it, then tell the listeners."""
        self.last_command = command
        send(command)
        for listener in self.command_listeners:
            listener(command)
