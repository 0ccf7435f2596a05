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

r"""``simulate``: run the closed loop offline, or a Monte Carlo of it, and report metrics.

One run (default)::

    simulate --duration 40 --control-rate 1000 --initial-error 0.3 -0.2 0.3 \
        --delta-mass 5 --json - --csv run.csv --plot run.png

Monte Carlo (vectorized, Theorem 1's region (12) and uncertainty bounds)::

    simulate --monte-carlo 1000 --duration 30 --window 5 --seed 1 --json mc.json

Every setting defaults to the config's (``--config FILE``, else the package default
:class:`~omni_msgs_config.params.Config`); overrides are validated by the same rules as
the YAML file. A bad input is reported on one line and exits with status 2; a run whose
numbers stop being finite (it diverged) exits with status 1 (``docs/reference/cli.md``).

Limits: a single run records every control period and is refused above
:data:`~omni_sim_plant.offline_simulator.MAX_RECORDED_PERIODS` periods (about 1.7 kB each); a
Monte Carlo keeps only its window but is held to the same number of periods per run (its
wall time grows with runs times periods) and to :data:`MAX_MONTE_CARLO_RUNS` runs.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys

import numpy as np

from omni_msgs_config.params import Config, ConfigError, LAW_NAMES, load_config
from omni_msgs_config.references import make_reference
from omni_relay_controller.output_files import (check_distinct, check_output_path,
                                                check_plot_format, OutputError, stdout_failed,
                                                written, written_text)
from omni_relay_controller.plotting import plot_runs

from .batch_runner import check_process_count, ProgressBar, SchedulerUnreachable
from .dynamics import check_integration_stable, substeps_problem
from .monte_carlo import run_monte_carlo, sampling_band
from .mujoco_engine import MujocoMissing
from .mujoco_frames import (DEFAULT_FRAME_COUNT, frame_rows, FrameRenderer, MAX_FRAME_COUNT,
                            QposRecorder, render_frames, RendererUnavailable, write_strip)
from .offline_simulator import BYTES_PER_PERIOD, initial_state, MAX_RECORDED_PERIODS, simulate
from .timed_run import simulate_timed
from .timing_defects import load_timing

#: Most runs of one ``--monte-carlo``.
MAX_MONTE_CARLO_RUNS = 1_000_000
#: Exit statuses shared by every executable (docs/reference/cli.md).
EXIT_OK, EXIT_RUNTIME, EXIT_USAGE = 0, 1, 2
#: Interrupted by Ctrl-C (SIGINT): 128 + 2, as a shell reports it.
EXIT_INTERRUPTED = 130
#: Longest a distributed Monte Carlo may take (cluster start, every chunk), s.
SWEEP_TIMEOUT_S = 3600.0
#: Longest the connection to a ``--scheduler`` may take, s: a scheduler on the network
#: answers in milliseconds, so a few seconds means nothing is listening there.
SCHEDULER_CONNECT_TIMEOUT_S = 5.0


class OneLineParser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage dump), exit status 2.

    ``tool`` names the tool in the error line when ``prog`` is a longer command line.
    """

    def __init__(self, *args, tool: str | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.tool = tool or self.prog

    def error(self, message):
        self.exit(EXIT_USAGE, f'{self.tool}: error: {message} (see {self.prog} --help)\n')


class RunDiverged(RuntimeError):
    """The run failed: its errors stopped being finite numbers, a sweep lost (exit 1)."""


def check_substeps(config: Config) -> None:
    """Refuse an integration_substep that makes one control period more than 100 RK4 steps.

    The plant node's check (``dynamics.substeps_problem``), as a one-line ConfigError.
    """
    problem = substeps_problem(config.simulation.control_rate,
                               config.simulation.integration_substep)
    if problem is not None:
        raise ConfigError(problem)


def check_run_periods(duration: float, rate: float, *, rate_flag: str = '',
                      per_run: str = '', held: str = '', hint: str = '') -> int:
    """Return the control periods of a run of ``duration`` s at ``rate`` Hz, or refuse it.

    At least 2, at most :data:`~omni_sim_plant.offline_simulator.MAX_RECORDED_PERIODS`.
    The one run-length check of simulate, compare, robustness, demo and figures; the
    arguments only word the message: ``rate_flag`` names the rate's option (e.g.
    ``'--rates[0] '``), ``per_run`` follows "control periods" (``' a run'``), ``held`` says
    who is held to the limit, ``hint`` ends the advice.
    """
    periods = duration * rate  # 1e308 s overflows to inf, which int() refuses
    steps = int(round(periods)) if math.isfinite(periods) else math.inf
    if steps < 2:
        raise ConfigError(f'--duration {duration:g} s at {rate_flag}{rate:g} Hz is {steps} '
                          f'control period{"" if steps == 1 else "s"}; a run needs at least 2 '
                          f'control periods')
    if steps > MAX_RECORDED_PERIODS:
        raise ConfigError(f'--duration {duration:g} s at {rate_flag}{rate:g} Hz is '
                          f'{steps if math.isfinite(steps) else "more than 1e308"} '
                          f'control periods{per_run}; {held}at most {MAX_RECORDED_PERIODS}: '
                          f'use at most --duration {MAX_RECORDED_PERIODS / rate:g} at this '
                          f'rate{hint}')
    return steps


def check_window_periods(window: float, rate: float, *, rate_flag: str = '') -> None:
    """Refuse a metrics ``window`` (s) that holds no control period at ``rate`` Hz.

    The window's metrics are of its last round(window x rate) periods: none is an empty
    array (``compare --window 1e-9`` was an IndexError traceback, ``robustness`` and a
    ``simulate --monte-carlo`` a ValueError).
    """
    if round(window * rate) < 1:
        raise ConfigError(f'--window {window:g} s at {rate_flag}{rate:g} Hz holds no control '
                          f'period; use at least --window {1.0 / rate:g}')


def check_periods(config: Config, monte_carlo: bool) -> int:
    """Return the number of control periods of ``simulate``'s run (:func:`check_run_periods`)."""
    sim = config.simulation
    held = ('a Monte Carlo run is held to ' if monte_carlo else
            f'a single run records every period (about {BYTES_PER_PERIOD / 1e3:g} kB '
            f'each) and is held to ')
    return check_run_periods(sim.duration, sim.control_rate, rate_flag='--control-rate ',
                             held=held, hint=', or a lower --control-rate')


def build_parser() -> argparse.ArgumentParser:
    """Command-line interface of ``simulate``."""
    p = OneLineParser(prog='simulate', description=__doc__.split('\n\n')[0],
                      formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('--config', metavar='FILE', help='YAML config (default: package default)')
    p.add_argument('--duration', type=float, metavar='S',
                   help=f'simulated time (s); duration x control rate is at most '
                   f'{MAX_RECORDED_PERIODS} control periods')
    p.add_argument('--control-rate', type=float, metavar='HZ',
                   help='sampling rate of the relay law (Hz)')
    p.add_argument('--initial-error', type=float, nargs=3, metavar=('DX', 'DY', 'DPSI'),
                   help='initial error (4): x1 (m), x2 (m), x3 (rad)')
    p.add_argument('--initial-velocity-error', type=float, nargs=3,
                   metavar=('DVX', 'DVY', 'DW'),
                   help='initial error rates (m/s, m/s, rad/s); default: the config\'s, '
                   'zero in the default config (the robot starts at the reference velocity)')
    p.add_argument('--delta-mass', type=float, metavar='KG',
                   help='true mass deviation dm of the simulated robot (kg)')
    p.add_argument('--delta-inertia', type=float, metavar='KGM2',
                   help='true inertia deviation dI of the simulated robot (kg*m^2)')
    p.add_argument('--reference', choices=('circle', 'figure_eight', 'constant'),
                   help='reference trajectory')
    p.add_argument('--law', choices=LAW_NAMES,
                   help="control law (default: the config's law.name, relay law (7))")
    p.add_argument('--engine', choices=('model2', 'mujoco'),
                   help="plant physics (default: the config's plant.engine, model2); mujoco "
                   'reports wheel slip and normal forces (docs/guide/mujoco.md)')
    p.add_argument('--wheel-model', choices=('rollers', 'anisotropic'),
                   help="wheels of the mujoco engine (default: the config's plant.wheel_model)")
    p.add_argument('--seed', type=int, help='seed of the Monte Carlo draws')
    p.add_argument('--window', type=float, metavar='S',
                   help='metrics window at the end of the run (s)')
    p.add_argument('--monte-carlo', type=int, metavar='N',
                   help='run N vectorized runs with dm, dI and initial errors drawn '
                   f'inside Theorem 1\'s bounds and region (12); 1 <= N <= '
                   f'{MAX_MONTE_CARLO_RUNS}')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, metavar='W',
                       help='with --monte-carlo: simulate the runs as seeded chunks on a local '
                       'Dask cluster of W worker processes (the same result, bit for bit); '
                       'W at most the chunks, the CPUs and what memory holds')
    where.add_argument('--scheduler', metavar='ADDRESS',
                       help='with --monte-carlo: simulate the chunks on the running Dask '
                       'scheduler at ADDRESS (e.g. tcp://127.0.0.1:8786)')
    p.add_argument('--chunk-size', type=int, metavar='RUNS',
                   help='with --monte-carlo: runs per chunk (default: runs / W with '
                   '--workers, 100 with --scheduler); without --workers/--scheduler the '
                   'chunks run one after another in this process (the same result, less '
                   'memory)')
    p.add_argument('--timing-config', metavar='YAML',
                   help='run with real loop timing (a timing: section, e.g. written by '
                   'analyze_bag --timing-config) through the controller\'s policy '
                   '(timed_run.simulate_timed; single run, model (2))')
    p.add_argument('--json', metavar='FILE|-', help='write the metrics as JSON (- = stdout)')
    p.add_argument('--csv', metavar='FILE', help='write the sampled run as CSV (single run)')
    p.add_argument('--plot', metavar='FILE.png', help='write a figure of the run (single run)')
    p.add_argument('--frames', metavar='FILE.png',
                   help='with --engine mujoco (single run): write a strip of frames of the '
                   "MuJoCo robot over the run, from above at an angle (MuJoCo's offscreen "
                   'renderer, headless over EGL; docs/guide/mujoco.md)')
    p.add_argument('--frame-count', type=int, metavar='N',
                   help=f'with --frames: frames in the strip, evenly spaced over the run, 2 to '
                   f'{MAX_FRAME_COUNT} (default {DEFAULT_FRAME_COUNT})')
    p.add_argument('--no-progress', action='store_true', help='never show a progress bar')
    return p


def _check_finite(name: str, values) -> None:
    for value in values if isinstance(values, (list, tuple)) else [values]:
        if value is not None and not math.isfinite(value):
            raise ConfigError(f'{name}: must be finite, got {value}')


def config_from_args(args) -> Config:
    """Load the config file (or the default) and apply the command-line overrides, checked."""
    config = load_config(args.config) if args.config else Config()
    for name in ('duration', 'control_rate', 'delta_mass', 'delta_inertia', 'window',
                 'initial_error', 'initial_velocity_error'):
        _check_finite('--' + name.replace('_', '-'), getattr(args, name))
    simulation = {key: value for key, value in (
        ('duration', args.duration), ('control_rate', args.control_rate),
        ('initial_error', args.initial_error),
        ('initial_velocity_error', args.initial_velocity_error), ('seed', args.seed),
        ('metrics_window', args.window)) if value is not None}
    plant = {key: value for key, value in (('delta_mass', args.delta_mass),
                                           ('delta_inertia', args.delta_inertia),
                                           ('engine', args.engine),
                                           ('wheel_model', args.wheel_model))
             if value is not None}
    updates = {'simulation': simulation, 'plant': plant}
    if args.reference is not None:
        updates['reference'] = {'type': args.reference}
    if args.law is not None:
        updates['law'] = {'name': args.law}
    return config.replace(**updates)


def _settings(config: Config) -> dict:
    sim, plant = config.simulation, config.plant
    return {'config': config.name, 'duration_s': sim.duration,
            'control_rate_hz': sim.control_rate, 'integration_substep_s': sim.integration_substep,
            'initial_error': list(sim.initial_error),
            'initial_velocity_error': list(sim.initial_velocity_error),
            'delta_mass': plant.delta_mass, 'delta_inertia': plant.delta_inertia,
            'reference': config.reference.type, 'seed': sim.seed,
            'window_s': sim.metrics_window, 'sigma_unit': config.gains.sigma_unit}


def write_csv(result, path) -> None:
    """Write the sampled run: t, pose, reference pose, applied u (N, N, N*m), wheel torques."""
    header = ['t', 'xi', 'eta', 'psi', 'xi_ref', 'eta_ref', 'psi_ref', 'u1', 'u2', 'u3']
    header += [f'tau{i + 1}' for i in range(result.torques.shape[1])]
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for k in range(len(result.t)):
            writer.writerow([repr(float(result.t[k])), *map(repr, result.state[k, :3].tolist()),
                             *map(repr, result.reference[k].tolist()),
                             *map(repr, result.u_applied[k].tolist()),
                             *map(repr, result.torques[k].tolist())])


def open_frames(config: Config, steps: int, count: int) -> tuple:
    """Bring up the renderer of ``--frames`` before the run; return (renderer, wrap_engine).

    RendererUnavailable (one line, what to install) when it does not come up here.
    """
    renderer = FrameRenderer(config)  # sets MUJOCO_GL=egl if unset, before mujoco's import
    rows = frame_rows(steps, count)
    recorders = []

    def wrap_engine(plant):
        recorders.append(QposRecorder(plant, rows))
        return recorders[-1]

    wrap_engine.recorders = recorders
    return renderer, wrap_engine


def run_single(config: Config, args, show_progress: bool) -> dict:
    """One closed-loop run of ``config``; writes the CSV, plot and frames asked for."""
    sim = config.simulation
    steps = int(round(sim.duration * sim.control_rate))
    renderer = wrap_engine = None
    if args.frames:
        try:
            renderer, wrap_engine = open_frames(config, steps, args.frame_count)
        except RendererUnavailable as error:
            raise ConfigError(f"--frames needs MuJoCo's offscreen renderer: {error}") from None
    try:
        with ProgressBar(steps, 'period', show_progress) as bar:
            done = [0]

            def callback(k):
                bar.update(k - done[0])
                done[0] = k
            timed = None
            if getattr(args, 'timing', None) is not None:
                timed = simulate_timed(config, args.timing)
                result = timed.result
            else:
                result = simulate(config, progress=callback, wrap_engine=wrap_engine)
        if renderer is not None:
            images, times = render_frames(renderer, wrap_engine.recorders[-1], result)
            with written('--frames', args.frames) as path:
                write_strip(path, images, times)
    finally:
        if renderer is not None:
            renderer.close()
    metrics = result.metrics(sim.metrics_window).as_dict()
    if not _finite(metrics):
        raise RunDiverged('the run diverged: its errors are not finite numbers; check the '
                          'initial errors, the deviations and the gains')
    band = sampling_band(config)
    out = {'mode': 'single', 'config': config.name, 'settings': _settings(config)}
    out.update(metrics)
    out['chattering'] = metrics['chattering_total_variation']
    out['saturation_share'] = result.saturation_share
    out['wall_time_s'] = result.wall_time_s
    out['real_time_factor'] = sim.duration / result.wall_time_s
    out['engine'] = config.plant.engine
    if timed is not None:
        out['timing'] = {'zero_reasons': timed.zero_reasons, **timed.counters,
                         'odometry_age_at_command_s_max': float(np.nanmax(timed.age_s))
                         if np.isfinite(timed.age_s).any() else None}
    if result.traction is not None:
        # MuJoCo: wheel slip (m/s, along each wheel's drive direction) and normal forces (N).
        out['wheel_model'] = config.plant.wheel_model
        out['traction'] = result.traction
    out['band'] = band.as_dict()
    out['within_band'] = bool(band.relay_dominates
                              and metrics['max_position_error'] <= band.position
                              and metrics['max_heading_error'] <= band.heading)
    if args.csv:
        with written('--csv', args.csv) as path:
            write_csv(result, path)
    if args.plot:
        with written('--plot', args.plot) as path:
            plot_runs([(f'dm = {config.plant.delta_mass:g} kg, dI = '
                        f'{config.plant.delta_inertia:g} kg*m^2', result)], path,
                      title=f'{config.name}: {config.reference.type}, '
                      f'{sim.control_rate:g} Hz, x(0) = {tuple(sim.initial_error)}',
                      band=(band.position, band.heading) if band.relay_dominates else None)
    return out


def _finite(value) -> bool:
    """Whether every number in a JSON-like value is finite."""
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(_finite(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return True


def run_mc(config: Config, runs: int, show_progress: bool, workers: int | None = None,
           scheduler: str | None = None, chunk_size: int | None = None) -> dict:
    """Monte Carlo of ``runs`` runs: one batch here, or seeded chunks (batch_runner)."""
    if chunk_size is None and (workers is not None or scheduler is not None):
        # One chunk per worker: a batch's cost is mostly per-period Python overhead,
        # nearly independent of its runs, so more chunks cost more in total
        # (bench/bench_monte_carlo.py).
        chunk_size = -(-runs // workers) if workers else min(runs, 100)
    try:
        result = run_monte_carlo(config, runs, chunk_size=chunk_size, workers=workers,
                                 scheduler=scheduler, timeout=SWEEP_TIMEOUT_S,
                                 connect_timeout=SCHEDULER_CONNECT_TIMEOUT_S,
                                 show_progress=show_progress)
    except ImportError as error:
        raise ConfigError(f'--workers/--scheduler need dask and distributed '
                          f'(requirements.txt): {error}') from None
    except SchedulerUnreachable as error:  # nothing ran: the address is the mistake
        raise ConfigError(f'--scheduler: {error}') from None
    except OSError as error:  # a cluster that did not start, a lost worker: the run
        raise RunDiverged(f'dask: the sweep failed: {" ".join(str(error).split())}') \
            from None
    out = {'mode': 'monte_carlo', 'config': config.name}
    out.update(result.as_dict())
    return out


def _summary_lines(out: dict) -> list:
    if out['mode'] == 'single':
        return [
            f"config {out['config']}: {out['settings']['duration_s']:g} s at "
            f"{out['settings']['control_rate_hz']:g} Hz, last {out['window_s']:g} s:",
            f"  position error rms {out['rms_position_error'] * 1e3:.3f} mm, max "
            f"{out['max_position_error'] * 1e3:.3f} mm (band {out['band']['position'] * 1e3:.1f}"
            f" mm)",
            f"  heading error rms {out['rms_heading_error']:.4f} rad, max "
            f"{out['max_heading_error']:.4f} rad (band {out['band']['heading']:.3f} rad)",
            f"  wall {out['wall_time_s']:.2f} s, {out['real_time_factor']:.1f}x real time, "
            f"saturation share {out['saturation_share']:.3f}"]
    low, high = out['interval']
    worst = out['worst']
    return [
        f"config {out['config']}: {out['runs']} runs, {out['settings']['duration_s']:g} s at "
        f"{out['settings']['control_rate_hz']:g} Hz, window last {out['settings']['window_s']:g}"
        f" s",
        f"  converged into the sampling band (position {out['band']['position'] * 1e3:.1f} mm,"
        f" heading {out['band']['heading']:.3f} rad): {out['successes']}/{out['runs']} = "
        f"{out['success_rate']:.4f}",
        f"  {out['confidence'] * 100:g} % Clopper-Pearson: rate >= {out['lower_bound']:.4f} "
        f"(one-sided), [{low:.4f}, {high:.4f}] (two-sided)",
        f"  worst run #{worst['index']}: dm {worst['delta_mass']:+.3f} kg, dI "
        f"{worst['delta_inertia']:+.4f} kg*m^2, x(0) "
        f"{[round(v, 3) for v in worst['initial_error']]}, max errors "
        f"{worst['max_position_error'] * 1e3:.2f} mm, {worst['max_heading_error']:.4f} rad "
        f"({worst['error_to_band_ratio']:.2f} of the band)",
        f"  wall {out['wall_time_s']:.1f} s"]


def main(argv=None) -> int:
    """Entry point; returns the exit status (0 ok, 1 the run diverged, 2 bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        config = config_from_args(args)
        if args.monte_carlo is not None:
            if args.monte_carlo < 1:
                raise ConfigError(f'--monte-carlo: must be >= 1 runs, got {args.monte_carlo}')
            if args.monte_carlo > MAX_MONTE_CARLO_RUNS:
                raise ConfigError(f'--monte-carlo: at most {MAX_MONTE_CARLO_RUNS} runs, got '
                                  f'{args.monte_carlo}')
            given = [flag for flag, value in (
                ('--initial-error', args.initial_error),
                ('--initial-velocity-error', args.initial_velocity_error),
                ('--delta-mass', args.delta_mass), ('--delta-inertia', args.delta_inertia),
                ('--csv', args.csv), ('--plot', args.plot), ('--frames', args.frames))
                if value is not None]
            if given:
                raise ConfigError(f'{", ".join(given)}: not used with --monte-carlo (the runs '
                                  f'draw dm, dI and the initial errors)')
            if args.chunk_size is not None and args.chunk_size < 1:
                raise ConfigError(f'--chunk-size: must be >= 1 runs, got {args.chunk_size}')
            if args.workers is not None:
                # Bounded before any process starts: 24 workers for 4 runs never finished,
                # 10000 was a process storm (issue 15, item 13).
                chunks = args.monte_carlo if args.chunk_size is None else \
                    -(-args.monte_carlo // args.chunk_size)
                check_process_count('--workers', args.workers, chunks, 'chunks of runs')
        else:
            given = [flag for flag, value in (('--workers', args.workers),
                                              ('--scheduler', args.scheduler),
                                              ('--chunk-size', args.chunk_size))
                     if value is not None]
            if given:
                raise ConfigError(f'{", ".join(given)}: only with --monte-carlo')
        if args.monte_carlo is not None and config.plant.engine != 'model2':
            raise ConfigError('--monte-carlo runs model (2) only: use --engine model2')
        if args.frame_count is not None and args.frames is None:
            raise ConfigError('--frame-count: only with --frames')
        args.timing = None
        if args.timing_config is not None:
            if args.monte_carlo is not None or config.plant.engine != 'model2' or args.frames:
                raise ConfigError('--timing-config: a single run of model (2) only (no '
                                  '--monte-carlo, --engine mujoco or --frames)')
            args.timing = load_timing(args.timing_config)
            args.timing.check_rate(config.simulation.control_rate)
        if args.frames is not None and args.monte_carlo is None:
            if config.plant.engine != 'mujoco':
                raise ConfigError('--frames: renders the MuJoCo robot; use --engine mujoco '
                                  '(model (2) has no 3-D robot to draw)')
            args.frame_count = DEFAULT_FRAME_COUNT if args.frame_count is None \
                else args.frame_count
            if not 2 <= args.frame_count <= MAX_FRAME_COUNT:
                raise ConfigError(f'--frame-count: 2 to {MAX_FRAME_COUNT} frames, got '
                                  f'{args.frame_count}')
        check_periods(config, args.monte_carlo is not None)
        if args.monte_carlo is not None:
            check_window_periods(config.simulation.metrics_window, config.simulation.control_rate,
                                 rate_flag='--control-rate ')
        check_substeps(config)
        # A stiff model (robot.mu_traction: 1.0e+4) diverges under RK4: refuse it here,
        # with the check the plant node and sim make at their start.
        check_integration_stable(config, monte_carlo=args.monte_carlo is not None)
        # Make sure the initial state is computable before a long run starts.
        initial_state(make_reference(config.reference), config.simulation.initial_error,
                      config.simulation.initial_velocity_error)
        # The outputs too: a run must not end in a path that cannot be written.
        outputs = (('--json', args.json), ('--csv', args.csv), ('--plot', args.plot),
                   ('--frames', args.frames))
        check_distinct(outputs, [('--config', args.config),
                                 ('--timing-config', args.timing_config)])
        for flag, path in outputs:
            if path is not None and not (flag == '--json' and path == '-'):
                check_output_path(flag, path)
        for flag, path in (('--plot', args.plot), ('--frames', args.frames)):
            if path is not None:
                check_plot_format(flag, path)
        show_progress = not args.no_progress and args.json != '-'
        # An absurd input (an initial error of 1e308) overflows: that is a diverged run
        # (one line, exit status 1), not a page of numpy warnings.
        with np.errstate(all='ignore'):
            if args.monte_carlo is not None:
                out = run_mc(config, args.monte_carlo, show_progress, args.workers,
                             args.scheduler, args.chunk_size)
            else:
                out = run_single(config, args, show_progress)
        if args.json == '-':
            json.dump(out, sys.stdout, indent=2)
            sys.stdout.write('\n')
        else:
            if args.json:
                with written_text('--json', args.json) as stream:
                    json.dump(out, stream, indent=2)
            print('\n'.join(_summary_lines(out)))
        sys.stdout.flush()  # here, not in Python's exit, which reports a failure on its own
    except (RunDiverged, OutputError) as error:
        parser.exit(EXIT_RUNTIME, f'simulate: error: {error}\n')
    except KeyboardInterrupt:
        # Ctrl-C: the user's choice, not an error; one line, the shell's status for SIGINT.
        parser.exit(EXIT_INTERRUPTED, 'simulate: interrupted\n')
    except ArithmeticError as error:
        # Values valid one by one whose products overflow (a gain of 1e308).
        parser.exit(EXIT_USAGE, f'simulate: error: the run cannot be computed with these '
                    f'magnitudes ({type(error).__name__}: {" ".join(str(error).split())})\n')
    except (ConfigError, ValueError, MujocoMissing) as error:
        parser.exit(EXIT_USAGE, f'simulate: error: {" ".join(str(error).split())}\n')
    except OSError as error:
        if error.filename is None:  # the summary or --json - (| head -1, a full disk)
            parser.exit(EXIT_RUNTIME, stdout_failed('simulate', error) + '\n')
        parser.exit(EXIT_USAGE, f'simulate: error: cannot write {error.filename}: '
                    f'{error.strerror}\n')
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
