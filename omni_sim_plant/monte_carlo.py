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

"""Monte Carlo check of Theorem 1 under sampling: draws, the sampling band, success bounds.

The paper's claim (Theorem 1) is that every run that starts in region (12), with any
|dm| < dm0 and |dI| < dI0, tracks the reference. A relay sampled at period T cannot do
that exactly: it is practically stable, the errors settle into a band that scales with
T (docs/paper/reading.md, "Discrete"). This module states that band as a formula, draws
runs that Theorem 1 covers, runs them vectorized with
:func:`omni_sim_plant.offline_simulator.simulate_batch` in seeded chunks through
:func:`omni_sim_plant.batch_runner.run_cases` (in process, or on Dask) and reports the
share that converged into the band with an exact (Clopper-Pearson) confidence bound.

The sampling band (a first-order sigma-delta argument)
-------------------------------------------------------
Between two samples the relay holds sign(z_i(t_k)). From (14), once the errors are small
the rate of z_i is the relay term plus the reference's disturbance,

    z1' = -mu1 (sigma1 sign z1(t_k) + d1(t)) / (m + dm) + O(|x|, |z|),

with |d1| <= D1 = (m + dm0) xi2max + h xi1max + (m_d psi1max + c_F) eta1max, the constant
term of (8) (D2 likewise from (9); D3 = (I + dI0) psi2max + 2L^2 h psi1max from (10) with
mu2 and I + dI). One held period therefore moves z_i by at most

    step_i = mu_i (sigma_i + D_i) T / M_min,   M_min = m - dm0 (translation), I - dI0 (yaw),

always towards zero while |z_i| > step_i (because sigma_i > D_i is what (8)-(10) demand),
so the samples of z_i end up within one step of zero, and |z_i(t)| <= step_i between
them. On the sliding surface the error obeys v x_i + mu_i x_i' = z_i, a low-pass of time
constant mu_i / v, hence

    |x_i| <= band_i = step_i / v        (after the transient has died out).

The position band is sqrt(band_1^2 + band_2^2) and the heading band band_3. The bound is
conservative: it takes the worst mass, the largest disturbance and a z that sits at its
extreme for ever, while the low-pass actually sees the mean of the toggling z.
``docs/guide/simulation.md`` compares it with the measured band (3-5x smaller in heading,
16x in position).

The exponential tail: on z = 0 the error decays like exp(-v t / mu_i) (mu1 / v = 3.3 s
for the default gains), so a run from |x| ~ 1 m still carries ~1 mm at t = 25 s. The
evaluation window must start late enough for that tail to be small against the band:
:func:`tail_bound` gives delta * exp(-v t / mu) for the window start and the report
includes it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math
import time

import numpy as np

from omni_msgs_config.params import Config
from omni_relay_controller.laws.bounds import relay_band_terms
from omni_relay_controller.theorem1 import in_initial_region, theorem_inputs

from . import batch_runner
from .batch_runner import check_placement, CONNECT_TIMEOUT_S
from .offline_simulator import simulate_batch

#: Largest memory the batch may keep for the window's errors (bytes).
MAX_KEPT_BYTES = 2e9

# ---------------------------------------------------------------------------------------
# Exact binomial confidence bounds (Clopper-Pearson), without scipy at run time
# ---------------------------------------------------------------------------------------


def _log_binomial_coefficients(k: int, n: int) -> np.ndarray:
    """Return log C(n, j) for j = k..n, by the recurrence C(n, j+1) = C(n, j) (n-j)/(j+1)."""
    j = np.arange(k, n)
    first = math.lgamma(n + 1) - math.lgamma(k + 1) - math.lgamma(n - k + 1)
    return first + np.concatenate(([0.0], np.cumsum(np.log(n - j) - np.log(j + 1))))


def binomial_sf(k: int, n: int, p: float) -> float:
    """P(X >= k) for X ~ Binomial(n, p), summed in log space (stable for n ~ 1e5)."""
    if k <= 0:
        return 1.0
    if k > n:
        return 0.0
    if p <= 0.0:
        return 0.0
    if p >= 1.0:
        return 1.0
    j = np.arange(k, n + 1)
    logs = _log_binomial_coefficients(k, n) + j * math.log(p) + (n - j) * math.log1p(-p)
    top = float(np.max(logs))
    return min(1.0, math.exp(top) * math.fsum(np.exp(logs - top).tolist()))


def _bisect_increasing(f, target: float, iterations: int = 200) -> float:
    """Find the p in [0, 1] where the increasing function f(p) crosses ``target``."""
    low, high = 0.0, 1.0
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        if f(mid) < target:
            low = mid
        else:
            high = mid
        if high - low < 1e-15:
            break
    return 0.5 * (low + high)


def clopper_pearson_lower(successes: int, trials: int, confidence: float = 0.95) -> float:
    """One-sided lower confidence bound on a binomial rate (Clopper-Pearson, exact).

    The p with P(X >= successes | p) = alpha, alpha = 1 - confidence. For
    successes == trials it has the closed form alpha**(1 / trials) (the "rule of three"
    regime); otherwise P(X >= k | p) increases in p and a bisection finds it.
    """
    _check_counts(successes, trials, confidence)
    alpha = 1.0 - confidence
    if successes == 0:
        return 0.0
    if successes == trials:
        return alpha ** (1.0 / trials)
    return _bisect_increasing(lambda p: binomial_sf(successes, trials, p), alpha)


def clopper_pearson(successes: int, trials: int, confidence: float = 0.95) -> tuple:
    """Two-sided exact (Clopper-Pearson) interval (lower, upper) on a binomial rate.

    lower solves P(X >= k | p) = alpha / 2, upper solves P(X <= k | p) = alpha / 2;
    the ends have the closed forms (alpha/2)**(1/n) for k = n and 1 - (alpha/2)**(1/n)
    for k = 0.
    """
    _check_counts(successes, trials, confidence)
    half = (1.0 - confidence) / 2.0
    lower = clopper_pearson_lower(successes, trials, 1.0 - half)
    if successes == trials:
        upper = 1.0
    elif successes == 0:
        upper = 1.0 - half ** (1.0 / trials)
    else:
        # P(X <= k | p) = 1 - P(X >= k + 1 | p) decreases in p.
        upper = _bisect_increasing(lambda p: binomial_sf(successes + 1, trials, p), 1.0 - half)
    return lower, upper


def _check_counts(successes: int, trials: int, confidence: float) -> None:
    if not (isinstance(trials, (int, np.integer)) and trials >= 1):
        raise ValueError(f'trials must be an integer >= 1, got {trials!r}')
    if not (isinstance(successes, (int, np.integer)) and 0 <= successes <= trials):
        raise ValueError(f'successes must be an integer in 0..{trials}, got {successes!r}')
    if not 0.0 < confidence < 1.0:
        raise ValueError(f'confidence must be in (0, 1), got {confidence!r}')


# ---------------------------------------------------------------------------------------
# The sampling band
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SamplingBand:
    """Band the sampled relay settles into (module docstring); m and rad, N and N*m."""

    control_rate: float  # Hz
    disturbance: tuple  # D1, D2 (N), D3 (N*m): constant terms of (8)-(10)
    step: tuple  # largest change of z1, z2 (m), z3 (rad) in one held period
    axis: tuple  # band_i = step_i / v on |x1|, |x2| (m), |x3| (rad)
    position: float  # sqrt(band_1^2 + band_2^2), m
    heading: float  # band_3, rad
    relay_dominates: bool  # sigma_i > D_i on every axis; without it there is no band

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


def sampling_band(config: Config, control_rate: float | None = None) -> SamplingBand:
    """Conservative steady error band of relay (7) sampled at ``control_rate`` (Hz).

    step_i = mu_i (sigma_i + D_i) T / M_min with M_min = m - dm0 (i = 1, 2) or I - dI0
    (i = 3), band_i = step_i / v; D_i are the reference-disturbance terms of (8)-(10)
    (module docstring for the derivation). The argument needs sigma_i > D_i (the relay
    outweighs the disturbance); ``relay_dominates`` says whether that holds.
    """
    rate = config.simulation.control_rate if control_rate is None else float(control_rate)
    period = 1.0 / rate
    p = theorem_inputs(config)
    # The relay's own terms (laws/bounds.py): sigma in N and the reference loads c of (8)-(10).
    terms = relay_band_terms(config)
    (s1, s2, s3), (d1, d2, d3) = terms.amplitude, terms.load
    mass_low, inertia_low = p.m - p.dm0, p.inertia - p.dI0
    step = (p.mu1 * (s1 + d1) * period / mass_low, p.mu1 * (s2 + d2) * period / mass_low,
            p.mu2 * (s3 + d3) * period / inertia_low)
    axis = tuple(s / p.v for s in step)
    dominates = s1 > d1 and s2 > d2 and s3 > d3
    return SamplingBand(rate, (d1, d2, d3), step, axis, math.hypot(axis[0], axis[1]),
                        axis[2], dominates)


def tail_bound(config: Config, t: float) -> tuple:
    """Transient left at time t on the sliding surface: (delta1 e^(-v t/mu1), delta2 e^(-v t/mu2)).

    On z = 0, v x + mu x' = 0, so x decays like exp(-v t / mu) from |x| < delta (12);
    the reaching phase is ignored (it is short: the relay outweighs D by a margin).
    """
    g, region = config.gains, config.theorem
    return (region.delta_translation * math.exp(-g.v * t / g.mu_translation),
            region.delta_rotation * math.exp(-g.v * t / g.mu_rotation))


# ---------------------------------------------------------------------------------------
# Draws inside region (12)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Draws:
    """R sampled runs: true deviations and initial errors (4) with their rates."""

    delta_mass: np.ndarray  # (R,) kg
    delta_inertia: np.ndarray  # (R,) kg*m^2
    initial_error: np.ndarray  # (R, 3) m, m, rad
    initial_velocity_error: np.ndarray  # (R, 3) m/s, m/s, rad/s


def _open_uniform(rng: np.random.Generator, bound: float, shape) -> np.ndarray:
    """Uniform draws in the open interval (-bound, bound) (redraws the measure-zero end)."""
    values = rng.uniform(-bound, bound, shape)
    while True:
        edge = values == -bound
        if not edge.any():
            return values
        values[edge] = rng.uniform(-bound, bound, int(edge.sum()))


def draw_runs(config: Config, runs: int, rng: np.random.Generator) -> Draws:
    """Draw ``runs`` robots and initial states that Theorem 1 covers.

    dm ~ U(-dm0, dm0), dI ~ U(-dI0, dI0) (the config's uncertainty bounds); x_i and z_i
    uniform in the open boxes of (16) (|x1|, |x2|, |z1|, |z2| < delta1, |x3|, |z3| < delta2)
    and the rates from (13): x_i' = (z_i - v x_i) / mu_i. Every draw is checked with
    :func:`theorem1.in_initial_region`.
    """
    if runs < 1:
        raise ValueError(f'runs must be >= 1, got {runs}')
    g, region, unc = config.gains, config.theorem, config.uncertainty
    delta_mass = rng.uniform(-unc.delta_mass_bound, unc.delta_mass_bound, runs)
    delta_inertia = rng.uniform(-unc.delta_inertia_bound, unc.delta_inertia_bound, runs)
    bounds = np.array([region.delta_translation, region.delta_translation,
                       region.delta_rotation])
    mu = np.array([g.mu_translation, g.mu_translation, g.mu_rotation])
    x = np.empty((runs, 3))
    rates = np.empty((runs, 3))
    todo = np.arange(runs)
    while todo.size:
        xs = np.column_stack([_open_uniform(rng, b, todo.size) for b in bounds])
        zs = np.column_stack([_open_uniform(rng, b, todo.size) for b in bounds])
        x[todo], rates[todo] = xs, (zs - g.v * xs) / mu
        # Rounding in (z - v x) / mu can, rarely, put z back on the boundary: redraw those.
        inside = in_initial_region(tuple(x[todo].T), tuple(rates[todo].T), g, region)
        todo = todo[~inside]
    return Draws(delta_mass, delta_inertia, x, rates)


# ---------------------------------------------------------------------------------------
# The Monte Carlo run
# ---------------------------------------------------------------------------------------


@dataclass
class MonteCarloResult:
    """Outcome of :func:`run_monte_carlo`; ``as_dict`` is the --json form."""

    runs: int
    successes: int
    success_rate: float
    confidence: float
    lower_bound: float  # one-sided Clopper-Pearson lower bound on the success rate
    interval: tuple  # two-sided Clopper-Pearson interval
    band: SamplingBand
    tail: tuple  # transient bound at the window start (m, rad)
    worst: dict
    max_position_error: dict  # over runs: median, p95, max of the window maxima (m)
    max_heading_error: dict  # likewise (rad)
    wall_time_s: float
    settings: dict

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        out = asdict(self)
        out['band'] = self.band.as_dict()
        out['interval'] = list(self.interval)
        out['tail'] = list(self.tail)
        return out


def _summary(values: np.ndarray) -> dict:
    return {'median': float(np.median(values)), 'p95': float(np.percentile(values, 95)),
            'max': float(np.max(values))}


def run_settings(config: Config, seed=None, duration=None, control_rate=None, window=None
                 ) -> tuple:
    """Return (seed, duration s, rate Hz, window s) of a Monte Carlo: the config's where None.

    ValueError unless 0 < window < duration.
    """
    sim = config.simulation
    seed = sim.seed if seed is None else int(seed)
    duration = sim.duration if duration is None else float(duration)
    rate = sim.control_rate if control_rate is None else float(control_rate)
    window = sim.metrics_window if window is None else float(window)
    if not (math.isfinite(window) and 0.0 < window < duration):
        raise ValueError(f'window must be in (0, duration = {duration:g}) s, got {window:g}')
    return seed, duration, rate, window


#: Per-run metrics of a chunk, in the order of :class:`offline_simulator.BatchResult`.
METRICS = ('rms_position_error', 'max_position_error', 'rms_heading_error',
           'max_heading_error', 'final_position_error', 'final_heading_error')


def chunk_bounds(runs: int, chunk_size: int | None) -> list:
    """Return the (start, stop) run indices of each chunk; ``None`` means one chunk of all."""
    if runs < 1:
        raise ValueError(f'runs must be >= 1, got {runs}')
    size = runs if chunk_size is None else int(chunk_size)
    if size < 1:
        raise ValueError(f'chunk_size must be >= 1, got {chunk_size}')
    return [(start, min(start + size, runs)) for start in range(0, runs, size)]


def check_kept_bytes(bounds, window: float, rate: float) -> None:
    """Refuse chunks whose window errors would not fit in :data:`MAX_KEPT_BYTES`.

    A batch keeps the window's position and heading errors of every run (2 x 8 bytes per
    run and period; a lone run is simulated twice over, :func:`simulate_chunk`).
    """
    largest = max(stop - start for start, stop in bounds)
    kept_bytes = 2 * 8 * max(largest, 2) * int(round(window * rate))
    if kept_bytes <= MAX_KEPT_BYTES:
        return
    if len(bounds) == 1:
        raise ValueError(f'{largest} runs with a {window:g} s window at {rate:g} Hz keep '
                         f'{kept_bytes / 1e9:.1f} GB of errors (limit '
                         f'{MAX_KEPT_BYTES / 1e9:g} GB); use fewer runs or a shorter window')
    raise ValueError(f'chunks of {largest} runs with a {window:g} s window at {rate:g} Hz '
                     f'keep {kept_bytes / 1e9:.1f} GB of errors each (limit '
                     f'{MAX_KEPT_BYTES / 1e9:g} GB); use smaller chunks or a shorter window')


def simulate_chunk(config: Config, delta_mass, delta_inertia, initial_error,
                   initial_velocity_error, duration: float, control_rate: float,
                   window: float, progress=None) -> dict:
    """Simulate one chunk of drawn runs; return its per-run :data:`METRICS` as arrays.

    One call of :func:`offline_simulator.simulate_batch` (a run's trajectory depends on its
    own draws only: every operation of the batch is elementwise over runs), in a worker
    process or here. numpy reduces a (K, R) array along axis 0 row by row when R >= 2 but
    pairwise when R = 1, so a chunk of a single run is simulated twice over (the run and a
    copy) and the copy dropped: its window rms then has the bits it has in a larger batch.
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
                           control_rate=control_rate, window=window, progress=progress)
    out = {name: np.asarray(getattr(batch, name))[:count].copy() for name in METRICS}
    out['wall_time_s'] = batch.wall_time_s
    return out


