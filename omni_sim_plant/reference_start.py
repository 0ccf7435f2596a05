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

"""When the reference node's reference (3) starts: its t = 0 (the origin) and chunk stamps.

Pure policy of ``reference_node`` (no rclpy); all times are integer ns of the node clock.

Without ``wait_for_controller`` the origin is fixed at the node's start: simulated time 0,
or (real time) the grid point at or before the start. A real-time controller that engages
seconds later then starts from wherever the robot went, at reference time t_e > 0.

With ``wait_for_controller`` the origin waits for the controller's latched
``controller_ready`` (active and holding a reference). The controller cannot be ready
without a reference, so while waiting every chunk starts at reference time 0 and carries
stamp 0, which the contract reads as "start on receipt" (``TrackingController.on_reference``):
a controller that takes it starts the reference at its own receipt, so it engages at
reference time 0, at the configured initial error. The first ``ready`` fixes the origin at
the time the node hears it (its receipt, not rounded to a grid, which is the controller's
receipt plus the latency of adopting and of ``controller_ready``, ~1 ms); from then on the
chunks are stamped on the grid ``origin + k * step``. Once started it stays started: a
controller that leaves and comes back picks up the chunk in force, as without waiting.
In lockstep the plant holds /clock at 0 until the same flag, so the origin stays 0.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ReferenceStart:
    """The reference's origin (ns of the node clock), or None while it waits for ready."""

    origin_ns: int | None

    @property
    def waiting(self) -> bool:
        """Whether the origin still waits for controller_ready."""
        return self.origin_ns is None


def initial_start(now_ns: int, step_ns: int, use_sim_time: bool,
                  wait_for_controller: bool) -> ReferenceStart:
    """Return the start at the node's start (module doc): waiting, 0, or the grid point."""
    if wait_for_controller:
        return ReferenceStart(None)
    if use_sim_time:
        return ReferenceStart(0)
    return ReferenceStart((int(now_ns) // int(step_ns)) * int(step_ns))


def on_controller_ready(start: ReferenceStart, ready: bool, now_ns: int) -> ReferenceStart:
    """Return the start after a controller_ready of ``ready`` heard at ``now_ns``.

    The first True fixes the origin at ``now_ns`` (never before the clock's 0); anything
    else leaves ``start`` as it is.
    """
    if not start.waiting or not ready:
        return start
    return ReferenceStart(max(0, int(now_ns)))


def chunk_start(start: ReferenceStart, now_ns: int, step_ns: int) -> int:
    """Return the stamp of the chunk to publish at ``now_ns`` (ns).

    Waiting: 0 ("start on receipt"; its points from reference time 0). Started: the grid
    point ``origin + k * step`` one step before the one at or before now, never before
    the origin.
    """
    if start.waiting:
        return 0
    elapsed = int(now_ns) - start.origin_ns
    return start.origin_ns + max(0, elapsed // int(step_ns) - 1) * int(step_ns)


def chunk_origin(start: ReferenceStart) -> int:
    """Return the origin the chunks sample against: 0 while waiting (stamp 0, t = 0)."""
    return 0 if start.waiting else start.origin_ns


def path_origin(start: ReferenceStart, now_ns: int) -> int:
    """Return the origin of reference_path at ``now_ns``: the origin, or now while waiting."""
    return int(now_ns) if start.waiting else start.origin_ns
