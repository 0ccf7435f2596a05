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

"""check_gains: check that a configuration satisfies Theorem 1 (v > 1 and (8)-(10)).

Prints a table (or ``--json``) of the inputs, each left-hand side with its margin and
verdict, the smallest sigma each condition needs, the reasons of any failure and the
inverse problems (largest region (12), largest uncertainty bounds). Exit status: 0 when
the hypotheses and (8)-(10) all hold, 1 when any fails, 2 on a usage or config error
(one line on stderr). The maths lives in :mod:`omni_relay_controller.theorem1`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys

from omni_msgs_config.params import Config, ConfigError, load_config
from omni_relay_controller import theorem1
from omni_relay_controller.laws import check_super_twisting

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


def _numbers(value):
    """Yield every float in a report's values (tuples, dataclasses, plain numbers)."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield float(value)
    elif isinstance(value, (tuple, list)):
        for item in value:
            yield from _numbers(item)
    elif dataclasses.is_dataclass(value):
        for fld in dataclasses.fields(value):
            yield from _numbers(getattr(value, fld.name))


def law_verdict(config: Config) -> tuple:
    """Return (satisfied, failures) of the selected law's condition for ``config``.

    Theorem 1's (8)-(10) for the relay and the boundary layer (and reported for computed
    torque, which has no condition of its own); the residual conditions for the
    feed-forward relay; the gain condition for super-twisting. Values valid one by one
    whose products overflow (v = 1e300, mu1 = 1e-300) make the quantities of the condition
    not computable or not finite: that raises :class:`ConfigError` saying so, never an
    ArithmeticError, so a node can refuse such a change with the reason.
    """
    try:
        if config.law.name == 'feedforward_relay':
            report = theorem1.evaluate_feedforward(config)
            failures = tuple(report.failures)
        elif config.law.name == 'super_twisting':
            report = check_super_twisting(config)
            axes = report.lines()[1:-1]  # title, one line per axis, verdict
            failures = tuple(line.strip() for line in axes if not line.rstrip().endswith('OK'))
        else:
            report = theorem1.evaluate(config)
            failures = tuple(report.failures)
        finite = all(math.isfinite(x) for x in _numbers(report))
    except (ArithmeticError, ValueError) as error:
        raise ConfigError(f'{config.law.name}: its condition cannot be computed with these '
                          f'magnitudes ({type(error).__name__}: {error}); check the gains, '
                          f'the robot and the reference bounds') from None
    if not finite:
        raise ConfigError(f'{config.law.name}: its condition is not finite with these '
                          f'magnitudes (an overflow); check the gains, the robot and the '
                          f'reference bounds')
    return bool(report.satisfied), failures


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
        # The selected law's own condition decides: (8)-(10) for the relay and the
        # boundary layer, the residual conditions for the feed-forward relay, the
        # super-twisting gain condition; computed torque has none (Theorem 1 reported).
        law_ok, extra = report.satisfied, None
        if config.law.name == 'feedforward_relay':
            extra = ('feedforward', theorem1.evaluate_feedforward(config))
        elif config.law.name == 'super_twisting':
            extra = ('super_twisting', check_super_twisting(config))
        if extra is not None:
            key, verdict = extra
            law_ok = verdict.satisfied
            text = (json.dumps({**json.loads(text), key: _as_dict(verdict)}, indent=2)
                    if args.json else text + '\n\n' + '\n'.join(verdict.lines()))
    except (ArithmeticError, ValueError) as error:
        # Values valid one by one whose products overflow (a gain of 1e308), or a number
        # JSON cannot carry: a config error, not a crash.
        print(f'check_gains: error: {source}: the check cannot be computed with these '
              f'magnitudes ({type(error).__name__}: {" ".join(str(error).split())})',
              file=sys.stderr)
        return EXIT_USAGE
    print(text)
    # Traction (issue 18): a warning beside Theorem 1, never its verdict; stderr under --json.
    from omni_relay_controller.traction import traction_report
    print(traction_report(config).line(), file=sys.stderr if args.json else sys.stdout)
    return EXIT_OK if law_ok else EXIT_FAIL


def _as_dict(verdict) -> dict:
    return verdict.as_dict() if hasattr(verdict, 'as_dict') else dataclasses.asdict(verdict)


if __name__ == '__main__':
    sys.exit(main())
