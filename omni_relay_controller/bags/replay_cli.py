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

"""``replay``: publish a bag's messages with their recorded timing, or re-run the controller.

The CLI only: timed playback over DDS is ``bags.play`` (rclpy), the deterministic
controller check ``bags.check`` (no ROS graph, no wall clock: the recorded inputs drive
the controller's own policy, ``TrackingController.on_sample`` / ``on_tick`` /
``on_reference`` / ``shutdown``, and its torques are compared with the recorded ones:
bit for bit when the bag's recorded machine is this one or with ``--bit-exact``, else
within ``check.CROSS_MACHINE_ULP_BOUND`` units of ulp(torque_limit)). Exit status: 0
done, 1 runtime or data error (missing or damaged bag), 2 usage or config error, 3 the
deterministic check found a difference.
"""

from __future__ import annotations

import json
import sys

from omni_msgs_config.params import ConfigError
from omni_relay_controller.bags.cli import (finite, input_files, Parser, print_provenance,
                                            report)
from omni_relay_controller.bags.deterministic_replay import (comparison_mode,
                                                             CROSS_MACHINE_ULP_BOUND,
                                                             DEFAULT_ODOM_TIMEOUT_S,
                                                             deterministic_replay)
from omni_relay_controller.bags.errors import (BagError, EXIT_ERROR, EXIT_INTERRUPTED,
                                               EXIT_MISMATCH, EXIT_OK, UsageError)
from omni_relay_controller.bags.provenance import config_of, load_config_file
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.run_config import describe_source
from omni_relay_controller.controller_settings import MIN_ODOM_TIMEOUT_S
from omni_relay_controller.output_files import (check_distinct, check_output_path, OutputError,
                                                stdout_failed, written_text)

#: Bounds of --rate (a speed factor): beyond them the schedule's ns overflow or stall.
MIN_RATE, MAX_RATE = 1e-6, 1e6


def build_parser() -> Parser:
    parser = Parser(
        prog='replay', description='Publish a rosbag2 bag with its recorded timing, or '
        're-run the controller on it deterministically (--deterministic). Exit status: '
        '0 done, 1 runtime or data error, 2 usage or config error, 3 the deterministic '
        'replay differs from the recording.')
    parser.add_argument('bag', help='bag directory (or .mcap / .db3 file)')
    parser.add_argument('--topics', nargs='+', help='only these topics (default: all)')
    parser.add_argument('--rate', '-r', type=float, default=1.0, help='speed factor')
    parser.add_argument('--loop', '-l', action='store_true', help='replay until interrupted')
    parser.add_argument('--start-offset', type=float, default=0.0,
                        help='skip this many seconds from the bag start')
    parser.add_argument('--remap', action='append', metavar='OLD:=NEW', default=[],
                        help='publish topic OLD as NEW (repeatable)')
    parser.add_argument('--clock', nargs='?', type=float, const=100.0, default=0.0,
                        metavar='HZ', help='publish bag time on /clock (default 100 Hz)')
    parser.add_argument('--qos-depth', type=int, default=1000)
    parser.add_argument('--wait-subscribers', type=float, default=0.0, metavar='S',
                        help='wait up to S seconds for a subscriber on every topic (/clock too)')
    parser.add_argument('--stats-json', help='write timing errors (p50, p99) to this file')
    parser.add_argument('--salvage', action='store_true',
                        help='a damaged bag (a chunk failing its CRC, a closed bag that '
                        'cannot be read whole): use its undamaged part instead of failing')
    det = parser.add_argument_group('deterministic replay')
    det.add_argument('--deterministic', action='store_true',
                     help='no ROS: re-run the controller on the recorded odometry and '
                     'reference and compare its torques with the recorded ones: bit for '
                     'bit when the bag was recorded on this machine (CPU, numpy SIMD, numpy/'
                     f'Python/libc versions), else within {CROSS_MACHINE_ULP_BOUND} units '
                     'of ulp(wheels.torque_limit) per torque')
    det.add_argument('--bit-exact', action='store_true',
                     help='with --deterministic: compare bit for bit whatever the machine')
    det.add_argument('--config', help='config YAML (default: the one stored in the bag)')
    det.add_argument('--odom-topic', default='odom')
    det.add_argument('--reference-topic', default='reference')
    det.add_argument('--torques-topic', default='wheel_torques')
    det.add_argument('--clock-topic', default='/clock',
                     help="the controller's sim clock (zero-stamp references, stale watch)")
    det.add_argument('--odom-timeout', type=float, default=None,
                     help='odometry timeout of the controller, s (default: the one the bag '
                     f'records, or {DEFAULT_ODOM_TIMEOUT_S:g} s with no grace for a bag that '
                     'records no controller settings)')
    return parser


