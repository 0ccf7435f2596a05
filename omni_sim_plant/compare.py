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

from . import batch_runner
from .offline_simulator import simulate_batch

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
)
CONDITIONS = tuple(c.name for c in CONDITION_TABLE)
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
    from omni_relay_controller.metrics import chattering, rms

    from .offline_simulator import simulate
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
