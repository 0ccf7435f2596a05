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


"""What a law's stability condition reports: :class:`ConditionReport`, structured, not text.

Every law answers ``law.condition(config, control_rate_hz)`` (the
:class:`~omni_relay_controller.laws.interface.ControlLaw` protocol) with the condition's
name and reference, whether it holds, a :class:`ConditionFailure` (quantity, value,
relation, bound, unit, message) per broken inequality, the config keys it reads and the
evaluations it is made of. ``control_rate_hz`` is the rate of whoever runs the law (the
controller node's ``control_rate``, ``simulation.control_rate`` offline); a condition
that does not depend on the sampling ignores it. The controller (``strict_theorem``, its
diagnostics) and ``check_gains`` call :func:`evaluate_condition`, which runs that one
method and turns an overflow into a :class:`ConfigError`; nothing branches on a law's name.

:func:`theorem1_condition` is Theorem 1 ((8)-(10), v > 1, dm0 < m, dI0 < I) as a report,
the relay's condition and the first half of the boundary layer's.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math

from omni_msgs_config.params import Config, ConfigError
from omni_relay_controller import theorem1
from omni_relay_controller.theorem1.failure import ConditionFailure

#: The config sections Theorem 1 reads: the robot's model (2), the relay gains, the
#: uncertainty bounds, the region (12) and the reference's derivative bounds.
THEOREM1_NEEDS = ('robot', 'wheels', 'gains', 'uncertainty', 'theorem', 'reference')
THEOREM1_TITLE = 'Theorem 1'
THEOREM1_CONDITION = 'Theorem 1: v > 1, dm0 < m, dI0 < I and the left-hand sides of (8)-(10) < 0'
THEOREM1_REFERENCE = 'Theorem 1 of the paper, conditions (8)-(10) (docs/paper/theorem1.md)'


@dataclass(frozen=True)
class ConditionReport:
    """A law's stability condition evaluated for one config at one control rate.

    law: ``law.name``; condition: what is checked, with its equations; reference: where
    it comes from; holds: every inequality of it holds; failures: one
    :class:`ConditionFailure` per broken one (empty when it holds); needs: the config
    keys (sections or ``section.field``) it reads; control_rate_hz: the rate it was
    evaluated at, None when it does not depend on the sampling; details: (key, report)
    pairs of the evaluations it is made of (``theorem1.TheoremReport``, ...); title: the
    condition's short name ('Theorem 1', 'Moreno-Osorio k2 bound', ...), what the node's
    messages say (:meth:`verdict`); None: ``condition`` itself.
    """

    law: str
    condition: str
    reference: str
    holds: bool
    failures: tuple = ()
    needs: tuple = ()
    control_rate_hz: float | None = None
    details: tuple = ()
    title: str | None = None

    @property
    def messages(self) -> tuple:
        """The failures' one-line reasons (what the node logs)."""
        return tuple(failure.message for failure in self.failures)

    def verdict(self) -> str:
        """One line: '<law>: <title> holds' or '<law>: <title> fails: <reason>; <reason>'."""
        title = self.condition if self.title is None else self.title
        if self.holds:
            return f'{self.law}: {title} holds'
        return f'{self.law}: {title} fails: {"; ".join(self.messages)}'

    def lines(self) -> list:
        """Return the report as text, one string per row (check_gains prints them)."""
        rate = '' if self.control_rate_hz is None else f' at {self.control_rate_hz:g} Hz'
        out = [f'Condition of law {self.law}{rate}: {self.condition}',
               f'  reference: {self.reference}',
               f'  {"holds" if self.holds else "does not hold"}']
        for f in self.failures:
            unit = f' {f.unit}' if f.unit else ''
            out.append(f'  - {f.quantity} = {f.value:.6g}{unit} must be {f.relation} '
                       f'{f.bound:.6g}{unit}: {f.message}')
        return out

    def as_dict(self, details: bool = True) -> dict:
        """JSON-ready mapping; ``details=False`` leaves the evaluations out."""
        data = {'law': self.law, 'title': self.title, 'condition': self.condition,
                'reference': self.reference,
                'holds': self.holds, 'failures': [f.as_dict() for f in self.failures],
                'needs': list(self.needs), 'control_rate_hz': self.control_rate_hz}
        if details:
            data['details'] = {key: _as_dict(value) for key, value in self.details}
        return data


def _as_dict(value) -> dict:
    return value.as_dict() if hasattr(value, 'as_dict') else dataclasses.asdict(value)


def theorem1_condition(law: str, config: Config) -> ConditionReport:
    """Theorem 1 for the config's relay gains, as the condition of ``law``."""
    report = theorem1.evaluate(config)
    return ConditionReport(law, THEOREM1_CONDITION, THEOREM1_REFERENCE, report.satisfied,
                           report.failed, THEOREM1_NEEDS, None, (('theorem1', report),),
                           THEOREM1_TITLE)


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


def evaluate_condition(law, config: Config, control_rate_hz: float) -> ConditionReport:
    """Return ``law.condition(config, control_rate_hz)``, refusing what cannot be computed.

    Values valid one by one whose products overflow (v = 1e300, mu1 = 1e-300) make the
    quantities of a condition not computable or not finite: that raises
    :class:`ConfigError` saying so, never an ArithmeticError, so a node can refuse such a
    change with the reason. A rate that is not finite and > 0 is a ConfigError too.
    """
    name = getattr(law, 'name', type(law).__name__)
    if not (isinstance(control_rate_hz, (int, float)) and math.isfinite(control_rate_hz)
            and control_rate_hz > 0.0):
        raise ConfigError(f'{name}: its condition needs a control rate finite and > 0 Hz, '
                          f'got {control_rate_hz!r}')
    try:
        report = law.condition(config, float(control_rate_hz))
        finite = all(math.isfinite(x) for x in _numbers(report))
    except (ArithmeticError, ValueError) as error:
        raise ConfigError(f'{name}: its condition cannot be computed with these '
                          f'magnitudes ({type(error).__name__}: {error}); check the gains, '
                          f'the robot and the reference bounds') from None
    if not finite:
        raise ConfigError(f'{name}: its condition is not finite with these '
                          f'magnitudes (an overflow); check the gains, the robot and the '
                          f'reference bounds')
    return report


__all__ = ['ConditionFailure', 'ConditionReport', 'evaluate_condition', 'THEOREM1_CONDITION',
           'theorem1_condition', 'THEOREM1_NEEDS', 'THEOREM1_REFERENCE', 'THEOREM1_TITLE']
