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

r"""Robustness map: how far past Theorem 1's hypotheses the sampled loop still converges.

::

    python -m omni_sim_plant.robustness [--config FILE] [--laws relay feedforward_relay]
        [--rates 200 500 1000] [--uncertainty K ...] [--initial S ...]
        [--duration 30] [--window 5] [--json F] [--plot F.png]

Two axes, for the relay law (7) and the feed-forward relay, at each control rate:

* the uncertainty factor k: the true robot has dm = +-k dm0 and dI = +-k dI0 (the four
  sign corners, every one must converge), k = 1 being the config's bounds;
* the initial-error scale s: x(0) = s (delta1, -delta1, delta2) / v with zero error
  rates, so z(0) = v x(0) lies on the boundary of region (12) at s = 1 (|z1| = delta1,
  |z3| = delta2) and outside it beyond.

**Empirical**: a point (k, s) converges when, in all four corners, the largest position
and heading errors over the last ``--window`` s are within the law's sampling band at
that rate: step_i = mu_i (sigma_i + D_i) T / M_min, band_i = step_i / v with the law's
own sigma and load D (``law.sampling_band_terms``: for the relay (8)-(10)'s reference
loads, i.e. ``monte_carlo.sampling_band``; for the feed-forward relay its amplitudes and
the residual loads D = (dm0 xi2max, dm0 eta2max, dI0 psi2max)), evaluated with the
bounds k dm0, k dI0 of the point: the band the first-order argument predicts for that
much uncertainty.

**Guaranteed**: the theorem covers (k, s) when its conditions hold with the uncertainty
bounds k dm0, k dI0 and the region (12) scaled by s (x(0) then lies in the region):
(8)-(10) and v > 1, dm0 < m, dI0 < I for the relay, (8ff)-(10ff) for the feed-forward
relay: each law's own ``condition`` (laws/conditions.py). Rate-independent.

The ratio reported is (grid points that converge) / (grid points guaranteed) on the same
grid, per law and rate; a ratio above 1 measures how conservative the condition is.
Every point that is guaranteed but does not converge is listed (the sampled loop is only
practically stable, so the band can be missed inside the guarantee).
"""

from __future__ import annotations

import itertools
import json
import math
import sys
import time

import numpy as np

from omni_msgs_config.params import Config, ConfigError, load_config
from omni_relay_controller.laws import make_law
from omni_relay_controller.optional import pyplot
from omni_relay_controller.output_files import (check_distinct, OutputError, stdout_failed,
                                                written, written_text)
from omni_relay_controller.theorem1 import theorem_inputs

from . import batch_runner
from .batch_runner import check_process_count, process_limit
from .monte_carlo import MAX_KEPT_BYTES
from .offline_simulator import simulate_batch
from .simulate_cli import (check_output_path, check_plot_format, check_run_periods,
                           check_window_periods, EXIT_INTERRUPTED, EXIT_RUNTIME, EXIT_USAGE,
                           OneLineParser)

#: The laws the map covers: those with a relay part whose sampled band the first-order
#: argument gives (``law.sampling_band_terms`` is not None; test_law_conditions checks).
LAWS = ('relay', 'feedforward_relay')
DEFAULT_RATES = (200.0, 500.0, 1000.0)
DEFAULT_UNCERTAINTY = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.3)
DEFAULT_INITIAL = (0.25, 0.5, 0.75, 1.0, 1.1, 1.2, 1.5, 2.0, 2.5, 2.9)
CORNERS = ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))
#: Highest --rates, Hz (as compare and simulate: the config's control_rate range).
MAX_RATE = 100000.0
#: Longest the maps may take on a cluster (its start included), s.
RUN_TIMEOUT_S = 3600.0
#: Longest the connection to a ``--scheduler`` may take, s (simulate's).
SCHEDULER_CONNECT_TIMEOUT_S = 5.0


