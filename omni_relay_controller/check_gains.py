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

"""check_gains: check that a configuration satisfies its law's condition (Theorem 1 by default).

Prints a table (or ``--json``) of the inputs, each left-hand side of (8)-(10) with its
margin and verdict, the smallest sigma each condition needs, the reasons of any failure
and the inverse problems (largest region (12), largest uncertainty bounds); then the
selected law's own condition (``law.condition``, :mod:`omni_relay_controller.laws.conditions`)
with each broken inequality's quantity and bound. Exit status: 0 when that condition
holds, 1 when it fails, 2 on a usage or config error (one line on stderr). The maths
lives in :mod:`omni_relay_controller.theorem1` and in the laws.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from omni_msgs_config.params import Config, ConfigError, load_config
from omni_relay_controller import theorem1
from omni_relay_controller.laws import make_law
from omni_relay_controller.laws.conditions import ConditionReport, evaluate_condition
from omni_relay_controller.output_files import stdout_failed
from omni_relay_controller.traction import traction_report

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


def law_condition(config: Config, control_rate_hz: float | None = None) -> ConditionReport:
    """Return the selected law's own condition, ``make_law(config).condition(...)``.

    ``control_rate_hz``: the rate the law runs at (the controller node passes its
    ``control_rate``); default ``simulation.control_rate``, the offline runs' rate. A
    condition whose quantities overflow or are not finite raises :class:`ConfigError`
    (:func:`~omni_relay_controller.laws.conditions.evaluate_condition`).
    """
    rate = config.simulation.control_rate if control_rate_hz is None else control_rate_hz
    return evaluate_condition(make_law(config), config, rate)


def law_verdict(config: Config, control_rate_hz: float | None = None) -> tuple:
    """Return (holds, failure messages) of :func:`law_condition` (what the node logs)."""
    report = law_condition(config, control_rate_hz)
    return bool(report.holds), report.messages


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line usage error (no usage dump), exit status 2."""

    def error(self, message):
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message}\n')


def build_parser() -> argparse.ArgumentParser:
    """Command-line interface."""
    parser = _Parser(prog='check_gains', description=__doc__.splitlines()[0])
    parser.add_argument('--config', help='YAML config (default: the package default, '
                        'identical to config/default.yaml)')
    parser.add_argument('--json', action='store_true', help='print JSON instead of a table')
    parser.add_argument('--delta1', type=float, help='override theorem.delta_translation (m)')
    parser.add_argument('--delta2', type=float, help='override theorem.delta_rotation (rad)')
    parser.add_argument('--control-rate', type=float, metavar='HZ',
                        help='rate the law runs at, for a condition that depends on the '
                        'sampling (boundary_layer); default simulation.control_rate')
    return parser


def _interval(interval, unit: str, closed_lower: bool = False) -> str:
    """Readable form of a :class:`theorem1.Interval` (open at its upper end).

    ``closed_lower``: the lower end is admissible (dm0 = 0), not only approached (delta > 0).
    """
    if interval is None:
        return 'not derived'
    if interval.status == 'empty':
        return 'empty (no admissible value)'
    if math.isinf(interval.upper):
        return f'unbounded (any value > {interval.lower:.4g} {unit})'
    low = f'{interval.lower:.4g} {"<=" if closed_lower else "<"} '
    return f'{low}x < {interval.upper:.4g} {unit} (supremum, not attained)'


