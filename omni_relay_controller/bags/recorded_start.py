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

"""Where a recorded run's transient starts: the controller's first engaged command.

In real time the three nodes start when their processes are ready: the reference's
t = 0 is the reference node's start (its ``origin_s`` in /diagnostics), the plant starts
at its initial state (the reference pose at t = 0 plus ``simulation.initial_error``) and
coasts under zero torque, and the controller engages only when it holds a reference and
odometry, one to several seconds later on a busy machine. So the real loop's transient
starts from the state of the sample its first engaged command answers, at reference time
t_e = that sample's stamp - the reference's origin, not from the configured initial error
at t = 0 as ``simulate`` starts. A law whose error is still in its transient at the end
of the run (super-twisting's tail on the sliding surface, x' = -(v/mu) x (13), about
3 s per e-fold) then ends a run of the same length at a different error. A plant and a
reference node with ``wait_for_controller`` (``sim.launch.py``, the benches) hold the
initial state and the reference's t = 0 until the controller is ready: then t_e is ~0
(minus the milliseconds of ``controller_ready``'s latency) and the state the configured
initial error, the start this finds.

:func:`engaged_start` (pure) finds that start in a run's odometry and commands;
:func:`read_start` reads them from a bag. A recorder whose odometry subscription matched
late (seconds, on a loaded machine) holds no sample for the first engaged commands; then
the start is the first engaged command whose sample the bag holds, and ``engaged_before``
counts the engaged commands before it (with the controller's ``engaged_commands`` of its
first /diagnostics report, those the bag lacks altogether too): 0 is the controller's own
first engagement, where a stateful law starts afresh; otherwise the offline run's law
starts afresh where the real one did not. The offline run that reproduces the recording
starts there (``timed_run.simulate_timed(state0=start.state,
reference_time_s=start.reference_time_s, duration=start.duration_s)``).
"""

from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal, InvalidOperation

from omni_msgs_config import decoding
from omni_relay_controller.bags.bag import Bag, resolve_loop_topics
from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.typestore import deserialize

#: The reference node's /diagnostics key of its reference's t = 0 (s on its clock).
ORIGIN_KEY = 'origin_s'
#: The controller's /diagnostics count of engaged commands (TrackingController.status).
ENGAGED_KEY = 'engaged_commands'


@dataclass(frozen=True)
class RecordedStart:
    """The first engaged command of a run (integer ns stamps; see the module doc).

    ``engage_stamp_ns``: the stamp of the odometry sample it answers; ``state``: that
    sample (xi, eta, psi, xi', eta', psi'; measured, so with the plant's noise if any);
    ``origin_ns``: the reference's t = 0 (None: not recorded); ``end_stamp_ns``: the
    last odometry stamp of the run; ``engaged_before``: engaged commands before it
    (0: the controller's first engagement; module doc).
    """

    engage_stamp_ns: int
    state: tuple
    origin_ns: int | None
    end_stamp_ns: int
    engaged_before: int = 0

    @property
    def reference_time_s(self) -> float | None:
        """The reference's time at the engaged sample (s), None without its origin."""
        if self.origin_ns is None:
            return None
        return (self.engage_stamp_ns - self.origin_ns) / 1e9

    @property
    def duration_s(self) -> float:
        """From the engaged sample to the last odometry sample (s)."""
        return (self.end_stamp_ns - self.engage_stamp_ns) / 1e9

    def as_dict(self) -> dict:
        """Plain values for a JSON report."""
        return {'engage_stamp_ns': self.engage_stamp_ns, 'state': list(self.state),
                'origin_ns': self.origin_ns, 'reference_time_s': self.reference_time_s,
                'duration_s': self.duration_s, 'engaged_before': self.engaged_before}


def origin_ns_of(text: str) -> int:
    """Return the decimal seconds ``text`` (the reference node's ``origin_s``) in whole ns.

    Exact (decimal arithmetic): '1797527638.320' is 1797527638320000000 ns, which a
    float of the epoch seconds (256 ns apart there) need not give.
    """
    try:
        value = Decimal(text.strip()) * 1_000_000_000
    except InvalidOperation:
        raise ValueError(f'{ORIGIN_KEY} {text!r} is not a number of seconds') from None
    if not value.is_finite():
        raise ValueError(f'{ORIGIN_KEY} {text!r} is not a number of seconds')
    return int(value.to_integral_value())


def engaged_start(odometry, commands, origin_ns: int | None = None,
                  unrecorded_engaged: int = 0) -> RecordedStart:
    """Return the start of the run: the first engaged command with its sample (module doc).

    ``odometry``: (stamp ns, state) of each sample in order; ``commands``: (stamp ns,
    zero) of each torque command in order (a command is stamped with the sample it
    answers; a zero command is not engaged); ``unrecorded_engaged``: engaged commands
    sent before the bag's first one (added to ``engaged_before``). ValueError without an
    engaged command whose sample the bag holds.
    """
    states = {}
    end = None
    for stamp, state in odometry:
        states.setdefault(int(stamp), tuple(float(v) for v in state))
        end = int(stamp) if end is None else max(end, int(stamp))
    before = int(unrecorded_engaged)
    engaged = None
    for stamp, zero in commands:
        if zero:
            continue
        if int(stamp) in states:
            engaged = int(stamp)
            break
        before += 1
    if engaged is None:
        raise ValueError('no engaged (non-zero) command answering a recorded odometry '
                         'sample: the controller never engaged' if before == unrecorded_engaged
                         else f'none of the {before} engaged commands answers a recorded '
                         'odometry sample')
    return RecordedStart(engaged, states[engaged],
                         None if origin_ns is None else int(origin_ns), end, before)


def read_start(bag: Bag, *, odom_topic='odom', torques_topic='wheel_torques',
               diagnostics_topic='/diagnostics') -> RecordedStart:
    """Read :func:`engaged_start` of a bag; the origin from the reference node's report.

    BagError when the bag has no odometry or torques, or no engaged command.
    """
    odom, tau, diag = resolve_loop_topics(bag, 'the start', odom_topic, torques_topic,
                                          diagnostics_topic)
    odometry, commands, origin = [], [], None
    # The controller's first report of engaged_commands against the bag's count by then.
    unrecorded = 0
    reported = False
    topics = [t for t in (odom, tau, diag) if t is not None]
    for topic, log_ns, data in bag.messages(topics):
        where = f'{bag.path}: {topic} logged at {log_ns} ns'
        if topic == odom:
            sample = decoding.cdr_odometry_to_sample(data)
            odometry.append((sample.stamp_ns, sample.state))
        elif topic == tau:
            msg = deserialize(data, bag.topics[tau].msgtype, where)
            commands.append((decoding.stamp_to_ns(msg.header.stamp),
                             not any(float(v) != 0.0 for v in msg.effort)))
        elif origin is None or not reported:
            msg = deserialize(data, bag.topics[diag].msgtype, where)
            for values in decoding.diagnostic_values(msg).values():
                if ORIGIN_KEY in values and origin is None:
                    origin = origin_ns_of(values[ORIGIN_KEY])
                elif ENGAGED_KEY in values and not reported \
                        and values[ENGAGED_KEY].isdigit():
                    reported = True
                    recorded = sum(1 for _, zero in commands if not zero)
                    unrecorded = max(0, int(values[ENGAGED_KEY]) - recorded)
    try:
        return engaged_start(odometry, commands, origin, unrecorded)
    except ValueError as error:
        raise BagError(f'{bag.path}: {error}') from None
