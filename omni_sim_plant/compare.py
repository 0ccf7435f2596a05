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


r"""The scenario matrix of ``compare``: every control law on the same cells, and running it.

The command line is ``compare_cli.py``; what is made of the cells (summary, target,
markdown, plots) is ``compare_report.py``.

The matrix (defaults): the five laws of ``law.name``; control rates 200, 500, 1000 Hz;
nine mass/inertia cells dm in {-dm0, 0, +dm0} x dI in {-dI0, 0, +dI0} (the config's
uncertainty bounds); the plant conditions of :data:`CONDITION_TABLE` (``--scenarios``):

* ``ideal``: model (2) as it is;
* ``delay``: the odometry one control period old (``plant.measurement_delay`` = 1/rate);
* ``noise``: odometry noise of sd ``--noise`` (1 mm, 2 mrad, 5 mm/s, 10 mrad/s);
* ``noise_delay``: both;
* ``lag``: actuator lag T_a = ``--lag`` (5 ms);
* ``friction``: Coulomb wheel friction ``--friction`` (0.5 N*m per wheel);

and, only when named in ``--scenarios``, the real-timing conditions (issue 17,
``timing_defects``): ``jitter`` (control ticks late by up to 0.75 of a period),
``missed_ticks`` (2 % of ticks start a burst of mean 2 missed periods),
``odometry_delay`` (delivery delay p50 0.2 ms, p99 4 ms, max 6.5 ms), ``dropouts`` (1 %
of samples start a drop-out of mean 3) and ``real_timing`` (all of them, at what the
three-process loop showed on a loaded machine). Their cells run one robot at a time
through the controller's own policy (``timed_run.simulate_timed``; ``zero_commands``
counts its zero torques), about 50x a batch run's cost;

and two references, circle (26) and the figure-eight of the same size, all from the
config's initial error, ``--duration`` 30 s each. Every cell reports over the last
``--window`` s (default ``simulation.metrics_window``) the rms and max position and
heading error, the chattering (total variation of the applied u per second, and sign
switchings per second), the saturation share, and over the whole run the control effort
and the settling time (1 cm and 0.01 rad, ``metrics.py``).

Vectorized: one :func:`simulator.simulate_batch` per law and rate holds every cell,
condition and reference of the matrix (108 runs by default; conditions and references
differ per run through the batch's per-run defects and a stacked reference); the
batches are the cases of :func:`batch_runner.run_cases` (in process, on ``--workers``
local processes or on a ``--scheduler``). Each run of a batch gives what the single run
(``simulate``) gives, up to the last bits of numpy's trigonometry.

``--engines model2 mujoco`` runs the matrix on the MuJoCo contact model too
(docs/guide/mujoco.md; ``--wheel-model``): one ``simulate`` per run (no batch), without the
``friction`` condition (a defect of model (2)); its cells carry the rms wheel slip.
Keep that matrix small: a MuJoCo run is about 100x slower than a batch's.
"""

from __future__ import annotations

from dataclasses import dataclass
import itertools
import math
import os
import time

import numpy as np

from omni_msgs_config.params import Config, LAW_NAMES  # noqa: F401 (the laws of the matrix)
from omni_msgs_config.references import make_reference, ReferenceSample
from omni_relay_controller.metrics import chattering, rms

from . import batch_runner
from .offline_simulator import simulate, simulate_batch
from .timed_run import simulate_timed
from .timing_defects import TimingDefects

#: Lateness quantiles (min, p50, p90, p99, max) of the jitter conditions, in periods.
JITTER_PERIODS = (0.0, 0.25, 0.4, 0.65, 0.75)
#: Odometry delivery delay quantiles of the delay conditions, s (measured at 500 Hz).
ODOMETRY_DELAY_S = (1e-4, 2e-4, 6e-4, 4e-3, 6.5e-3)
#: sd of position (m), heading (rad), velocity (m/s), yaw rate (rad/s).
DEFAULT_NOISE = (0.001, 0.002, 0.005, 0.01)
DEFAULT_LAG = 0.005  # s
DEFAULT_FRICTION = 0.5  # N*m per wheel
#: The plant values a condition may set, and their values when it sets none.
NO_DEFECTS = {'odometry_noise': (0.0,) * 4, 'measurement_delay': 0.0, 'actuator_lag': 0.0,
              'coulomb_friction': 0.0}