def band(config: Config, law: str, rate: float) -> tuple:
    """Return the (position m, heading rad) band of ``law`` at ``rate`` (module docstring).

    The law gives its relay amplitude sigma and the load D it must outweigh
    (``sampling_band_terms``: (8)-(10)'s reference loads for the relay, which makes this
    ``monte_carlo.sampling_band``; the residual loads for the feed-forward relay); then
    step_i = mu_i (sigma_i + D_i) T / M_min and band_i = step_i / v.
    """
    terms = make_law(config, law).sampling_band_terms(config)
    if terms is None:
        raise ValueError(f'{law}: no sampling band (the first-order relay argument does '
                         f'not cover it)')
    p = theorem_inputs(config)
    sigma, loads = terms.amplitude, terms.load
    period = 1.0 / rate
    step = (p.mu1 * (sigma[0] + loads[0]) * period / (p.m - p.dm0),
            p.mu1 * (sigma[1] + loads[1]) * period / (p.m - p.dm0),
            p.mu2 * (sigma[2] + loads[2]) * period / (p.inertia - p.dI0))
    axis = tuple(s / p.v for s in step)
    return math.hypot(axis[0], axis[1]), axis[2]


def scaled_uncertainty(config: Config, k: float) -> Config | None:
    """Return the config with bounds k dm0, k dI0; None if Section 2's dm0 < m, dI0 < I fail."""
    unc = config.uncertainty
    try:
        return config.replace(uncertainty={'delta_mass_bound': k * unc.delta_mass_bound,
                                           'delta_inertia_bound': k * unc.delta_inertia_bound})
    except ConfigError:
        return None


def guaranteed(config: Config, law: str, k: float, s: float) -> bool:
    """Whether the law's condition covers uncertainty factor ``k`` and initial scale ``s``."""
    unc, region = config.uncertainty, config.theorem
    # x(0) on the boundary of the scaled region at s: the open region must be a hair larger.
    grow = s * (1.0 + 1e-9)
    try:
        scaled = config.replace(
            uncertainty={'delta_mass_bound': k * unc.delta_mass_bound,
                         'delta_inertia_bound': k * unc.delta_inertia_bound},
            theorem={'delta_translation': grow * region.delta_translation,
                     'delta_rotation': grow * region.delta_rotation})
    except ConfigError:
        return False  # k dm0 >= m or k dI0 >= I: outside Section 2's hypotheses
    # The law's own condition (Theorem 1 for the relay); both ignore the sampling rate.
    return bool(make_law(scaled, law).condition(scaled, scaled.simulation.control_rate).holds)


def initial_error(config: Config, s: float) -> tuple:
    """Return x(0) = s (delta1, -delta1, delta2) / v."""
    v, region = config.gains.v, config.theorem
    return (s * region.delta_translation / v, -s * region.delta_translation / v,
            s * region.delta_rotation / v)


def run_map(config_mapping: dict, law: str, rate: float, ks, ss, duration: float,
            window: float, progress=None) -> dict:
    """Every (k, s, corner) of one law at one rate in one batch; the converged grid.

    ``progress(k)``, when given, hears of every thousandth control period.
    """
    config = Config.from_mapping(config_mapping).replace(law={'name': law})
    dm0, di0 = config.uncertainty.delta_mass_bound, config.uncertainty.delta_inertia_bound
    coeff = config.coefficients
    points = list(itertools.product(range(len(ks)), range(len(ss)), CORNERS))
    dm = np.array([ks[i] * cm * dm0 for i, _, (cm, _) in points])
    di = np.array([ks[i] * ci * di0 for i, _, (_, ci) in points])
    # A robot with no mass or inertia left cannot be simulated: it does not converge.
    feasible = (coeff.mass + dm > 1e-3) & (coeff.inertia + di > 1e-4)
    x0 = np.array([initial_error(config, ss[j]) for _, j, _ in points])
    batch = simulate_batch(config, np.where(feasible, dm, 0.0), np.where(feasible, di, 0.0),
                           x0, np.zeros_like(x0), duration=duration, control_rate=rate,
                           window=window, progress=progress)
    bands = []
    for k in ks:
        scaled = scaled_uncertainty(config, k)
        bands.append(band(scaled, law, rate) if scaled is not None else (0.0, 0.0))
    pos_band = np.array([bands[i][0] for i, _, _ in points])
    head_band = np.array([bands[i][1] for i, _, _ in points])
    with np.errstate(invalid='ignore', divide='ignore'):
        ok = feasible & (batch.max_position_error <= pos_band) \
            & (batch.max_heading_error <= head_band)
    grid = np.ones((len(ks), len(ss)), dtype=bool)
    worst = np.zeros((len(ks), len(ss)))
    for n, (i, j, _) in enumerate(points):
        grid[i, j] &= bool(ok[n])
        with np.errstate(invalid='ignore', divide='ignore'):
            ratio = max(batch.max_position_error[n] / pos_band[n],
                        batch.max_heading_error[n] / head_band[n])
        worst[i, j] = max(worst[i, j], ratio if math.isfinite(ratio) and feasible[n]
                          else math.inf)
    return {'law': law, 'rate_hz': rate, 'band': [list(b) for b in bands],
            'converged': grid.tolist(), 'error_to_band': worst.tolist(),
            'wall_time_s': batch.wall_time_s}


