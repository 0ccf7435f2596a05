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

"""Seeded Monte Carlo chunks (omni_sim_plant.sweeps): the same bits whatever the chunking.

Every per-run metric of a sweep must equal, to the bit (``np.array_equal``), the one
batch of :func:`run_monte_carlo`, for chunks of 1, 7 and all runs, in process and on a
LocalCluster of 2 worker processes on the loopback interface. The Dask tests skip only
when dask (or distributed) is not importable.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_sim_plant.monte_carlo import run_monte_carlo
from omni_sim_plant.sweeps import chunk_bounds, METRICS, run_sweep

RUNS = 15
#: Short runs: the bits are the point, not convergence.
SETTINGS = {'seed': 7, 'duration': 0.6, 'window': 0.3}
CHUNKS = (1, 7, None)  # None: one chunk of all runs
TIMEOUT_S = 60.0  # cluster start, connection and sweep, each

HAVE_DASK = all(importlib.util.find_spec(name) is not None for name in ('dask', 'distributed'))
needs_dask = pytest.mark.skipif(not HAVE_DASK, reason='dask / distributed not installed')


def _verdict(result) -> dict:
    """Return the MonteCarloResult without what may differ (wall time, where it ran)."""
    out = result.as_dict()
    out.pop('wall_time_s')
    settings = out.pop('settings')
    for key in ('chunk_size', 'chunks', 'workers', 'scheduler'):
        settings.pop(key, None)
    out['settings'] = settings
    return out


@pytest.fixture(scope='module')
def reference():
    """Return run_monte_carlo's batch and the one-chunk sweep with its per-run metrics."""
    config = Config()
    batch = run_monte_carlo(config, RUNS, **SETTINGS)
    result, metrics = run_sweep(config, RUNS, per_run=True, **SETTINGS)
    return batch, result, metrics


def _assert_same_bits(metrics, expected):
    for name in METRICS:
        assert metrics[name].shape == (RUNS,)
        assert np.array_equal(metrics[name], expected[name]), name


def test_chunk_bounds():
    assert chunk_bounds(5, None) == [(0, 5)]
    assert chunk_bounds(5, 2) == [(0, 2), (2, 4), (4, 5)]
    assert chunk_bounds(3, 10) == [(0, 3)]
    for runs, size in ((0, 1), (3, 0)):
        with pytest.raises(ValueError):
            chunk_bounds(runs, size)


def test_one_chunk_is_run_monte_carlo(reference):
    batch, result, _ = reference
    assert _verdict(result) == _verdict(batch)
    assert result.settings['chunks'] == 1


@pytest.mark.parametrize('chunk_size', CHUNKS)
def test_in_process_chunks_same_bits(reference, chunk_size):
    batch, _, expected = reference
    result, metrics = run_sweep(Config(), RUNS, chunk_size=chunk_size, per_run=True,
                                **SETTINGS)
    _assert_same_bits(metrics, expected)
    assert _verdict(result) == _verdict(batch)


def test_bad_arguments():
    with pytest.raises(ValueError):
        run_sweep(Config(), 2, workers=2, scheduler='tcp://127.0.0.1:1', **SETTINGS)
    with pytest.raises(ValueError):
        run_sweep(Config(), 2, workers=0, **SETTINGS)
    with pytest.raises(ValueError):
        run_sweep(Config(), 2, chunk_size=0, **SETTINGS)


@needs_dask
def test_local_cluster_two_workers_same_bits(reference):
    """Chunks of 1, 7 and all runs on an existing 2-process LocalCluster (``scheduler=``)."""
    from distributed import LocalCluster

    batch, _, expected = reference
    cluster = None
    try:
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None, host='127.0.0.1', timeout=TIMEOUT_S)
        address = cluster.scheduler_address
        assert address.startswith('tcp://127.0.0.1:')
        for chunk_size in CHUNKS:
            result, metrics = run_sweep(Config(), RUNS, chunk_size=chunk_size,
                                        scheduler=address, timeout=TIMEOUT_S, per_run=True,
                                        **SETTINGS)
            _assert_same_bits(metrics, expected)
            assert _verdict(result) == _verdict(batch)
            assert result.settings['scheduler'] == address
    finally:
        if cluster is not None:
            cluster.close(timeout=TIMEOUT_S)


@needs_dask
def test_workers_option_starts_and_closes_its_cluster(reference):
    """``workers=2`` starts its own LocalCluster for the sweep; same bits."""
    _, _, expected = reference
    result, metrics = run_sweep(Config(), RUNS, chunk_size=7, workers=2, timeout=TIMEOUT_S,
                                per_run=True, **SETTINGS)
    _assert_same_bits(metrics, expected)
    assert result.settings['workers'] == 2 and result.settings['chunks'] == 3


@needs_dask
def test_unreachable_scheduler_fails_within_its_timeout():
    """No scheduler on the loopback port: an OSError after the timeout, not a hang."""
    with pytest.raises(OSError, match='127.0.0.1:1'):
        run_sweep(Config(), 3, scheduler='tcp://127.0.0.1:1', timeout=2.0, **SETTINGS)


@needs_dask
def test_unreachable_scheduler_is_bounded_by_the_connect_timeout():
    """Issue 15, item 13: an hour's sweep timeout must not be the connection's."""
    from omni_sim_plant.sweeps import SchedulerUnreachable
    with pytest.raises(SchedulerUnreachable, match='no Dask scheduler answered at '
                       'tcp://127.0.0.1:1 within 1 s'):
        run_sweep(Config(), 3, scheduler='tcp://127.0.0.1:1', timeout=3600.0,
                  connect_timeout=1.0, **SETTINGS)
    with pytest.raises(ValueError, match='connect_timeout'):
        run_sweep(Config(), 3, scheduler='tcp://127.0.0.1:1', connect_timeout=0.0,
                  **SETTINGS)


def test_simulate_cli_on_a_local_cluster_gives_the_in_process_result(tmp_path):
    # The executable's path: --workers runs the chunks on a LocalCluster; the metrics
    # (the wall time aside) are those of the one-batch run.
    pytest.importorskip('distributed')
    import json
    import subprocess
    import sys
    root = Path(__file__).resolve().parent.parent
    outputs = {}
    for name, extra in (('batch', []), ('cluster', ['--workers', '2', '--chunk-size', '3'])):
        path = tmp_path / f'{name}.json'
        done = subprocess.run([sys.executable, '-m', 'omni_sim_plant.simulate_cli',
                               '--monte-carlo', '8', '--duration', '2', '--window', '1',
                               '--no-progress', '--json', str(path), *extra], cwd=root,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        result = json.loads(path.read_text())
        result.pop('wall_time_s', None)
        for key in ('chunk_size', 'chunks', 'workers', 'scheduler'):
            result.get('settings', {}).pop(key, None)
        outputs[name] = result
    assert outputs['cluster'] == outputs['batch']
