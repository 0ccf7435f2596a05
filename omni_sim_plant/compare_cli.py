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


r"""``compare``: the command line of the scenario matrix (``compare.py``), checked input.

::

    compare [--config FILE] [--laws ...] [--rates ...] [--scenarios ...] [--references ...]
            [--duration S] [--window S] [--workers N | --scheduler ADDRESS]
            [--json F] [--markdown F] [--plot F.png]

Checks every input before anything runs (one line naming the field and the rule, exit
status 2, nothing written), runs :func:`compare.run_matrix` and writes what
``compare_report`` makes of it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from omni_msgs_config.params import Config, ConfigError, LAW_NAMES, load_config
from omni_relay_controller.output_files import (check_distinct, OutputError, stdout_failed,
                                                written, written_text)

from .batch_runner import check_process_count, process_limit, SchedulerUnreachable
from .compare import (CELLS, condition_timing, CONDITIONS, DEFAULT_CONDITIONS,
                      DEFAULT_FRICTION, DEFAULT_LAG, DEFAULT_NOISE, DEFAULT_RATES, ENGINES,
                      MAX_RATE, REFERENCES, run_matrix)
from .compare_report import (chatter_plot_path, markdown_table, plot_chatter, plot_rates,
                             summary_lines, with_summary)
from .monte_carlo import MAX_KEPT_BYTES
from .mujoco_engine import import_mujoco, MujocoMissing
from .simulate_cli import (check_output_path, check_plot_format, check_run_periods,
                           check_window_periods, EXIT_INTERRUPTED, EXIT_RUNTIME, EXIT_USAGE,
                           OneLineParser)
from .timed_run import controller_options

#: What a batch keeps of every run and period (``simulate_batch(details=True)``): the
#: position and heading errors (8 + 8 bytes), the applied u (3 x 8) and the saturation
#: flag (1).
BYTES_PER_RUN_PERIOD = 41


def build_parser() -> argparse.ArgumentParser:
    """Command-line interface of ``compare``."""
    p = OneLineParser(prog='compare', description=__doc__.split('\n\n')[0].strip('r"'),
                      formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--config', help='YAML config (default: the package default)')
    p.add_argument('--laws', nargs='+', default=list(LAW_NAMES), metavar='LAW',
                   help=f'laws to compare (default: all: {", ".join(LAW_NAMES)})')
    p.add_argument('--rates', nargs='+', type=float, default=list(DEFAULT_RATES),
                   metavar='HZ', help='control rates (default: 200 500 1000)')
    p.add_argument('--scenarios', nargs='+', default=list(DEFAULT_CONDITIONS),
                   metavar='CONDITION',
                   help=f'plant conditions (default: {", ".join(DEFAULT_CONDITIONS)}; the '
                   'real-timing ones, run one robot at a time through the controller\'s '
                   'policy: ' + ', '.join(c for c in CONDITIONS if c not in DEFAULT_CONDITIONS)
                   + ')')
    p.add_argument('--references', nargs='+', default=list(REFERENCES), metavar='REF',
                   help='references (default: circle figure_eight)')
    p.add_argument('--duration', type=float, default=30.0, help='simulated s per run (30)')
    p.add_argument('--window', type=float, default=None,
                   help='metrics over the last S s (default: simulation.metrics_window)')
    p.add_argument('--noise', nargs=4, type=float, default=list(DEFAULT_NOISE),
                   metavar=('POS', 'HEAD', 'VEL', 'RATE'),
                   help='odometry noise sd of the noise conditions: m, rad, m/s, rad/s')
    p.add_argument('--lag', type=float, default=DEFAULT_LAG,
                   help='actuator lag T_a of the lag condition, s (0.005)')
    p.add_argument('--friction', type=float, default=DEFAULT_FRICTION,
                   help='Coulomb torque per wheel of the friction condition, N*m (0.5)')
    p.add_argument('--engines', nargs='+', default=['model2'], metavar='ENGINE',
                   help='plant physics: model2 (batches) and/or mujoco (one simulate per '
                   'run, no friction condition; docs/guide/mujoco.md). Default: model2')
    p.add_argument('--wheel-model', choices=('rollers', 'anisotropic'), default=None,
                   help="wheels of the mujoco engine (default: the config's plant.wheel_model)")
    where = p.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, default=None, metavar='N',
                       help='run the batches on a local Dask cluster of N worker processes '
                       '(default: the number of CPUs, at most the batches; 1: in this '
                       'process)')
    where.add_argument('--jobs', type=int, default=None, metavar='N',
                       help='the older name of --workers')
    where.add_argument('--scheduler', default=None, metavar='ADDRESS',
                       help='run the batches on the running Dask scheduler at ADDRESS '
                       '(e.g. tcp://127.0.0.1:8786)')
    p.add_argument('--json', help='every cell and the summary as JSON')
    p.add_argument('--markdown', help='the summary table as markdown')
    p.add_argument('--plot', help='error against control rate (PNG); the error-versus-'
                   'chattering plot goes to F_chatter.png')
    p.add_argument('--no-progress', action='store_true', help='never show a progress bar')
    return p


def _choices(flag: str, values, allowed) -> list:
    for v in values:
        if v not in allowed:
            raise ConfigError(f'{flag}: must be one of {", ".join(allowed)}, got {v!r}')
    return list(dict.fromkeys(values))


def check_batch_size(duration: float, rate: float, runs: int) -> None:
    """Refuse a batch above simulate's limits: periods per run, and the memory it keeps.

    A batch records every period of its ``runs`` runs (:data:`BYTES_PER_RUN_PERIOD`
    each), so it is held to :data:`offline_simulator.MAX_RECORDED_PERIODS` periods per run
    (:func:`simulate_cli.check_run_periods`) and to :data:`monte_carlo.MAX_KEPT_BYTES` in
    all (``--duration 1e9`` was a MemoryError).
    """
    steps = check_run_periods(duration, rate, per_run=' a run')
    kept = steps * runs * BYTES_PER_RUN_PERIOD
    if kept > MAX_KEPT_BYTES:
        longest = MAX_KEPT_BYTES / (runs * BYTES_PER_RUN_PERIOD * rate)
        raise ConfigError(f'--duration {duration:g} s at {rate:g} Hz: a batch of {runs} runs '
                          f'keeps every period ({BYTES_PER_RUN_PERIOD} bytes per run and '
                          f'period), {kept / 1e9:.3g} GB; at most {MAX_KEPT_BYTES / 1e9:g} GB: '
                          f'use at most --duration {math.floor(longest):g} at this rate, or '
                          f'fewer --scenarios / --references')


def _check_mujoco(config: Config, rates) -> None:
    """Refuse ``--engines mujoco`` without the mujoco module or at a rate it cannot run."""
    try:
        import_mujoco()
    except MujocoMissing as error:
        raise ConfigError(f'--engines mujoco: {error}') from None
    step = config.plant.physics_step
    for rate in rates:
        ratio = (1.0 / rate) / step
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ConfigError(f'--engines mujoco: the control period of {rate:g} Hz is not a '
                              f'whole number of physics steps (plant.physics_step = {step:g} s)')


def validate(args) -> tuple:
    """Return the config, laws, rates, options and jobs of ``args``; ConfigError if bad."""
    config = load_config(args.config) if args.config else Config()
    laws = _choices('--laws', args.laws, LAW_NAMES)
    conditions = _choices('--scenarios', args.scenarios, CONDITIONS)
    references = _choices('--references', args.references, REFERENCES)
    rates = list(dict.fromkeys(args.rates))
    for i, rate in enumerate(rates):
        if not (math.isfinite(rate) and 0.0 < rate <= MAX_RATE):
            raise ConfigError(f'--rates[{i}]: must be > 0 and <= {MAX_RATE:g} Hz, got {rate:g}')
    duration = args.duration
    if not (math.isfinite(duration) and duration > 0.0):
        raise ConfigError(f'--duration: must be finite and > 0 s, got {duration:g}')
    window = config.simulation.metrics_window if args.window is None else args.window
    if not (math.isfinite(window) and 0.0 < window <= duration):
        raise ConfigError(f'--window: must be in (0, --duration = {duration:g}] s, got '
                          f'{window:g}')
    check_batch_size(duration, max(rates), len(references) * len(conditions) * len(CELLS))
    check_run_periods(duration, min(rates), rate_flag='--rates ')  # at least 2 at the lowest
    check_window_periods(window, min(rates), rate_flag='--rates ')
    # The defects through the config's own rules (field names of the plant section).
    for i, sd in enumerate(args.noise):
        if not (math.isfinite(sd) and sd >= 0.0):
            raise ConfigError(f'--noise[{i}] (plant.odometry_noise[{i}]): must be >= 0, '
                              f'got {sd:g}')
    for flag, value, field in (('--lag', args.lag, 'actuator_lag'),
                               ('--friction', args.friction, 'coulomb_friction')):
        try:
            config.replace(plant={field: value})
        except ConfigError as error:
            raise ConfigError(f'{flag} ({error})') from None
    for rate in rates:
        config.replace(plant={'measurement_delay': 1.0 / rate})
        if (1.0 / rate) / config.simulation.integration_substep > 100 + 1e-9:
            raise ConfigError(f'--rates: {rate:g} Hz makes more than 100 RK4 steps per '
                              f'period with simulation.integration_substep '
                              f'{config.simulation.integration_substep:g} s')
    # Bounded before any process forks (--jobs 10000 forked them all: issue 15, item 13).
    engines = _choices('--engines', args.engines, ENGINES)
    if 'mujoco' in engines:
        _check_mujoco(config, rates)
    batches = len(laws) * len(rates) * len(engines)
    flag, count = ('--jobs', args.jobs) if args.jobs is not None else \
        ('--workers', args.workers)
    if args.scheduler is not None:
        jobs = 1
    elif count is None:
        jobs = process_limit(batches, 'batches')[0]
    else:
        jobs = check_process_count(flag, count, batches, 'batches (laws x rates)')
    options = {'conditions': conditions, 'references': references, 'duration': duration,
               'window': window, 'noise': tuple(args.noise), 'lag': args.lag,
               'friction': args.friction, 'engines': engines,
               'wheel_model': args.wheel_model or config.plant.wheel_model}
    for condition in conditions:  # the real-timing ones run the controller node's policy
        for rate in rates:
            try:
                if condition_timing(condition, rate, options) is not None:
                    controller_options(control_rate_hz=rate)
            except ConfigError as error:  # --rates 100000: a traceback from the run
                raise ConfigError(f'--rates: {rate:g} Hz cannot run the {condition} condition '
                                  f"(the controller node's policy): {error}") from None
    check_distinct([('--json', args.json), ('--markdown', args.markdown), ('--plot', args.plot),
                    ('--plot', chatter_plot_path(args.plot) if args.plot else None)],
                   [('--config', args.config)])
    for flag in ('--json', '--markdown', '--plot'):
        path = getattr(args, flag[2:])
        if path is not None:
            check_output_path(flag, path)
    if args.plot is not None:
        check_plot_format('--plot', args.plot)
        check_output_path('--plot', chatter_plot_path(args.plot))
    return config, laws, rates, options, jobs


def main(argv=None) -> int:
    """Entry point: 0 ok, 2 bad input, 130 interrupted."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        config, laws, rates, options, jobs = validate(args)
    except (ConfigError, ValueError) as error:
        parser.exit(EXIT_USAGE, f'compare: error: {" ".join(str(error).split())}\n')
    try:
        with np.errstate(all='ignore'):
            out = with_summary(run_matrix(config, laws, rates, options, jobs,
                                          show_progress=not args.no_progress,
                                          scheduler=args.scheduler))
        if args.json:
            with written_text('--json', args.json) as stream:
                json.dump(out, stream, indent=1)
        if args.markdown:
            with written_text('--markdown', args.markdown) as stream:
                stream.write(markdown_table(out['summary']))
        if args.plot:
            with written('--plot', args.plot) as path:
                plot_rates(out['summary'], path, laws, rates)
            with written('--plot', chatter_plot_path(args.plot)) as path:
                plot_chatter(out['summary'], path, laws)
        print('\n'.join(summary_lines(out)))
        sys.stdout.flush()  # here, not in Python's exit, which reports a failure on its own
    except SchedulerUnreachable as error:
        parser.exit(EXIT_USAGE, f'compare: error: --scheduler: '
                    f'{" ".join(str(error).split())}\n')
    except KeyboardInterrupt:
        parser.exit(EXIT_INTERRUPTED, 'compare: interrupted\n')
    except OutputError as error:  # a full disk after the run: nothing half-written is left
        parser.exit(EXIT_RUNTIME, f'compare: error: {error}\n')
    except OSError as error:  # standard output (| head -1, a full disk): was a traceback
        parser.exit(EXIT_RUNTIME, stdout_failed('compare', error) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