def run_monte_carlo(config: Config, runs: int, *, seed: int | None = None,
                    duration: float | None = None, control_rate: float | None = None,
                    window: float | None = None, confidence: float = 0.95,
                    chunk_size: int | None = None, workers: int | None = None,
                    scheduler: str | None = None, timeout: float = CONNECT_TIMEOUT_S,
                    connect_timeout: float | None = None, show_progress: bool = False,
                    per_run: bool = False):
    """Draw ``runs`` runs (:func:`draw_runs`), simulate them in chunks, judge each.

    A run succeeds when over the last ``window`` seconds its largest position error is
    within the position band and its largest heading error within the heading band
    (:func:`sampling_band`, at the run's control rate): "converged into the sampling
    band"; where the relay does not outweigh the disturbance (``relay_dominates`` false)
    no run succeeds. The worst run is the one with the largest error-to-band ratio.

    The result is the same, to the bit (``wall_time_s`` aside), whatever the chunking and
    wherever the chunks run: every run is drawn up front from one
    ``numpy.random.default_rng(seed)``, the draws are cut into chunks of ``chunk_size``
    consecutive runs (None: one chunk of all), each chunk is one :func:`simulate_chunk`,
    and :func:`batch_runner.run_cases` returns the chunks in run order (``workers``,
    ``scheduler``, ``timeout``, ``connect_timeout`` and ``show_progress`` as there).
    ``per_run=True`` returns ``(result, metrics)`` with the per-run arrays of
    :data:`METRICS`.
    """
    connect_timeout = timeout if connect_timeout is None else connect_timeout
    check_placement(workers, scheduler, timeout, connect_timeout)
    seed, duration, rate, window = run_settings(config, seed, duration, control_rate, window)
    bounds = chunk_bounds(runs, chunk_size)
    check_kept_bytes(bounds, window, rate)
    draws = draw_runs(config, runs, np.random.default_rng(seed))
    chunks = [(draws.delta_mass[start:stop], draws.delta_inertia[start:stop],
               draws.initial_error[start:stop], draws.initial_velocity_error[start:stop],
               duration, rate, window) for start, stop in bounds]
    started = time.perf_counter()
    # Through the module: test_batch_runner checks that the Monte Carlo runs through it.
    results = batch_runner.run_cases(simulate_chunk, chunks, shared=(config,),
                                     weights=[int(round(duration * rate))] * len(chunks),
                                     workers=workers, scheduler=scheduler, timeout=timeout,
                                     connect_timeout=connect_timeout,
                                     show_progress=show_progress, unit='period',
                                     name='mc-chunk')
    wall = time.perf_counter() - started
    metrics = {name: np.concatenate([r[name] for r in results]) for name in METRICS}
    result = judge_runs(config, draws, metrics, seed=seed, duration=duration, control_rate=rate,
                        window=window, confidence=confidence, wall_time_s=wall)
    result.settings.update({'chunk_size': bounds[0][1] - bounds[0][0],
                            'chunks': len(bounds), 'workers': workers,
                            'scheduler': scheduler})
    return (result, metrics) if per_run else result