@dataclass(frozen=True)
class Condition:
    """One plant condition of the matrix: the ``plant`` values it sets at a control rate.

    ``plant(rate_hz, options)`` returns the keys of :data:`NO_DEFECTS` it changes
    (``options``: the matrix's ``noise``, ``lag``, ``friction``); ``mujoco`` says whether
    the MuJoCo engine models it too.
    """

    name: str
    plant: object
    mujoco: bool = True
    #: ``timing(rate_hz, options)`` -> the run's ``TimingDefects`` (real loop timing,
    #: omni_sim_plant.timing_defects): its cells run one robot at a time through
    #: ``timed_run.simulate_timed`` instead of the batch. None: the ideal loop's timing.
    timing: object = None
    #: In the default matrix (``--scenarios`` without names). The timing conditions are
    #: not: a run of one robot through the controller's policy is ~50x a batch run's cost.
    default: bool = True


#: The conditions, in the order of the summary. To add one, add a row here (and, for a
#: plant value not in :data:`NO_DEFECTS`, its per-run array in :func:`run_batch`).
CONDITION_TABLE = (
    Condition('ideal', lambda rate, o: {}),
    Condition('delay', lambda rate, o: {'measurement_delay': 1.0 / rate}),
    Condition('noise', lambda rate, o: {'odometry_noise': tuple(o['noise'])}),
    Condition('noise_delay', lambda rate, o: {'odometry_noise': tuple(o['noise']),
                                              'measurement_delay': 1.0 / rate}),
    Condition('lag', lambda rate, o: {'actuator_lag': o['lag']}),
    # Coulomb friction is a defect of model (2)'s wheels; the MuJoCo wheels have their own.
    Condition('friction', lambda rate, o: {'coulomb_friction': o['friction']}, mujoco=False),
    # Real loop timing (issue 17, item 2), each defect alone and all together at what
    # analyze_bag measured of the three-process loop at 500 Hz on a loaded 2-core machine
    # (docs/guide/simulation.md, "Real timing"); latenesses in fractions of the period.
    Condition('jitter', lambda rate, o: {}, mujoco=False, default=False,
              timing=lambda rate, o: _timing(rate, tick_jitter=JITTER_PERIODS)),
    Condition('missed_ticks', lambda rate, o: {}, mujoco=False, default=False,
              timing=lambda rate, o: _timing(rate, missed_ticks=0.02, missed_burst=2.0)),
    Condition('odometry_delay', lambda rate, o: {}, mujoco=False, default=False,
              timing=lambda rate, o: _timing(rate, odometry_delay=ODOMETRY_DELAY_S)),
    Condition('dropouts', lambda rate, o: {}, mujoco=False, default=False,
              timing=lambda rate, o: _timing(rate, odometry_dropouts=0.01, dropout_burst=3.0)),
    Condition('real_timing', lambda rate, o: {}, mujoco=False, default=False,
              timing=lambda rate, o: _timing(
                  rate, tick_jitter=JITTER_PERIODS, missed_ticks=0.03, missed_burst=1.4,
                  odometry_phase_periods=0.5, odometry_jitter=JITTER_PERIODS,
                  odometry_delay=ODOMETRY_DELAY_S, odometry_dropouts=0.03, dropout_burst=1.8)),
)
CONDITIONS = tuple(c.name for c in CONDITION_TABLE)
#: The conditions of the default matrix.
DEFAULT_CONDITIONS = tuple(c.name for c in CONDITION_TABLE if c.default)
#: Plant physics (``plant.engine``); the MuJoCo engine does not model the friction condition.
ENGINES = ('model2', 'mujoco')
REFERENCES = ('circle', 'figure_eight')
DEFAULT_RATES = (200.0, 500.0, 1000.0)
#: The (dm / dm0, dI / dI0) cells.
CELLS = tuple(itertools.product((-1.0, 0.0, 1.0), (-1.0, 0.0, 1.0)))
METRICS = ('rms_position_error', 'max_position_error', 'rms_heading_error',
           'max_heading_error', 'chattering_total_variation', 'switching_rate',
           'saturation_share', 'control_effort', 'settling_time')
MAX_RATE = 100000.0
#: Longest the matrix may take on a cluster (its start included), s.
RUN_TIMEOUT_S = 3600.0
#: Longest the connection to a ``--scheduler`` may take, s (simulate's).
SCHEDULER_CONNECT_TIMEOUT_S = 5.0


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


def _timing(rate: float, tick_jitter=None, odometry_jitter=None, odometry_phase_periods=0.0,
            **fields) -> TimingDefects:
    """Return a timing section at ``rate`` Hz (latenesses given in periods, in seconds)."""
    period = 1.0 / rate
    for name, periods in (('tick_jitter', tick_jitter), ('odometry_jitter', odometry_jitter)):
        if periods is not None:
            fields[name] = tuple(p * period for p in periods)
    return TimingDefects(odometry_phase=odometry_phase_periods * period, **fields)


