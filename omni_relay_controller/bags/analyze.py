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
state (``conversions.odometry_to_sample``), the reference sample in force at its stamp,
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
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import sys

import numpy as np

from omni_relay_controller.bags.check import DEFAULT_ODOM_TIMEOUT_S, NodeClock
from omni_relay_controller.bags.cli import finite, Parser, print_provenance, report
from omni_relay_controller.bags.errors import BagError, EXIT_OK
from omni_relay_controller.bags.provenance import config_of, load_config_file
from omni_relay_controller.bags.reader import Bag, open_bag, resolve_topic
from omni_relay_controller.bags.salvage import write_recovered
from omni_relay_controller.bags.typestore import deserialize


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


def extract_run(bag: Bag, config, *, odom_topic='odom', reference_topic='reference',
                torques_topic='wheel_torques', clock_topic='/clock', wheel_names=None
                ) -> RecordedRun:
    """Pair odometry, reference and torques of a bag into samples (see module docstring)."""
    from omni_msgs_config import conversions
    from omni_msgs_config.contract import DEFAULT_WHEEL_NAMES
    from omni_msgs_config.samples import ACCEPTED
    from omni_msgs_config.wheels import WheelMapping
    from omni_relay_controller.relay_law import sliding_variables, tracking_errors
    from omni_relay_controller.tracking import TrackingController, TRIGGER_ODOMETRY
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
    core = TrackingController(config, odom_timeout_s=DEFAULT_ODOM_TIMEOUT_S,
                              trigger=TRIGGER_ODOMETRY)
    samples, torques = [], {}
    rejected_reference = rejected_odometry = 0
    topics = [t for t in (odom, ref, tau_topic, clock) if t is not None]
    for topic, log_ns, data in bag.messages(topics):
        msg = deserialize(data, bag.topics[topic].msgtype)
        if topic == clock:
            node_clock.sim_ns = conversions.stamp_to_ns(msg.clock)
        elif topic == ref:
            verdict = core.on_reference(conversions.trajectory_to_reference(msg),
                                        received_ns=node_clock.at(log_ns))
            rejected_reference += not verdict.accepted
        elif topic == odom:
            sample = conversions.odometry_to_sample(msg)
            verdict = core.on_odometry(sample, received_ns=node_clock.at(log_ns))
            if not verdict.accepted:
                rejected_odometry += 1
            if verdict.reason != ACCEPTED or core.reference is None:
                continue
            samples.append((sample, core.reference.sample(sample.stamp_ns)))
        else:
            try:
                torques[conversions.stamp_to_ns(msg.header.stamp)] = \
                    conversions.joint_state_to_torques(msg, wheel_names)
            except conversions.CommandError as error:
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
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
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
    from omni_relay_controller.metrics import tracking_metrics
    run = extract_run(bag, config, **topics)
    window = config.simulation.metrics_window if window is None else window
    metrics = tracking_metrics(run.t, run.errors, run.u_applied, window).as_dict()
    info = {k: v for k, v in bag.run.items() if k != 'config_yaml'}
    return {'bag': str(bag.path), 'status': bag.status, 'notes': bag.notes + run.notes,
            'samples': int(len(run.t)), 'duration_s': float(run.t[-1]),
            'control_rate_hz': run.control_rate, 'config': config.name, 'run': info,
            **metrics}, run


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
    return parser


def main(argv=None) -> int:
    """Entry point of ``analyze_bag``; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        if args.window is not None:
            finite('--window', args.window, minimum=0.0, exclusive=True)
        config = load_config_file(args.config) if args.config is not None else None
        bag = open_bag(args.bag, salvage=args.salvage or bool(args.write_recovered))
        for note in bag.notes:
            print(f'analyze_bag: warning: {bag.path}: {note}', file=sys.stderr)
        print_provenance('analyze_bag', bag)
        if args.write_recovered:
            count = write_recovered(bag, args.write_recovered)
            print(f'analyze_bag: wrote {count} messages to {args.write_recovered}',
                  file=sys.stderr)
        if config is None:
            config = config_of(bag, default_fallback=True, warn=lambda text: print(
                f'analyze_bag: warning: {text}', file=sys.stderr))
        result, run = analyze(bag, config, window=args.window, odom_topic=args.odom_topic,
                              reference_topic=args.reference_topic,
                              torques_topic=args.torques_topic, clock_topic=args.clock_topic)
        if args.plot:
            _plot(run, args.plot, f'{bag.path.name} ({config.name})')
        text = json.dumps(result, indent=2)
        if args.json == '-':
            print(text)
        else:
            with open(args.json, 'w', encoding='utf-8') as stream:
                stream.write(text + '\n')
    except BagError as error:
        return report('analyze_bag', error)
    except OSError as error:
        return report('analyze_bag', BagError(f'{error.filename or ""}: {error.strerror}'))
    return EXIT_OK


def _plot(run: RecordedRun, path: str, title: str) -> None:
    # simulate's figure (omni_relay_controller.plotting.plot_runs) takes any object with the
    # SimulationResult attributes it reads; RecordedRun has them.
    from pathlib import Path

    from omni_relay_controller.plotting import plot_runs
    plot_runs([('recorded', run)], path, title=title)
    target = Path(path)
    plot_sliding(run, target.with_name(target.stem + '_sliding' + target.suffix), title)


if __name__ == '__main__':
    sys.exit(main())