def _check_args(args):
    """Check the options (one-line :class:`UsageError`); return the --config if given."""
    finite('--rate', args.rate, minimum=MIN_RATE, maximum=MAX_RATE)
    finite('--start-offset', args.start_offset, minimum=0.0)
    finite('--clock', args.clock, minimum=0.0, maximum=1e6)
    finite('--wait-subscribers', args.wait_subscribers, minimum=0.0)
    if args.odom_timeout is not None:
        # The controller's own bounds (1e-300 s passed > 0, then rounded to 0 ns: exit 1).
        finite('--odom-timeout', args.odom_timeout, minimum=MIN_ODOM_TIMEOUT_S, maximum=3600.0)
    if args.bit_exact and not args.deterministic:
        raise UsageError('--bit-exact needs --deterministic')
    if args.stats_json is not None:
        if args.deterministic:  # it wrote nothing, silently
            raise UsageError('--stats-json: the timing of the timed playback; not with '
                             '--deterministic')
        try:  # before the playback, not after it; never one of the files it reads
            check_distinct([('--stats-json', args.stats_json)], input_files(args))
            check_output_path('--stats-json', args.stats_json)
        except ConfigError as error:
            raise UsageError(str(error)) from None
    if args.qos_depth <= 0:
        raise UsageError(f'--qos-depth must be > 0, got {args.qos_depth}')
    return load_config_file(args.config) if args.config is not None else None


def main(argv=None) -> int:
    """Entry point of ``replay``; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        config = _check_args(args)
        bag = open_bag(args.bag, salvage=args.salvage)
        duration_s = (bag.end_ns - bag.start_ns) * 1e-9
        if args.start_offset > duration_s:
            raise UsageError(f'--start-offset {args.start_offset:g} s is past the end of the '
                             f'bag ({duration_s:.3f} s long)')
        for note in bag.notes:
            print(f'replay: warning: {bag.path}: {note}', file=sys.stderr)
        print_provenance('replay', bag)
        status = _deterministic(bag, args, config) if args.deterministic else _timed(bag, args)
        sys.stdout.flush()  # here, not in Python's exit, which reports a failure on its own
        return status
    except BagError as error:
        return report('replay', error)
    except KeyboardInterrupt:  # Ctrl-C (--deterministic; the playback stops on its own): was
        print('replay: interrupted', file=sys.stderr)  # a traceback
        return EXIT_INTERRUPTED
    except OSError as error:
        if error.filename is None:  # standard output (| head -1, a full disk)
            print(stdout_failed('replay', error), file=sys.stderr)
            return EXIT_ERROR
        return report('replay', BagError(f'{error.filename}: {error.strerror}'))


def _deterministic(bag, args, config) -> int:
    mode, reason = comparison_mode(bag, bit_exact=args.bit_exact)
    config = config or config_of(bag)
    source, unchecked = describe_source(bag.run, args.config, config=config)
    if source is not None:
        print(f'replay: config: {source}', file=sys.stderr)
    if unchecked is not None:
        print(f'replay: warning: {bag.path}: {unchecked}', file=sys.stderr)
    check = deterministic_replay(bag, config, odom_topic=args.odom_topic,
                                 reference_topic=args.reference_topic,
                                 torques_topic=args.torques_topic,
                                 clock_topic=args.clock_topic,
                                 odom_timeout_s=args.odom_timeout, mode=mode,
                                 mode_reason=reason)
    print(json.dumps(check.summary(), indent=2))
    print(f'replay: {check.comparison_line()}', file=sys.stderr)
    for stamp, recorded, replayed in check.mismatches[:5]:
        print(f'replay: mismatch at {stamp} ns: recorded {recorded}, replayed {replayed}',
              file=sys.stderr)
    return EXIT_OK if check.ok else EXIT_MISMATCH


def _timed(bag, args) -> int:
    # Only the timed playback needs rclpy: replay --deterministic and every usage error run
    # without it (test/test_bag_tools_without_ros.py).
    from omni_relay_controller.bags import dds_playback as play
    stats = play.play(bag, topics=args.topics, remaps=play.parse_remaps(args.remap),
                      rate=args.rate, loop=args.loop, start_offset_s=args.start_offset,
                      clock_hz=args.clock, qos_depth=args.qos_depth,
                      wait_subscribers_s=args.wait_subscribers)
    print(f'replay: published {stats["published"]} messages; timing error p50 '
          f'{stats["timing_error_p50_us"]:.0f} us, p99 {stats["timing_error_p99_us"]:.0f} us',
          file=sys.stderr)
    if args.stats_json:
        try:
            with written_text('--stats-json', args.stats_json) as stream:
                json.dump(stats, stream, indent=2)
        except OutputError as error:  # a full disk: nothing half-written is left
            raise BagError(str(error)) from None
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