def judge_runs(config: Config, draws: Draws, metrics, *, seed: int, duration: float,
               control_rate: float, window: float, confidence: float = 0.95,
               wall_time_s: float = math.nan) -> MonteCarloResult:
    """Judge simulated runs: the verdict of :func:`run_monte_carlo`, for any batch.

    ``metrics`` carries per-run arrays ``max_position_error``, ``max_heading_error``,
    ``rms_position_error``, ``rms_heading_error`` (a ``BatchResult`` or a mapping of them,
    e.g. gathered from chunks), in the order of ``draws``.
    """
    def get(name):
        return metrics[name] if isinstance(metrics, dict) else getattr(metrics, name)
    max_pos, max_head = get('max_position_error'), get('max_heading_error')
    band = sampling_band(config, control_rate)
    ratio_pos = max_pos / band.position
    ratio_head = max_head / band.heading
    ratio = np.maximum(ratio_pos, ratio_head)
    # Without sigma_i > D_i there is no band to converge into (e.g. the newton reading).
    success = (ratio_pos <= 1.0) & (ratio_head <= 1.0) & band.relay_dominates
    successes = int(np.sum(success))
    runs = len(draws.delta_mass)
    w = int(np.argmax(ratio))
    worst = {
        'index': w, 'converged': bool(success[w]),
        'delta_mass': float(draws.delta_mass[w]),
        'delta_inertia': float(draws.delta_inertia[w]),
        'initial_error': draws.initial_error[w].tolist(),
        'initial_velocity_error': draws.initial_velocity_error[w].tolist(),
        'max_position_error': float(max_pos[w]),
        'max_heading_error': float(max_head[w]),
        'rms_position_error': float(get('rms_position_error')[w]),
        'rms_heading_error': float(get('rms_heading_error')[w]),
        'error_to_band_ratio': float(ratio[w]),
    }
    settings = {'config': config.name, 'runs': runs, 'seed': seed, 'duration_s': duration,
                'control_rate_hz': control_rate, 'window_s': window,
                'delta_mass_bound': config.uncertainty.delta_mass_bound,
                'delta_inertia_bound': config.uncertainty.delta_inertia_bound,
                'delta1': config.theorem.delta_translation,
                'delta2': config.theorem.delta_rotation, 'reference': config.reference.type}
    return MonteCarloResult(
        runs=runs, successes=successes, success_rate=successes / runs, confidence=confidence,
        lower_bound=clopper_pearson_lower(successes, runs, confidence),
        interval=clopper_pearson(successes, runs, confidence), band=band,
        tail=tail_bound(config, duration - window), worst=worst,
        max_position_error=_summary(max_pos), max_heading_error=_summary(max_head),
        wall_time_s=wall_time_s, settings=settings)