def format_report(report: theorem1.TheoremReport, region: theorem1.RegionReport,
                  uncertainty: theorem1.UncertaintyReport, source: str, name: str) -> str:
    """Render the human-readable table."""
    p = report.inputs
    b = p.bounds
    su = theorem1.SIGMA_UNITS[p.sigma_unit]
    sigma = ', '.join(f'{s:g} {u}' for s, u in zip(p.sigma, su))
    sigma_n = ', '.join(f'{s:.4g} {u}' for s, u in zip(p.sigma_newton, ('N', 'N', 'N*m')))
    lines = [
        f'Theorem 1 check of {source} ({name})',
        '',
        'Inputs',
        f'  model (2), {p.coefficient_model} factors: m = {p.m:.6g} kg, m_d = {p.m_d:.5g} kg, '
        f'I = {p.inertia:.5g} kg*m^2,',
        f'    h = {p.h:.6g} N*s/m, c_F = 2n*muF/R = {p.c_F:.6g} N*s/m, '
        f'2L^2h = {p.h_rotation:.5g} N*m*s',
        f'  uncertainty: dm0 = {p.dm0:g} kg, dI0 = {p.dI0:g} kg*m^2',
        f'  gains: v = {p.v:g}, mu1 = {p.mu1:g} s, mu2 = {p.mu2:g} s, sigma = ({sigma})',
        *([] if p.sigma_unit == 'newton' else
          [f'    = ({sigma_n}) with kappa = n*k2/(R*Ra) = {p.kappa:.4g} N/V']),
        f'  region (12): delta1 = {p.delta1:g} m, delta2 = {p.delta2:g} rad',
        f'  reference {p.reference_type} bounds: first derivatives xi {b.xi1:.4g}, '
        f'eta {b.eta1:.4g}, psi {b.psi1:.4g};',
        f'    second derivatives xi {b.xi2:.4g}, eta {b.eta2:.4g}, psi {b.psi2:.4g}',
        '',
        f'Conditions (left-hand sides in the units of sigma: {p.sigma_unit}; must be < 0)',
        f'  {"cond":<6}{"lhs":>11}{"margin":>11}  {"unit":<9}{"sigma needed":<30}status',
    ]
    lhs = (report.lhs8, report.lhs9, report.lhs10)
    for i, number in enumerate((8, 9, 10)):
        need = f'sigma{i + 1} > {report.sigma_min[i]:.4g} {su[i]}'
        if p.sigma_unit == 'volt':
            need += f' ({report.sigma_min_newton[i]:.4g} {("N", "N", "N*m")[i]})'
        status = 'OK' if lhs[i] < 0.0 else 'FAIL'
        lines.append(f'  {f"({number})":<6}{lhs[i]:>+11.4g}{-lhs[i]:>+11.4g}  '
                     f'{report.lhs_unit[i]:<9}{need:<30}{status}')
    lines += [
        f'  {"v > 1 (hypothesis of Theorem 1): v = " + format(p.v, "g"):<67}'
        f'{"OK" if report.v_gt_1 else "FAIL"}',
        f'  {"dm0 < m, dI0 < I (Section 2)":<67}'
        f'{"OK" if report.mass_bound_ok and report.inertia_bound_ok else "FAIL"}',
        '',
        f'Verdict: {"PASS" if report.satisfied else "FAIL"}',
    ]
    lines += [f'  - {reason}' for reason in report.failures]
    lines += [
        '',
        'Inverse problems (other parameters as configured)',
        f'  delta2 from (10): {_interval(region.delta2, "rad")}',
        f'  delta1 from (8)-(9) at that delta2: {_interval(region.delta1_at_delta2_max, "m")}',
        f'  delta1 from (8)-(9) at delta2 = {region.config_delta2:g} rad: '
        f'{_interval(region.delta1_at_config_delta2, "m")}',
        f'  delta2 for which (8)-(10) leave some delta1: {_interval(region.delta2_joint, "rad")}',
        f'  dm0: {_interval(uncertainty.dm0, "kg", True)}; limited by '
        f'{uncertainty.dm0_limited_by}',
        f'  dI0: {_interval(uncertainty.dI0, "kg*m^2", True)}; limited by '
        f'{uncertainty.dI0_limited_by}',
    ]
    lines += [f'  note: {note}' for note in region.notes]
    return '\n'.join(lines)


def report_json(report: theorem1.TheoremReport, region: theorem1.RegionReport,
                uncertainty: theorem1.UncertaintyReport, source: str, name: str) -> str:
    """Render the JSON document: the report's fields plus the inverse problems."""
    data = {'config': source, 'name': name, **report.as_dict(),
            'max_region': region.as_dict(), 'max_uncertainty': uncertainty.as_dict()}
    return json.dumps(data, indent=2, allow_nan=False)


def main(argv=None) -> int:
    """Run the check; return 0 pass, 1 fail, 2 usage/config error (the script's exit status)."""
    args = build_parser().parse_args(argv)
    try:
        if args.config is None:
            config, source = Config(), '<package default>'
        else:
            config, source = load_config(args.config), args.config
        overrides = {}
        if args.delta1 is not None:
            overrides['delta_translation'] = args.delta1
        if args.delta2 is not None:
            overrides['delta_rotation'] = args.delta2
        if overrides:
            config = config.replace(theorem=overrides)
    except ConfigError as error:
        # One line even when the YAML parser's message spans several (a mark and a caret).
        print(f'check_gains: error: {" ".join(str(error).split())}', file=sys.stderr)
        return EXIT_USAGE
    try:
        report = theorem1.evaluate(config)
        region = theorem1.max_region(config)
        uncertainty = theorem1.max_uncertainty(config)
        render = report_json if args.json else format_report
        text = render(report, region, uncertainty, source, config.name)
        # The selected law's own condition decides (law.condition); the Theorem 1 table of
        # the relay gains above is printed for every law, for reference.
        condition = law_condition(config, args.control_rate)
        law_ok = condition.holds
        extra = [(key, detail) for key, detail in condition.details if detail != report]
        if args.json:
            data, details = json.loads(text), condition.as_dict()['details']
            data.update((key, details[key]) for key, _ in extra)
            data['condition'] = condition.as_dict(details=False)
            text = json.dumps(data, indent=2, allow_nan=False)
        else:
            for _, detail in extra:
                if hasattr(detail, 'lines'):
                    text += '\n\n' + '\n'.join(detail.lines())
            text += '\n\n' + '\n'.join(condition.lines())
    except ConfigError as error:
        print(f'check_gains: error: {source}: {" ".join(str(error).split())}', file=sys.stderr)
        return EXIT_USAGE
    except (ArithmeticError, ValueError) as error:
        # Values valid one by one whose products overflow (a gain of 1e308), or a number
        # JSON cannot carry: a config error, not a crash.
        print(f'check_gains: error: {source}: the check cannot be computed with these '
              f'magnitudes ({type(error).__name__}: {" ".join(str(error).split())})',
              file=sys.stderr)
        return EXIT_USAGE
    try:  # a full disk or a closed pipe (check_gains | head -1) was a traceback
        print(text)
        # Traction (issue 18): a warning beside Theorem 1, never its verdict; stderr under
        # --json.
        print(traction_report(config).line(), file=sys.stderr if args.json else sys.stdout)
        sys.stdout.flush()
    except OSError as error:
        print(stdout_failed('check_gains', error), file=sys.stderr)
        return EXIT_FAIL
    return EXIT_OK if law_ok else EXIT_FAIL


if __name__ == '__main__':
    sys.exit(main())
