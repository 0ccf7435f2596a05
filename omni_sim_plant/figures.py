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

"""Make the README figures of the offline simulation and print the numbers beside them.

    .venv/bin/python -m omni_sim_plant.figures --out docs/figures

(a) ``section4_mass_extremes.png``: Section 4's scenario (default config, circle (26),
    1 kHz) from an initial error inside (12), for dm = +dm0 and dm = -dm0 (Fig. 2 style
    path, errors, wheel torques);
(b) ``newton_reading.png``: the same with config/paper_newton.yaml (sigma read literally
    in newtons), the reading that fails;
(c) the steady error band against the sampling rate (250 Hz .. 4 kHz): a Markdown table
    on stdout and ``band_vs_rate.png``.

Every number printed is measured by the runs made here; nothing is typed in.
``--config FILE`` replaces the default config of (a) and (c). A usage or config error
(a ``--duration`` of more than 1e6 control periods at the highest rate, an ``--out``
that cannot be written) is one line on stderr and exit status 2 (``docs/reference/cli.md``).
"""

from __future__ import annotations

import math
from pathlib import Path
import sys
import tempfile

import numpy as np

from omni_msgs_config.params import Config, ConfigError, load_config
from omni_relay_controller.laws.interface import sigma_generalized
from omni_relay_controller.optional import pyplot
from omni_relay_controller.output_files import OutputError, stdout_failed, written
from omni_relay_controller.plotting import plot_runs
from omni_relay_controller.theorem1 import in_initial_region

from .monte_carlo import sampling_band
from .offline_simulator import simulate
from .simulate_cli import (check_run_periods, check_substeps, EXIT_INTERRUPTED, EXIT_OK,
                           EXIT_RUNTIME, EXIT_USAGE, OneLineParser)

ROOT = Path(__file__).resolve().parent.parent
#: Initial error (4) of the figures: x1, x2 (m), x3 (rad), at the reference's velocity.
INITIAL_ERROR = (0.5, -0.4, 0.6)
RATES_HZ = (250.0, 500.0, 1000.0, 4000.0)


def _config_path(name: str) -> Path:
    """config/NAME.yaml of the source tree, else of the installed share directory."""
    for base in (ROOT / 'config', Path(sys.prefix) / 'share' / 'omni_relay_controller' / 'config'):
        if (base / name).is_file():
            return base / name
    raise ConfigError(f'cannot find config/{name}')


def _line(label: str, config: Config, result) -> str:
    m = result.metrics(config.simulation.metrics_window)
    return (f'  {label}: last {m.window_s:.0f} s: position max {m.max_position_error * 1e3:.2f} mm'
            f' rms {m.rms_position_error * 1e3:.2f} mm; heading max {m.max_heading_error:.4f} '
            f'rad rms {m.rms_heading_error:.4f} rad; settling (1 cm, 0.01 rad) '
            f'{m.settling_time if m.settling_time is None else round(m.settling_time, 2)} s; '
            f'saturation share {result.saturation_share:.3f}; wall {result.wall_time_s:.2f} s')


def mass_extremes(config: Config, out: Path, name: str, duration: float) -> None:
    """Run dm = +dm0 and -dm0 from INITIAL_ERROR; plot both in one figure, print metrics."""
    base = config.replace(simulation={'initial_error': INITIAL_ERROR,
                                      'initial_velocity_error': (0.0, 0.0, 0.0)})
    inside = bool(in_initial_region(INITIAL_ERROR, (0.0, 0.0, 0.0), base.gains, base.theorem))
    dm0 = base.uncertainty.delta_mass_bound
    runs = []
    print(f'{name}: config {base.name}, {duration:g} s at {base.simulation.control_rate:g} Hz, '
          f'x(0) = {INITIAL_ERROR}, x\'(0) = 0, inside region (12): {inside}')
    for dm in (dm0, -dm0):
        c = base.replace(plant={'delta_mass': dm})
        result = simulate(c, duration=duration)
        runs.append((f'dm = {dm:+g} kg', result))
        print(_line(f'dm = {dm:+g} kg', c, result))
    band = sampling_band(base)
    if band.relay_dominates:
        print(f'  sampling band (conservative): position {band.position * 1e3:.1f} mm, heading '
              f'{band.heading:.3f} rad')
    else:
        print(f'  no sampling band: sigma (N, N, N*m) {tuple(round(s, 2) for s in _sigma(base))}'
              f' does not exceed the disturbance D {tuple(round(d, 2) for d in band.disturbance)}')
    with written('--out', out / name) as path:
        plot_runs(runs, path, title=f'{base.name} ({base.gains.sigma_unit} reading): circle '
                  f'(26), {base.simulation.control_rate:g} Hz, x(0) = {INITIAL_ERROR}',
                  band=(band.position, band.heading) if band.relay_dominates else None)


