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

"""bench/machine_counters.py: the kernel's counters parsed and differenced, the CPU split.

Expected values: read off the sample texts by hand (they are laid out as the kernel
writes them, columns and descriptions included) and subtracted by hand.
"""

from pathlib import Path
import sys

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'bench'))
import machine_counters as mc  # noqa: E402, I100  (bench/ is not a package)

STAT = """cpu  5565000 30964 544479 1680777 11087 0 15957 18967 0 0
cpu0 2698927 13902 261685 935601 2939 0 7270 9691 0 0
cpu1 2866073 17061 282794 745175 8147 3 8686 9276 0 0
intr 123 4 5
ctxt 999
"""

INTERRUPTS = """           CPU0       CPU1
 36:          0    1544784 PCI-MSIX-0000:00:02.0   1-edge      virtio1-req.0
 39:      33081          0 PCI-MSIX-0000:00:03.0   2-edge      virtio2-output.0
LOC:   22836956   22258616   Local timer interrupts
RES:   13472999   13643401   Rescheduling interrupts
ERR:          0
MIS:          0
"""

SOFTIRQS = """                    CPU0       CPU1
          HI:          0          0
       TIMER:     913752    1223883
      NET_RX:    5442936    5383323
"""


def test_stat_gives_each_cpu_its_fields_and_skips_the_total_and_other_lines():
    stat = mc.parse_stat(STAT)
    assert sorted(stat) == [0, 1]
    assert stat[1] == {'user': 2866073, 'nice': 17061, 'system': 282794, 'idle': 745175,
                       'iowait': 8147, 'irq': 3, 'softirq': 8686, 'steal': 9276}
    assert stat[0]['steal'] == 9691 and stat[0]['irq'] == 0


def test_interrupts_keyed_by_number_and_device_or_name_totals_left_out():
    irq = mc.parse_per_cpu(INTERRUPTS)
    assert irq == {'36 virtio1-req.0': [0, 1544784], '39 virtio2-output.0': [33081, 0],
                   'LOC': [22836956, 22258616], 'RES': [13472999, 13643401]}


def test_softirqs_per_cpu():
    assert mc.parse_per_cpu(SOFTIRQS) == {'HI': [0, 0], 'TIMER': [913752, 1223883],
                                          'NET_RX': [5442936, 5383323]}
    assert mc.parse_per_cpu('') == {}


def test_vmstat_keeps_the_named_counters_only():
    text = 'nr_free_pages 1000\npgfault 363556862\npgmajfault 66140\npswpin 0\n'
    assert mc.parse_vmstat(text) == {'pgfault': 363556862, 'pgmajfault': 66140}


def test_schedstat_fields():
    assert mc.parse_schedstat('506388084 14557616 7312\n') == {
        'run_ns': 506388084, 'wait_ns': 14557616, 'slices': 7312}


def test_difference_subtracts_keeps_what_changed_and_counts_new_keys_from_zero():
    before = {'stat': {0: {'user': 10, 'steal': 4}, 1: {'user': 7, 'steal': 4}},
              'interrupts': {'LOC': [100, 200], 'RES': [5, 5]},
              'schedstat': {'main': {'run_ns': 1000, 'wait_ns': 50, 'slices': 3}}}
    after = {'stat': {0: {'user': 25, 'steal': 4}, 1: {'user': 7, 'steal': 6}},
             'interrupts': {'LOC': [140, 260], 'RES': [5, 5], 'TLB': [0, 2]},
             'schedstat': {'main': {'run_ns': 1600, 'wait_ns': 50, 'slices': 9},
                           '42': {'run_ns': 30, 'wait_ns': 0, 'slices': 1}}}
    assert mc.difference(before, after) == {
        'stat': {0: {'user': 15}, 1: {'steal': 2}},
        'interrupts': {'LOC': [40, 60], 'TLB': [0, 2]},
        'schedstat': {'main': {'run_ns': 600, 'slices': 6}, '42': {'run_ns': 30, 'slices': 1}}}


def test_steal_is_summed_over_the_cpus_in_milliseconds():
    # 3 + 4 ticks of steal at 100 ticks/s = 70 ms; a CPU with no steal has no key.
    window = {0: {'steal': 3, 'user': 50}, 1: {'steal': 4}, 2: {'idle': 9}}
    assert mc.steal_ms(window, 100) == 70.0
    assert mc.steal_ms({}, 100) == 0.0


def test_cpu_split_puts_the_measured_process_alone_and_the_rest_on_the_others():
    assert mc.cpu_split({0, 1}, 1) == ({1}, {0})
    assert mc.cpu_split([0, 1, 2, 3], 0) == ({0}, {1, 2, 3})
    with pytest.raises(ValueError, match='not one of'):
        mc.cpu_split({0, 1}, 2)
    with pytest.raises(ValueError, match='no CPU for the others'):
        mc.cpu_split({3}, 3)
