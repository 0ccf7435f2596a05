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

"""What the machine did over a measured window: Linux's counters, read and differenced.

Pure parsers of the kernel's text (no I/O but ``snapshot``), for bench/bench_realtime.py:

- ``/proc/stat``'s per-CPU lines: time in user, system, hard and soft interrupts, steal
  (the hypervisor's), idle, in clock ticks;
- ``/proc/interrupts`` and ``/proc/softirqs``: counts per source and per CPU;
- ``/proc/vmstat``: the machine's page faults (minor and major), page-cache refaults and
  direct reclaim (``VMSTAT_FIELDS``);
- ``/proc/<pid>/task/<tid>/schedstat``: a thread's time on a CPU, its time waiting on a
  run queue (runnable, not running: the contention a pinned process would show) and its
  time slices, in ns;
- ``cpu_split``: the CPUs of a pinned run, the measured process's one and the others'.
"""

STAT_FIELDS = ('user', 'nice', 'system', 'idle', 'iowait', 'irq', 'softirq', 'steal')
VMSTAT_FIELDS = ('pgfault', 'pgmajfault', 'workingset_refault_file', 'pgscan_direct',
                 'allocstall_normal', 'thp_fault_alloc')


def parse_stat(text: str) -> dict:
    """Parse /proc/stat's per-CPU times: {cpu index: {field: ticks}} (``cpuN`` lines)."""
    out = {}
    for line in text.splitlines():
        fields = line.split()
        if not fields or not fields[0].startswith('cpu') or fields[0] == 'cpu':
            continue
        out[int(fields[0][3:])] = {name: int(value)
                                   for name, value in zip(STAT_FIELDS, fields[1:])}
    return out


def parse_per_cpu(text: str) -> dict:
    """Parse /proc/interrupts or /proc/softirqs: {source: [count per CPU]}.

    The header line names the CPUs; a source with fewer counts than CPUs (``ERR``,
    ``MIS``: machine-wide totals) is left out. A numbered interrupt is keyed by its number
    and its device (``36 virtio1-req.0``), a named one by its name (``LOC``).
    """
    lines = text.splitlines()
    if not lines:
        return {}
    cpus = len(lines[0].split())
    out = {}
    for line in lines[1:]:
        label, sep, rest = line.partition(':')
        fields = rest.split()
        if not sep or len(fields) < cpus or not all(f.isdigit() for f in fields[:cpus]):
            continue
        name = label.strip()
        if name.isdigit() and len(fields) > cpus:
            name = f'{name} {fields[-1]}'
        out[name] = [int(f) for f in fields[:cpus]]
    return out


def parse_vmstat(text: str) -> dict:
    """Parse /proc/vmstat's ``VMSTAT_FIELDS``: {name: count} (those the kernel has)."""
    out = {}
    for line in text.splitlines():
        name, _, value = line.partition(' ')
        if name in VMSTAT_FIELDS and value.strip().isdigit():
            out[name] = int(value)
    return out


def parse_schedstat(text: str) -> dict:
    """Parse a thread's /proc schedstat: ns on a CPU, ns runnable but waiting, slices."""
    run_ns, wait_ns, slices = (int(f) for f in text.split()[:3])
    return {'run_ns': run_ns, 'wait_ns': wait_ns, 'slices': slices}


def difference(before, after):
    """``after - before`` of nested counters (dicts, lists of counts, numbers) of one shape.

    Keys missing from ``before`` count from 0; keys whose difference is all zero are left
    out of dicts, so that a window's figures list what happened.
    """
    if isinstance(after, dict):
        out = {}
        for key, value in after.items():
            delta = difference(before.get(key, _zero(value)) if before else _zero(value),
                               value)
            if _nonzero(delta):
                out[key] = delta
        return out
    if isinstance(after, list):
        return [a - b for a, b in zip(after, before)]
    return after - before


def _zero(value):
    if isinstance(value, dict):
        return {}
    if isinstance(value, list):
        return [0] * len(value)
    return 0


def _nonzero(value) -> bool:
    if isinstance(value, dict):
        return bool(value)
    if isinstance(value, list):
        return any(value)
    return value != 0


def steal_ms(stat_difference: dict, ticks_per_s: float) -> float:
    """Return the hypervisor's steal over a window (ms), summed over the CPUs.

    ``stat_difference``: the ``stat`` part of a :func:`difference` of two snapshots; the
    ``steal`` column is in clock ticks (``SC_CLK_TCK`` per second, 10 ms units at 100).
    """
    ticks = sum(times.get('steal', 0) for times in stat_difference.values())
    return ticks * 1000.0 / ticks_per_s


def cpu_split(cpus, pin: int) -> tuple:
    """Return ({pin}, the other CPUs) of a run pinned to ``pin`` among ``cpus``.

    ValueError if ``pin`` is not one of ``cpus`` or no other CPU is left for the rest.
    """
    cpus = set(cpus)
    if pin not in cpus:
        raise ValueError(f'CPU {pin} is not one of this process\'s CPUs {sorted(cpus)}')
    others = cpus - {pin}
    if not others:
        raise ValueError(f'pinning to CPU {pin} leaves no CPU for the others')
    return {pin}, others


def snapshot(pid=None) -> dict:
    """Read the machine's counters now (and the schedstat of ``pid``'s threads, if given)."""
    from pathlib import Path

    def read(path):
        try:
            return Path(path).read_text()
        except OSError:
            return ''

    out = {'stat': parse_stat(read('/proc/stat')),
           'interrupts': parse_per_cpu(read('/proc/interrupts')),
           'softirqs': parse_per_cpu(read('/proc/softirqs')),
           'vmstat': parse_vmstat(read('/proc/vmstat'))}
    if pid is not None:
        threads = {}
        try:
            tids = sorted(int(p.name) for p in Path(f'/proc/{pid}/task').iterdir())
        except OSError:
            tids = []
        for tid in tids:
            text = read(f'/proc/{pid}/task/{tid}/schedstat')
            if text:
                threads['main' if tid == pid else str(tid)] = parse_schedstat(text)
        out['schedstat'] = threads
    return out
