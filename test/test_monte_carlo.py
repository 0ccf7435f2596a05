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

"""Tests of the Monte Carlo tools: Clopper-Pearson bounds, draws in (12), the band, chunks.

Seeded chunks: every per-run metric of a chunked Monte Carlo must equal, to the bit
(``np.array_equal``), one plain :func:`simulate_batch` of all the draws, for chunks of 1, 7
and all runs, in process and on a LocalCluster of 2 worker processes on the loopback
interface. The Dask tests skip only when dask (or distributed) is not importable.
"""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_relay_controller.laws.interface import sliding_variables
from omni_relay_controller.theorem1 import in_initial_region
from omni_sim_plant.monte_carlo import (binomial_sf, chunk_bounds, clopper_pearson,
                                        clopper_pearson_lower, draw_runs, METRICS,
                                        run_monte_carlo, sampling_band, tail_bound)
from omni_sim_plant.offline_simulator import simulate_batch

CONFIG = Config()


@pytest.fixture(scope='module')
def stats():
    """Return scipy.stats, imported by the tests that use it (~0.6 s, not at collection)."""
    from scipy import stats
    return stats


@pytest.mark.parametrize('k, n', [(0, 1), (1, 1), (0, 10), (3, 10), (9, 10), (10, 10),
                                  (995, 1000), (1000, 1000), (1, 5000)])
def test_clopper_pearson_matches_scipy(stats, k, n):
    # scipy's exact binomial interval is the independent implementation.
    ci = stats.binomtest(k, n).proportion_ci(0.95, method='exact')
    low, high = clopper_pearson(k, n, 0.95)
    assert low == pytest.approx(ci.low, abs=1e-10)
    assert high == pytest.approx(ci.high, abs=1e-10)
    # One-sided lower bound: the alpha quantile of Beta(k, n - k + 1).
    expected = 0.0 if k == 0 else stats.beta.ppf(0.05, k, n - k + 1)
    assert clopper_pearson_lower(k, n, 0.95) == pytest.approx(expected, abs=1e-10)


def test_clopper_pearson_closed_forms():
    # All successes: P(X = n | p) = p^n = alpha, so p = alpha^(1/n); 0.05^(1/10) by hand
    # is exp(ln(0.05) / 10) = exp(-0.29957) = 0.74113.
    assert clopper_pearson_lower(10, 10) == pytest.approx(0.74113, abs=1e-5)
    assert clopper_pearson(10, 10) == pytest.approx((0.025 ** 0.1, 1.0))
    # 1000 / 1000: the "rule of three" says about 1 - 3/n.
    assert clopper_pearson_lower(1000, 1000) == pytest.approx(1.0 - 3.0 / 1000, abs=2e-4)


def test_binomial_sf_matches_scipy(stats):
    for k, n, p in [(1, 10, 0.3), (5, 10, 0.5), (990, 1000, 0.99), (3, 3, 0.2), (0, 4, 0.5)]:
        assert binomial_sf(k, n, p) == pytest.approx(stats.binom.sf(k - 1, n, p), rel=1e-10)


@pytest.mark.parametrize('args', [(0, 0), (5, 4), (-1, 3), (1, 2, 1.0)])
def test_clopper_pearson_rejects_bad_counts(args):
    with pytest.raises(ValueError):
        clopper_pearson(*args)


def test_draws_lie_in_region_12_and_the_bounds():
    g, region = CONFIG.gains, CONFIG.theorem
    draws = draw_runs(CONFIG, 4000, np.random.default_rng(11))
    x, rates = draws.initial_error, draws.initial_velocity_error
    assert np.all(in_initial_region(tuple(x.T), tuple(rates.T), g, region))
    # The boxes of (16), recomputed here: z = v x + mu x'.
    z = np.array(sliding_variables(tuple(x.T), tuple(rates.T), g)).T
    assert np.all(np.abs(x[:, :2]) < region.delta_translation)
    assert np.all(np.abs(z[:, :2]) < region.delta_translation)
    assert np.all(np.abs(x[:, 2]) < region.delta_rotation)
    assert np.all(np.abs(z[:, 2]) < region.delta_rotation)
    assert np.all(np.abs(draws.delta_mass) < CONFIG.uncertainty.delta_mass_bound)
    assert np.all(np.abs(draws.delta_inertia) < CONFIG.uncertainty.delta_inertia_bound)
    # Uniform: the box is filled (each coordinate reaches 95 % of its range), mean ~ 0.
    assert np.all(np.max(np.abs(x), axis=0) > 0.95 * np.array([1.0, 1.0, 1.0]))
    assert np.all(np.abs(np.mean(z, axis=0)) < 0.05)


