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

"""Speed of the offline closed loop: simulate() against two baselines measured in this run.

(a) A 60 s run at 1 kHz with :func:`omni_sim_plant.offline_simulator.simulate` (the specialised
    scalar path: RK4 stepper and wheel rows bound once per run): wall time and real-time
    factor, and the ratio to the generic loop (``simulator._step`` each period: the
    WheelMapping methods and ``integrate_zoh`` called per period, i.e. the loop before
    the optimisation).
(b) The same problem with scipy.integrate.solve_ivp (RK45), stepped per control period
    as a user would: each period one solve_ivp over [t_k, t_k + T] with u held. It must
    end with the same final error (within a stated tolerance) and the wall-time ratio is
    printed. It is slow, so it runs over a shorter span (``--ivp-duration``) and its
    time is compared with simulate() over the same span.

    .venv/bin/python bench/bench_simulate.py                  # 3 repeats, medians
    .venv/bin/python bench/bench_simulate.py --repeats 5 --json out.json

Medians of repeated runs; no assertion on time (the machine is shared).
"""

import argparse
import json
from pathlib import Path
import platform
import statistics
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from omni_msgs_config.numerics import SCALAR  # noqa: E402
from omni_msgs_config.params import Config  # noqa: E402
from omni_msgs_config.references import make_reference  # noqa: E402
from omni_msgs_config.wheels import WheelMapping  # noqa: E402
from omni_relay_controller.metrics import position_error  # noqa: E402
from omni_sim_plant.dynamics import PlantModel, state_derivative, substeps_for  # noqa: E402
from omni_sim_plant.offline_simulator import (_step, initial_state, relay_law_for,  # noqa: E402
                                              simulate)


def generic_loop(config: Config, duration: float):
    """Run the closed loop through ``simulator._step`` each period (no specialisation)."""
    sim = config.simulation
    period = 1.0 / sim.control_rate
    steps = int(round(duration * sim.control_rate))
    substeps = substeps_for(period, sim.integration_substep)
    model, law = PlantModel.from_config(config), relay_law_for(config)
    reference, wheels = make_reference(config.reference), WheelMapping.from_config(config)
    state = initial_state(reference, sim.initial_error, sim.initial_velocity_error)
    started = time.perf_counter()
    for k in range(steps):
        _, _, _, state = _step(model, law, wheels, reference.sample(k * period), state,
                               period, substeps, SCALAR)
    return time.perf_counter() - started, state


def solve_ivp_loop(config: Config, duration: float, rtol: float, atol: float):
    """Run the same sampled loop with each period integrated by solve_ivp (RK45), u held."""
    from scipy.integrate import solve_ivp

    sim = config.simulation
    period = 1.0 / sim.control_rate
    steps = int(round(duration * sim.control_rate))
    model, law = PlantModel.from_config(config), relay_law_for(config)
    reference, wheels = make_reference(config.reference), WheelMapping.from_config(config)
    state = initial_state(reference, sim.initial_error, sim.initial_velocity_error)
    errors = []
    started = time.perf_counter()
    for k in range(steps):
        out = law.compute(state, reference.sample(k * period), period)
        applied = wheels.generalized_forces(wheels.saturate(wheels.torques(out.u)))
        errors.append(out.errors)
        sol = solve_ivp(lambda t, y: state_derivative(model, y, applied),
                        (k * period, (k + 1) * period), state, method='RK45', rtol=rtol,
                        atol=atol)
        state = tuple(sol.y[:, -1].tolist())
    return time.perf_counter() - started, np.array(errors)


