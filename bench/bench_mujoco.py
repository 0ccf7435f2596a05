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

"""Speed of the MuJoCo plant engine against the model-(2) plant, measured in the same run.

At 1 kHz physics (plant.physics_step 1 ms), pinned to one core, for each wheel model
(``rollers``, ``anisotropic``) and for model (2) as the baseline:

(a) the plant alone: one ``advance`` per 1 ms period with the wheel torques of a fixed
    pattern (MuJoCo: ``MujocoPlant.advance``, traction statistics included; model (2):
    the wheel forces and one RK4 step of ``zoh_stepper``); also MuJoCo's bare
    ``mj_step`` loop, to show the Python overhead;
(b) the closed loop, ``simulate()`` with super-twisting at 1 kHz control.

Targets (issue 18): rollers >= 10x real time, anisotropic >= 30x, for the plant (a).

    .venv/bin/python bench/bench_mujoco.py                    # 3 repeats, medians
    .venv/bin/python bench/bench_mujoco.py --repeats 5 --duration 20 --json out.json

Medians of repeated runs; the load average is printed before and after (the machine is
shared); no assertion on time.
"""

import argparse
import json
import math
import os
from pathlib import Path
import platform
import statistics
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from omni_msgs_config.params import Config  # noqa: E402
from omni_msgs_config.wheels import WheelMapping  # noqa: E402
from omni_sim_plant.dynamics import PlantModel, zoh_stepper  # noqa: E402
from omni_sim_plant.mujoco_engine import import_mujoco, MujocoMissing, MujocoPlant  # noqa: E402
from omni_sim_plant.offline_simulator import simulate  # noqa: E402

PERIOD = 0.001
TARGETS = {'rollers': 10.0, 'anisotropic': 30.0}


def torque_pattern(k: int) -> tuple:
    """Wheel torques of period k (N*m): slow turns and pushes, well inside traction."""
    t = k * PERIOD
    return (1.5 * math.sin(2.0 * t), 1.5 * math.sin(2.0 * t + 2.0), 1.0 * math.cos(3.0 * t))


def plant_mujoco(config: Config, model: str, duration: float) -> float:
    """Wall time of ``duration`` s of the MuJoCo plant alone, one advance per period."""
    plant = MujocoPlant(config, wheel_model=model)
    state = (0.0,) * 6
    steps = int(round(duration / PERIOD))
    torques = [torque_pattern(k) for k in range(steps)]
    advance = plant.advance
    started = time.perf_counter()
    for tau in torques:
        state = advance(state, tau, PERIOD)
    return time.perf_counter() - started


def bare_mj_step(config: Config, model: str, duration: float) -> float:
    """Wall time of the same number of bare ``mj_step`` calls (no Python per period)."""
    mujoco = import_mujoco()
    plant = MujocoPlant(config, wheel_model=model)
    plant.set_state((0.0,) * 6)
    steps = int(round(duration / PERIOD))
    started = time.perf_counter()
    mujoco.mj_step(plant.model, plant.data, steps)
    return time.perf_counter() - started


def plant_model2(config: Config, duration: float) -> float:
    """Wall time of ``duration`` s of the model-(2) plant: wheel forces and one RK4 step."""
    wheels = WheelMapping.from_config(config)
    advance = zoh_stepper(PlantModel.from_config(config), PERIOD, 1)
    forces = wheels.generalized_forces
    state = (0.0,) * 6
    steps = int(round(duration / PERIOD))
    torques = [torque_pattern(k) for k in range(steps)]
    started = time.perf_counter()
    for tau in torques:
        state = advance(state, forces(tau))
    return time.perf_counter() - started


def closed_loop(config: Config, duration: float) -> float:
    """Wall time of ``simulate()`` (its own measure: the loop and the arrays)."""
    return simulate(config, duration=duration, control_rate=1.0 / PERIOD).wall_time_s


def main(argv=None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=10.0, help='simulated s per run')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--cpu', type=int, default=None,
                        help='core to pin to (default: the last one this process may use)')
    parser.add_argument('--json', metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args(argv)
    if args.repeats < 1 or not args.duration > 0:
        parser.error('--repeats and --duration must be positive')
    try:
        import_mujoco()
    except MujocoMissing as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    cpus = sorted(os.sched_getaffinity(0))
    cpu = cpus[-1] if args.cpu is None else args.cpu
    os.sched_setaffinity(0, {cpu})
    base = Config().replace(robot={'coefficient_model': 'n_wheel'},
                            law={'name': 'super_twisting'})
    load_before = os.getloadavg()
    print(f'machine: {platform.processor() or platform.machine()}, python '
          f'{platform.python_version()}, mujoco {import_mujoco().__version__}; pinned to '
          f'core {cpu}; load average {load_before[0]:.2f} {load_before[1]:.2f} '
          f'{load_before[2]:.2f}; medians of {args.repeats} runs of {args.duration:g} s')
    figures = {'duration_s': args.duration, 'repeats': args.repeats, 'cpu': cpu,
               'load_average_before': load_before}
    rows = {'model2': ([], [])}
    for model in TARGETS:
        rows[model] = ([], [])
        figures[f'{model}_bare_mj_step_rtf'] = []
    for _ in range(args.repeats):
        rows['model2'][0].append(plant_model2(base, args.duration))
        rows['model2'][1].append(closed_loop(base, args.duration))
        for model in TARGETS:
            config = base.replace(plant={'engine': 'mujoco', 'wheel_model': model})
            rows[model][0].append(plant_mujoco(config, model, args.duration))
            rows[model][1].append(closed_loop(config, args.duration))
            figures[f'{model}_bare_mj_step_rtf'].append(
                args.duration / bare_mj_step(config, model, args.duration))
    for name, (plant_s, loop_s) in rows.items():
        plant_rtf = args.duration / statistics.median(plant_s)
        loop_rtf = args.duration / statistics.median(loop_s)
        figures[f'{name}_plant_rtf'] = plant_rtf
        figures[f'{name}_closed_loop_rtf'] = loop_rtf
        line = (f'{name:12s} plant alone {plant_rtf:7.1f}x real time '
                f'({statistics.median(plant_s) / args.duration * 1e6 / 1e3:.1f} us per 1 ms '
                f'period); closed loop simulate() {loop_rtf:6.1f}x')
        if name in TARGETS:
            bare = statistics.median(figures[f'{name}_bare_mj_step_rtf'])
            figures[f'{name}_bare_mj_step_rtf'] = bare
            verdict = 'met' if plant_rtf >= TARGETS[name] else 'NOT met'
            line += (f'; bare mj_step {bare:.1f}x; target >= {TARGETS[name]:g}x {verdict}')
        print(line)
    load_after = os.getloadavg()
    figures['load_average_after'] = load_after
    print(f'load average after: {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}')
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
