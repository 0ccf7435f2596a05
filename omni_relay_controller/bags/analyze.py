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

"""``analyze_bag``: the metrics and plots of ``simulate`` from a recorded run.

A bag from the simulated plant or from a real robot gives, per odometry sample: the
state (``decoding.odometry_to_sample``), the reference sample in force at its stamp,
the errors (4)
and the sliding variables (13) (``relay_law.tracking_errors`` / ``sliding_variables``
with the run's gains), and the wheel torques answering it, mapped to the generalized
forces u (``WheelMapping.generalized_forces``). ``metrics.tracking_metrics`` turns those
into the same figures as ``simulate``; the plots are ``simulate``'s (Fig. 2 path, errors,
torques) plus the sliding variables.

Which samples count and which reference is in force is the controller's policy, not a
copy of it: the bag's references and odometry go through a
:class:`omni_relay_controller.tracking.TrackingController` as the controller node
feeds them (``on_reference`` / ``on_sample`` with the node clock at receipt, as in
``bags.check``): an accepted sample (not a duplicate, not rejected) is analysed against
the reference the core holds, started on receipt when its stamp is zero.

A bag is analysed only if its decoded values are ones a recording can hold
(:class:`Plausibility`): finite odometry, references and torques, torques within the
config's ``wheels.torque_limit``, header stamps in order per topic; else one line and
exit 1. A metric that comes out non-finite is refused the same way. Whether the bag's
CRCs cover it is reported (``integrity``), and the recorded torques are checked against
what the controller computes from the recorded inputs (``consistency``, the check of
``replay --deterministic``): a difference is a flag (a warning line and ``flags``), not
a refusal, since a real-time run may legitimately differ (docs/reference/bags.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
from pathlib import Path
import sys

import numpy as np

from omni_msgs_config import decoding
from omni_msgs_config.contract import DEFAULT_WHEEL_NAMES
from omni_msgs_config.params import ConfigError
from omni_msgs_config.samples import ACCEPTED, implausibility
from omni_msgs_config.timing import timing_yaml
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.bags import timing_stats
from omni_relay_controller.bags.bag import Bag, resolve_topic
from omni_relay_controller.bags.cli import finite, input_files, Parser, report
from omni_relay_controller.bags.deterministic_replay import (comparison_mode,
                                                             deterministic_replay, NodeClock,
                                                             recorded_freshness)
from omni_relay_controller.bags.errors import (BagError, EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK,
                                               UsageError)
from omni_relay_controller.bags.provenance import (config_of, describe_machine, load_config_file,
                                                   machine_info, recorded_machine)
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.run_config import describe_source
from omni_relay_controller.bags.salvage import write_recovered
from omni_relay_controller.bags.typestore import deserialize
from omni_relay_controller.laws.interface import sliding_variables, tracking_errors
from omni_relay_controller.metrics import tracking_metrics
from omni_relay_controller.optional import pyplot
from omni_relay_controller.output_files import (check_distinct, check_output_path,
                                                check_plot_format, OutputError, stdout_failed,
                                                written, written_text)
from omni_relay_controller.plotting import plot_runs
from omni_relay_controller.tracking import TrackingController, TRIGGER_ODOMETRY


@dataclass
class RecordedRun:
    """Samples of a recorded run, shaped as ``simulator.SimulationResult`` for plotting."""

    t: np.ndarray  # (K,) s from the first analysed sample
    stamps_ns: np.ndarray  # (K,) odometry stamps
    state: np.ndarray  # (K + 1, 6): the last row repeats the last sample
    reference: np.ndarray  # (K, 3)
    errors: np.ndarray  # (K, 3)
    rates: np.ndarray  # (K, 3)
    sliding: np.ndarray  # (K, 3)
    torques: np.ndarray  # (K, N), NaN-free; zeros where none was recorded
    u_applied: np.ndarray  # (K, 3)
    control_rate: float
    notes: list = field(default_factory=list)
    has_torques: bool = True


class Plausibility:
    """Refuse decoded values no recording of these nodes can hold (:class:`BagError`, exit 1).

    Non-finite numbers, wheel torques beyond ``torque_limit`` (the controller saturates
    at it), a header stamp before the previous one of the same topic (publishers stamp
    in order; re-sends repeat a stamp). In a bag without CRCs such values are the visible
    part of damage. One exception: a wheel-torque stamp may go back after a zero command,
    which the controller stamps with its own clock when it answers no odometry sample (the
    first command answering a sample carries that sample's earlier stamp).
    """

    def __init__(self, bag: Bag, torque_limit: float):
        self.bag = bag
        self.torque_limit = float(torque_limit)
        self.last_stamp: dict[str, int] = {}

    def refuse(self, topic: str, log_ns: int, what: str):
        raise BagError(f'{self.bag.path}: {topic} logged at {log_ns} ns: {what}, which no '
                       'recording holds; the bag is damaged (no analysis)')

    def stamp(self, topic: str, log_ns: int, stamp_ns: int, may_go_back: bool = False) -> None:
        """Check that ``stamp_ns`` does not go back on ``topic`` (unless ``may_go_back``)."""
        previous = self.last_stamp.get(topic)
        if previous is not None and stamp_ns < previous and not may_go_back:
            self.refuse(topic, log_ns, f'stamp {stamp_ns} ns before the previous one '
                        f'({previous} ns)')
        self.last_stamp[topic] = stamp_ns

    def finite(self, topic: str, log_ns: int, name: str, values) -> None:
        """Check that every value is a finite number."""
        if not all(math.isfinite(v) for v in values):
            self.refuse(topic, log_ns, f'a non-finite {name} ({", ".join(map(str, values))})')

    def state(self, topic: str, log_ns: int, values) -> None:
        """Check an odometry state: finite and one a robot can have (``implausibility``)."""
        self.finite(topic, log_ns, 'odometry value', values)
        problem = implausibility(values)
        if problem is not None:
            self.refuse(topic, log_ns, f'an odometry state no robot has ({problem})')

    def torques(self, topic: str, log_ns: int, values) -> None:
        """Check wheel torques: finite and within +-torque_limit."""
        self.finite(topic, log_ns, 'torque', values)
        beyond = [v for v in values if abs(v) > self.torque_limit]
        if beyond:
            self.refuse(topic, log_ns, f'a torque of {beyond[0]!r} N*m, beyond the '
                        f'torque limit {self.torque_limit:g} N*m')

    def reference(self, topic: str, log_ns: int, msg) -> None:
        """Check every number of a trajectory_msgs/MultiDOFJointTrajectory."""
        for point in msg.points:
            values = []
            for tf in point.transforms:
                values += [tf.translation.x, tf.translation.y, tf.translation.z,
                           tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w]
            for twist in (*point.velocities, *point.accelerations):
                values += [twist.linear.x, twist.linear.y, twist.linear.z,
                           twist.angular.x, twist.angular.y, twist.angular.z]
            self.finite(topic, log_ns, 'reference value', [float(v) for v in values])


def extract_run(bag: Bag, config, *, odom_topic='odom', reference_topic='reference',
                torques_topic='wheel_torques', clock_topic='/clock', wheel_names=None
                ) -> RecordedRun:
    """Pair odometry, reference and torques of a bag into samples (see module docstring)."""
    wheel_names = tuple(wheel_names or DEFAULT_WHEEL_NAMES)
    notes = []
    odom = resolve_topic(bag, odom_topic)
    ref = resolve_topic(bag, reference_topic)
    tau_topic = resolve_topic(bag, torques_topic)
    if odom is None or not bag.topics[odom].count:
        raise BagError(f'{bag.path}: no {odom_topic} messages; nothing to analyse (topics: '
                       f'{", ".join(bag.topics) or "none"})')
    if ref is None or not bag.topics[ref].count:
        raise BagError(f'{bag.path}: no {reference_topic} messages, so no errors (4) can be '
                       'computed; record the reference topic too')
    if tau_topic is None or not bag.topics[tau_topic].count:
        notes.append(f'no {torques_topic} messages: effort and chattering metrics are zero')
    wheels = WheelMapping.from_config(config)
    clock = resolve_topic(bag, clock_topic) if clock_topic else None
    node_clock = NodeClock(clock is not None)
    # The controller's policy decides which samples count and which reference is in
    # force; its commands are not used here (the recorded torques are analysed).
    core = TrackingController(config, trigger=TRIGGER_ODOMETRY,
                              **recorded_freshness(bag.run))
    samples, torques = [], {}
    rejected_reference = rejected_odometry = 0
    plausible = Plausibility(bag, config.wheels.torque_limit)
    previous_was_zero = False
    topics = [t for t in (odom, ref, tau_topic, clock) if t is not None]
    for topic, log_ns, data in bag.messages(topics):
        msg = deserialize(data, bag.topics[topic].msgtype,
                          f'{bag.path}: {topic} logged at {log_ns} ns')
        if topic == clock:
            node_clock.sim_ns = decoding.stamp_to_ns(msg.clock)
            plausible.stamp(topic, log_ns, node_clock.sim_ns)
        elif topic == ref:
            plausible.reference(topic, log_ns, msg)
            verdict = core.on_reference(decoding.trajectory_to_reference(msg),
                                        received_ns=node_clock.at(log_ns))
            rejected_reference += not verdict.accepted
        elif topic == odom:
            try:
                sample = decoding.odometry_to_sample(msg)
            except (ValueError, ArithmeticError) as error:
                plausible.refuse(topic, log_ns, f'odometry that does not convert ({error})')
            plausible.stamp(topic, log_ns, sample.stamp_ns)
            plausible.state(topic, log_ns, sample.state)
            verdict = core.on_odometry(sample, received_ns=node_clock.at(log_ns))
            if not verdict.accepted:
                rejected_odometry += 1
            if verdict.reason != ACCEPTED or core.reference is None:
                continue
            samples.append((sample, core.reference.sample(sample.stamp_ns)))
        else:
            stamp_ns = decoding.stamp_to_ns(msg.header.stamp)
            # A zero command that answers no sample carries the controller's clock; the
            # first command after it answers the first sample, stamped a little earlier.
            plausible.stamp(topic, log_ns, stamp_ns, may_go_back=previous_was_zero)
            previous_was_zero = not any(msg.effort)
            plausible.finite(topic, log_ns, 'torque', [float(v) for v in msg.effort])
            try:
                torques[stamp_ns] = decoding.joint_state_to_torques(msg, wheel_names)
                plausible.torques(topic, log_ns, torques[stamp_ns])
            except decoding.CommandError as error:
                notes.append(f'torques at {msg.header.stamp.sec}.{msg.header.stamp.nanosec:09d}'
                             f' skipped: {error}')
    if rejected_reference:
        notes.append(f'{rejected_reference} invalid reference message(s) ignored')
    if rejected_odometry:
        notes.append(f'{rejected_odometry} odometry message(s) rejected by the controller '
                     'policy (not analysed)')
    if len(samples) < 2:
        raise BagError(f'{bag.path}: fewer than 2 odometry samples while a reference was '
                       'in force; nothing to analyse')
    stamps = np.array([s.stamp_ns for s, _ in samples], dtype=np.int64)
    state = np.array([s.state for s, _ in samples], dtype=float)
    errors, rates, sliding, reference = [], [], [], []
    for sample, ref_sample in samples:
        e, r = tracking_errors(sample.state, ref_sample)
        errors.append(e)
        rates.append(r)
        sliding.append(sliding_variables(e, r, config.gains))
        reference.append(ref_sample.position)
    # Torques answering each sample (same stamp); a sample without one holds the previous.
    tau = np.zeros((len(samples), config.wheels.count))
    missing = 0
    last = np.zeros(config.wheels.count)
    for k, stamp in enumerate(stamps):
        if int(stamp) in torques:
            last = np.array(torques[int(stamp)])
        else:
            missing += 1
        tau[k] = last
    if torques and missing:
        notes.append(f'{missing} of {len(samples)} samples had no torques of their stamp '
                     '(previous held)')
    u = np.array([wheels.generalized_forces(tuple(row)) for row in tau])
    period = np.median(np.diff(stamps)) * 1e-9
    return RecordedRun(
        t=(stamps - stamps[0]) * 1e-9, stamps_ns=stamps,
        state=np.vstack([state, state[-1:]]), reference=np.array(reference),
        errors=np.array(errors), rates=np.array(rates), sliding=np.array(sliding),
        torques=tau, u_applied=u, control_rate=1.0 / period if period > 0 else 0.0,
        notes=notes, has_torques=bool(torques))


def plot_sliding(run: RecordedRun, path, title: str = '') -> None:
    """Write the sliding variables z1, z2, z3 of (13) against time to ``path``."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    for j, label in enumerate(('z1 (m)', 'z2 (m)', 'z3 (rad)')):
        ax.plot(run.t, run.sliding[:, j], lw=0.8, label=label)
    ax.axhline(0.0, color='k', lw=0.5)
    ax.set_xlabel('t (s)')
    ax.set_ylabel('sliding variable (13)')
    ax.set_title(title or 'sliding variables (13)')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper right', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def analyze(bag: Bag, config, *, window: float | None = None, **topics) -> dict:
    """Metrics of a bag as a JSON-ready dict (``simulate``'s metric names)."""
    run = extract_run(bag, config, **topics)
    window = config.simulation.metrics_window if window is None else window
    metrics = tracking_metrics(run.t, run.errors, run.u_applied, window).as_dict()
    bad = [name for name, value in metrics.items()
           if isinstance(value, float) and not math.isfinite(value)]
    if bad:
        raise BagError(f'{bag.path}: {bad[0]} = {metrics[bad[0]]} is not a result (a '
                       f'non-finite metric{f", and {len(bad) - 1} more" if bad[1:] else ""}'
                       '); the bag holds values no run produces')
    consistency, flags = _consistency(bag, config, run, topics)
    timing, no_timing = _timing(bag, window, topics)
    info = {k: v for k, v in bag.run.items() if k != 'config_yaml'}
    here = machine_info()
    return {'bag': str(bag.path), 'status': bag.status,
            'notes': bag.notes + run.notes + ([f'no timing: {no_timing}'] if no_timing else []),
            'recorded_on': describe_machine(recorded_machine(bag.run)),
            'analyzed_on': describe_machine(here), 'analyzed_by': {
                k: here[k] for k in ('package_version', 'git_commit')},
            'integrity': 'verified' if bag.verified else 'unverified',
            'consistency': consistency, 'flags': flags,
            'samples': int(len(run.t)), 'duration_s': float(run.t[-1]),
            'control_rate_hz': run.control_rate, 'config': config.name, 'run': info,
            **metrics, 'timing': timing}, run


def _timing(bag: Bag, window: float, topics: dict) -> tuple[dict | None, str | None]:
    """Measure the run's timing over the metrics window (``timing_stats``).

    Returns (the statistics, None), or (None, why there are none: no commands, a sim clock).
    """
    names = {k: topics[k] for k in ('odom_topic', 'torques_topic') if topics.get(k)}
    try:
        return timing_stats.timing_statistics(timing_stats.read_timing(bag, **names),
                                              timing_stats.recorded_rate(bag.run),
                                              window_s=window), None
    except BagError as error:
        return None, str(error)


def _consistency(bag: Bag, config, run: RecordedRun, topics: dict) -> tuple[dict, list]:
    """Replay the controller on the recorded inputs and compare with the recorded torques.

    Returns (the replay's summary with ``checked``, flag lines). Not checked without
    recorded torques; a replay that cannot run on recorded torques (one that names other
    wheels, say) is a flag with its reason.
    """
    if not run.has_torques:
        return {'checked': False, 'reason': 'no recorded torques'}, []
    mode, reason = comparison_mode(bag)
    try:
        check = deterministic_replay(bag, config, mode=mode, mode_reason=reason,
                                     **{k: v for k, v in topics.items() if v is not None})
    except BagError as error:
        return {'checked': False, 'reason': str(error)}, [
            f'the recorded torques cannot be checked against the controller: {error}']
    summary = {'checked': True, **check.summary()}
    flags = []
    if check.state_mismatches:
        flags.append(f'the recorded controller_state is not what the controller computes '
                     f'from the recorded odometry and reference ({len(check.state_mismatches)}'
                     f' of {check.states_compared} differ in {check.mode} mode): damaged data '
                     'or another controller or config')
    if check.ok:
        return summary, flags
    flags.append(f'the recorded torques are not what the controller computes from the '
                 f'recorded odometry and reference ({len(check.mismatches)} of '
                 f'{check.compared} commands differ in {check.mode} mode, '
                 f'{check.unmatched_recorded} recorded and {check.unmatched_replayed} '
                 'replayed unmatched): damaged data, or another controller, config or '
                 'timing than the replay assumes')
    return summary, flags


def build_parser() -> Parser:
    parser = Parser(
        prog='analyze_bag', description='Tracking metrics and plots of a recorded run '
        '(simulated plant or real robot), as simulate reports them. Exit status: 0 done, '
        '1 runtime or data error (missing or damaged bag), 2 usage or config error.')
    parser.add_argument('bag', help='bag directory (or .mcap / .db3 file)')
    parser.add_argument('--config', help='config YAML (default: the one stored in the bag; '
                        'for a bag without one, the package default, with a warning)')
    parser.add_argument('--json', metavar='FILE|-', default='-',
                        help='write the metrics as JSON (default -: stdout)')
    parser.add_argument('--plot', metavar='PNG', help='write the Fig. 2 style figure here '
                        '(and the sliding variables next to it, *_sliding.png)')
    parser.add_argument('--window', type=float, help='metrics window at the end (s)')
    parser.add_argument('--odom-topic', default='odom')
    parser.add_argument('--reference-topic', default='reference')
    parser.add_argument('--torques-topic', default='wheel_torques')
    parser.add_argument('--clock-topic', default='/clock',
                        help="the controller's sim clock (when a zero-stamp reference starts)")
    parser.add_argument('--salvage', action='store_true',
                        help='a damaged bag (a chunk failing its CRC, a closed bag that '
                        'cannot be read whole): use its undamaged part instead of failing')
    parser.add_argument('--write-recovered', metavar='DIR',
                        help='also write what could be read as a complete bag here '
                        '(implies --salvage)')
    parser.add_argument('--timing-config', metavar='YAML',
                        help='write the run\'s measured timing (over the window) as the '
                        'timing section of an offline run (simulate --timing-config)')
    return parser


def main(argv=None) -> int:
    """Entry point of ``analyze_bag``; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        if args.window is not None:
            finite('--window', args.window, minimum=0.0, exclusive=True)
        config = load_config_file(args.config) if args.config is not None else None
        _check_outputs(args)
        bag = open_bag(args.bag, salvage=args.salvage or bool(args.write_recovered))
        for note in bag.notes:
            print(f'analyze_bag: warning: {bag.path}: {note}', file=sys.stderr)
        if args.write_recovered:
            count = write_recovered(bag, args.write_recovered)
            print(f'analyze_bag: wrote {count} messages to {args.write_recovered}',
                  file=sys.stderr)
        if config is None:
            config = config_of(bag, default_fallback=True, warn=lambda text: print(
                f'analyze_bag: warning: {text}', file=sys.stderr))
        source, unchecked = describe_source(bag.run, args.config, config=config)
        if source is not None:
            print(f'analyze_bag: config: {source}', file=sys.stderr)
        if unchecked is not None:
            print(f'analyze_bag: warning: {bag.path}: {unchecked}', file=sys.stderr)
        result, run = analyze(bag, config, window=args.window, odom_topic=args.odom_topic,
                              reference_topic=args.reference_topic,
                              torques_topic=args.torques_topic, clock_topic=args.clock_topic)
        result['config_source'] = source or 'the package default (no config in the bag)'
        if args.timing_config:
            _write_timing(result, args.timing_config, bag)
        if result.get('timing') is not None:
            result['timing'] = timing_stats.public(result['timing'])
        result['config_checked'] = unchecked is None and source is not None
        for flag in result['flags']:
            print(f'analyze_bag: warning: {bag.path}: {flag}', file=sys.stderr)
        if args.plot:
            _plot(run, args.plot, f'{bag.path.name} ({config.name})')
        text = json.dumps(result, indent=2)
        if args.json == '-':
            print(text)
            sys.stdout.flush()  # here, not in Python's exit, which reports a failure on its own
        else:
            with written_text('--json', args.json) as stream:
                stream.write(text + '\n')
    except BagError as error:
        return report('analyze_bag', error)
    except OutputError as error:
        return report('analyze_bag', BagError(str(error)))
    except KeyboardInterrupt:  # Ctrl-C: one line, the shell's status (was a traceback)
        print('analyze_bag: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as error:
        if error.filename is None:  # standard output (| head -1, a full disk)
            print(stdout_failed('analyze_bag', error), file=sys.stderr)
            return EXIT_ERROR
        return report('analyze_bag', BagError(f'{error.filename}: {error.strerror}'))
    return EXIT_OK


def _write_timing(result: dict, path: str, bag: Bag) -> None:
    """Write the measured timing as a ``timing:`` YAML (BagError if there is none)."""
    stats = result.get('timing')
    if stats is None:
        why = [note for note in result['notes'] if note.startswith('no timing: ')]
        raise BagError(f'{bag.path}: --timing-config: {why[0] if why else "no timing"} '
                       '(it needs the wheel torques of a run on the wall clock)')
    try:
        config = timing_stats.timing_config(stats)
    except ConfigError as error:  # a measured figure beyond what the offline model draws
        raise BagError(f'{bag.path}: --timing-config: the measured timing is not one an '
                       f'offline run models: {error}') from None
    comment = (f'Timing measured by analyze_bag on {bag.path} over the last '
               f"{stats['window_s']:g} s at {stats['control_rate_hz']:g} Hz "
               f"(commands {stats['commands']}, missed periods {stats['missed_periods']}).")
    with written_text('--timing-config', path) as stream:
        stream.write(timing_yaml(config, comment))


def _sliding_path(path: str) -> Path:
    target = Path(path)
    return target.with_name(target.stem + '_sliding' + target.suffix)


def _check_outputs(args) -> None:
    """Refuse, before the bag is read, an output that cannot be written (UsageError)."""
    outputs = [('--json', args.json if args.json != '-' else None),
               ('--timing-config', args.timing_config), ('--plot', args.plot),
               ('--plot', _sliding_path(args.plot) if args.plot else None)]
    try:
        check_distinct(outputs, input_files(args))  # not the bag's own files
        for flag, path in outputs:
            if path is not None:
                check_output_path(flag, path)
        if args.plot:
            check_plot_format('--plot', args.plot)
    except ConfigError as error:
        raise UsageError(str(error)) from None
    if args.write_recovered and Path(args.write_recovered).exists():
        # BagWriter's own refusal says 'pass --overwrite', an option analyze_bag has not;
        # exit 1 as record's existing output (docs/reference/bags.md), before the analysis.
        raise BagError(f'--write-recovered: {args.write_recovered} exists; name a new folder '
                       '(analyze_bag replaces nothing)')


def _plot(run: RecordedRun, path: str, title: str) -> None:
    # simulate's figure (omni_relay_controller.plotting.plot_runs) takes any object with the
    # SimulationResult attributes it reads; RecordedRun has them.
    with written('--plot', path) as temporary:
        plot_runs([('recorded', run)], temporary, title=title)
    with written('--plot', _sliding_path(path)) as temporary:
        plot_sliding(run, temporary, title)


if __name__ == '__main__':
    sys.exit(main())