def main(argv=None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=60.0, help='simulated s for (a)')
    parser.add_argument('--ivp-duration', type=float, default=5.0,
                        help='simulated s for the solve_ivp comparison (b)')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--rtol', type=float, default=1e-8, help='solve_ivp rtol')
    parser.add_argument('--atol', type=float, default=1e-10, help='solve_ivp atol')
    parser.add_argument('--json', metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args(argv)
    if args.repeats < 1 or not args.duration > 0 or not args.ivp_duration > 0:
        parser.error('--repeats, --duration and --ivp-duration must be positive')
    config = Config()
    rate = config.simulation.control_rate
    print(f'machine: {platform.processor() or platform.machine()}, python '
          f'{platform.python_version()}; shared 2-core box, medians of {args.repeats} runs')

    fast, fast_cpu, generic = [], [], []
    for _ in range(args.repeats):
        # Wall and CPU time of the whole call (set-up, loop, the arrays at the end).
        wall, cpu = time.perf_counter(), time.process_time()
        simulate(config, duration=args.duration)
        fast_cpu.append(time.process_time() - cpu)
        fast.append(time.perf_counter() - wall)
        generic.append(generic_loop(config, args.duration)[0])
    fast_s, generic_s = statistics.median(fast), statistics.median(generic)
    cpu_s = statistics.median(fast_cpu)
    print(f'(a) {args.duration:g} s at {rate:g} Hz: simulate() {fast_s:.3f} s wall = '
          f'{args.duration / fast_s:.1f}x real time (best {args.duration / min(fast):.1f}x; '
          f'CPU {cpu_s:.3f} s = {args.duration / cpu_s:.1f}x); generic _step loop '
          f'{generic_s:.3f} s = {args.duration / generic_s:.1f}x; speed-up '
          f'{generic_s / fast_s:.2f}x')

    short = [simulate(config, duration=args.ivp_duration) for _ in range(args.repeats)]
    short_s = statistics.median(r.wall_time_s for r in short)
    ivp_s, ivp_errors = [], None
    for _ in range(args.repeats):
        wall, ivp_errors = solve_ivp_loop(config, args.ivp_duration, args.rtol, args.atol)
        ivp_s.append(wall)
    ivp_med = statistics.median(ivp_s)
    final_rk4 = float(position_error(short[0].errors)[-1])
    final_ivp = float(position_error(ivp_errors)[-1])
    head_rk4, head_ivp = float(short[0].errors[-1, 2]), float(ivp_errors[-1, 2])
    tolerance = 1e-6  # m and rad: far below the 1 kHz sampling band (~mm)
    agree = abs(final_rk4 - final_ivp) < tolerance and abs(head_rk4 - head_ivp) < tolerance
    print(f'(b) {args.ivp_duration:g} s: solve_ivp RK45 per period (rtol {args.rtol:g}, atol '
          f'{args.atol:g}) {ivp_med:.2f} s vs simulate() {short_s:.3f} s: '
          f'{ivp_med / short_s:.0f}x slower')
    print(f'    final position error {final_rk4 * 1e3:.6f} mm (RK4) vs {final_ivp * 1e3:.6f} mm '
          f'(RK45), heading {head_rk4:.8f} vs {head_ivp:.8f} rad: '
          f'{"agree" if agree else "DIFFER"} within {tolerance:g}')
    figures = {'duration_s': args.duration, 'control_rate_hz': rate, 'repeats': args.repeats,
               'simulate_wall_s': fast_s, 'real_time_factor': args.duration / fast_s,
               'simulate_cpu_s': cpu_s, 'real_time_factor_cpu': args.duration / cpu_s,
               'real_time_factor_best': args.duration / min(fast),
               'generic_wall_s': generic_s, 'speedup_vs_generic': generic_s / fast_s,
               'ivp_duration_s': args.ivp_duration, 'ivp_wall_s': ivp_med,
               'simulate_short_wall_s': short_s, 'ivp_ratio': ivp_med / short_s,
               'final_position_error_rk4': final_rk4, 'final_position_error_ivp': final_ivp,
               'final_heading_error_rk4': head_rk4, 'final_heading_error_ivp': head_ivp,
               'agree_within': tolerance, 'agree': agree}
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0 if agree else 1


if __name__ == '__main__':
    sys.exit(main())
