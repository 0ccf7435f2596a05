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

"""The deterministic controller check of a bag (``replay --deterministic``): no ROS graph.

The recorded odometry, reference and /clock drive a fresh
:class:`omni_relay_controller.tracking.TrackingController` through the calls the
controller node makes (control_cycle.py), in bag order, and each command it returns
is compared with the recorded wheel torques of the same stamp, bit for bit or within
:data:`CROSS_MACHINE_ULP_BOUND` units of ulp(torque_limit)
(``omni_relay_controller.reproducibility.ulp_distance``; :func:`comparison_mode`
chooses):

- odometry -> ``on_sample(sample, received_ns=R)``: the verdict and the command of an
  accepted sample or a duplicate come from the core;
- reference -> ``on_reference(trajectory, received_ns=R)`` (a zero "start on receipt"
  stamp starts at R);
- /clock -> ``on_tick(clock)``: the node's control timer on its sim clock (the stale
  watch in odometry trigger);
- the end -> ``shutdown(R)``: the node's last zero command.

R, the node clock at receipt: the newest recorded /clock when the bag has /clock (the
node runs on sim time; 0 before the first), else the message's recorded (log) time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
import struct

from omni_msgs_config import decoding
from omni_msgs_config.contract import DEFAULT_WHEEL_NAMES
from omni_msgs_config.samples import DUPLICATE
from omni_relay_controller.bags.bag import Bag, resolve_topic
from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.provenance import machine_info, recorded_machine, same_machine
from omni_relay_controller.bags.typestore import deserialize
from omni_relay_controller.odometry_freshness import grace_ns_of
from omni_relay_controller.reproducibility import ULP_BOUND, ulp_distance
from omni_relay_controller.tracking import TrackingController, TRIGGER_ODOMETRY

#: Odometry timeout of the deterministic controller for a bag that records no controller
#: settings (recorded before issue 17): the node's default then, with no grace (zero
#: torques past it), the policy such a bag was recorded with.
DEFAULT_ODOM_TIMEOUT_S = 0.01


def recorded_freshness(run, odom_timeout_s: float | None = None) -> dict:
    """Return the stale-odometry keyword arguments of ``TrackingController`` for a bag.

    ``run``: the bag's run metadata (``Bag.run``). A bag that records the controller's
    settings (``controller_settings``, ``bags.run_config``) gets its odom_timeout, grace
    (odom_grace_periods at its control_rate) and max_clock_skew; an older bag the policy
    it was recorded with (:data:`DEFAULT_ODOM_TIMEOUT_S`, no grace). ``odom_timeout_s``
    (``replay --odom-timeout``) overrides the timeout. A malformed entry is a
    :class:`BagError`.
    """
    text = run.get('controller_settings')
    options = {'odom_timeout_s': DEFAULT_ODOM_TIMEOUT_S}
    if text is not None:
        try:
            settings = json.loads(text)
            options = {'odom_timeout_s': float(settings['odom_timeout'])}
            if 'max_clock_skew' in settings:
                options['max_clock_skew_s'] = float(settings['max_clock_skew'])
            if 'odom_grace_periods' in settings:
                options['odom_grace_s'] = grace_ns_of(
                    int(settings['odom_grace_periods']), float(settings['control_rate'])) / 1e9
        except (ValueError, TypeError, KeyError) as error:
            raise BagError(f'controller_settings in the bag metadata are invalid: '
                           f'{type(error).__name__}: {error}') from None
    if odom_timeout_s is not None:
        options['odom_timeout_s'] = odom_timeout_s
    return options


#: Largest difference of one torque a replay on another machine may show, in units of
#: ulp(torque_limit): ``reproducibility.ULP_BOUND`` (the reason is in its module).
CROSS_MACHINE_ULP_BOUND = ULP_BOUND

#: Comparison modes of :func:`deterministic_replay`.
BIT_EXACT, TOLERANT = 'bit-exact', 'tolerant'


def comparison_mode(bag: Bag, bit_exact: bool = False) -> tuple[str, str]:
    """Choose how :func:`deterministic_replay` compares: (``BIT_EXACT``/``TOLERANT``, why).

    Bit for bit when asked (``bit_exact``) or when the bag's recorded machine
    (``provenance.machine_info`` at record time) equals this one in
    ``provenance.MACHINE_IDENTITY_KEYS``; else within :data:`CROSS_MACHINE_ULP_BOUND`.
    """
    if bit_exact:
        return BIT_EXACT, '--bit-exact asked for it'
    same, why = same_machine(recorded_machine(bag.run), machine_info())
    if same:
        return BIT_EXACT, why
    return TOLERANT, why


@dataclass
class ReplayCheck:
    """Outcome of a deterministic replay: which recorded commands were reproduced.

    Recorded and replayed commands are paired per stamp in order (the k-th recorded
    torques of a stamp with the k-th replayed command of that stamp), so a duplicate
    odometry sample answered twice is compared twice. ``identical`` counts the bitwise
    equal pairs, ``mismatches`` the pairs the mode refuses (bit-exact: any difference;
    tolerant: a ``reproducibility.ulp_distance`` above ``ulp_bound`` units of
    ulp(``torque_limit``)).
    """

    compared: int = 0
    identical: int = 0
    mismatches: list = field(default_factory=list)  # (stamp_ns, recorded, replayed)
    mode: str = BIT_EXACT
    mode_reason: str = 'bit for bit (the default of deterministic_replay)'
    ulp_bound: float | None = None  # tolerant mode only
    torque_limit: float = 1.0  # N*m per wheel: the ulp unit is ulp(torque_limit)
    max_ulp_distance: float = 0.0  # over every compared pair
    max_abs_difference: float = 0.0  # over every compared pair (inf for a non-finite one)
    unmatched_recorded: int = 0  # recorded torques with no replayed command of that stamp
    unmatched_replayed: int = 0  # stamps answered in replay, with no recorded torques
    odometry: int = 0
    duplicate_odometry: int = 0
    rejected_odometry: int = 0
    references: int = 0
    clock: int = 0
    stale_commands: int = 0  # zero torques of the stale-odometry watch (/clock driven)
    shutdown_zero: int = 0  # the controller's final zero torques (SIGINT/SIGTERM)
    unanswered_duplicates: int = 0  # re-sent samples in the bag the controller did not take
    replayed: list = field(default_factory=list)  # Commands, in order
    #: Recorded controller_state (errors, rates, sliding variables, u) compared with the
    #: replayed command's law output (not part of ``ok``: a monitoring topic).
    states_compared: int = 0
    state_mismatches: list = field(default_factory=list)  # (stamp_ns, recorded, replayed)

    @property
    def ok(self) -> bool:
        return (self.compared > 0 and not self.mismatches
                and not self.unmatched_recorded and not self.unmatched_replayed)

    def compare(self, stamp: int, recorded, replayed) -> None:
        """Compare one recorded command with its replayed one, in this check's mode."""
        self.compared += 1
        if bits(recorded) == bits(replayed):
            self.identical += 1
            return
        distance = ulp_distance(recorded, replayed, self.torque_limit)
        self.max_ulp_distance = max(self.max_ulp_distance, distance)
        difference = max((abs(r - p) for r, p in zip(recorded, replayed)), default=math.inf)
        if len(recorded) != len(replayed) or math.isnan(difference):
            difference = math.inf
        self.max_abs_difference = max(self.max_abs_difference, difference)
        if self.mode == BIT_EXACT or not distance <= self.ulp_bound:
            self.mismatches.append((stamp, recorded, replayed))

    def comparison_line(self) -> str:
        """One line: the mode, why, and the largest differences seen."""
        bound = '' if self.mode == BIT_EXACT else \
            f' (bound {self.ulp_bound:g} x ulp({self.torque_limit:g} N*m))'
        return (f'compared {self.compared} commands {self.mode}{bound}: {self.mode_reason}; '
                f'{self.identical} bit identical, {len(self.mismatches)} mismatched; '
                f'largest difference {self.max_ulp_distance:g} x ulp(torque_limit), '
                f'{self.max_abs_difference:.3g} absolute')

    def summary(self) -> dict:
        def number(value):  # JSON has no inf: say it in words
            return value if math.isfinite(value) else str(value)
        return {'compared': self.compared, 'identical': self.identical,
                'mismatched': len(self.mismatches), 'mode': self.mode,
                'mode_reason': self.mode_reason, 'ulp_bound': self.ulp_bound,
                'ulp_unit': math.ulp(self.torque_limit),
                'max_ulp_distance': number(self.max_ulp_distance),
                'max_abs_difference': number(self.max_abs_difference),
                'unmatched_recorded': self.unmatched_recorded,
                'unmatched_replayed': self.unmatched_replayed, 'odometry': self.odometry,
                'duplicate_odometry': self.duplicate_odometry,
                'rejected_odometry': self.rejected_odometry, 'references': self.references,
                'clock': self.clock, 'stale_commands': self.stale_commands,
                'shutdown_zero': self.shutdown_zero,
                'unanswered_duplicates': self.unanswered_duplicates,
                'states_compared': self.states_compared,
                'states_mismatched': len(self.state_mismatches),
                'bit_identical': self.ok and self.identical == self.compared, 'ok': self.ok}

    def compare_state(self, stamp: int, recorded, replayed) -> None:
        """Compare a recorded controller_state's 12 law values with the replayed ones.

        Bit for bit in bit-exact mode; tolerant: within ``ulp_bound`` ulps of the largest
        recorded value (they have no torque limit to scale by).
        """
        self.states_compared += 1
        if bits(recorded) == bits(replayed):
            return
        finite = [abs(v) for v in recorded if math.isfinite(v)]
        scale = max(finite, default=0.0) or 1.0
        if self.mode == BIT_EXACT or not ulp_distance(recorded, replayed,
                                                      scale) <= self.ulp_bound:
            self.state_mismatches.append((stamp, recorded, replayed))


