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


"""What ``compare`` makes of its cells: the summary, the target check, markdown, two plots.

Plain functions of the cells :func:`compare.run_matrix` returns (dicts, one per run of
the matrix): :func:`summarize` takes the worst over the mass/inertia cells of each
scenario, :func:`target_check` reads the offline target's cell, :func:`markdown_table`
and :func:`summary_lines` format, :func:`plot_rates` and :func:`plot_chatter` draw.
"""

from __future__ import annotations

import os

import numpy as np

from omni_relay_controller.optional import pyplot

from .compare import CONDITIONS, DEFAULT_NOISE, METRICS, REFERENCES

#: The law whose chattering the offline target is measured against: the paper's relay (7).
#: A named baseline of the report, not a decision about how a law behaves.
BASELINE_LAW = 'relay'


def _worst(values):
    """Largest value; None (never settled, or diverged) wins."""
    if any(v is None for v in values):
        return None
    return max(values)


def summarize(cells) -> list:
    """Per (reference, condition, rate, law): the worst over the mass/inertia cells.

    Errors, saturation and settling take the worst cell; chattering and effort the mean.
    Sorted per scenario (reference, condition, rate), then by rms position error.
    """
    groups = {}
    for c in cells:
        groups.setdefault((c['reference'], c['condition'], c['rate_hz'], c['law'],
                           c.get('engine', 'model2')), []).append(c)
    rows = []
    for (reference, condition, rate, law, engine), group in groups.items():
        row = {'reference': reference, 'condition': condition, 'rate_hz': rate, 'law': law,
               'engine': engine, 'cells': len(group)}
        if 'rms_slip_speed' in group[0]:  # MuJoCo: the worst cell's wheel slip
            row['rms_slip_speed'] = max(g['rms_slip_speed'] for g in group)
        for name in METRICS:
            values = [g[name] for g in group]
            if name in ('chattering_total_variation', 'switching_rate', 'control_effort'):
                finite = [v for v in values if v is not None]
                row[name] = float(np.mean(finite)) if len(finite) == len(values) else None
            else:
                row[name] = _worst(values)
        rows.append(row)
    order = {name: i for i, name in enumerate(CONDITIONS)}
    refs = {name: i for i, name in enumerate(REFERENCES)}
    big = float('inf')
    rows.sort(key=lambda r: (refs.get(r['reference'], 9), order.get(r['condition'], 9),
                             r['rate_hz'], r['engine'] != 'model2', r['rms_position_error']
                             if r['rms_position_error'] is not None else big))
    return rows


def target_check(cells, noise=DEFAULT_NOISE, baseline: str = BASELINE_LAW) -> dict | None:
    """Check the offline target: 500 Hz, +dm0, +dI0, one period of delay, default noise.

    The best law must reach <= 1 mm and <= 1 mrad rms and <= 1/10 of the ``baseline``
    law's chattering (the relay's) in the same cell (circle (26)): the law meeting the
    most of the three targets, ties broken by the smaller rms position error. The keys
    ``relay_chattering`` and ``chattering_ratio`` carry the baseline's figures.
    """
    pick = [c for c in cells if c['rate_hz'] == 500.0 and c['condition'] == 'noise_delay'
            and c['dm_factor'] == 1.0 and c['dI_factor'] == 1.0 and c['reference'] == 'circle'
            and c.get('engine', 'model2') == 'model2']
    if not pick or tuple(noise) != DEFAULT_NOISE:
        return None
    relay = next((c for c in pick if c['law'] == baseline), None)
    finite = [c for c in pick if c['rms_position_error'] is not None
              and c['rms_heading_error'] is not None]
    if not finite:
        return None
    relay_tv = relay['chattering_total_variation'] if relay is not None else None

    def score(c):
        met = (c['rms_position_error'] <= 1e-3) + (c['rms_heading_error'] <= 1e-3)
        if relay_tv:
            met += (c['chattering_total_variation'] or 0.0) <= 0.1 * relay_tv
        return (-met, c['rms_position_error'])

    best = min(finite, key=score)
    out = {'law': best['law'], 'rms_position_error': best['rms_position_error'],
           'rms_heading_error': best['rms_heading_error'],
           'chattering_total_variation': best['chattering_total_variation'],
           'position_met': best['rms_position_error'] <= 1e-3,
           'heading_met': best['rms_heading_error'] <= 1e-3}
    if relay is not None and relay['chattering_total_variation']:
        ratio = best['chattering_total_variation'] / relay['chattering_total_variation']
        out.update(relay_chattering=relay['chattering_total_variation'],
                   chattering_ratio=ratio, chattering_met=ratio <= 0.1)
    out['met'] = out['position_met'] and out['heading_met'] and out.get('chattering_met', True)
    return out


def _fmt(value, scale=1.0, digits=2):
    if value is None:
        return 'never' if scale == 1.0 else 'n/a'
    return f'{value * scale:.{digits}f}'