def condition_timing(condition: str, rate: float, options: dict | None = None):
    """Return the ``TimingDefects`` of a timing condition at ``rate`` (Hz), else None."""
    row = next(c for c in CONDITION_TABLE if c.name == condition)
    return None if row.timing is None else row.timing(rate, options or {})


def condition_defects(condition: str, rate: float, noise=DEFAULT_NOISE, lag=DEFAULT_LAG,
                      friction=DEFAULT_FRICTION) -> dict:
    """Return the ``plant`` values of one condition at ``rate`` (Hz): every key of NO_DEFECTS."""
    row = next(c for c in CONDITION_TABLE if c.name == condition)
    options = {'noise': noise, 'lag': lag, 'friction': friction}
    return {**NO_DEFECTS, **row.plant(rate, options)}


def mujoco_conditions(conditions) -> list:
    """Return the ``conditions`` the MuJoCo engine models (:class:`Condition` ``mujoco``)."""
    modelled = {c.name for c in CONDITION_TABLE if c.mujoco}
    return [c for c in conditions if c in modelled]


def _reference_configs(config: Config, references) -> list:
    return [type(config.reference).from_mapping({**config.reference.to_mapping(), 'type': name})
            for name in references]


def run_mujoco(config_mapping: dict, law: str, rate: float, options: dict, progress=None):
    """Every cell, condition (not friction) and reference of one law on the MuJoCo engine.

    One ``simulate`` per run, with the batch's metrics over the same window; each cell
    adds the run's rms wheel slip (m/s).
    """
    config = Config.from_mapping(config_mapping).replace(
        law={'name': law}, plant={'engine': 'mujoco', 'wheel_model': options['wheel_model']})
    dm0, di0 = config.uncertainty.delta_mass_bound, config.uncertainty.delta_inertia_bound
    conditions = mujoco_conditions(options['conditions'])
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
        values = run_values(run, rate, window, options['duration'])
        row = cell_row(law, 'mujoco', rate, reference, condition, (fm, fi), (dm0, di0),
                       values)
        row['rms_slip_speed'] = run.traction['rms_slip_speed']
        cells.append(row)
    return cells, wall


def cell_row(law: str, engine: str, rate: float, reference: str, condition: str, factors,
             bounds, values) -> dict:
    """One cell's row: its coordinates and the ``METRICS`` of ``values`` (None: not finite).

    ``factors`` (fm, fi) scale the uncertainty ``bounds`` (dm0 kg, dI0 kg m^2) to the
    cell's delta_mass and delta_inertia.
    """
    (fm, fi), (dm0, di0) = factors, bounds
    row = {'law': law, 'engine': engine, 'rate_hz': rate, 'reference': reference,
           'condition': condition, 'dm_factor': fm, 'dI_factor': fi,
           'delta_mass': fm * dm0, 'delta_inertia': fi * di0}
    for name in METRICS:
        value = values[name]
        row[name] = None if value is None or not math.isfinite(value) else float(value)
    return row


def run_values(run, rate: float, window: float, duration: float) -> dict:
    """Return the batch's metrics of one recorded run (``SimulationResult``) over ``window``."""
    n = min(len(run.t), int(round(window * rate)))  # the batch's window
    metrics = run.metrics(window=duration)  # effort, settling: whole run
    pos = np.hypot(run.errors[-n:, 0], run.errors[-n:, 1])
    head = np.abs(run.errors[-n:, 2])
    tv, switches = chattering(run.t[-n:], run.u_applied[-n:])
    saturated = np.any(np.abs(run.torques[-n:]) >= run.torque_limit, axis=1)
    return {'rms_position_error': rms(pos), 'max_position_error': pos.max(),
            'rms_heading_error': rms(head), 'max_heading_error': head.max(),
            'chattering_total_variation': tv, 'switching_rate': switches,
            'saturation_share': saturated.mean(),
            'control_effort': metrics.control_effort,
            'settling_time': metrics.settling_time}