def robustness(config: Config, laws=LAWS, rates=DEFAULT_RATES, ks=DEFAULT_UNCERTAINTY,
               ss=DEFAULT_INITIAL, duration: float = 30.0, window: float = 5.0,
               jobs: int = 1, progress=None, scheduler: str | None = None) -> dict:
    """Map every law and rate, with the guaranteed region and the ratios.

    The maps are the cases of :func:`batch_runner.run_cases`: in this process for
    ``jobs`` 1, on a local cluster of ``jobs`` worker processes, or on the Dask
    ``scheduler`` at that address. ``progress``, when given, is called as
    ``progress(done, total, map)`` after each map.
    """
    ks, ss = [float(k) for k in ks], [float(s) for s in ss]
    guarantee = {law: [[guaranteed(config, law, k, s) for s in ss] for k in ks] for law in laws}
    tasks = [(law, float(rate), ks, ss, duration, window)
             for law in laws for rate in sorted(rates, reverse=True)]
    done = []

    def on_done(index, got):
        done.append(index)
        if progress is not None:
            progress(len(done), len(tasks), got)
    started = time.perf_counter()
    maps = batch_runner.run_cases(
        run_map, tasks, shared=(config.to_mapping(),),
        workers=jobs if jobs > 1 and scheduler is None else None, scheduler=scheduler,
        timeout=RUN_TIMEOUT_S, connect_timeout=SCHEDULER_CONNECT_TIMEOUT_S,
        on_done=on_done, name='robustness-map')
    wall = time.perf_counter() - started
    for m in maps:
        g = np.array(guarantee[m['law']])
        c = np.array(m['converged'])
        m['guaranteed_points'] = int(g.sum())
        m['converged_points'] = int(c.sum())
        m['ratio'] = (m['converged_points'] / m['guaranteed_points']
                      if m['guaranteed_points'] else None)
        m['guaranteed_but_not_converged'] = [[ks[i], ss[j]] for i, j in zip(*np.nonzero(g & ~c))]
    return {'settings': {'config': config.name, 'laws': list(laws),
                         'rates_hz': [float(r) for r in rates], 'uncertainty_factors': ks,
                         'initial_scales': ss, 'duration_s': duration, 'window_s': window,
                         'corners': [list(c) for c in CORNERS]},
            'guaranteed': guarantee, 'maps': maps, 'wall_time_s': wall}