def markdown_table(rows) -> str:
    """Format the summary as one markdown table: per scenario, laws by rms position."""
    engines = any(r.get('engine', 'model2') != 'model2' for r in rows)
    lines = ['| reference | condition | rate Hz | law | rms pos mm | max pos mm | rms head mrad '
             '| max head mrad | TV/s of u | switch/s | effort N²s | saturation | settling s |',
             '|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|']
    if engines:  # --engines with mujoco: which plant, and its rms wheel slip
        lines = [lines[0].replace('| law |', '| law | engine |') + ' rms slip m/s |',
                 '|---|---|---:|---|---|' + '---:|' * 10]
    for r in rows:
        engine = f" {r.get('engine', 'model2')} |" if engines else ''
        value = r.get('rms_slip_speed')
        slip = (' — |' if value is None else f' {value:.3f} |') if engines else ''
        lines.append(
            f"| {r['reference']} | {r['condition']} | {r['rate_hz']:g} | {r['law']} |{engine} "
            f"{_fmt(r['rms_position_error'], 1e3)} | {_fmt(r['max_position_error'], 1e3)} | "
            f"{_fmt(r['rms_heading_error'], 1e3)} | {_fmt(r['max_heading_error'], 1e3)} | "
            f"{_fmt(r['chattering_total_variation'], 1.0, 0)} | "
            f"{_fmt(r['switching_rate'], 1.0, 0)} | {_fmt(r['control_effort'], 1.0, 0)} | "
            f"{_fmt(r['saturation_share'], 1.0, 3)} | {_fmt(r['settling_time'], 1.0, 2)} |"
            + slip)
    return '\n'.join(lines) + '\n'


def plot_rates(rows, path, laws, rates):
    """Worst-cell rms errors against the control rate, one line per law (circle and eight)."""
    plt = pyplot()
    conditions = [c for c in ('ideal', 'noise_delay') if any(r['condition'] == c for r in rows)]
    conditions = conditions or [rows[0]['condition']]
    fig, axes = plt.subplots(2, len(conditions), figsize=(5.5 * len(conditions), 7),
                             squeeze=False)
    reference = rows[0]['reference']
    for j, condition in enumerate(conditions):
        for law in laws:
            pick = sorted((r for r in rows if r['law'] == law and r['condition'] == condition
                           and r['reference'] == reference), key=lambda r: r['rate_hz'])
            x = [r['rate_hz'] for r in pick]
            for i, (name, scale) in enumerate((('rms_position_error', 1e3),
                                               ('rms_heading_error', 1e3))):
                y = [np.nan if r[name] is None else max(r[name] * scale, 1e-4) for r in pick]
                axes[i, j].plot(x, y, 'o-', label=law)
        axes[0, j].set_title(f'{reference}, {condition} (worst of 9 cells)')
        axes[0, j].set_ylabel('rms position error, mm')
        axes[1, j].set_ylabel('rms heading error, mrad')
        for i in range(2):
            axes[i, j].set_xscale('log')
            axes[i, j].set_yscale('log')
            axes[i, j].set_xticks(rates)
            axes[i, j].set_xticklabels([f'{r:g}' for r in rates])
            axes[i, j].grid(True, which='both', alpha=0.3)
        axes[1, j].set_xlabel('control rate, Hz')
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_chatter(rows, path, laws):
    """Rms position error against chattering: each law a point per scenario."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for law in laws:
        pick = [r for r in rows if r['law'] == law and r['rms_position_error'] is not None
                and r['chattering_total_variation']]
        tv = [r['chattering_total_variation'] for r in pick]
        axes[0].scatter(tv, [max(r['rms_position_error'] * 1e3, 1e-4) for r in pick], s=12,
                        label=law)
        axes[1].scatter(tv, [max(r['rms_heading_error'] * 1e3, 1e-4) for r in pick], s=12,
                        label=law)
    for ax, what in zip(axes, ('rms position error, mm', 'rms heading error, mrad')):
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel('chattering: total variation of u per second (N/s)')
        ax.set_ylabel(what)
        ax.grid(True, which='both', alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title('each point: one scenario (reference, condition, rate), worst cell')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def chatter_plot_path(path) -> str:
    """``F.png`` -> ``F_chatter.png``."""
    stem, ext = os.path.splitext(str(path))
    return f'{stem}_chatter{ext or ".png"}'


def with_summary(out: dict) -> dict:
    """Return :func:`compare.run_matrix`'s ``out`` with the target and the summary added."""
    front = {key: value for key, value in out.items() if key != 'cells'}
    return {**front, 'target': target_check(out['cells'], out['settings']['noise_sd']),
            'summary': summarize(out['cells']), 'cells': out['cells']}


def summary_lines(out: dict) -> list:
    """Return the lines compare prints: the timing and the target."""
    s = out['settings']
    lines = [f"compare: {len(s['laws'])} laws x {len(s['rates_hz'])} rates x "
             f"{len(s['cells'])} cells x {len(s['conditions'])} conditions x "
             f"{len(s['references'])} references = {s['runs']} runs of {s['duration_s']:g} s "
             f"in {out['wall_time_s']:.1f} s ({s['jobs']} processes)"]
    target = out.get('target')
    if target:
        lines.append(
            f"target (500 Hz, +dm0, +dI0, noise + one period of delay): best {target['law']} "
            f"{target['rms_position_error'] * 1e3:.3f} mm, "
            f"{target['rms_heading_error'] * 1e3:.3f} mrad rms"
            + (f", chattering {target['chattering_ratio']:.3g} of the relay's"
               if 'chattering_ratio' in target else '')
            + (': met' if target['met'] else ': NOT met'))
    return lines