def run_timed(config: Config, law: str, rate: float, options: dict, conditions):
    """Every cell and reference of the timing ``conditions``: one ``simulate_timed`` each.

    The robot and its controller policy one at a time (no batch); the metrics are the
    batch's over the same window, from the sampled odometry instants.
    """
    dm0, di0 = config.uncertainty.delta_mass_bound, config.uncertainty.delta_inertia_bound
    cells, wall = [], 0.0
    for reference, condition, (fm, fi) in itertools.product(options['references'],
                                                            conditions, CELLS):
        plant = condition_defects(condition, rate, options['noise'], options['lag'],
                                  options['friction'])
        run_config = config.replace(reference={'type': reference}, plant={
            **plant, 'delta_mass': fm * dm0, 'delta_inertia': fi * di0})
        timed = simulate_timed(run_config, condition_timing(condition, rate, options),
                               duration=options['duration'], control_rate=rate)
        wall += timed.result.wall_time_s
        values = run_values(timed.result, rate, options['window'], options['duration'])
        row = cell_row(law, 'model2', rate, reference, condition, (fm, fi), (dm0, di0),
                       values)
        row['zero_commands'] = int(sum(timed.zero_reasons.values()))
        cells.append(row)
    return cells, wall


def run_batch(config_mapping: dict, law: str, rate: float, options: dict, progress=None):
    """Every cell, condition and reference of one law at one rate: one vectorized batch.

    The timing conditions' cells run through :func:`run_timed` instead.
    """
    if options.get('engine', 'model2') == 'mujoco':
        return run_mujoco(config_mapping, law, rate, options, progress)
    config = Config.from_mapping(config_mapping).replace(law={'name': law})
    timed = [c for c in options['conditions'] if condition_timing(c, rate) is not None]
    conditions, references = [c for c in options['conditions'] if c not in timed], \
        options['references']
    timed_cells, timed_wall = run_timed(config, law, rate, options, timed) if timed \
        else ([], 0.0)
    if not conditions:
        return timed_cells, timed_wall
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
        cells.append(cell_row(law, 'model2', rate, references[r], condition, (fm, fi),
                              (dm0, di0), {name: float(values[name][i]) for name in METRICS}))
    return cells + timed_cells, batch.wall_time_s + timed_wall


# --------------------------------------------------------------------------- running

def run_matrix(config: Config, laws, rates, options: dict, jobs: int = 1,
               show_progress: bool = False, scheduler: str | None = None) -> dict:
    """Run every (law, rate, engine) batch through :func:`batch_runner.run_cases`.

    In this process for ``jobs`` 1, else on a local cluster of ``jobs`` worker processes,
    or on the Dask ``scheduler`` at that address. Returns the settings, the timing and
    every cell (``compare_report.with_summary`` adds the summary and the target).
    """
    engines = options.get('engines', ('model2',))
    # The longest first, for the workers' balance (a MuJoCo task is far longer than a
    # batch); the cells come back in this order wherever they ran.
    tasks = sorted(((law, float(rate), engine) for engine in engines for law in laws
                    for rate in rates), key=lambda t: (t[2] == 'model2', -t[1]))
    per_task = {'model2': 1, 'mujoco': len(options['references']) * len(CELLS) * len(
        mujoco_conditions(options['conditions']))}
    steps = [int(round(options['duration'] * rate)) * per_task[engine]
             for _, rate, engine in tasks]
    started = time.perf_counter()
    # Through the module: test_batch_runner checks that compare runs through it.
    results = batch_runner.run_cases(
        run_batch, [(law, rate, {**options, 'engine': engine}) for law, rate, engine in tasks],
        shared=(config.to_mapping(),), weights=steps,
        workers=jobs if jobs > 1 and scheduler is None else None, scheduler=scheduler,
        timeout=RUN_TIMEOUT_S, connect_timeout=SCHEDULER_CONNECT_TIMEOUT_S,
        show_progress=show_progress, unit='period', desc=f'compare: {len(tasks)} batches',
        name='compare-batch')
    wall = time.perf_counter() - started
    cells = [cell for got, _ in results for cell in got]
    load = os.getloadavg() if hasattr(os, 'getloadavg') else None
    return {'settings': {'config': config.name, 'laws': list(laws),
                         'rates_hz': [float(r) for r in rates],
                         'conditions': list(options['conditions']),
                         'references': list(options['references']),
                         'cells': [list(c) for c in CELLS],
                         'duration_s': options['duration'], 'window_s': options['window'],
                         'noise_sd': list(options['noise']), 'actuator_lag_s': options['lag'],
                         'coulomb_friction_nm': options['friction'], 'jobs': jobs,
                         'scheduler': scheduler, 'engines': list(engines),
                         'wheel_model': options.get('wheel_model'),
                         'initial_error': list(config.simulation.initial_error),
                         'runs': len(cells)},
            'wall_time_s': wall, 'batch_cpu_s': sum(w for _, w in results),
            'machine': {'cpus': os.cpu_count(), 'load_average_end': list(load) if load else None},
            'cells': cells}
