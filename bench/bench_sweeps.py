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

"""Speed-up of the Monte Carlo with ``--workers W`` against one process, and why it is what it is.

Times :func:`omni_sim_plant.monte_carlo.run_monte_carlo` alternately in one process:

* one process: one chunk of all runs (``simulate --monte-carlo N``), the baseline;
* ``workers=W``: chunks of runs / W on a LocalCluster started and closed inside the call
  (what ``simulate --monte-carlo N --workers W`` pays, the cluster start included);
* ``--warm``: also on an already running cluster (``scheduler=``), start-up excluded.

Prints the medians and the ratio one process / workers, checks that every per-run metric
is bit-identical, and prints the batch's cost model measured in the same run: the CPU
time of a batch of 1 run and of N runs over a short run gives t(R) = a + b R per control
period, a the per-period Python overhead, b the per-run numpy work. W chunks cannot be
faster than (a + b N) / (a + b N / W) (Amdahl's bound, start-up aside): printed as the
"ceiling", next to t(N) / t(N / W) measured directly (the batch's (6, R) blocks make t(R)
not quite linear down to R = 1). The overhead a is then split by part, each timed alone
at R = 1 on the functions ``simulate_batch`` calls: the control step shared with the
controller node (the law, the wheel chain), the plant's RK4 step, the reference sample.
The load average before and after says how shared the machine was.

    .venv/bin/python bench/bench_sweeps.py                      # 400 x 30 s, W = 2, 3 repeats
    .venv/bin/python bench/bench_sweeps.py --runs 2000 --duration 10 --repeats 1

Medians of the repeats; no assertion on time.
"""

import argparse
import json
import math
import os
from pathlib import Path
import statistics
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from omni_msgs_config.numerics import ARRAY  # noqa: E402
from omni_msgs_config.params import Config  # noqa: E402
from omni_msgs_config.references import make_reference  # noqa: E402
from omni_msgs_config.wheels import WheelMapping  # noqa: E402
from omni_relay_controller import control_step  # noqa: E402
from omni_relay_controller.control_step import wheel_chain  # noqa: E402
from omni_relay_controller.laws import make_law  # noqa: E402
from omni_sim_plant.batch_runner import LOCAL_CLUSTER_CONFIG  # noqa: E402
from omni_sim_plant.dynamics import PlantModel, substeps_for, zoh_stepper  # noqa: E402
from omni_sim_plant.monte_carlo import (draw_runs, METRICS, run_monte_carlo,  # noqa: E402
                                        run_settings)
from omni_sim_plant.offline_simulator import initial_state, simulate_batch  # noqa: E402


def _load() -> str:
    return '/'.join(f'{v:.2f}' for v in os.getloadavg())


def cost_model(config: Config, runs: int, chunk: int, duration: float = 1.0,
               repeats: int = 3) -> tuple:
    """Return (a, b, t(N), t(chunk)) per control period (s), t(R) = a + b R: best of ``repeats``.

    a and b from R = 1 and R = N; t(chunk) measured, not interpolated. CPU time of this
    thread (the batch is single-threaded), which other processes inflate less than wall
    time; the speed-up itself is wall time.
    """
    draws = draw_runs(config, runs, np.random.default_rng(0))
    rate = config.simulation.control_rate
    steps = int(round(duration * rate))
    best = {}
    for r in dict.fromkeys((1, chunk, runs)):
        cpu = []
        for _ in range(repeats):
            started = time.thread_time()
            simulate_batch(
                config, draws.delta_mass[:r], draws.delta_inertia[:r], draws.initial_error[:r],
                draws.initial_velocity_error[:r], duration=duration, control_rate=rate,
                window=duration / 2)
            cpu.append(time.thread_time() - started)
        best[r] = min(cpu) / steps
    b = max(0.0, (best[runs] - best[1]) / max(runs - 1, 1))
    return best[1] - b, b, best[runs], best[chunk]


def _best_call(function, calls: int = 2000, repeats: int = 5) -> float:
    """Best mean CPU time of one ``function()`` call over ``repeats`` rounds (s)."""
    best = math.inf
    for _ in range(repeats):
        started = time.thread_time()
        for _ in range(calls):
            function()
        best = min(best, (time.thread_time() - started) / calls)
    return best


def overhead_parts(config: Config) -> dict:
    """Per-period cost (s) of each part of ``simulate_batch``'s period, one run (R = 1).

    The same objects the batch builds: the config's law and reference, the wheel chain
    and the plant's stepper for ``ARRAY``, at the initial state of one drawn run.
    """
    draws = draw_runs(config, 1, np.random.default_rng(0))
    period = 1.0 / config.simulation.control_rate
    model = PlantModel.from_config(config, draws.delta_mass, draws.delta_inertia)
    law, reference = make_law(config), make_reference(config.reference)
    chain = wheel_chain(WheelMapping.from_config(config), ARRAY)
    advance = zoh_stepper(model, period, substeps_for(
        period, config.simulation.integration_substep), ARRAY)
    state = advance(initial_state(reference, draws.initial_error.T,
                                  draws.initial_velocity_error.T), (np.zeros(1),) * 3)
    sample = reference.sample(0.5)
    out, _, applied = control_step.control_step(law, chain, state, sample, period, ARRAY)
    return {'reference sample': _best_call(lambda: reference.sample(0.5)),
            'control step': _best_call(lambda: control_step.control_step(
                law, chain, state, sample, period, ARRAY)),
            'of which the law': _best_call(lambda: law.compute(state, sample, period, ARRAY)),
            'of which the wheel chain': _best_call(lambda: chain(out.u)),
            'plant RK4 step': _best_call(lambda: advance(state, applied))}