def test_draws_are_reproducible_from_the_seed():
    a = draw_runs(CONFIG, 50, np.random.default_rng(5))
    b = draw_runs(CONFIG, 50, np.random.default_rng(5))
    c = draw_runs(CONFIG, 50, np.random.default_rng(6))
    assert np.array_equal(a.initial_error, b.initial_error)
    assert np.array_equal(a.delta_mass, b.delta_mass)
    assert not np.array_equal(a.initial_error, c.initial_error)


def test_sampling_band_by_hand():
    # docs/paper/reading.md's derived values: m = 20.43304, m_d = 0.43304, h = 205.911, c_F = 73.5,
    # kappa = 5.739 N/V, 2L^2h = 18.596; I = 0.34011. Circle (26): r w = 0.4, r w^2 = 0.32,
    # varpi = pi/6. D1 = 25.43304 * 0.32 + 205.911 * 0.4 + (0.43304 pi/6 + 73.5) * 0.4
    # = 8.1386 + 82.3644 + 29.4907 = 119.994 N; D3 = 18.596 * pi/6 = 9.737 N*m.
    band = sampling_band(CONFIG, 1000.0)
    assert band.disturbance[0] == pytest.approx(119.994, rel=1e-4)
    assert band.disturbance[2] == pytest.approx(9.737, rel=1e-3)
    step1 = 3.5 * (5.739 * 30.0 + 119.994) * 1e-3 / (20.43304 - 5.0)
    step3 = 2.0 * (5.739 * 5.0 + 9.737) * 1e-3 / (0.34011 - 0.1)
    assert band.step[0] == pytest.approx(step1, rel=1e-3)
    assert band.step[2] == pytest.approx(step3, rel=1e-3)
    assert band.position == pytest.approx(math.sqrt(2.0) * step1 / 1.05, rel=1e-3)
    assert band.heading == pytest.approx(step3 / 1.05, rel=1e-3)
    # Linear in the period.
    assert sampling_band(CONFIG, 250.0).position == pytest.approx(4.0 * band.position)


def test_relay_dominates_only_in_the_volt_reading(repo_root):
    # Volt reading: sigma1 = 172.2 N > D1 = 120.0 N and sigma3 = 28.7 > D3 = 9.74 N*m;
    # newton reading: 30 N < 120 N (docs/paper/reading.md: about 82 N along the path from h alone).
    from omni_msgs_config.params import load_config
    assert sampling_band(CONFIG).relay_dominates
    newton = load_config(repo_root / 'config' / 'paper_newton.yaml')
    assert not sampling_band(newton).relay_dominates


def test_tail_bound():
    # delta1 exp(-v t / mu1) at t = 25 s: exp(-1.05 * 25 / 3.5) = exp(-7.5) = 5.53e-4.
    assert tail_bound(CONFIG, 25.0)[0] == pytest.approx(5.5308e-4, rel=1e-4)


def test_small_monte_carlo_is_reproducible():
    kwargs = dict(seed=3, duration=1.0, control_rate=500.0, window=0.5)
    a = run_monte_carlo(CONFIG, 3, **kwargs).as_dict()
    b = run_monte_carlo(CONFIG, 3, **kwargs).as_dict()
    for result in (a, b):
        result.pop('wall_time_s')
    assert a == b
    assert a['settings']['seed'] == 3 and a['runs'] == 3


def test_small_monte_carlo_converges():
    # 6 runs x 12 s at 1 kHz, window the last 2 s: the paper's claim, every run converges
    # into the band (it can fail: the newton reading below does not).
    result = run_monte_carlo(CONFIG, 6, seed=3, duration=12.0, control_rate=1000.0,
                             window=2.0)
    assert result.successes == 6 and result.success_rate == 1.0
    assert result.lower_bound == pytest.approx(0.05 ** (1 / 6))
    worst = result.worst
    assert worst['error_to_band_ratio'] == pytest.approx(max(
        result.max_position_error['max'] / result.band.position,
        result.max_heading_error['max'] / result.band.heading))


def test_monte_carlo_of_the_newton_reading_fails(repo_root):
    # sigma3 = 5 N*m cannot hold the yaw rate pi/6 against 2L^2h = 18.6 N*m*s (9.7 N*m
    # needed): the heading slips away from the reference, by more than 1 rad in every run.
    from omni_msgs_config.params import load_config
    config = load_config(repo_root / 'config' / 'paper_newton.yaml')
    result = run_monte_carlo(config, 4, seed=1, duration=12.0, control_rate=250.0, window=2.0)
    assert result.success_rate == 0.0
    assert result.max_heading_error['median'] > 1.0