def _sigma(config: Config) -> tuple:
    return sigma_generalized(config.gains, config.coefficients.kappa)


def band_table(config: Config, out: Path, duration: float = 40.0) -> None:
    """Measure the steady band (max error, last 10 s of 40 s, dm = 0) per sampling rate."""
    rows = []
    for rate in RATES_HZ:
        c = config.replace(simulation={'control_rate': rate, 'metrics_window': 10.0})
        m = simulate(c, duration=duration).metrics(10.0)
        band = sampling_band(c)
        rows.append((rate, m.max_position_error, m.max_heading_error, m.rms_position_error,
                     band.position, band.heading))
    print(f'band vs rate: config {config.name}, circle, dm = 0, x(0) = '
          f'{tuple(config.simulation.initial_error)}, {duration:g} s, errors over the last 10 s')
    print('| rate | max position error | rms position error | max heading error | '
          'band formula: position | heading | measured / formula (position, heading) |')
    print('|---:|---:|---:|---:|---:|---:|---:|')
    for rate, pos, head, rms, bpos, bhead in rows:
        print(f'| {rate:g} Hz | {pos * 1e3:.2f} mm | {rms * 1e3:.2f} mm | {head:.4f} rad | '
              f'{bpos * 1e3:.1f} mm | {bhead:.3f} rad | {pos / bpos:.3f}, {head / bhead:.3f} |')
    rates = np.array([r[0] for r in rows])
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.loglog(rates, [r[1] for r in rows], 'o-', label='measured max position error (m)')
    ax.loglog(rates, [r[2] for r in rows], 's-', label='measured max heading error (rad)')
    ax.loglog(rates, [r[4] for r in rows], 'o:', color='tab:blue', alpha=0.6,
              label='band formula, position (m)')
    ax.loglog(rates, [r[5] for r in rows], 's:', color='tab:orange', alpha=0.6,
              label='band formula, heading (rad)')
    ax.set_xlabel('control (sampling) rate (Hz)')
    ax.set_ylabel('steady error, last 10 s of 40 s')
    ax.set_title('Sampled relay: steady band vs sampling rate')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    try:
        with written('--out', out / 'band_vs_rate.png') as path:
            fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)


def check_duration(duration: float, *configs: Config) -> None:
    """Refuse a run length that is not positive or that simulate would refuse."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise ConfigError(f'--duration must be a positive number, got {duration}')
    rate = max([*RATES_HZ, *(c.simulation.control_rate for c in configs)])
    check_run_periods(duration, rate, held='a recorded run is held to ')
    check_run_periods(duration, min(RATES_HZ))


def check_out_dir(out: Path) -> None:
    """Create ``out`` and make sure files can be written in it, before the runs."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix='.figures-write-test-'):
            pass
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise ConfigError(f'--out: cannot write in {out} ({error.filename or out}: '
                          f'{reason})') from None


def main(argv=None) -> int:
    """Make the figures in ``--out``; return 0, or 2 on a usage or config error."""
    parser = OneLineParser(prog='python -m omni_sim_plant.figures', tool='figures',
                           description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', default='docs/figures', help='directory of the PNG files')
    parser.add_argument('--duration', type=float, default=40.0, help='simulated s per run')
    parser.add_argument('--config', metavar='FILE',
                        help='YAML config of (a) and (c) (default: the package default)')
    args = parser.parse_args(argv)
    out = Path(args.out)
    try:
        default = load_config(args.config) if args.config else Config()
        newton = load_config(_config_path('paper_newton.yaml'))
        check_duration(args.duration, default, newton)
        for config in (default, newton):
            for rate in {*RATES_HZ, config.simulation.control_rate}:
                check_substeps(config.replace(simulation={'control_rate': rate}))
        check_out_dir(out)
        mass_extremes(default, out, 'section4_mass_extremes.png', args.duration)
        mass_extremes(newton, out, 'newton_reading.png', args.duration)
        band_table(default, out, args.duration)
        sys.stdout.flush()  # here, not in Python's exit, which reports a failure on its own
    except ConfigError as error:
        parser.exit(EXIT_USAGE, f'figures: error: {error}\n')
    except KeyboardInterrupt:
        # Ctrl-C: the user's choice, not an error; one line, the shell's status for SIGINT.
        parser.exit(EXIT_INTERRUPTED, 'figures: interrupted\n')
    except OutputError as error:  # a full disk after the runs: nothing half-written left
        parser.exit(EXIT_RUNTIME, f'figures: error: {error}\n')
    except OSError as error:
        if error.filename is None:  # standard output (| head -1, a full disk)
            parser.exit(EXIT_RUNTIME, stdout_failed('figures', error) + '\n')
        parser.exit(EXIT_USAGE, f'figures: error: cannot write {error.filename}: '
                    f'{error.strerror or type(error).__name__}\n')
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
