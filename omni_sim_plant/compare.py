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

r"""``compare``: every control law on one scenario matrix, one table, two pictures.

::

    compare [--config FILE] [--laws ...] [--rates ...] [--scenarios ...] [--references ...]
            [--duration S] [--window S] [--json F] [--markdown F] [--plot F.png]

The matrix (defaults): the five laws of ``law.name``; control rates 200, 500, 1000 Hz;
nine mass/inertia cells dm in {-dm0, 0, +dm0} x dI in {-dI0, 0, +dI0} (the config's
uncertainty bounds); six plant conditions (``--scenarios``):

* ``ideal``: model (2) as it is;
* ``delay``: the odometry one control period old (``plant.measurement_delay`` = 1/rate);
* ``noise``: odometry noise of sd ``--noise`` (1 mm, 2 mrad, 5 mm/s, 10 mrad/s);
* ``noise_delay``: both;
* ``lag``: actuator lag T_a = ``--lag`` (5 ms);
* ``friction``: Coulomb wheel friction ``--friction`` (0.5 N*m per wheel);

and two references, circle (26) and the figure-eight of the same size, all from the
config's initial error, ``--duration`` 30 s each. Every cell reports over the last
``--window`` s (default ``simulation.metrics_window``) the rms and max position and
heading error, the chattering (total variation of the applied u per second, and sign
switchings per second), the saturation share, and over the whole run the control effort
and the settling time (1 cm and 0.01 rad, ``metrics.py``).

Vectorized: one :func:`simulator.simulate_batch` per law and rate holds every cell,
condition and reference of the matrix (108 runs by default; conditions and references
differ per run through the batch's per-run defects and a stacked reference), and
``--jobs`` processes share the batches. Each run of a batch gives what the single run
(``simulate``) gives, up to the last bits of numpy's trigonometry.

``--engines model2 mujoco`` runs the matrix on the MuJoCo contact model too
(docs/guide/mujoco.md; ``--wheel-model``): one ``simulate`` per run (no batch), without the
``friction`` condition (a defect of model (2)); its cells carry the rms wheel slip.
Keep that matrix small: a MuJoCo run is about 100x slower than a batch's.

Bad input is one line naming the field and the rule, exit status 2, nothing written.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import itertools
import json
import math
import multiprocessing
import os
import queue
import sys
import time

import numpy as np

from omni_msgs_config.params import Config, ConfigError, LAW_NAMES, load_config
from omni_msgs_config.references import make_reference, ReferenceSample

from .monte_carlo import MAX_KEPT_BYTES
from .offline_simulator import MAX_RECORDED_PERIODS, simulate_batch
from .simulate_cli import (check_output_path, check_plot_format, check_process_count,
                           EXIT_INTERRUPTED, EXIT_USAGE, OneLineParser, process_limit)

CONDITIONS = ('ideal', 'delay', 'noise', 'noise_delay', 'lag', 'friction')
#: Plant physics (``plant.engine``); the MuJoCo engine does not model the friction condition.
ENGINES = ('model2', 'mujoco')
REFERENCES = ('circle', 'figure_eight')
DEFAULT_RATES = (200.0, 500.0, 1000.0)
#: sd of position (m), heading (rad), velocity (m/s), yaw rate (rad/s).
DEFAULT_NOISE = (0.001, 0.002, 0.005, 0.01)
DEFAULT_LAG = 0.005  # s
DEFAULT_FRICTION = 0.5  # N*m per wheel
#: The (dm / dm0, dI / dI0) cells.
CELLS = tuple(itertools.product((-1.0, 0.0, 1.0), (-1.0, 0.0, 1.0)))
METRICS = ('rms_position_error', 'max_position_error', 'rms_heading_error',
           'max_heading_error', 'chattering_total_variation', 'switching_rate',
           'saturation_share', 'control_effort', 'settling_time')
MAX_RATE = 100000.0
#: What a batch keeps of every run and period (``simulate_batch(details=True)``): the
#: position and heading errors (8 + 8 bytes), the applied u (3 x 8) and the saturation
#: flag (1).
BYTES_PER_RUN_PERIOD = 41


class StackedReference:
    """Several references as one whose samples are (R,) arrays: run r follows ``index[r]``."""

    def __init__(self, references, index):
        self.references = list(references)
        self.index = np.asarray(index, dtype=int)
        self._memo = {}

    def sample(self, t: float) -> ReferenceSample:
        """Per-run position, velocity and acceleration at ``t`` (the last few are kept)."""
        found = self._memo.get(t)
        if found is not None:
            return found
        samples = [r.sample(t) for r in self.references]
        if len(samples) == 1:
            return samples[0]
        index = self.index
        found = ReferenceSample(*(tuple(np.asarray(values)[index] for values in zip(*parts))
                                  for parts in zip(*samples)))
        if len(self._memo) > 4:
            self._memo.clear()
        self._memo[t] = found
        return found


def condition_defects(condition: str, rate: float, noise=DEFAULT_NOISE, lag=DEFAULT_LAG,
                      friction=DEFAULT_FRICTION) -> dict:
    """Return the ``plant`` values of one condition at ``rate`` (Hz)."""
    noisy = condition in ('noise', 'noise_delay')
    return {'odometry_noise': tuple(noise) if noisy else (0.0,) * 4,
            'measurement_delay': 1.0 / rate if condition in ('delay', 'noise_delay') else 0.0,
            'actuator_lag': lag if condition == 'lag' else 0.0,
            'coulomb_friction': friction if condition == 'friction' else 0.0}


def _reference_configs(config: Config, references) -> list:
    return [type(config.reference).from_mapping({**config.reference.to_mapping(), 'type': name})
            for name in references]


def run_mujoco(config_mapping: dict, law: str, rate: float, options: dict, progress=None):
    """Every cell, condition (not friction) and reference of one law on the MuJoCo engine.

    One ``simulate`` per run, with the batch's metrics over the same window; each cell
    adds the run's rms wheel slip (m/s).
    """
    from omni_relay_controller.metrics import chattering, rms

    from .offline_simulator import simulate
    config = Config.from_mapping(config_mapping).replace(
        law={'name': law}, plant={'engine': 'mujoco', 'wheel_model': options['wheel_model']})
    dm0, di0 = config.uncertainty.delta_mass_bound, config.uncertainty.delta_inertia_bound
    conditions = [c for c in options['conditions'] if c != 'friction']
    references, window = options['references'], options['window']
    cells, wall = [], 0.0
    for reference, condition, (fm, fi) in itertools.product(references, conditions, CELLS):
        plant = condition_defects(condition, rate, options['noise'], options['lag'], 0.0)
        run_config = config.replace(reference={'type': reference}, plant={
            **plant, 'delta_mass': fm * dm0, 'delta_inertia': fi * di0})
        done = len(cells) * int(round(options['duration'] * rate))  # periods run so far
        run = simulate(run_config, duration=options['duration'], control_rate=rate,
                       progress=None if progress is None else
                       (lambda k, done=done: progress(done + k)))
        wall += run.wall_time_s
        n = min(len(run.t), int(round(window * rate)))  # the batch's window
        metrics = run.metrics(window=options['duration'])  # effort, settling: whole run
        pos = np.hypot(run.errors[-n:, 0], run.errors[-n:, 1])
        head = np.abs(run.errors[-n:, 2])
        tv, switches = chattering(run.t[-n:], run.u_applied[-n:])
        saturated = np.any(np.abs(run.torques[-n:]) >= run.torque_limit, axis=1)
        values = {'rms_position_error': rms(pos), 'max_position_error': pos.max(),
                  'rms_heading_error': rms(head), 'max_heading_error': head.max(),
                  'chattering_total_variation': tv, 'switching_rate': switches,
                  'saturation_share': saturated.mean(),
                  'control_effort': metrics.control_effort,
                  'settling_time': metrics.settling_time}
        row = {'law': law, 'engine': 'mujoco', 'rate_hz': rate, 'reference': reference,
               'condition': condition, 'dm_factor': fm, 'dI_factor': fi,
               'delta_mass': fm * dm0, 'delta_inertia': fi * di0}
        for name in METRICS:
            value = values[name]
            row[name] = None if value is None or not math.isfinite(value) else float(value)
        row['rms_slip_speed'] = run.traction['rms_slip_speed']
        cells.append(row)
    return cells, wall


def run_batch(config_mapping: dict, law: str, rate: float, options: dict, progress=None):
    """Every cell, condition and reference of one law at one rate: one vectorized batch."""
    if options.get('engine', 'model2') == 'mujoco':
        return run_mujoco(config_mapping, law, rate, options, progress)
    config = Config.from_mapping(config_mapping).replace(law={'name': law})
    conditions, references = options['conditions'], options['references']
    dm0, di0 = config.uncertainty.delta_mass_bound, config.uncertainty.delta_inertia_bound
    runs = list(itertools.product(range(len(references)), conditions, CELLS))
    n = len(runs)
    defects = [condition_defects(c, rate, options['noise'], options['lag'],
                                 options['friction']) for _, c, _ in runs]
    refs = [make_reference(spec) for spec in _reference_configs(config, references)]
    stacked = StackedReference(refs, [r for r, _, _ in runs])
    sim = config.simulation
    batch = simulate_batch(
        config, [fm * dm0 for _, _, (fm, _) in runs], [fi * di0 for _, _, (_, fi) in runs],
        np.tile(sim.initial_error, (n, 1)), np.tile(sim.initial_velocity_error, (n, 1)),
        duration=options['duration'], control_rate=rate, window=options['window'],
        progress=progress, details=True, reference=stacked,
        noise=tuple(np.array([d['odometry_noise'][i] for d in defects]) for i in range(4)),
        actuator_lag=np.array([d['actuator_lag'] for d in defects]),
        coulomb_friction=np.array([d['coulomb_friction'] for d in defects]),
        measurement_delay=np.array([d['measurement_delay'] for d in defects]))
    values = {
        'rms_position_error': batch.rms_position_error,
        'max_position_error': batch.max_position_error,
        'rms_heading_error': batch.rms_heading_error,
        'max_heading_error': batch.max_heading_error, **batch.details}
    cells = []
    for i, (r, condition, (fm, fi)) in enumerate(runs):
        row = {'law': law, 'engine': 'model2', 'rate_hz': rate, 'reference': references[r],
               'condition': condition, 'dm_factor': fm, 'dI_factor': fi,
               'delta_mass': fm * dm0, 'delta_inertia': fi * di0}
        for name in METRICS:
            value = float(values[name][i])
            row[name] = value if math.isfinite(value) else None
        cells.append(row)
    return cells, batch.wall_time_s


def _worst(values):
    """Largest value; None (never settled, or diverged) wins."""
    if any(v is None for v in values):
        return None
    return max(values)


def summarize(cells) -> list:
    """Per (reference, condition, rate, law): the worst over the mass/inertia cells.

    Errors, saturation and settling take the worst cell; chattering and effort the mean.
    Sorted per scenario (reference, condition, rate), then by rms position error.
    """
    groups = {}
    for c in cells:
        groups.setdefault((c['reference'], c['condition'], c['rate_hz'], c['law'],
                           c.get('engine', 'model2')), []).append(c)
    rows = []
    for (reference, condition, rate, law, engine), group in groups.items():
        row = {'reference': reference, 'condition': condition, 'rate_hz': rate, 'law': law,
               'engine': engine, 'cells': len(group)}
        if 'rms_slip_speed' in group[0]:  # MuJoCo: the worst cell's wheel slip
            row['rms_slip_speed'] = max(g['rms_slip_speed'] for g in group)
        for name in METRICS:
            values = [g[name] for g in group]
            if name in ('chattering_total_variation', 'switching_rate', 'control_effort'):
                finite = [v for v in values if v is not None]
                row[name] = float(np.mean(finite)) if len(finite) == len(values) else None
            else:
                row[name] = _worst(values)
        rows.append(row)
    order = {name: i for i, name in enumerate(CONDITIONS)}
    refs = {name: i for i, name in enumerate(REFERENCES)}
    big = float('inf')
    rows.sort(key=lambda r: (refs.get(r['reference'], 9), order.get(r['condition'], 9),
                             r['rate_hz'], r['engine'] != 'model2', r['rms_position_error']
                             if r['rms_position_error'] is not None else big))
    return rows


def target_check(cells, noise=DEFAULT_NOISE) -> dict | None:
    """Check the offline target: 500 Hz, +dm0, +dI0, one period of delay, default noise.

    The best law must reach <= 1 mm and <= 1 mrad rms and <= 1/10 of the relay's
    chattering in the same cell (circle (26)): the law meeting the most of the three
    targets, ties broken by the smaller rms position error.
    """
    pick = [c for c in cells if c['rate_hz'] == 500.0 and c['condition'] == 'noise_delay'
            and c['dm_factor'] == 1.0 and c['dI_factor'] == 1.0 and c['reference'] == 'circle'
            and c.get('engine', 'model2') == 'model2']
    if not pick or tuple(noise) != DEFAULT_NOISE:
        return None
    relay = next((c for c in pick if c['law'] == 'relay'), None)
    finite = [c for c in pick if c['rms_position_error'] is not None
              and c['rms_heading_error'] is not None]
    if not finite:
        return None
    relay_tv = relay['chattering_total_variation'] if relay is not None else None

    def score(c):
        met = (c['rms_position_error'] <= 1e-3) + (c['rms_heading_error'] <= 1e-3)
        if relay_tv:
            met += (c['chattering_total_variation'] or 0.0) <= 0.1 * relay_tv
        return (-met, c['rms_position_error'])

    best = min(finite, key=score)
    out = {'law': best['law'], 'rms_position_error': best['rms_position_error'],
           'rms_heading_error': best['rms_heading_error'],
           'chattering_total_variation': best['chattering_total_variation'],
           'position_met': best['rms_position_error'] <= 1e-3,
           'heading_met': best['rms_heading_error'] <= 1e-3}
    if relay is not None and relay['chattering_total_variation']:
        ratio = best['chattering_total_variation'] / relay['chattering_total_variation']
        out.update(relay_chattering=relay['chattering_total_variation'],
                   chattering_ratio=ratio, chattering_met=ratio <= 0.1)
    out['met'] = out['position_met'] and out['heading_met'] and out.get('chattering_met', True)
    return out


def _fmt(value, scale=1.0, digits=2):
    if value is None:
        return 'never' if scale == 1.0 else 'n/a'
    return f'{value * scale:.{digits}f}'


def markdown_table(rows) -> str:
    """Format the summary as one markdown table: per scenario, laws by rms position."""
    engines = any(r.get('engine', 'model2') != 'model2' for r in rows)
    lines = ['| reference | condition | rate Hz | law | rms pos mm | max pos mm | rms head mrad '
             '| max head mrad | TV/s of u | switch/s | effort N²s | saturation | settling s |',
             '|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|']
    if engines:  # --engines with mujoco: which plant, and its rms wheel slip
        lines = [lines[0].replace('| law |', '| law | engine |') + ' rms slip m/s |',
                 '|---|---|---:|---|---|' + '---:|' * 10]
    for r in rows:
        engine = f" {r.get('engine', 'model2')} |" if engines else ''
        value = r.get('rms_slip_speed')
        slip = (' — |' if value is None else f' {value:.3f} |') if engines else ''
        lines.append(
            f"| {r['reference']} | {r['condition']} | {r['rate_hz']:g} | {r['law']} |{engine} "
            f"{_fmt(r['rms_position_error'], 1e3)} | {_fmt(r['max_position_error'], 1e3)} | "
            f"{_fmt(r['rms_heading_error'], 1e3)} | {_fmt(r['max_heading_error'], 1e3)} | "
            f"{_fmt(r['chattering_total_variation'], 1.0, 0)} | "
            f"{_fmt(r['switching_rate'], 1.0, 0)} | {_fmt(r['control_effort'], 1.0, 0)} | "
            f"{_fmt(r['saturation_share'], 1.0, 3)} | {_fmt(r['settling_time'], 1.0, 2)} |"
            + slip)
    return '\n'.join(lines) + '\n'


def plot_rates(rows, path, laws, rates):
    """Worst-cell rms errors against the control rate, one line per law (circle and eight)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    conditions = [c for c in ('ideal', 'noise_delay') if any(r['condition'] == c for r in rows)]
    conditions = conditions or [rows[0]['condition']]
    fig, axes = plt.subplots(2, len(conditions), figsize=(5.5 * len(conditions), 7),
                             squeeze=False)
    reference = rows[0]['reference']
    for j, condition in enumerate(conditions):
        for law in laws:
            pick = sorted((r for r in rows if r['law'] == law and r['condition'] == condition
                           and r['reference'] == reference), key=lambda r: r['rate_hz'])
            x = [r['rate_hz'] for r in pick]
            for i, (name, scale) in enumerate((('rms_position_error', 1e3),
                                               ('rms_heading_error', 1e3))):
                y = [np.nan if r[name] is None else max(r[name] * scale, 1e-4) for r in pick]
                axes[i, j].plot(x, y, 'o-', label=law)
        axes[0, j].set_title(f'{reference}, {condition} (worst of 9 cells)')
        axes[0, j].set_ylabel('rms position error, mm')
        axes[1, j].set_ylabel('rms heading error, mrad')
        for i in range(2):
            axes[i, j].set_xscale('log')
            axes[i, j].set_yscale('log')
            axes[i, j].set_xticks(rates)
            axes[i, j].set_xticklabels([f'{r:g}' for r in rates])
            axes[i, j].grid(True, which='both', alpha=0.3)
        axes[1, j].set_xlabel('control rate, Hz')
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_chatter(rows, path, laws):
    """Rms position error against chattering: each law a point per scenario."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for law in laws:
        pick = [r for r in rows if r['law'] == law and r['rms_position_error'] is not None
                and r['chattering_total_variation']]
        tv = [r['chattering_total_variation'] for r in pick]
        axes[0].scatter(tv, [max(r['rms_position_error'] * 1e3, 1e-4) for r in pick], s=12,
                        label=law)
        axes[1].scatter(tv, [max(r['rms_heading_error'] * 1e3, 1e-4) for r in pick], s=12,
                        label=law)
    for ax, what in zip(axes, ('rms position error, mm', 'rms heading error, mrad')):
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel('chattering: total variation of u per second (N/s)')
        ax.set_ylabel(what)
        ax.grid(True, which='both', alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title('each point: one scenario (reference, condition, rate), worst cell')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def chatter_plot_path(path) -> str:
    """``F.png`` -> ``F_chatter.png``."""
    stem, ext = os.path.splitext(str(path))
    return f'{stem}_chatter{ext or ".png"}'


# --------------------------------------------------------------------------- running

def _task(args):
    config_mapping, law, rate, options, progress_queue = args

    def report(k, q=progress_queue):
        if k % 5000 == 0:
            q.put(5000)
    return run_batch(config_mapping, law, rate, options,
                     report if progress_queue is not None else None)


def run_matrix(config: Config, laws, rates, options: dict, jobs: int = 1,
               show_progress: bool = False) -> dict:
    """Run every (law, rate) batch, in ``jobs`` processes; cells, summary and timing."""
    mapping = config.to_mapping()
    engines = options.get('engines', ('model2',))
    # The longest first, for the pool's balance (a MuJoCo task is far longer than a batch).
    tasks = sorted(((law, float(rate), engine) for engine in engines for law in laws
                    for rate in rates), key=lambda t: (t[2] == 'model2', -t[1]))
    per_task = {'model2': 1, 'mujoco': len(options['references']) * len(CELLS) * len(
        [c for c in options['conditions'] if c != 'friction'])}
    steps = [int(round(options['duration'] * rate)) * per_task[engine]
             for _, rate, engine in tasks]
    bar = None
    if show_progress:
        from tqdm import tqdm
        bar = tqdm(total=sum(steps), unit='period', file=sys.stderr, leave=False,
                   mininterval=0.5 if sys.stderr.isatty() else 5.0,
                   desc=f'compare: {len(tasks)} batches')
    started = time.perf_counter()
    cells, batch_wall = [], 0.0
    try:
        if jobs <= 1:
            for (law, rate, engine), n in zip(tasks, steps):
                got, wall = run_batch(mapping, law, rate, {**options, 'engine': engine})
                cells += got
                batch_wall += wall
                if bar is not None:
                    bar.update(n)
        else:
            context = multiprocessing.get_context('fork' if sys.platform != 'win32'
                                                  else 'spawn')
            manager = context.Manager() if bar is not None else None
            q = manager.Queue() if manager is not None else None
            with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
                futures = [pool.submit(_task, (mapping, law, rate, {**options, 'engine': engine},
                                               q))
                           for law, rate, engine in tasks]
                pending = set(futures)
                while pending:
                    done = {f for f in pending if f.done()}
                    pending -= done
                    if q is not None:
                        try:
                            while True:
                                bar.update(q.get(timeout=0.2 if pending else 0.0))
                        except queue.Empty:
                            pass
                    elif pending:
                        time.sleep(0.05)
                for f in futures:
                    got, wall = f.result()
                    cells += got
                    batch_wall += wall
            if manager is not None:
                manager.shutdown()
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - started
    rows = summarize(cells)
    load = os.getloadavg() if hasattr(os, 'getloadavg') else None
    return {'settings': {'config': config.name, 'laws': list(laws),
                         'rates_hz': [float(r) for r in rates],
                         'conditions': list(options['conditions']),
                         'references': list(options['references']),
                         'cells': [list(c) for c in CELLS],
                         'duration_s': options['duration'], 'window_s': options['window'],
                         'noise_sd': list(options['noise']), 'actuator_lag_s': options['lag'],
                         'coulomb_friction_nm': options['friction'], 'jobs': jobs,
                         'engines': list(engines),
                         'wheel_model': options.get('wheel_model'),
                         'initial_error': list(config.simulation.initial_error),
                         'runs': len(cells)},
            'wall_time_s': wall, 'batch_cpu_s': batch_wall,
            'machine': {'cpus': os.cpu_count(), 'load_average_end': list(load) if load else None},
            'target': target_check(cells, options['noise']),
            'summary': rows, 'cells': cells}


# --------------------------------------------------------------------------- the CLI

def build_parser() -> argparse.ArgumentParser:
    """Command-line interface of ``compare``."""
    p = OneLineParser(prog='compare', description=__doc__.split('\n\n')[0].strip('r"'),
                      formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--config', help='YAML config (default: the package default)')
    p.add_argument('--laws', nargs='+', default=list(LAW_NAMES), metavar='LAW',
                   help=f'laws to compare (default: all: {", ".join(LAW_NAMES)})')
    p.add_argument('--rates', nargs='+', type=float, default=list(DEFAULT_RATES),
                   metavar='HZ', help='control rates (default: 200 500 1000)')
    p.add_argument('--scenarios', nargs='+', default=list(CONDITIONS), metavar='CONDITION',
                   help=f'plant conditions (default: all: {", ".join(CONDITIONS)})')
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
    p.add_argument('--jobs', type=int, default=None,
                   help='processes (default: the number of CPUs, at most the batches)')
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
    each), so it is held to :data:`simulator.MAX_RECORDED_PERIODS` periods per run and
    to :data:`monte_carlo.MAX_KEPT_BYTES` in all (``--duration 1e9`` was a MemoryError).
    """
    steps = int(round(duration * rate))
    if steps > MAX_RECORDED_PERIODS:
        raise ConfigError(f'--duration {duration:g} s at {rate:g} Hz is {steps} control '
                          f'periods a run; at most {MAX_RECORDED_PERIODS}: use at most '
                          f'--duration {MAX_RECORDED_PERIODS / rate:g} at this rate')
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
    from .mujoco_engine import import_mujoco, MujocoMissing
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
    if min(rates) * duration < 2:
        raise ConfigError(f'--duration * --rates: a run needs at least 2 control periods, '
                          f'got {min(rates) * duration:g}')
    check_batch_size(duration, max(rates), len(references) * len(conditions) * len(CELLS))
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
    jobs = process_limit(batches, 'batches')[0] if args.jobs is None else \
        check_process_count('--jobs', args.jobs, batches, 'batches (laws x rates)')
    options = {'conditions': conditions, 'references': references, 'duration': duration,
               'window': window, 'noise': tuple(args.noise), 'lag': args.lag,
               'friction': args.friction, 'engines': engines,
               'wheel_model': args.wheel_model or config.plant.wheel_model}
    for flag in ('--json', '--markdown', '--plot'):
        path = getattr(args, flag[2:])
        if path is not None:
            check_output_path(flag, path)
    if args.plot is not None:
        check_plot_format('--plot', args.plot)
        check_output_path('--plot', chatter_plot_path(args.plot))
    return config, laws, rates, options, jobs


