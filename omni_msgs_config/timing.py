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

"""The timing section of an offline run: how late and how often a real loop's events are.

:class:`TimingDefects` (YAML section ``timing``, all off by default) is the parameter
half of ``omni_sim_plant.timing_defects`` (which turns it into a seeded schedule; the
model is in its docstring). It lives in the contract because both sides use it: the
offline run reads it (``simulate --timing-config``, ``compare``'s timing conditions) and
``analyze_bag --timing-config`` writes the timing a recorded run measured.

Each lateness or delay is a distribution given by five quantiles (min, p50, p90, p99,
max) in s (:data:`QUANTILE_LEVELS`); (0, 0, 0, 0, 0) is none. The length of a burst of
missed ticks or of a drop-out is geometric of the given mean, or, when its five
quantiles (in periods or samples) are given, drawn from them: a real loop's bursts have
a long tail (one 36- or 46-period stall among hundreds of 1-2 period ones on the 2-core
machine) that a geometric length of mean 2 never draws, and a gap past the controller's
grace resets a stateful law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import yaml

from omni_msgs_config.params import ConfigError, ParameterSection, spec

#: Probability levels of the five quantiles of a timing distribution.
QUANTILE_LEVELS = (0.0, 0.5, 0.9, 0.99, 1.0)
#: Names of the five quantiles, in order (the YAML comment and analyze_bag's report).
QUANTILE_NAMES = ('min', 'p50', 'p90', 'p99', 'max')
_NONE = (0.0, 0.0, 0.0, 0.0, 0.0)
#: Largest lateness or delay a timing config may hold (s): beyond it, odometry is gone.
MAX_TIMING_S = 10.0


def _quantiles(description: str):
    return spec(_NONE, description + ': quantiles min, p50, p90, p99, max (non-decreasing)',
                's', minimum=0.0, length=5)


#: Longest burst a length distribution may hold (periods or samples).
MAX_BURST = 1e6


def _lengths(description: str, unit: str):
    return spec(_NONE, description + ': quantiles min, p50, p90, p99, max (non-decreasing, '
                'min >= 1); all 0: geometric of the mean', unit, minimum=0.0, length=5)


@dataclass(frozen=True)
class TimingDefects(ParameterSection):
    """Real timing of the loop (the model: ``omni_sim_plant.timing_defects``); all off."""

    SECTION = 'timing'
    tick_jitter: tuple = _quantiles('Lateness of a control tick behind its due time k T '
                                    '(below one period)')
    missed_ticks: float = spec(0.0, 'Probability that a burst of missed control ticks starts '
                               'at a tick', '', minimum=0.0, maximum=0.5)
    missed_burst: float = spec(1.0, 'Mean length of a burst of missed ticks (geometric)',
                               'periods', minimum=1.0, maximum=1000.0)
    missed_burst_lengths: tuple = _lengths('Length of a burst of missed ticks', 'periods')
    odometry_phase: float = spec(0.0, 'Offset of the plant\'s sampling grid behind the '
                                 'controller\'s (below one period)', 's', minimum=0.0,
                                 maximum=1.0)
    odometry_jitter: tuple = _quantiles('Lateness of an odometry capture behind its grid time '
                                        '(below one period); the stamp is the capture time')
    odometry_delay: tuple = _quantiles('Delay from an odometry sample\'s stamp to its '
                                       'delivery to the controller')
    odometry_dropouts: float = spec(0.0, 'Probability that a drop-out of odometry samples '
                                    'starts at a sample', '', minimum=0.0, maximum=0.5)
    dropout_burst: float = spec(1.0, 'Mean length of an odometry drop-out (geometric)',
                                'samples', minimum=1.0, maximum=1000.0)
    dropout_burst_lengths: tuple = _lengths('Length of an odometry drop-out', 'samples')
    seed: int = spec(0, 'Seed of the timing draws (independent of simulation.seed)',
                     minimum=0)

    def _check(self):
        for name in ('tick_jitter', 'odometry_jitter', 'odometry_delay'):
            values = getattr(self, name)
            if any(b < a for a, b in zip(values, values[1:])):
                raise ConfigError(f'timing.{name}: quantiles must not decrease, got '
                                  f'{list(values)}')
            if values[-1] > MAX_TIMING_S:
                raise ConfigError(f'timing.{name}: must be <= {MAX_TIMING_S:g} s, got '
                                  f'{values[-1]:g}')
        for name in ('missed_burst_lengths', 'dropout_burst_lengths'):
            values = getattr(self, name)
            if not any(values):
                continue
            if any(b < a for a, b in zip(values, values[1:])) or values[0] < 1.0:
                raise ConfigError(f'timing.{name}: quantiles must not decrease and start at '
                                  f'1 or more (all 0: geometric), got {list(values)}')
            if values[-1] > MAX_BURST:
                raise ConfigError(f'timing.{name}: must be <= {MAX_BURST:g}, got '
                                  f'{values[-1]:g}')

    @property
    def active(self) -> bool:
        """Whether any timing defect is on (else the schedule is the ideal loop's)."""
        return any(v > 0.0 for v in (*self.tick_jitter, *self.odometry_jitter,
                                     *self.odometry_delay)) \
            or self.missed_ticks > 0.0 or self.odometry_phase > 0.0 \
            or self.odometry_dropouts > 0.0

    def check_rate(self, rate_hz: float) -> None:
        """Raise ConfigError unless the phase and the jitters stay below one period."""
        period = 1.0 / float(rate_hz)
        for name, value in (('odometry_phase', self.odometry_phase),
                            ('tick_jitter', self.tick_jitter[-1]),
                            ('odometry_jitter', self.odometry_jitter[-1])):
            if not value < period:
                raise ConfigError(f'timing.{name}: must be below one control period '
                                  f'({period:g} s at {rate_hz:g} Hz), got {value:g} s '
                                  '(a longer lateness is a missed period)')


# --- burst lengths ----------------------------------------------------------------------

def burst_lengths(quantiles, uniforms) -> np.ndarray:
    """Whole burst lengths (>= 1) of U[0, 1) draws through five length quantiles.

    The piecewise-linear inverse CDF through (QUANTILE_LEVELS, ``quantiles``), rounded to
    the nearest whole number, at least 1 (the rule of ``timing_defects.bursts``).
    """
    values = np.interp(np.asarray(uniforms, dtype=float), QUANTILE_LEVELS,
                       np.asarray(quantiles, dtype=float))
    return np.maximum(1, np.rint(values)).astype(np.int64)


def mean_burst_length(quantiles, mean: float) -> float:
    """Return the model's mean burst length: ``mean`` (geometric) when no quantile is set.

    Else the mean of :func:`burst_lengths` (midpoint rule on 10^5 uniforms; a step
    function, so within 1e-4 of the integral): a quantile model's mean is not the
    measured mean (rounding, the linear pieces), and the start probability that gives
    the measured missed fraction f is f / (mean (1 - f)).
    """
    if not any(quantiles):
        return float(mean)
    count = 100_000
    return float(burst_lengths(quantiles, (np.arange(count) + 0.5) / count).mean())


# --- files ------------------------------------------------------------------------------

def timing_from_mapping(data: Mapping[str, Any] | None) -> TimingDefects:
    """Build the section from a mapping (a YAML ``timing:`` section); ConfigError by name."""
    return TimingDefects.from_mapping(data)


def load_timing(path) -> TimingDefects:
    """Read a timing config: a YAML file with a ``timing:`` section (other keys ignored).

    ConfigError (one line) for a file that cannot be read or parsed or that breaks a rule.
    """
    try:
        with open(path, encoding='utf-8') as stream:
            text = stream.read(1 << 20)
    except OSError as error:
        raise ConfigError(f'{path}: {error.strerror}') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        line = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ConfigError(f'{path}: not YAML ({line})') from None
    if not isinstance(data, Mapping) or not isinstance(data.get('timing'), Mapping):
        raise ConfigError(f'{path}: expected a mapping with a timing: section')
    try:
        return timing_from_mapping(data['timing'])
    except ConfigError as error:
        raise ConfigError(f'{path}: {error}') from None


def timing_yaml(timing: TimingDefects, comment: str = '') -> str:
    """YAML text of a timing config (``load_timing`` reads it back to an equal section)."""
    head = ''.join(f'# {line}\n' for line in comment.splitlines())
    return head + yaml.safe_dump({'timing': timing.to_mapping()}, sort_keys=False,
                                 default_flow_style=None)