def bits(values) -> bytes:
    """Pack float64 values to IEEE-754 bytes: equal bytes means bitwise-equal floats."""
    return struct.pack(f'<{len(values)}d', *values)


class NodeClock:
    """The controller node's clock at each message, as the bag lets it be known.

    With /clock in the bag: the newest /clock so far (0 before the first, as a node
    on sim time before any /clock); without: the message's recorded (log) time.
    """

    def __init__(self, has_clock: bool):
        self.has_clock = has_clock
        self.sim_ns = 0

    def at(self, log_time_ns: int) -> int:
        """R for a message recorded at ``log_time_ns``."""
        return self.sim_ns if self.has_clock else int(log_time_ns)


def deterministic_replay(bag: Bag, config, *, odom_topic='odom',
                         reference_topic='reference', torques_topic='wheel_torques',
                         clock_topic='/clock', wheel_names=None,
                         state_topic='controller_state',
                         odom_timeout_s=None, law=None,
                         mode: str = BIT_EXACT, mode_reason: str | None = None,
                         ulp_bound: float = CROSS_MACHINE_ULP_BOUND) -> ReplayCheck:
    """Drive a fresh TrackingController with the bag's inputs (see the module docstring).

    Its stale-odometry policy is the recorded one (:func:`recorded_freshness`;
    ``odom_timeout_s`` overrides the timeout).

    Recorded torques (sensor_msgs/JointState, stamped with the odometry sample they
    answer) are paired per stamp with the replayed commands and compared in ``mode``
    (``BIT_EXACT``, the default, or ``TOLERANT``: within ``ulp_bound`` units of
    ulp(``config.wheels.torque_limit``);
    :func:`comparison_mode` gives the mode and the reason for a bag);
    replayed answers to duplicates beyond the recorded ones are counted as
    ``unanswered_duplicates`` (the node's KEEP_LAST 10 queue can drop re-sends that the
    recorder's KEEP_ALL queue keeps; a duplicate's answer equals the first one's). The
    last recorded torques are the node's shutdown zero when they equal, bit for bit,
    the core's ``shutdown`` command and no replayed command is left for them: counted
    as ``shutdown_zero``, not compared.
    """
    wheel_names = tuple(wheel_names or DEFAULT_WHEEL_NAMES)
    topics = {}
    for role, name in (('odom', odom_topic), ('reference', reference_topic),
                       ('torques', torques_topic)):
        found = resolve_topic(bag, name)
        if found is None:
            raise BagError(f'{bag.path}: no {name} topic in the bag (topics: '
                           f'{", ".join(bag.topics) or "none"})')
        topics[found] = role
    clock = resolve_topic(bag, clock_topic) if clock_topic else None
    if clock is not None:
        topics[clock] = 'clock'
    state = resolve_topic(bag, state_topic) if state_topic else None
    if state is not None and bag.topics[state].msgtype == 'std_msgs/msg/Float64MultiArray':
        topics[state] = 'state'
    node_clock = NodeClock(clock is not None)
    try:
        controller = TrackingController(config, law, trigger=TRIGGER_ODOMETRY,
                                        **recorded_freshness(bag.run, odom_timeout_s))
    except ValueError as error:
        raise BagError(str(error)) from None
    if mode not in (BIT_EXACT, TOLERANT):
        raise ValueError(f'unknown comparison mode {mode!r}')
    check = ReplayCheck(mode=mode, ulp_bound=ulp_bound if mode == TOLERANT else None,
                        torque_limit=float(config.wheels.torque_limit))
    if mode_reason is not None:
        check.mode_reason = mode_reason
    recorded: dict[int, list] = {}
    replayed: dict[int, list] = {}
    states: dict[int, list] = {}
    last_recorded = None  # (stamp, torques) of the last recorded message, bag order
    last_log_ns = 0

    def answer(command):
        replayed.setdefault(command.stamp_ns, []).append(command)
        check.replayed.append(command)

    for topic, log_ns, data in bag.messages(list(topics)):
        role = topics[topic]
        last_log_ns = log_ns
        msg = deserialize(data, bag.topics[topic].msgtype,
                          f'{bag.path}: {topic} logged at {log_ns} ns')
        if role == 'odom':
            check.odometry += 1
            verdict, command = controller.on_sample(decoding.odometry_to_sample(msg),
                                                    received_ns=node_clock.at(log_ns))
            if not verdict.accepted:
                check.rejected_odometry += 1
            check.duplicate_odometry += verdict.reason == DUPLICATE
            if command is not None:
                answer(command)
        elif role == 'reference':
            check.references += 1
            controller.on_reference(decoding.trajectory_to_reference(msg),
                                    received_ns=node_clock.at(log_ns))
        elif role == 'state':
            values = [float(v) for v in msg.data]
            if len(values) == 15:  # contract.CONTROLLER_STATE_FIELDS
                stamp = int(values[0]) * 1_000_000_000 + int(values[1]) \
                    if all(math.isfinite(v) for v in values[:2]) else -1
                states.setdefault(stamp, []).append(values[3:])
        elif role == 'clock':
            check.clock += 1
            node_clock.sim_ns = decoding.stamp_to_ns(msg.clock)
            command = controller.on_tick(node_clock.sim_ns)
            if command is not None:
                check.stale_commands += 1
                answer(command)
        else:
            stamp = decoding.stamp_to_ns(msg.header.stamp)
            try:
                torques = decoding.joint_state_to_torques(msg, wheel_names)
            except decoding.CommandError as error:
                raise BagError(f'{bag.path}: recorded {topic} at {stamp} ns is not a '
                               f'command of {", ".join(wheel_names)}: {error}') from None
            recorded.setdefault(stamp, []).append(torques)
            last_recorded = (stamp, torques)
    final = controller.shutdown(node_clock.at(last_log_ns))
    if final is not None and last_recorded is not None and \
            last_recorded[0] == final.stamp_ns and \
            len(recorded[final.stamp_ns]) > len(replayed.get(final.stamp_ns, ())) and \
            bits(last_recorded[1]) == bits(final.torques):
        recorded[final.stamp_ns].pop()  # the zero of a controller stopped by a signal
        check.shutdown_zero = 1
    for stamp, values in recorded.items():
        commands = replayed.get(stamp, [])
        for torques, command in zip(values, commands):
            check.compare(stamp, torques, command.torques)
        check.unmatched_recorded += max(0, len(values) - len(commands))
        # Fewer answers than samples of a stamp: re-sent duplicates the controller never
        # took (its KEEP_LAST 10 queue overflows when the plant re-sends faster than it
        # answers, while the recorder's KEEP_ALL queue keeps them). Not an error: a
        # duplicate's answer equals the first one, which was compared.
        check.unanswered_duplicates += max(0, len(commands) - len(values)) if values else 0
    for stamp, values in states.items():
        outputs = [c.output for c in replayed.get(stamp, [])]
        for recorded_state, output in zip(values, outputs):
            replayed_state = [math.nan] * 12 if output is None else \
                [*output.errors, *output.rates, *output.sliding, *output.u]
            check.compare_state(stamp, recorded_state, [float(v) for v in replayed_state])
    # Commands after the last recorded torques are not missing: the recording ended (or,
    # in a salvaged bag, the chunk holding their torques was lost).
    last = max(recorded, default=-1)
    check.unmatched_replayed = sum(1 for stamp in replayed
                                   if stamp <= last and stamp not in recorded)
    return check
