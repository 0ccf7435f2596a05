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

"""Ratio of two event rates from their counts, with an exact interval and a verdict.

For "the controller misses at most 1.5x as many periods as the bare timer" from counts
of a few per 10,000 periods: a median of per-run ratios is meaningless when the bare
timer's count is 0, and counts that small are Poisson noise. Here the counts are pooled
over all runs (a ratio of sums) and the rate ratio gets an exact 95 % interval:
with ``a`` events of the subject over exposure ``ta`` and ``b`` of the baseline over
``tb`` (Poisson, rates la and lb), given ``n = a + b`` the subject's count is
Binomial(n, p) with p = la ta / (la ta + lb tb), so the Clopper-Pearson interval of p,
[p-, p+], maps to the rate ratio r = (p / (1 - p)) (tb / ta). The verdict against a
limit: met if r+ <= limit, not met if r- > limit, otherwise undecided (the counts cannot
tell: run longer or repeat more).

That interval assumes independent events. Missed periods are not: one stall of the
machine can take 50 periods at once, and it would count as 50 independent pieces of
evidence. ``burst_rate_ratio`` takes the sizes of the late gaps instead (each gap one
event of ``k`` periods: a compound Poisson count), whose sum has variance sum(k^2); by the
delta method log(A / B) has variance sum_a(k^2) / A^2 + sum_b(k^2) / B^2, and the 95 %
interval is r exp(+-1.96 sqrt(that)). With every gap one period it is the Poisson case
(1 / A + 1 / B). A zero count leaves the log undefined: the exact interval then.
"""

from __future__ import annotations

import math

MET, NOT_MET, UNDECIDED = 'met', 'not met', 'undecided'


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple:
    """Exact (Clopper-Pearson) interval of a binomial proportion: k successes of n."""
    from scipy.stats import beta  # dev requirement, like the benches' numpy

    alpha = 1.0 - level
    low = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1 - alpha / 2, k + 1, n - k))
    return low, high


def rate_ratio(a: int, b: int, ta: float = 1.0, tb: float = 1.0,
               level: float = 0.95) -> dict:
    """Ratio of rates (a / ta) / (b / tb) and its exact interval (module docstring).

    Returns ``ratio`` (inf when b is 0 and a is not, nan when both are 0), ``low`` and
    ``high`` (the interval; 0 and inf when the counts say nothing).
    """
    if a < 0 or b < 0 or ta <= 0 or tb <= 0:
        raise ValueError('counts must be >= 0 and exposures > 0')
    scale = tb / ta
    n = a + b
    if n == 0:
        return {'ratio': float('nan'), 'low': 0.0, 'high': math.inf, 'a': a, 'b': b}
    p_low, p_high = clopper_pearson(a, n, level)

    def odds(p):
        return math.inf if p >= 1.0 else p / (1.0 - p) * scale

    ratio = math.inf if b == 0 else (a / ta) / (b / tb)
    return {'ratio': ratio, 'low': odds(p_low), 'high': odds(p_high), 'a': a, 'b': b}


def burst_rate_ratio(sizes_a, sizes_b, ta: float = 1.0, tb: float = 1.0,
                     z: float = 1.959963984540054) -> dict:
    """Ratio of rates of periods that come in bursts: ``sizes_*`` the periods of each gap.

    The interval by the delta method on the log of the ratio (module docstring); ``z`` the
    normal quantile (95 %). A side with no period: ``rate_ratio``'s exact interval.
    """
    a, b = int(sum(sizes_a)), int(sum(sizes_b))
    if a == 0 or b == 0:
        return {**rate_ratio(a, b, ta, tb), 'method': 'exact (a zero count)'}
    variance = sum(k * k for k in sizes_a) / a ** 2 + sum(k * k for k in sizes_b) / b ** 2
    ratio = (a / ta) / (b / tb)
    half = z * math.sqrt(variance)
    return {'ratio': ratio, 'low': ratio * math.exp(-half), 'high': ratio * math.exp(half),
            'a': a, 'b': b, 'method': 'compound Poisson (bursts)'}


def verdict(interval: dict, limit: float) -> str:
    """Met (the interval's top <= limit), not met (its bottom > limit), or undecided."""
    if interval['high'] <= limit:
        return MET
    if interval['low'] > limit:
        return NOT_MET
    return UNDECIDED
