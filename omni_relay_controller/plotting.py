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

"""Figures of a run (simulated or recorded): the path as in Fig. 2, errors, wheel torques.

matplotlib with the Agg backend (no display needed), imported on the first figure
(:mod:`omni_relay_controller.optional`); the functions write a PNG and return nothing. A
figure shows one or more runs of the same reference, so the two mass extremes
(dm = +dm0 and -dm0) can be compared in one picture.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from omni_relay_controller.metrics import position_error
from omni_relay_controller.optional import pyplot

#: Line colours of successive runs.
COLOURS = ('tab:blue', 'tab:red', 'tab:green', 'tab:purple')


def _moving_mean(values: np.ndarray, samples: int) -> np.ndarray:
    """Centred moving mean over ``samples`` samples along axis 0 (the relay's average)."""
    if samples <= 1 or len(values) < samples:
        return values
    kernel = np.ones(samples) / samples
    return np.column_stack([np.convolve(values[:, i], kernel, mode='same')
                            for i in range(values.shape[1])])


def plot_runs(runs: Sequence[tuple], path, title: str = '', band: tuple | None = None,
              mean_window_s: float = 0.05) -> None:
    """Write a 2x2 figure of ``runs`` = [(label, SimulationResult), ...] to ``path``.

    A run is anything with the SimulationResult attributes read here: ``t``, ``state``,
    ``reference``, ``errors``, ``torques`` and ``control_rate`` (``analyze_bag`` passes
    recorded runs).

    Panels: (a) reference and actual path in the odom plane (xi, eta), as Fig. 2 of the
    paper; (b) position error sqrt(x1^2 + x2^2) and (c) heading error |x3| against time,
    on a log scale so the transient and the steady sampling band both show; (d) wheel
    torques of the first run, raw (the relay chatters at the control rate) and their
    moving mean over ``mean_window_s``. ``band`` = (position m, heading rad) draws the
    sampling band (``omni_sim_plant.monte_carlo.sampling_band`` computes it).
    """
    if not runs:
        raise ValueError('plot_runs needs at least one run')
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    ax_path, ax_pos, ax_head, ax_tau = axes.ravel()
    first = runs[0][1]
    ax_path.plot(first.reference[:, 0], first.reference[:, 1], 'k--', lw=1.5,
                 label='reference')
    for i, (label, res) in enumerate(runs):
        colour = COLOURS[i % len(COLOURS)]
        ax_path.plot(res.state[:-1, 0], res.state[:-1, 1], color=colour, lw=1.0, label=label)
        ax_path.plot(res.state[0, 0], res.state[0, 1], 'o', color=colour, ms=5)
        floor = 1e-6
        ax_pos.semilogy(res.t, np.maximum(position_error(res.errors), floor), color=colour,
                        lw=0.8, label=label)
        ax_head.semilogy(res.t, np.maximum(np.abs(res.errors[:, 2]), floor), color=colour,
                         lw=0.8, label=label)
    ax_path.set_xlabel('xi (m)')
    ax_path.set_ylabel('eta (m)')
    ax_path.set_aspect('equal', adjustable='datalim')
    ax_path.set_title('(a) path in the odom plane (o: start)')
    ax_path.legend(loc='best', fontsize=8)
    if band is not None:
        ax_pos.axhline(band[0], color='grey', ls=':', label=f'sampling band {band[0]:.3g} m')
        ax_head.axhline(band[1], color='grey', ls=':',
                        label=f'sampling band {band[1]:.3g} rad')
    ax_pos.set_ylabel('position error sqrt(x1^2 + x2^2) (m)')
    ax_pos.set_title('(b) position error (4)')
    ax_head.set_ylabel('heading error |x3| (rad)')
    ax_head.set_title('(c) heading error (4)')
    for ax in (ax_pos, ax_head):
        ax.set_xlabel('t (s)')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    samples = max(1, int(round(mean_window_s * first.control_rate)))
    mean = _moving_mean(first.torques, samples)
    for j in range(first.torques.shape[1]):
        colour = COLOURS[j % len(COLOURS)]
        ax_tau.plot(first.t, first.torques[:, j], color=colour, lw=0.3, alpha=0.25)
        ax_tau.plot(first.t, mean[:, j], color=colour, lw=1.2,
                    label=f'tau{j + 1} ({mean_window_s * 1e3:g} ms mean)')
    ax_tau.set_xlabel('t (s)')
    ax_tau.set_ylabel('wheel-shaft torque (N*m)')
    ax_tau.set_title(f'(d) wheel torques of {runs[0][0]} (faint: raw)', fontsize=10)
    ax_tau.grid(True, alpha=0.3)
    ax_tau.legend(loc='upper right', fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
