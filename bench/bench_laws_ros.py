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

"""Every control law through the real ROS loop: three processes in real time, recorded.

For each law (``--laws``) and plant condition (``--conditions``: ``ideal``, and
``noise_delay``: odometry noise of sd 1 mm, 2 mrad, 5 mm/s, 10 mrad/s and one period of
measurement delay), this starts the reference, controller and plant nodes as separate
processes (``bench/common.py``), the controller and the plant at ``--rate`` (500 Hz) in
real time (controller trigger timer, the default; plant ``time_mode`` realtime), records
every contract topic with ``record``, and measures the bag with ``analyze_bag --window``
(the last 10 s). The plant and the reference node wait for ``controller_ready``
(``wait_for_controller``) and the reference node starts once the recorder records
(``common.run_nodes_while_recording``), so every run starts at the configured initial
error at reference time ~0 and the bag holds it, and the recorder is stopped
``--duration`` s after the start. The
table is printed (markdown) and written to ``--json``. analyze_bag measures the error from
the recorded odometry: with the noisy, delayed plant that is the *measured* error (it
includes the noise).

    .venv/bin/python bench/bench_laws_ros.py                       # 5 laws x 2 conditions
    .venv/bin/python bench/bench_laws_ros.py --laws relay --conditions ideal --duration 20
"""

import argparse
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import common  # noqa: E402

LAWS = ('relay', 'boundary_layer', 'feedforward_relay', 'super_twisting', 'computed_torque_pd')
NOISE = [0.001, 0.002, 0.005, 0.01]


def plant_defects(condition: str, rate: float) -> dict:
    """Plant parameters of a condition."""
    if condition == 'ideal':
        return {}
    if condition == 'noise_delay':
        return {'plant.odometry_noise': NOISE, 'plant.measurement_delay': 1.0 / rate}
    raise SystemExit(f'bench_laws_ros: error: --conditions: unknown {condition!r}')


def run_one(law: str, condition: str, rate: float, duration: float, window: float,
            workdir: Path) -> dict:
    """One law and condition: the three nodes, ``record``, then ``analyze_bag``."""
    bag = workdir / f'{law}_{condition}'
    controller = {'law.name': law, 'control_rate': rate}
    plant = {'time_mode': 'realtime', 'simulation.control_rate': rate,
             **plant_defects(condition, rate)}
    load_before = os.getloadavg()
    recorder = common.start_process([common.venv_script('record'), '-o', str(bag),
                                     '--duration', str(duration + common.RECORD_BOUND_S),
                                     '--overwrite'])
    codes, logs, launch = common.run_nodes_while_recording(recorder, controller, plant,
                                                           duration, timeout=60.0)
    analysis = subprocess.run([common.venv_script('analyze_bag'), str(bag), '--json', '-',
                               '--window', str(window)], capture_output=True, text=True,
                              timeout=300)
    if analysis.returncode != 0:
        return {'law': law, 'condition': condition, 'error': analysis.stderr.strip(),
                'exit_codes': codes, 'logs_tail': [log[-400:] for log in logs]}
    metrics = json.loads(analysis.stdout)
    shutil.rmtree(bag, ignore_errors=True)
    return {'law': law, 'condition': condition, 'rate_hz': rate, 'duration_s': duration,
            'window_s': window, **launch,
            'load_average_before': list(load_before),
            'load_average_after': list(os.getloadavg()), 'metrics': metrics,
            'exit_codes': codes}


def _get(metrics: dict, *names):
    for name in names:
        value = metrics.get(name)
        if value is not None:
            return value
    return None


def table(rows) -> str:
    """Format the measured rows as a markdown table."""
    lines = ['| law | plant | rms position mm | max position mm | rms heading mrad | '
             'max heading mrad | TV/s of u | load avg |',
             '|---|---|---:|---:|---:|---:|---:|---:|']
    for r in rows:
        if 'error' in r:
            lines.append(f"| {r['law']} | {r['condition']} | failed: {r['error'][:60]} |||||")
            continue
        m = r['metrics'].get('metrics', r['metrics'])
        tv = _get(m, 'chattering_total_variation', 'chattering')
        lines.append(
            f"| {r['law']} | {r['condition']} | {m['rms_position_error'] * 1e3:.2f} | "
            f"{m['max_position_error'] * 1e3:.2f} | {m['rms_heading_error'] * 1e3:.2f} | "
            f"{m['max_heading_error'] * 1e3:.2f} | "
            f"{'n/a' if tv is None else f'{tv:.0f}'} | "
            f"{r['load_average_before'][0]:.1f} |")
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Run the matrix; print the table."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--laws', nargs='+', default=list(LAWS))
    p.add_argument('--conditions', nargs='+', default=['ideal', 'noise_delay'])
    p.add_argument('--rate', type=float, default=500.0)
    p.add_argument('--duration', type=float, default=30.0)
    p.add_argument('--window', type=float, default=10.0)
    p.add_argument('--json')
    args = p.parse_args(argv)
    common.claim_ros_domain()
    rows = []
    with tempfile.TemporaryDirectory(prefix='bench_laws_ros_') as tmp:
        for condition in args.conditions:
            for law in args.laws:
                row = run_one(law, condition, args.rate, args.duration, args.window, Path(tmp))
                rows.append(row)
                print(table([row]).splitlines()[-1], flush=True)
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