def plot_map(out: dict, path) -> None:
    """One panel per law and rate: converged points over the guaranteed region."""
    plt = pyplot()
    s = out['settings']
    ks, ss = np.array(s['uncertainty_factors']), np.array(s['initial_scales'])
    laws, rates = s['laws'], sorted(s['rates_hz'])
    fig, axes = plt.subplots(len(laws), len(rates), figsize=(4.2 * len(rates),
                                                             3.8 * len(laws)), squeeze=False)
    for i, law in enumerate(laws):
        g = np.array(out['guaranteed'][law])
        for j, rate in enumerate(rates):
            ax = axes[i, j]
            m = next(m for m in out['maps'] if m['law'] == law and m['rate_hz'] == rate)
            c = np.array(m['converged'])
            kk, sss = np.meshgrid(ks, ss, indexing='ij')
            ax.contourf(kk, sss, g.astype(float), levels=[0.5, 1.5], colors=['#cfe3ff'])
            ax.scatter(kk[c], sss[c], marker='o', s=28, color='tab:green', label='converges')
            ax.scatter(kk[~c], sss[~c], marker='x', s=28, color='tab:red', label='does not')
            ax.axvline(1.0, color='gray', lw=0.8, ls='--')
            ax.axhline(1.0, color='gray', lw=0.8, ls='--')
            ratio = m['ratio']
            ax.set_title(f'{law}, {rate:g} Hz: empirical/guaranteed = '
                         f'{"inf" if ratio is None else f"{ratio:.2f}"}', fontsize=9)
            ax.set_xlabel('uncertainty factor k (dm = ±k dm0, dI = ±k dI0)')
            ax.set_ylabel('initial error scale s (1 = edge of (12))')
    axes[0, 0].legend(fontsize=7, loc='upper right')
    fig.suptitle('blue: guaranteed by the condition; dots: simulation (all 4 sign corners)',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def build_parser():
    """Command-line interface."""
    p = OneLineParser(prog='robustness', description='Robustness map of the relay and the '
                      'feed-forward relay against Theorem 1\'s guaranteed region.')
    p.add_argument('--config')
    p.add_argument('--laws', nargs='+', default=list(LAWS))
    p.add_argument('--rates', nargs='+', type=float, default=list(DEFAULT_RATES))
    p.add_argument('--uncertainty', nargs='+', type=float, default=list(DEFAULT_UNCERTAINTY))
    p.add_argument('--initial', nargs='+', type=float, default=list(DEFAULT_INITIAL))
    p.add_argument('--duration', type=float, default=30.0)
    p.add_argument('--window', type=float, default=5.0)
    where = p.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, default=None, metavar='N',
                       help='run the maps on a local Dask cluster of N worker processes '
                       '(default: the CPUs, at most the laws x rates maps; 1: in this '
                       'process)')
    where.add_argument('--jobs', type=int, default=None, metavar='N',
                       help='the older name of --workers')
    where.add_argument('--scheduler', default=None, metavar='ADDRESS',
                       help='run the maps on the running Dask scheduler at ADDRESS')
    p.add_argument('--json')
    p.add_argument('--plot')
    return p


def check_map_size(rates, duration: float, window: float, runs: int) -> None:
    """Refuse maps above simulate's limits (``--rates 1e9`` was a MemoryError).

    Every rate at most :data:`MAX_RATE`; a run at most
    :data:`offline_simulator.MAX_RECORDED_PERIODS` periods (``simulate_cli.check_run_periods``);
    a batch of ``runs`` keeps the window's
    errors (16 bytes per run and period) within :data:`monte_carlo.MAX_KEPT_BYTES`.
    """
    for i, rate in enumerate(rates):
        if rate > MAX_RATE:
            raise ConfigError(f'--rates[{i}]: must be <= {MAX_RATE:g} Hz, got {rate:g}')
        check_run_periods(duration, rate, rate_flag=f'--rates[{i}] ', per_run=' a run')
        check_window_periods(window, rate, rate_flag=f'--rates[{i}] ')
        kept = 16 * runs * int(round(window * rate))
        if kept > MAX_KEPT_BYTES:
            raise ConfigError(f'--window {window:g} s at --rates[{i}] {rate:g} Hz keeps '
                              f'{kept / 1e9:.3g} GB of errors for {runs} runs (16 bytes per '
                              f'run and period); at most {MAX_KEPT_BYTES / 1e9:g} GB: use a '
                              f'shorter --window or fewer --uncertainty / --initial values')


