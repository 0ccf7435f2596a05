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

"""Monte Carlo sweeps as seeded chunks: in process, on a local Dask cluster or on a remote one.

The result is the same, to the bit, whatever the chunk size and the worker count:

1. the client draws every run up front with :func:`monte_carlo.draw_runs` from one
   ``numpy.random.default_rng(seed)`` (the draws of :func:`monte_carlo.run_monte_carlo`);
2. the draws are cut into chunks of ``chunk_size`` consecutive runs, and each chunk is one
   call of the public :func:`simulator.simulate_batch` with those runs' dm, dI and initial
   errors (a run's trajectory depends on its own draws only: every operation of the batch
   is elementwise over runs);
3. the per-run metrics come back in run order, are concatenated and judged exactly as
   :func:`run_monte_carlo` judges its one batch (the band, the Clopper-Pearson bounds,
   the worst run).

One detail keeps the bits: numpy reduces a (K, R) array along axis 0 row by row when
R >= 2 but with pairwise summation when R = 1, so the window rms of a lone run would
differ in the last bit. A chunk of one run is therefore simulated twice over (the run
and a copy of it) and the copy dropped.

Where the chunks run: ``workers=None, scheduler=None`` (the default) runs them one after
another in this process and needs no Dask; ``workers=N`` starts a ``LocalCluster`` of N
single-threaded worker processes for the sweep and closes it after; ``scheduler=ADDRESS``
(e.g. ``tcp://127.0.0.1:8786``) submits them to a running scheduler, whose workers must
be able to import this package.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings

import numpy as np

from omni_msgs_config.params import Config

from .monte_carlo import draw_runs, Draws, judge_runs, MAX_KEPT_BYTES, run_settings
from .offline_simulator import simulate_batch

#: Per-run metrics of a chunk, in the order of :class:`simulator.BatchResult`.
METRICS = ('rms_position_error', 'max_position_error', 'rms_heading_error',
           'max_heading_error', 'final_position_error', 'final_heading_error')
#: Default seconds to wait for a cluster to start, a client to connect, a sweep to finish.
CONNECT_TIMEOUT_S = 60.0


def chunk_bounds(runs: int, chunk_size: int | None) -> list:
    """Return the (start, stop) run indices of each chunk; ``None`` means one chunk of all."""
    if runs < 1:
        raise ValueError(f'runs must be >= 1, got {runs}')
    size = runs if chunk_size is None else int(chunk_size)
    if size < 1:
        raise ValueError(f'chunk_size must be >= 1, got {chunk_size}')
    return [(start, min(start + size, runs)) for start in range(0, runs, size)]


def simulate_chunk(config: Config, delta_mass, delta_inertia, initial_error,
                   initial_velocity_error, duration: float, control_rate: float,
                   window: float) -> dict:
    """Simulate one chunk of drawn runs; return its per-run :data:`METRICS` as arrays.

    Runs in a worker process (or in the client for the in-process sweep). A chunk of a
    single run is padded with a copy of it (module docstring) so that its rms has the
    bits it has inside a larger batch.
    """
    delta_mass = np.asarray(delta_mass, dtype=float)
    count = len(delta_mass)
    if count == 1:
        delta_mass = np.repeat(delta_mass, 2)
        delta_inertia = np.repeat(np.asarray(delta_inertia, dtype=float), 2)
        initial_error = np.repeat(np.asarray(initial_error, dtype=float), 2, axis=0)
        initial_velocity_error = np.repeat(np.asarray(initial_velocity_error, dtype=float),
                                           2, axis=0)
    batch = simulate_batch(config, delta_mass, delta_inertia, initial_error,
                           initial_velocity_error, duration=duration,
                           control_rate=control_rate, window=window)
    out = {name: np.asarray(getattr(batch, name))[:count].copy() for name in METRICS}
    out['wall_time_s'] = batch.wall_time_s
    return out


def _chunk_args(draws: Draws, start: int, stop: int) -> tuple:
    return (draws.delta_mass[start:stop], draws.delta_inertia[start:stop],
            draws.initial_error[start:stop], draws.initial_velocity_error[start:stop])


def _run_in_process(config, draws, bounds, settings, progress):
    results = []
    for start, stop in bounds:
        results.append(simulate_chunk(config, *_chunk_args(draws, start, stop), *settings))
        if progress is not None:
            progress(stop)
    return results


def _run_on_client(client, config, draws, bounds, settings, progress, timeout):
    """Submit every chunk to ``client`` and gather the results in run order."""
    from distributed import as_completed

    # One copy of the config on the cluster instead of one per task.
    [config_future] = client.scatter([config], broadcast=True)
    futures = [client.submit(simulate_chunk, config_future, *_chunk_args(draws, start, stop),
                             *settings, pure=False, key=f'mc-chunk-{index}-{start}-{stop}')
               for index, (start, stop) in enumerate(bounds)]
    sizes = {future.key: stop - start for future, (start, stop) in zip(futures, bounds)}
    done = 0
    for future in as_completed(futures, timeout=timeout):
        done += sizes[future.key]
        if progress is not None:
            progress(done)
        if future.status == 'error':
            future.result()  # re-raises the worker's exception here
    return client.gather(futures)


class SchedulerUnreachable(OSError):
    """No Dask scheduler answered at the address within the connection timeout."""


def _run_on_dask(config, draws, bounds, settings, progress, workers, scheduler, timeout,
                 connect_timeout):
    from distributed import Client, LocalCluster

    cluster = client = None
    try:
        if scheduler is not None:
            try:
                client = Client(scheduler, timeout=connect_timeout)
            except OSError as error:  # TimeoutError and refused connections
                raise SchedulerUnreachable(
                    f'no Dask scheduler answered at {scheduler} within {connect_timeout:g} s '
                    f'({" ".join(str(error).split())}); start one (dask scheduler) or give '
                    f'its address') from None
        else:
            # Everything on the loopback interface: with no dashboard the scheduler's HTTP
            # server (health routes) binds to 127.0.0.1 too, on 8787 or, when another
            # cluster holds that port, on a free one (a warning not worth showing).
            with warnings.catch_warnings():
                warnings.filterwarnings('ignore', message='Port .* is already in use')
                cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1,
                                       processes=True, dashboard_address=None,
                                       host='127.0.0.1', timeout=timeout)
            client = Client(cluster, timeout=timeout)
        return _run_on_client(client, config, draws, bounds, settings, progress, timeout)
    finally:
        if client is not None:
            client.close(timeout=timeout)
        if cluster is not None:
            cluster.close(timeout=timeout)


def run_sweep(config: Config, runs: int, *, seed: int | None = None,
              duration: float | None = None, control_rate: float | None = None,
              window: float | None = None, confidence: float = 0.95,
              chunk_size: int | None = None, workers: int | None = None,
              scheduler: str | None = None, timeout: float = CONNECT_TIMEOUT_S,
              connect_timeout: float | None = None, progress=None, per_run: bool = False):
    """Run the Monte Carlo of :func:`monte_carlo.run_monte_carlo` as seeded chunks.

    Same arguments and the same :class:`MonteCarloResult` (bit for bit, ``wall_time_s``
    aside); ``chunk_size`` runs per chunk (None: one chunk of all runs), ``workers`` /
    ``scheduler`` where the chunks run (module docstring; at most one of them), ``timeout``
    (s) bounds the cluster start, the connection and the sweep; ``connect_timeout`` (s,
    default ``timeout``) the connection to ``scheduler`` alone (:class:`SchedulerUnreachable`
    after it). ``progress``, when given,
    is called with the number of runs done after each chunk. ``per_run=True`` returns
    ``(result, metrics)`` with the gathered per-run arrays of :data:`METRICS`.
    """
    if workers is not None and scheduler is not None:
        raise ValueError('give workers or scheduler, not both')
    if workers is not None and int(workers) < 1:
        raise ValueError(f'workers must be >= 1, got {workers}')
    connect_timeout = timeout if connect_timeout is None else connect_timeout
    for name, value in (('timeout', timeout), ('connect_timeout', connect_timeout)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'{name} must be a finite number > 0 s, got {value}')
    seed, duration, rate, window = run_settings(config, seed, duration, control_rate, window)
    bounds = chunk_bounds(runs, chunk_size)
    largest = max(stop - start for start, stop in bounds)
    kept_bytes = 2 * 8 * max(largest, 2) * int(round(window * rate))
    if kept_bytes > MAX_KEPT_BYTES:
        raise ValueError(f'chunks of {largest} runs with a {window:g} s window at {rate:g} Hz '
                         f'keep {kept_bytes / 1e9:.1f} GB of errors each (limit '
                         f'{MAX_KEPT_BYTES / 1e9:g} GB); use smaller chunks or a shorter '
                         f'window')
    draws = draw_runs(config, runs, np.random.default_rng(seed))
    settings = (duration, rate, window)
    started = time.perf_counter()
    if workers is None and scheduler is None:
        results = _run_in_process(config, draws, bounds, settings, progress)
    else:
        results = _run_on_dask(config, draws, bounds, settings, progress, workers, scheduler,
                               timeout, connect_timeout)
    wall = time.perf_counter() - started
    metrics = {name: np.concatenate([r[name] for r in results]) for name in METRICS}
    result = judge_runs(config, draws, metrics, seed=seed, duration=duration, control_rate=rate,
                        window=window, confidence=confidence, wall_time_s=wall)
    result.settings.update({'chunk_size': bounds[0][1] - bounds[0][0],
                            'chunks': len(bounds), 'workers': workers,
                            'scheduler': scheduler})
    return (result, metrics) if per_run else result


def main(argv=None) -> int:
    """``python -m omni_sim_plant.sweeps``: one sweep, its result as JSON on stdout."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=1000)
    parser.add_argument('--duration', type=float, default=30.0)
    parser.add_argument('--window', type=float, default=5.0)
    parser.add_argument('--control-rate', type=float, default=None)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--chunk-size', type=int, default=None)
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, default=None, metavar='N')
    where.add_argument('--scheduler', default=None, metavar='ADDRESS')
    parser.add_argument('--timeout', type=float, default=600.0)
    args = parser.parse_args(argv)
    from .simulate_cli import check_process_count
    try:
        if args.workers is not None:
            check_process_count('--workers', args.workers, len(chunk_bounds(
                args.runs, args.chunk_size)), 'chunks of runs')
        result = run_sweep(Config(), args.runs, seed=args.seed, duration=args.duration,
                           control_rate=args.control_rate, window=args.window,
                           chunk_size=args.chunk_size, workers=args.workers,
                           scheduler=args.scheduler, timeout=args.timeout)
    except (ValueError, ImportError, OSError) as exc:  # ConfigError is a ValueError
        print(f'sweeps: error: {exc}', file=sys.stderr)
        return 2
    print(json.dumps(result.as_dict(), indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