def summary_lines(out: dict) -> list:
    """Return the lines compare prints: the timing and the target."""
    s = out['settings']
    lines = [f"compare: {len(s['laws'])} laws x {len(s['rates_hz'])} rates x "
             f"{len(s['cells'])} cells x {len(s['conditions'])} conditions x "
             f"{len(s['references'])} references = {s['runs']} runs of {s['duration_s']:g} s "
             f"in {out['wall_time_s']:.1f} s ({s['jobs']} processes)"]
    target = out.get('target')
    if target:
        lines.append(
            f"target (500 Hz, +dm0, +dI0, noise + one period of delay): best {target['law']} "
            f"{target['rms_position_error'] * 1e3:.3f} mm, "
            f"{target['rms_heading_error'] * 1e3:.3f} mrad rms"
            + (f", chattering {target['chattering_ratio']:.3g} of the relay's"
               if 'chattering_ratio' in target else '')
            + (': met' if target['met'] else ': NOT met'))
    return lines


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
            out = run_matrix(config, laws, rates, options, jobs,
                             show_progress=not args.no_progress)
        if args.json:
            with open(args.json, 'w', encoding='utf-8') as stream:
                json.dump(out, stream, indent=1)
        if args.markdown:
            with open(args.markdown, 'w', encoding='utf-8') as stream:
                stream.write(markdown_table(out['summary']))
        if args.plot:
            plot_rates(out['summary'], args.plot, laws, rates)
            plot_chatter(out['summary'], chatter_plot_path(args.plot), laws)
        print('\n'.join(summary_lines(out)))
    except KeyboardInterrupt:
        parser.exit(EXIT_INTERRUPTED, 'compare: interrupted\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
