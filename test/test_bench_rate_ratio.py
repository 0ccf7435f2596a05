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

"""bench/rate_ratio.py: the pooled missed-period ratio, its exact interval, the verdict.

Expected values: the binomial tail sums written out with math.comb (the interval's
definition), closed forms at k = 0 and k = n, and the textbook interval of 5 of 10.
"""

import math
from pathlib import Path
import sys

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'bench'))
import rate_ratio  # noqa: E402, I100  (bench/ is not a package)


def tail_at_least(k, n, p):
    return sum(math.comb(n, i) * p ** i * (1 - p) ** (n - i) for i in range(k, n + 1))


def tail_at_most(k, n, p):
    return sum(math.comb(n, i) * p ** i * (1 - p) ** (n - i) for i in range(0, k + 1))


@pytest.mark.parametrize('k, n', [(1, 3), (7, 19), (12, 30), (40, 41)])
def test_interval_bounds_are_where_the_binomial_tails_are_2_5_percent(k, n):
    low, high = rate_ratio.clopper_pearson(k, n)
    assert tail_at_least(k, n, low) == pytest.approx(0.025, abs=1e-9)
    assert tail_at_most(k, n, high) == pytest.approx(0.025, abs=1e-9)


def test_interval_closed_forms_and_the_textbook_value():
    # k = 0: (1 - p)^n = 0.025 at the top; k = n: p^n = 0.025 at the bottom.
    assert rate_ratio.clopper_pearson(0, 40) == (0.0, pytest.approx(1 - 0.025 ** (1 / 40)))
    assert rate_ratio.clopper_pearson(9, 9) == (pytest.approx(0.025 ** (1 / 9)), 1.0)
    low, high = rate_ratio.clopper_pearson(5, 10)
    assert (round(low, 4), round(high, 4)) == (0.1871, 0.8129)


def test_rate_ratio_maps_the_proportion_interval_to_the_ratio_with_exposures():
    # 5 of 10 events: the proportion interval (0.1871, 0.8129); odds p / (1 - p); the
    # subject over twice the baseline's exposure halves the ratio and its bounds.
    same = rate_ratio.rate_ratio(5, 5)
    assert same['ratio'] == 1.0
    assert same['low'] == pytest.approx(0.18709 / 0.81291, rel=1e-3)
    assert same['high'] == pytest.approx(0.81291 / 0.18709, rel=1e-3)
    double = rate_ratio.rate_ratio(5, 5, ta=2.0, tb=1.0)
    assert double['ratio'] == 0.5
    assert double['low'] == pytest.approx(same['low'] / 2)
    assert double['high'] == pytest.approx(same['high'] / 2)


def test_zero_counts_say_nothing_or_only_one_side():
    none = rate_ratio.rate_ratio(0, 0)
    assert math.isnan(none['ratio']) and (none['low'], none['high']) == (0.0, math.inf)
    no_baseline = rate_ratio.rate_ratio(3, 0)
    assert no_baseline['ratio'] == math.inf and no_baseline['high'] == math.inf
    assert no_baseline['low'] == pytest.approx(0.025 ** (1 / 3) / (1 - 0.025 ** (1 / 3)))
    with pytest.raises(ValueError):
        rate_ratio.rate_ratio(-1, 2)


def test_verdict_needs_the_whole_interval_on_one_side_of_the_limit():
    # 0 against 40: top 0.0880 / 0.9120 = 0.096 <= 1.5. 100 against 20: bottom > 1.5.
    assert rate_ratio.verdict(rate_ratio.rate_ratio(0, 40), 1.5) == rate_ratio.MET
    assert rate_ratio.verdict(rate_ratio.rate_ratio(100, 20), 1.5) == rate_ratio.NOT_MET
    # 12 against 10 (ratio 1.2, under the limit) and 4 against 1 (ratio 4, over it):
    # both too few to tell.
    assert rate_ratio.verdict(rate_ratio.rate_ratio(12, 10), 1.5) == rate_ratio.UNDECIDED
    assert rate_ratio.verdict(rate_ratio.rate_ratio(4, 1), 1.5) == rate_ratio.UNDECIDED
    assert rate_ratio.verdict(rate_ratio.rate_ratio(0, 0), 1.5) == rate_ratio.UNDECIDED


def test_burst_ratio_with_single_period_gaps_is_the_poisson_log_interval():
    # 40 gaps of 1 against 20 of 1: var(log r) = 1/40 + 1/20 = 0.075 (hand), ratio 2.
    ratio = rate_ratio.burst_rate_ratio([1] * 40, [1] * 20)
    half = 1.96 * math.sqrt(0.075)
    assert ratio['ratio'] == 2.0
    assert ratio['low'] == pytest.approx(2.0 * math.exp(-half), rel=1e-4)
    assert ratio['high'] == pytest.approx(2.0 * math.exp(half), rel=1e-4)


def test_one_burst_widens_the_interval_it_would_otherwise_decide():
    # Bare: one stall of 50 periods and 10 single ones (60 periods); system: 30 single.
    # var = 30/30^2 + (2500 + 10)/60^2 = 0.0333 + 0.6972 = 0.7306 (hand), ratio 0.5.
    bursty = rate_ratio.burst_rate_ratio([1] * 30, [50] + [1] * 10)
    half = 1.96 * math.sqrt(1 / 30 + 2510 / 3600)
    assert bursty['ratio'] == 0.5
    assert bursty['high'] == pytest.approx(0.5 * math.exp(half), rel=1e-4)  # about 2.66
    assert rate_ratio.verdict(bursty, 1.5) == rate_ratio.UNDECIDED
    # The same totals as independent periods would wrongly decide: [0.31, 0.79] < 1.5.
    assert rate_ratio.verdict(rate_ratio.rate_ratio(30, 60), 1.5) == rate_ratio.MET


def test_burst_ratio_falls_back_to_the_exact_interval_on_a_zero_count():
    assert rate_ratio.burst_rate_ratio([], [1] * 40)['high'] == pytest.approx(
        rate_ratio.rate_ratio(0, 40)['high'])
    assert rate_ratio.burst_rate_ratio([], [], 1.0, 1.0)['high'] == math.inf
