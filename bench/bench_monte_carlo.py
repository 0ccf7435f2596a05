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

"""Speed of the vectorized Monte Carlo: 1000 runs x 30 s at 1 kHz in one numpy batch.

Times :func:`omni_sim_plant.monte_carlo.run_monte_carlo` (draws, the batch, the verdict)
and, as the baseline measured in the same run, one scalar :func:`simulate` of the same
length: the ratio says how much faster a run is inside the batch than on its own.
Prints the success rate and its Clopper-Pearson bound too (the figures of docs/paper/results.md).

    .venv/bin/python bench/bench_monte_carlo.py                       # 1000 x 30 s, 3 repeats
    .venv/bin/python bench/bench_monte_carlo.py --runs 200 --repeats 1

Medians of repeated runs; no assertion on time (the machine is shared).
"""

import argparse
import json
from pathlib import Path
import statistics
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from omni_msgs_config.params import Config  # noqa: E402
from omni_sim_plant.monte_carlo import run_monte_carlo  # noqa: E402
from omni_sim_plant.offline_simulator import simulate  # noqa: E402


def main(argv=None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=1000)
    parser.add_argument('--duration', type=float, default=30.0, help='simulated s per run')
    parser.add_argument('--window', type=float, default=5.0, help='metrics window (s)')
    parser.add_argument('--control-rate', type=float, default=1000.0)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--json', metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args(argv)
    if args.runs < 1 or args.repeats < 1:
        parser.error('--runs and --repeats must be >= 1')
    config = Config()
    walls, cpus, result = [], [], None
    for _ in range(args.repeats):
        cpu = time.process_time()
        result = run_monte_carlo(config, args.runs, seed=args.seed, duration=args.duration,
                                 control_rate=args.control_rate, window=args.window)
        cpus.append(time.process_time() - cpu)
        walls.append(result.wall_time_s)
    scalar = statistics.median(
        simulate(config, duration=args.duration, control_rate=args.control_rate).wall_time_s
        for _ in range(args.repeats))
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    low, high = result.interval
    print(f'Monte Carlo {args.runs} runs x {args.duration:g} s at {args.control_rate:g} Hz '
          f'(medians of {args.repeats}): batch {wall:.1f} s wall ({cpu:.1f} s CPU), '
          f'{wall / args.runs * 1e3:.1f} ms per run; one scalar run {scalar:.2f} s: the batch '
          f'is {args.runs * scalar / wall:.0f}x faster per run')
    print(f'  converged into the band: {result.successes}/{result.runs}, 95 % Clopper-Pearson '
          f'lower bound {result.lower_bound:.4f}, two-sided [{low:.4f}, {high:.4f}]')
    worst = result.worst
    print(f'  worst run: dm {worst["delta_mass"]:+.3f} kg, dI {worst["delta_inertia"]:+.4f}, '
          f'x(0) {[round(v, 3) for v in worst["initial_error"]]}, '
          f'x\'(0) {[round(v, 3) for v in worst["initial_velocity_error"]]}: '
          f'{worst["max_position_error"] * 1e3:.2f} mm, {worst["max_heading_error"]:.4f} rad '
          f'= {worst["error_to_band_ratio"]:.3f} of the band '
          f'({result.band.position * 1e3:.1f} mm, {result.band.heading:.3f} rad)')
    pos, head = result.max_position_error, result.max_heading_error
    print(f'  window maxima over runs: position median {pos["median"] * 1e3:.2f} mm, p95 '
          f'{pos["p95"] * 1e3:.2f}, max {pos["max"] * 1e3:.2f}; heading median '
          f'{head["median"]:.4f} rad, p95 {head["p95"]:.4f}, max {head["max"]:.4f}')
    if args.json:
        figures = result.as_dict()
        figures.update({'batch_wall_s_median': wall, 'batch_cpu_s_median': cpu,
                        'scalar_run_wall_s': scalar, 'repeats': args.repeats})
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