def test_window_must_fit_the_run():
    with pytest.raises(ValueError):
        run_monte_carlo(CONFIG, 2, duration=2.0, window=2.0)


# --- seeded chunks (was test_sweeps.py) ------------------------------------------------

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
    """Return the one-chunk Monte Carlo and, as expected metrics, one plain batch of its draws.

    The second path: the draws of ``default_rng(seed)`` simulated by one direct
    :func:`simulate_batch` call (no chunks, no runner).
    """
    config = Config()
    batch = run_monte_carlo(config, RUNS, **SETTINGS)
    draws = draw_runs(config, RUNS, np.random.default_rng(SETTINGS['seed']))
    plain = simulate_batch(config, draws.delta_mass, draws.delta_inertia, draws.initial_error,
                           draws.initial_velocity_error, duration=SETTINGS['duration'],
                           control_rate=config.simulation.control_rate,
                           window=SETTINGS['window'])
    expected = {name: np.asarray(getattr(plain, name)) for name in METRICS}
    return batch, expected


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


def test_one_chunk_is_the_plain_batch(reference):
    batch, expected = reference
    result, metrics = run_monte_carlo(Config(), RUNS, per_run=True, **SETTINGS)
    _assert_same_bits(metrics, expected)
    assert _verdict(result) == _verdict(batch)
    assert result.settings['chunks'] == 1


@pytest.mark.parametrize('chunk_size', CHUNKS)
def test_in_process_chunks_same_bits(reference, chunk_size):
    batch, expected = reference
    result, metrics = run_monte_carlo(Config(), RUNS, chunk_size=chunk_size, per_run=True,
                                      **SETTINGS)
    _assert_same_bits(metrics, expected)
    assert _verdict(result) == _verdict(batch)


def test_bad_arguments():
    with pytest.raises(ValueError):
        run_monte_carlo(Config(), 2, workers=2, scheduler='tcp://127.0.0.1:1', **SETTINGS)
    with pytest.raises(ValueError):
        run_monte_carlo(Config(), 2, workers=0, **SETTINGS)
    with pytest.raises(ValueError):
        run_monte_carlo(Config(), 2, chunk_size=0, **SETTINGS)


def test_memory_bound_names_the_chunks():
    # 2 x 8 bytes x 200 runs x 1e6 periods = 3.2 GB > 2 GB: one chunk, then chunks of 200.
    settings = {'duration': 1001.0, 'window': 1000.0, 'control_rate': 1000.0}
    with pytest.raises(ValueError, match='^200 runs with a 1000 s window at 1000 Hz keep 3.2 '
                       'GB of errors .*use fewer runs'):
        run_monte_carlo(Config(), 200, **settings)
    with pytest.raises(ValueError, match='^chunks of 200 runs .* keep 3.2 GB of errors each'):
        run_monte_carlo(Config(), 400, chunk_size=200, **settings)


@needs_dask
def test_local_cluster_two_workers_same_bits(reference):
    """Chunks of 1, 7 and all runs on an existing 2-process LocalCluster (``scheduler=``)."""
    from distributed import LocalCluster

    batch, expected = reference
    cluster = None
    try:
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None, host='127.0.0.1', timeout=TIMEOUT_S)
        address = cluster.scheduler_address
        assert address.startswith('tcp://127.0.0.1:')
        for chunk_size in CHUNKS:
            result, metrics = run_monte_carlo(Config(), RUNS, chunk_size=chunk_size,
                                              scheduler=address, timeout=TIMEOUT_S,
                                              per_run=True, **SETTINGS)
            _assert_same_bits(metrics, expected)
            assert _verdict(result) == _verdict(batch)
            assert result.settings['scheduler'] == address
    finally:
        if cluster is not None:
            cluster.close(timeout=TIMEOUT_S)


@needs_dask
def test_workers_option_starts_and_closes_its_cluster(reference):
    """``workers=2`` starts its own LocalCluster for the sweep; same bits."""
    _, expected = reference
    result, metrics = run_monte_carlo(Config(), RUNS, chunk_size=7, workers=2,
                                      timeout=TIMEOUT_S, per_run=True, **SETTINGS)
    _assert_same_bits(metrics, expected)
    assert result.settings['workers'] == 2 and result.settings['chunks'] == 3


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