def main(argv=None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=400)
    parser.add_argument('--duration', type=float, default=30.0, help='simulated s per run')
    parser.add_argument('--window', type=float, default=5.0, help='metrics window (s)')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--chunk-size', type=int, default=None,
                        help='runs per chunk on the cluster (default: runs / workers, as '
                        'simulate --workers)')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--warm', action='store_true',
                        help='also time an already running cluster (start-up excluded)')
    parser.add_argument('--timeout', type=float, default=900.0, help='s, per sweep')
    parser.add_argument('--json', metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args(argv)
    if args.runs < 1 or args.repeats < 1 or args.workers < 1:
        parser.error('--runs, --repeats and --workers must be >= 1')
    config = Config()
    try:  # the Monte Carlo's own check of duration, window and rate, as one usage line
        run_settings(config, args.seed, args.duration, None, args.window)
    except ValueError as error:
        parser.error(str(error))
    chunk = args.chunk_size or math.ceil(args.runs / args.workers)
    common = {'seed': args.seed, 'duration': args.duration, 'window': args.window,
              'timeout': args.timeout, 'per_run': True}
    print(f'{args.runs} runs x {args.duration:g} s, {args.workers} workers, chunks of {chunk}; '
          f'{os.cpu_count()} cores; load average (1/5/15 min) before: {_load()}', flush=True)
    one, cold, warm, same = [], [], [], True
    cluster = None
    if args.warm:
        import dask
        from distributed import LocalCluster
        with dask.config.set(LOCAL_CLUSTER_CONFIG):  # the workers run_cases starts
            cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1,
                                   processes=True, dashboard_address=None, host='127.0.0.1',
                                   timeout=60)
    try:
        for _ in range(args.repeats):
            wall = time.perf_counter()
            _, base = run_monte_carlo(config, args.runs, **common)
            one.append(time.perf_counter() - wall)
            wall = time.perf_counter()
            _, got = run_monte_carlo(config, args.runs, chunk_size=chunk,
                                     workers=args.workers, **common)
            cold.append(time.perf_counter() - wall)
            same = same and all(np.array_equal(base[m], got[m]) for m in METRICS)
            line = (f'  repeat: one process {one[-1]:.2f} s, workers={args.workers} '
                    f'{cold[-1]:.2f} s')
            if cluster is not None:
                wall = time.perf_counter()
                _, got = run_monte_carlo(config, args.runs, chunk_size=chunk,
                                         scheduler=cluster.scheduler_address, **common)
                warm.append(time.perf_counter() - wall)
                same = same and all(np.array_equal(base[m], got[m]) for m in METRICS)
                line += f', running cluster {warm[-1]:.2f} s'
            print(f'{line}; load {_load()}', flush=True)
    finally:
        if cluster is not None:
            cluster.close(timeout=60)
    a, b, t_runs, t_chunk = cost_model(config, args.runs, chunk)
    ceiling = (a + b * args.runs) / (a + b * chunk)
    parts = overhead_parts(config)
    t_one, t_cold = statistics.median(one), statistics.median(cold)
    print(f'medians of {args.repeats}: one process {t_one:.2f} s; --workers {args.workers} '
          f'(cluster start included) {t_cold:.2f} s')
    if warm:
        print(f'  running cluster {statistics.median(warm):.2f} s = '
              f'{t_one / statistics.median(warm):.2f}x')
    print(f'batch cost per control period: a = {a * 1e6:.0f} us overhead + b = '
          f'{b * 1e6:.3f} us per run; {args.runs} runs: {(a + b * args.runs) * 1e6:.0f} us, '
          f'a chunk of {chunk}: {(a + b * chunk) * 1e6:.0f} us -> ceiling '
          f'{ceiling:.2f}x with {args.workers} workers (start-up aside); measured t({args.runs}) '
          f'/ t({chunk}) = {t_runs * 1e6:.0f} / {t_chunk * 1e6:.0f} us = {t_runs / t_chunk:.2f}x')
    print('overhead by part, one run: ' + ', '.join(
        f'{name} {value * 1e6:.0f} us' for name, value in parts.items()))
    print(f'per-run metrics bit-identical: {same}; load average after: {_load()}')
    print(f'speedup (one process / --workers {args.workers}): {t_one / t_cold:.2f}x')
    if args.json:
        Path(args.json).write_text(json.dumps({
            'runs': args.runs, 'duration_s': args.duration, 'workers': args.workers,
            'chunk_size': chunk, 'repeats': args.repeats, 'one_process_s': t_one,
            'workers_s': t_cold, 'speedup': t_one / t_cold,
            'running_cluster_s': statistics.median(warm) if warm else None,
            'overhead_per_period_s': a, 'per_run_per_period_s': b, 'ceiling': ceiling,
            'period_s_all_runs': t_runs, 'period_s_one_chunk': t_chunk,
            'overhead_parts_s': parts,
            'bit_identical': same, 'load_after': os.getloadavg()}, indent=2))
    return 0 if same else 1


if __name__ == '__main__':
    sys.exit(main())