def _validate(args):
    config = load_config(args.config) if args.config else Config()
    for law in args.laws:
        if law not in LAWS:
            raise ConfigError(f'--laws: must be one of {", ".join(LAWS)}, got {law!r}')
    for flag, values, low in (('--rates', args.rates, 0.0), ('--uncertainty', args.uncertainty,
                                                             -1e-300),
                              ('--initial', args.initial, 0.0)):
        for i, v in enumerate(values):
            if not (math.isfinite(v) and v > low):
                raise ConfigError(f'{flag}[{i}]: must be finite and > {max(low, 0):g}, '
                                  f'got {v:g}' if low == 0.0 else
                                  f'{flag}[{i}]: must be finite and >= 0, got {v:g}')
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ConfigError(f'--duration: must be > 0 s, got {args.duration:g}')
    if not (math.isfinite(args.window) and 0 < args.window <= args.duration):
        raise ConfigError(f'--window: must be in (0, --duration] s, got {args.window:g}')
    check_map_size(args.rates, args.duration, args.window,
                   len(args.uncertainty) * len(args.initial) * len(CORNERS))
    check_distinct([('--json', args.json), ('--plot', args.plot)], [('--config', args.config)])
    for flag in ('--json', '--plot'):
        path = getattr(args, flag[2:])
        if path:
            check_output_path(flag, path)
    if args.plot:
        check_plot_format('--plot', args.plot)
    return config


def _print_progress(done: int, total: int, got: dict) -> None:
    print(f"robustness: {done}/{total} maps done ({got['law']} at {got['rate_hz']:g} Hz)",
          file=sys.stderr, flush=True)


def main(argv=None) -> int:
    """Entry point: 0 ok, 2 bad input, 130 interrupted (Ctrl-C)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        config = _validate(args)
        maps = len(args.laws) * len(args.rates)
        # Bounded before any process starts (issue 15, item 13).
        flag, count = ('--jobs', args.jobs) if args.jobs is not None else \
            ('--workers', args.workers)
        jobs = 1 if args.scheduler is not None else process_limit(maps, 'maps')[0] \
            if count is None else check_process_count(flag, count, maps, 'maps (laws x rates)')
    except (ConfigError, ValueError) as error:
        parser.exit(EXIT_USAGE, f'robustness: error: {" ".join(str(error).split())}\n')
    where = f'on the Dask scheduler at {args.scheduler}' if args.scheduler is not None else \
        f'in {jobs} process{"es" if jobs > 1 else ""}'
    try:
        print(f'robustness: {maps} maps ({len(args.laws)} laws x {len(args.rates)} rates) of '
              f'{len(args.uncertainty) * len(args.initial) * len(CORNERS)} runs, '
              f'{args.duration:g} s each, {where}', file=sys.stderr, flush=True)
        with np.errstate(all='ignore'):
            out = robustness(config, args.laws, args.rates, args.uncertainty, args.initial,
                             args.duration, args.window, jobs, progress=_print_progress,
                             scheduler=args.scheduler)
    except batch_runner.SchedulerUnreachable as error:
        parser.exit(EXIT_USAGE, f'robustness: error: --scheduler: '
                    f'{" ".join(str(error).split())}\n')
    except KeyboardInterrupt:
        # Ctrl-C: the user's choice; one line, the shell's SIGINT status (docs/reference/cli.md).
        parser.exit(EXIT_INTERRUPTED, 'robustness: interrupted\n')
    try:
        if args.json:
            with written_text('--json', args.json) as stream:
                json.dump(out, stream, indent=1)
        if args.plot:
            with written('--plot', args.plot) as path:
                plot_map(out, path)
        for m in out['maps']:
            ratio = m['ratio']
            print(f"{m['law']} at {m['rate_hz']:g} Hz: converged {m['converged_points']} / "
                  f"guaranteed {m['guaranteed_points']} grid points, ratio "
                  f"{'inf' if ratio is None else f'{ratio:.2f}'}; guaranteed but missed the "
                  f"band: {m['guaranteed_but_not_converged'] or 'none'}")
        print(f"wall time {out['wall_time_s']:.1f} s")
        sys.stdout.flush()  # here, not in Python's exit, which reports a failure on its own
    except OutputError as error:  # a full disk after the run: nothing half-written is left
        parser.exit(EXIT_RUNTIME, f'robustness: error: {error}\n')
    except OSError as error:  # standard output (| head -1, a full disk): was a traceback
        parser.exit(EXIT_RUNTIME, stdout_failed('robustness', error) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
