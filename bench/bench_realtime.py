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

"""Real time that holds? The controller's torque stream at 500 Hz and 1 kHz, measured honestly.

Cases (``--cases``; every one with and without ``realtime_priority``, ``--priorities``):

- ``alone``: the controller (trigger timer, ``--alone-rate``, 1 kHz) fed by an odometry
  source process (this script, ``--role feeder``: odometry at the same rate, paced by
  sleep then a short spin, and one reference covering the run);
- ``loop``: the three processes (reference, controller, plant in ``time_mode`` realtime)
  at each of ``--rates``;
- ``sim``: the ``sim`` executable (the three nodes in one process) at each of ``--rates``
  (skipped, and said so, when omni_sim_plant/sim_cli.py does not exist);
- ``flood``: ``alone`` with the source at ``--flood-hz`` (10 kHz) instead;
- ``hogs``: ``alone`` beside two CPU hogs (``python -c 'while True: pass'``, started by the
  bench, stopped at the end of the run).

Each run has its baseline: a bare rclpy timer process at the same rate and priority
(``bench_pingpong.py --role timer``) in the same surroundings (the same feeder and hogs
running), measured the same way, just before the run in repeats 1, 3, 5, ... and just
after it in repeats 2, 4, ... Runs of all configurations are interleaved, repeat by
repeat, so that a change in the machine's load spreads over all of them. The two do
not run at once: side by side at the same FIFO priority on two CPUs they would take CPU
from each other's DDS threads and from the feeder, and measure that.

How "at most 1.5x the bare timer's missed periods" is decided (the ``vs_bare`` target):
the missed periods at the publisher (``missed_published``: a late gap's periods less the
messages the writer published in it that this listener never received, told by the
writers' publication sequence numbers, ``listener_lost``; a reliable keep-last-10 writer
drops what a listener starved for more than 10 periods has not acknowledged, and the
listener here is an ordinary process, unless ``--listener-priority`` gives it SCHED_FIFO
below the measured processes: at load 7-8 that took the listener's losses from
hundreds of periods per run to none) are summed over the repeats, for the system and
for its baselines,
and the ratio of the two sums (over equal nominal periods) gets a 95 % interval
(``rate_ratio.burst_rate_ratio``: each late gap one event of its periods, so that one
stall of 50 periods is not 50 pieces of evidence). Met if the whole interval is <= 1.5,
not met if it is all above, else OPEN (undecided: the counts are too few; run longer or
repeat more). A few missed periods per 10,000 are Poisson noise, and a median of per-run
ratios means nothing when a bare count is 0; the medians in the table are kept for the
jitter and the other figures. The missed periods as received and the late publications
(one per late gap, exact interval) are reported the same way beside it.

The machine: ``steal_ms``, the CPU time the hypervisor took over each window
(/proc/stat; coarse, 10 ms units); with ``--witness``, one witness process per CPU
(SCHED_FIFO 99, waking every 1 ms) records every wake-up later than 0.5 ms: a stall of
the machine no process priority can avoid (``machine_stalls``), and the missed periods
of the late gaps that overlap one (``missed_in_stalls``), for the system and the bare
timer alike. The witness costs both a few microseconds per millisecond of each CPU.
Over each window the kernel's own counters are kept in the JSON (``proc``,
bench/machine_counters.py): per CPU the times of /proc/stat, the interrupts and soft
interrupts by source, and the measured process's threads' time on a CPU and waiting on a
run queue (``measured_wait_ms``: its spinning thread's, printed).

Pinning (``--pin CPU``, several values: one configuration each, interleaved): the
measured process, the controller or the bare timer alike, with all its threads (the
affinity is set before the fork, so its DDS threads inherit it), on that CPU; the feeder,
the listener (this process) and the loop's other nodes on the others. The witnesses stay
one per CPU, the hogs anywhere.

Window: both skip ``--warmup`` s once their stream runs, then measure ``--duration`` s
on the publisher's clock. The system's stream runs for this purpose once the controller
holds the reference (its /diagnostics say so): its start-up (decoding the feeder's
10,000-point reference, the burst of missed periods that once came with it) is outside
the window, as the bare timer has none. What the controller missed before the window is
reported apart (``startup_missed``: its own ``missed_periods.timer_late`` count when the
window opens).

Timestamps: the listener (this process) records for every torque message the DDS
source timestamp (the publisher's system clock when it wrote the message), the DDS
receive timestamp (this process's DDS layer) and the header stamp (the stamp of the
odometry sample the command answers). Jitter is therefore measured at the publisher and
does not include this listener's own scheduling.

Figures per run (the table: the median over ``--repeats``; the pooled lines: sums):
- jitter: |publish interval - period|: p50, p99, max (ms);
- missed periods: sum over publish gaps of round(gap / period) - 1, and its share of the
  nominal count (``--duration`` x rate); rate: messages / nominal; in the JSON, where
  (``missed_at_s``: s into the window of each late publication and the periods it missed);
- latency: DDS receive time - header stamp (ms): p50, p99;
- safe zero: zero-torque commands (sum of the controller's /diagnostics
  ``zero_torque.*`` counters) / commands, over the measured window, with the reasons;
- FIFO: whether the controller's spinning thread runs SCHED_FIFO (read back from the
  process, and no ``refused`` line in its log);
- CPU: the controller process's CPU time / wall time, and its involuntary context switches.

    .venv/bin/python bench/bench_realtime.py                                  # everything
    .venv/bin/python bench/bench_realtime.py --cases alone --duration 10 --repeats 3
    .venv/bin/python bench/bench_realtime.py --cases alone --priorities 80 --duration 30 \
        --repeats 8 --witness --listener-priority 1 --json /tmp/rt_alone.json  # the 1.5x
    .venv/bin/python bench/bench_realtime.py --cases alone --priorities 80 --duration 10 \
        --repeats 4 --witness --listener-priority 1 --pin -1 1      # unpinned vs pinned
    .venv/bin/python bench/bench_realtime.py --cases alone --priorities 80 --duration 30 \
        --repeats 8 --witness --listener-priority 1 --pin -1 1 --feeder-priority 70
    .venv/bin/python bench/bench_realtime.py --cases loop sim --rates 500 --priorities 0
    .venv/bin/python bench/bench_realtime.py --json /tmp/rt.json
    .venv/bin/python bench/bench_realtime.py --cases loop --rates 500 --priorities 0 80 \
        --plant-param plant.engine:=mujoco --plant-param plant.wheel_model:=anisotropic
"""

import argparse
import contextlib
import errno
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402, I100  (bench/ is not a package)
import machine_counters  # noqa: E402
import rate_ratio  # noqa: E402

from omni_msgs_config.ros.realtime import pin_process  # noqa: E402, I100, I202

CONTROLLER_STATUS = '/controller: relay controller'
TORQUES = 'wheel_torques'
ODOM = 'odom'
SIM = 'omni_sim_plant.sim_cli'
CASES = ('alone', 'loop', 'sim', 'flood', 'hogs')
#: The controller's /diagnostics keys of its per-tick cost (tick_statistics).
TICK_KEYS = ('tick_duration_ms.', 'command_odometry_age_ms.', 'missed_periods.',
             'late_commands')
HOG = 'while True: pass'
#: Most late publications listed per run (``missed_at_s``: [s into the window, periods]).
MAX_MISSES_LISTED = 500
#: The machine witness (``--witness``): SCHED_FIFO priority, period, and the lateness of a
#: wake-up it records as a stall of the machine (s).
WITNESS_PRIORITY = 99
WITNESS_PERIOD_S = 0.001
WITNESS_LATE_S = 0.0005
#: Most stalls a witness keeps.
MAX_STALLS = 100_000
#: The CPUs this bench may use (``--pin`` splits them).
ALL_CPUS = frozenset(os.sched_getaffinity(0))
#: Targets of issue 11 (quiet machine), checked on the median rows they name; vs_bare on
#: the sums over the repeats (``pooled``, the module docstring).
TARGETS = {
    'alone': {'rate': 1000.0, 'jitter_p99_ms': 0.5, 'missed_share': 0.001, 'vs_bare': 1.5},
    'flood': {'rate': 1000.0, 'rate_error': 0.01},
    'loop': {'rate': 500.0, 'missed_share': 0.01, 'safe_zero_share': 0.005},
    'sim': {'rate': 500.0, 'missed_share': 0.01, 'safe_zero_share': 0.005},
}


# --------------------------------------------------------------------------- feeder

def feed(odom_hz: float, horizon_s: float, realtime_priority: int = 0) -> int:
    """Odometry source: one reference covering ``horizon_s``, then odometry until SIGINT.

    Up to 2 kHz the source sleeps until 0.2 ms before each due time and spins the rest
    (a steady source costing a fraction of a CPU); above, it spins (a flood). A slot it
    missed is skipped, not caught up with a burst.
    """
    import rclpy
    from nav_msgs.msg import Odometry
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from omni_msgs_config import contract
    from omni_msgs_config.ros import conversions, qos
    from omni_msgs_config.params import Config
    from omni_msgs_config.ros.realtime import apply_realtime, raise_helper_threads
    from omni_msgs_config.references import make_reference
    from omni_msgs_config.trajectory import TrajectoryReference

    for line in apply_realtime(realtime_priority):
        print(f'feeder: warning: {line}', file=sys.stderr, flush=True)
    rclpy.init()
    node = rclpy.create_node('realtime_feeder')
    odom = node.create_publisher(Odometry, contract.ODOM_TOPIC, qos.CONTROL_QOS)
    ref = node.create_publisher(MultiDOFJointTrajectory, contract.REFERENCE_TOPIC,
                                qos.REFERENCE_QOS)
    # Its DDS threads one below it, as the controller's (node_main.run_node).
    for line in raise_helper_threads(realtime_priority):
        print(f'feeder: warning: {line}', file=sys.stderr, flush=True)
    points = 10_000
    step_ns = max(10_000_000, int(horizon_s * 1e9 / (points - 1)))
    now = time.time_ns()
    ref.publish(conversions.reference_to_trajectory(TrajectoryReference.from_reference(
        make_reference(Config().reference), now, step_ns, points, contract.ODOM_FRAME, now)))
    state = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    period = 1.0 / odom_hz
    sleeps = odom_hz <= 2000.0
    due = time.perf_counter()
    try:
        while True:
            odom.publish(conversions.sample_to_odometry(time.time_ns(), state))
            due += period
            now = time.perf_counter()
            if now > due:  # late: skip the missed slots
                due += period * int((now - due) / period + 1)
            if sleeps and due - now > 2e-4:
                time.sleep(due - now - 2e-4)
            while time.perf_counter() < due:
                pass
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def witness(out: str, cpu: int) -> int:
    """Machine witness on ``cpu``: wake every 1 ms at SCHED_FIFO 99; on SIGINT write stalls.

    Nothing in the benchmark runs above it, so a wake-up later than 0.5 ms is the
    machine's (a hypervisor taking the virtual CPU, interrupts), not a process's: each
    one is written to ``out`` as [due (system clock ns), lateness ns]. One per CPU (the
    bench starts them), each costing a few microseconds per ms, beside the bare timer and
    the controller alike.
    """
    import gc

    signal.signal(signal.SIGINT, signal.default_int_handler)  # also from a nohup shell
    gc.disable()
    os.sched_setaffinity(0, {cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(WITNESS_PRIORITY))
    except OSError as error:
        print(f'witness: warning: SCHED_FIFO {WITNESS_PRIORITY} refused '
              f'({os.strerror(error.errno)}): stalls include preemption', file=sys.stderr)
    period, late = int(WITNESS_PERIOD_S * 1e9), int(WITNESS_LATE_S * 1e9)
    stalls = []
    due = time.time_ns() + period
    try:
        while True:
            wait = due - time.time_ns()
            if wait > 0:
                time.sleep(wait * 1e-9)
            now = time.time_ns()
            if now - due > late and len(stalls) < MAX_STALLS:
                stalls.append((due, now - due))
            due += period
            if now > due:  # late: skip the missed slots
                due += period * ((now - due) // period + 1)
    except KeyboardInterrupt:
        pass
    Path(out).write_text(json.dumps(stalls))
    return 0


# --------------------------------------------------------------------------- figures

def stream_figures(torques, period_s, window_ns, stalls=None) -> dict:
    """Figures of one stream of (source ns, receive ns, stamp ns) over ``window_ns``.

    The window is on the publisher's clock (source timestamps; one system clock for all
    processes here), so a listener that receives late does not move messages out of it.
    ``stalls`` (the witness's [due ns, lateness ns], or None): the missed periods of the
    late gaps that overlap a stall of the machine are counted apart (``missed_in_stalls``).
    """
    start, end = window_ns
    rows = np.array([t for t in torques if start <= t[0] < end], dtype=np.int64)
    nominal = (end - start) * 1e-9 / period_s
    if rows.shape[0] < 2:
        return {'messages': int(rows.shape[0]), 'nominal': nominal, 'rate_share': 0.0,
                'jitter_ms': common.percentiles([]), 'missed_periods': int(nominal),
                'missed_share': 1.0, 'latency_ms': common.percentiles([]),
                'publish_latency_ms': common.percentiles([])}
    source, received, stamps = rows[:, 0], rows[:, 1], rows[:, 2]
    order = np.argsort(source, kind='stable')
    ordered = source[order]
    gaps = np.diff(ordered) * 1e-9
    skipped = np.maximum(np.round(gaps / period_s) - 1, 0)
    missed = int(np.sum(skipped))
    # Messages the writer published in a gap that never reached this listener (its
    # sequence numbers jump): a reliable keep-last-10 writer drops what a listener
    # starved for more than 10 periods has not acknowledged. Those periods were not
    # missed by the publisher.
    lost = np.zeros_like(skipped)
    if rows.shape[1] > 3 and np.all(rows[:, 3] > 0):
        lost = np.maximum(np.diff(rows[order, 3]) - 1, 0).astype(float)
    published_gaps = np.maximum(skipped - lost, 0)
    # Where in the window: bursts (start-up, a neighbour's load) against a steady rate.
    late = np.nonzero(skipped > 0)[0][:MAX_MISSES_LISTED]
    missed_at = [[round((int(ordered[i + 1]) - start) * 1e-9, 4), int(skipped[i])]
                 for i in late]
    extra = {}
    if stalls is not None:
        extra = witness_figures(stalls, window_ns)
        extra['missed_in_stalls'] = missed_in_stalls(ordered, skipped, stalls)
        if stalls and len(stalls[0]) > 2:
            extra['missed_in_stalls_by_cpu'] = missed_in_stalls_by_cpu(ordered, skipped, stalls)
        # The late gaps no stall of the machine explains, by their periods (for the ratio).
        outside = skipped[(skipped > 0) & ~in_stalls(ordered, skipped, stalls)]
        extra['missed_outside_stalls'] = int(np.sum(outside))
        extra['late_gap_periods_outside_stalls'] = {str(int(k)): int(n) for k, n in zip(
            *np.unique(outside, return_counts=True))}
    return {**extra, 'messages': int(rows.shape[0]), 'nominal': nominal,
            'rate_share': rows.shape[0] / nominal,
            'jitter_ms': common.percentiles(np.abs(gaps - period_s), 1e3),
            'missed_periods': missed, 'missed_share': missed / nominal,
            'late_over_half_period': int(np.sum(gaps > 1.5 * period_s)),
            # Late gaps by the periods each missed ({periods: gaps}): bursts, for the ratio.
            'late_gap_periods': {str(int(k)): int(n) for k, n in zip(
                *np.unique(skipped[skipped > 0], return_counts=True))},
            'listener_lost': int(np.sum(lost)),
            'missed_published': int(np.sum(published_gaps)),
            'late_published': int(np.sum(published_gaps > 0)),
            'late_gap_periods_published': {str(int(k)): int(n) for k, n in zip(
                *np.unique(published_gaps[published_gaps > 0], return_counts=True))},
            'missed_at_s': missed_at,
            'latency_ms': common.percentiles((received - stamps) * 1e-9, 1e3),
            'publish_latency_ms': common.percentiles((source - stamps) * 1e-9, 1e3)}


def witness_figures(stalls, window_ns) -> dict:
    """Return the witness's stalls in the window: count, total and longest (ms)."""
    start, end = window_ns
    late = [stall[1] for stall in stalls if start <= stall[0] < end]
    return {'machine_stalls': len(late), 'machine_stalled_ms': sum(late) * 1e-6,
            'machine_stall_max_ms': max(late, default=0) * 1e-6}


def missed_in_stalls(ordered, skipped, stalls) -> int:
    """Missed periods of the late gaps [publication i, i + 1] that overlap a stall."""
    return int(np.sum(skipped[in_stalls(ordered, skipped, stalls)]))


def missed_in_stalls_by_cpu(ordered, skipped, stalls) -> dict:
    """Missed periods of the late gaps that overlap a stall, by the stalled CPU.

    ``stalls``: [due ns, lateness ns, CPU] (the witness of that CPU). A gap that
    overlaps stalls of several CPUs counts under ``both``. A process pinned to one CPU
    whose misses fall in the other CPU's stalls depends on that CPU (a lock, a wake-up).
    """
    out = {}
    for cpu in sorted({stall[2] for stall in stalls}):
        mine = [stall for stall in stalls if stall[2] == cpu]
        out[cpu] = in_stalls(ordered, skipped, mine)
    if not out:
        return {}
    hits = np.array(list(out.values()))
    several = hits.sum(axis=0) > 1
    figures = {str(cpu): int(np.sum(skipped[mask & ~several])) for cpu, mask in out.items()}
    figures['both'] = int(np.sum(skipped[several]))
    return figures


def in_stalls(ordered, skipped, stalls):
    """Return, per gap [publication i, i + 1], whether it is late and overlaps a stall."""
    mask = np.zeros(len(skipped), dtype=bool)
    spans = np.array([(stall[0], stall[0] + stall[1]) for stall in stalls], dtype=np.int64)
    if spans.size == 0:
        return mask
    spans = spans[np.argsort(spans[:, 0])]
    for i in np.nonzero(skipped > 0)[0]:
        # Stalls that began before the gap ended and ended after it began.
        began = spans[:np.searchsorted(spans[:, 0], ordered[i + 1]), 1]
        mask[i] = bool(np.any(began > ordered[i]))
    return mask


def _cpu_sample(pid):
    """(CPU seconds, involuntary context switches over all threads) of a process."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        cpu = (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
        switches = 0
        for task in Path(f'/proc/{pid}/task').iterdir():
            for line in (task / 'status').read_text().splitlines():
                if line.startswith('nonvoluntary_ctxt_switches'):
                    switches += int(line.split()[1])
        return cpu, switches
    except (OSError, ValueError, IndexError):
        return float('nan'), 0


def _fifo(proc) -> bool:
    """Return whether the process's main (spinning) thread runs SCHED_FIFO."""
    try:
        return os.sched_getscheduler(proc.pid) == os.SCHED_FIFO
    except OSError:
        return False


def load_average() -> list:
    """Return the 1, 5 and 15 minute load averages."""
    return [round(x, 2) for x in os.getloadavg()]


# --------------------------------------------------------------------------- runs

def _deep_qos():
    from omni_msgs_config.ros import qos
    q = qos.CONTROL_QOS
    # A listener that falls behind by more than 10 samples must not lose any.
    return type(q)(depth=10000, history=q.history, reliability=q.reliability,
                   durability=q.durability)


def _joint_state():
    from sensor_msgs.msg import JointState
    return JointState


def _surroundings(cfg, duration):
    """Start what runs beside the measured process: the odometry source, the hogs, the witness.

    The witnesses (``cfg['witness']``: one per CPU) come first, each process's output
    file its ``witness_path``.
    """
    procs = []
    for cpu in sorted(os.sched_getaffinity(0)) if cfg.get('witness') else ():
        out = tempfile.NamedTemporaryFile(prefix='witness_', suffix='.json', delete=False)
        out.close()
        proc = common.start_process([sys.executable, __file__, '--role', 'witness',
                                     '--witness-out', out.name, '--witness-cpu', str(cpu)])
        proc.witness_path, proc.witness_cpu = out.name, cpu
        procs.append(proc)
    if cfg['case'] in ('alone', 'flood', 'hogs'):
        with started_on(split_cpus(cfg)[1]):
            procs.append(common.start_process([
                sys.executable, __file__, '--role', 'feeder', '--odom-hz',
                str(cfg['odom_hz']), '--horizon', str(duration + 60.0),
                '--feeder-priority', str(cfg.get('feeder_priority', 0))],
                env=dict(os.environ, PYTHONPATH=str(common.ROOT))))
    if cfg['case'] == 'hogs':
        procs += [common.start_process([sys.executable, '-c', HOG]) for _ in range(2)]
    return procs


def _measure(monitor, torques, duration, warmup, machine, pid=None):
    """Skip ``warmup`` s, then record ``duration`` s; return the window (system ns).

    ``machine['steal_ms']``: the hypervisor's steal over the window, from /proc/stat's
    per-CPU counters (``machine_counters.steal_ms``; 0 on bare metal, 10 ms units);
    ``machine['proc']``: what the kernel counted over it (``machine_counters``: per CPU
    the times of /proc/stat, the interrupts and soft interrupts by source; the measured
    process ``pid``'s threads' time on a CPU and waiting on a run queue), and
    ``measured_wait_ms``, the run-queue wait of its main (spinning) thread.
    """
    monitor.spin_for(warmup)
    torques.clear()
    counters0, start = machine_counters.snapshot(pid), time.time_ns()
    monitor.spin_for(duration)
    end = time.time_ns()
    machine['proc'] = machine_counters.difference(counters0, machine_counters.snapshot(pid))
    machine['steal_ms'] = machine_counters.steal_ms(machine['proc'].get('stat', {}),
                                                    os.sysconf('SC_CLK_TCK'))
    main = machine['proc'].get('schedstat', {}).get('main', {})
    machine['measured_wait_ms'] = main.get('wait_ns', 0) * 1e-6
    machine['measured_cpus'] = _cpus_of(pid)
    return start, end


def _cpus_of(pid):
    """Return the CPUs each thread of ``pid`` may run on, as {CPU list: threads} (None: no pid)."""
    if pid is None:
        return None
    out = {}
    try:
        for task in Path(f'/proc/{pid}/task').iterdir():
            for line in (task / 'status').read_text().splitlines():
                if line.startswith('Cpus_allowed_list'):
                    key = line.split(':', 1)[1].strip()
                    out[key] = out.get(key, 0) + 1
    except OSError:
        pass
    return out


def split_cpus(cfg) -> tuple:
    """Return (measured CPUs, others' CPUs) of a configuration; (None, None) unpinned.

    ``cfg['pin']`` (``--pin``): the measured process (the controller, or the bare timer)
    on that CPU, the feeder, the listener and the loop's other nodes on the rest.
    """
    if cfg.get('pin') is None:
        return None, None
    return machine_counters.cpu_split(ALL_CPUS, cfg['pin'])


@contextlib.contextmanager
def started_on(cpus):
    """Start the block's processes on ``cpus`` (None: where this thread may run).

    A child inherits the CPU affinity of the thread that forks it, and its threads that of
    the thread creating them: set on this thread before the fork, it covers all of the
    child's threads (its DDS threads too) from their start.
    """
    if not cpus:
        yield
        return
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, cpus)
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


def listener_cpus(cpus):
    """Run this process's threads (the listener's, its DDS threads) on ``cpus`` (None: all)."""
    try:
        pin_process(cpus or ALL_CPUS)
    except OSError as error:
        print(f'warning: listener CPUs {sorted(cpus or ALL_CPUS)} refused '
              f'({os.strerror(error.errno)})', file=sys.stderr)


def listener_priority(priority: int):
    """Run this process's threads (the listener's, its DDS threads) at SCHED_FIFO ``priority``.

    With SCHED_RESET_ON_FORK: the processes and threads it starts later begin ordinary.
    0 puts them back to ordinary. A refusal is one warning line.
    """
    policy = os.SCHED_FIFO | os.SCHED_RESET_ON_FORK if priority > 0 else os.SCHED_OTHER
    refused = []
    for tid in os.listdir('/proc/self/task'):
        try:
            os.sched_setscheduler(int(tid), policy, os.sched_param(priority))
        except OSError as error:
            if error.errno != errno.ESRCH:  # a thread that has just ended
                refused.append(os.strerror(error.errno))
    if refused:
        print(f'warning: listener priority {priority} refused for {len(refused)} thread(s) '
              f'({refused[0]})', file=sys.stderr)


def _stop_surroundings(procs):
    """Stop the surroundings; return the witnesses' stalls, all CPUs (None: no witness)."""
    for proc in procs:
        common.stop_process(proc)
    stalls = None
    for proc in procs:
        path = getattr(proc, 'witness_path', None)
        if path:
            text = Path(path).read_text()
            Path(path).unlink(missing_ok=True)
            cpu = proc.witness_cpu
            stalls = (stalls or []) + [[due, late, cpu] for due, late in
                                       (json.loads(text) if text else [])]
    return stalls


def run_baseline(cfg, duration, warmup) -> dict:
    """Run a bare rclpy timer at the configuration's rate and priority, same surroundings."""
    script = str(Path(__file__).resolve().parent / 'bench_pingpong.py')
    procs = _surroundings(cfg, duration)
    with started_on(split_cpus(cfg)[0]):
        child = common.start_process([sys.executable, script, '--role', 'timer', '--rate',
                                      str(cfg['rate']), '--realtime-priority',
                                      str(cfg['priority'])],
                                     env=dict(os.environ, PYTHONPATH=str(common.ROOT)))
    procs.append(child)
    try:
        with common.Monitor('bench_realtime_baseline') as monitor:
            torques = monitor.record_timestamps(TORQUES, _joint_state(), _deep_qos())
            listener_priority(cfg.get('listener_priority', 0))
            listener_cpus(split_cpus(cfg)[1])
            monitor.wait_for(lambda: len(torques) > 10, 60.0, 'the timer stream')
            fifo = _fifo(child)
            machine = {}
            window = _measure(monitor, torques, duration, warmup, machine, child.pid)
            monitor.spin_for(0.5)  # what was published in the window and is still on its way
            samples = list(torques)
    finally:
        listener_priority(0)
        listener_cpus(None)
        stalls = _stop_surroundings(procs)
    figures = stream_figures(samples, 1.0 / cfg['rate'], window, stalls)
    figures.update(machine, fifo=fifo if cfg['priority'] else None)
    return figures


def _system_nodes(cfg):
    """Start the nodes of a configuration; return (processes, the controller's process)."""
    prio = cfg['priority']
    rt = {'realtime_priority': prio} if prio else {}
    controller = {'trigger': 'timer', 'control_rate': float(cfg['rate']), **rt,
                  **cfg.get('controller_params', {})}
    measured, others = split_cpus(cfg)
    if cfg['case'] == 'sim':
        with started_on(measured):
            sim = common.start_node(SIM, {**controller, 'time_mode': 'realtime',
                                          'simulation.control_rate': float(cfg['rate'])})
        return [sim], sim
    if cfg['case'] == 'loop':
        with started_on(others):
            procs = [common.start_node(common.REFERENCE)]
        with started_on(measured):
            procs.append(common.start_node(cfg.get('controller_module', common.CONTROLLER),
                                           controller, env=cfg.get('env')))
        with started_on(others):
            procs.append(common.start_node(common.PLANT, {
                'time_mode': 'realtime', 'simulation.control_rate': float(cfg['rate']), **rt,
                **cfg.get('plant_params', {})}))
        return procs, procs[1]
    with started_on(measured):
        proc = common.start_node(cfg.get('controller_module', common.CONTROLLER), controller,
                                 env=cfg.get('env'))
    return [proc], proc


def run_system(cfg, duration, warmup) -> dict:
    """Run the configuration's nodes in real time; figures over ``duration`` s once engaged."""
    procs = _surroundings(cfg, duration)
    nodes, controller = [], None
    try:
        with common.Monitor('bench_realtime_monitor') as monitor:
            monitor.watch_diagnostics()
            torques = monitor.record_timestamps(TORQUES, _joint_state(), _deep_qos())
            listener_priority(cfg.get('listener_priority', 0))
            listener_cpus(split_cpus(cfg)[1])
            nodes, controller = _system_nodes(cfg)
            monitor.wait_for(lambda: monitor.diagnostics.get(CONTROLLER_STATUS, {}).get(
                'reference_held') == 'True' and len(torques) > 10, 60.0,
                'the controller to hold the reference')
            monitor.spin_for(warmup)
            before = dict(monitor.diagnostics[CONTROLLER_STATUS])
            cpu0, wall0 = _cpu_sample(controller.pid), time.monotonic()
            machine = {}
            window = _measure(monitor, torques, duration, 0.0, machine, controller.pid)
            cpu1, wall1 = _cpu_sample(controller.pid), time.monotonic()
            fifo = _fifo(controller)
            received = lambda: monitor.diagnostics[CONTROLLER_STATUS]['_received_ns']  # noqa
            last = received()
            monitor.wait_for(lambda: received() != last, 15.0, 'one more /diagnostics report')
            after = dict(monitor.diagnostics[CONTROLLER_STATUS])
            samples = list(torques)  # after >= 1 s more: late deliveries are in
    finally:
        listener_priority(0)
        listener_cpus(None)
        common.stop_nodes(nodes)
        log = ''.join(common.node_log(p) for p in nodes)
        common.remove_logs(nodes)
        stalls = _stop_surroundings(procs)
    figures = stream_figures(samples, 1.0 / cfg['rate'], window, stalls)
    figures.update(machine)
    commands = int(after['commands']) - int(before['commands'])
    zeros = {k.split('.', 1)[1]: int(v) - int(before.get(k, 0)) for k, v in after.items()
             if k.startswith('zero_torque.')}
    zeros = {k: v for k, v in zeros.items() if v > 0}
    figures.update({
        'commands': commands,
        'safe_zero_share': sum(zeros.values()) / commands if commands else float('nan'),
        'zero_torque_reasons': zeros,
        'superseded_odometry': int(after.get('superseded_odometry', 0)) - int(
            before.get('superseded_odometry', 0)),
        'fifo': (fifo and 'refused' not in log) if cfg['priority'] else None,
        'refused_lines': [line for line in log.splitlines() if 'refused' in line][:3],
        'startup_missed': int(before.get('missed_periods.timer_late', 0)),
        'cpu_share': (cpu1[0] - cpu0[0]) / (wall1 - wall0),
        'involuntary_switches': cpu1[1] - cpu0[1],
        # The controller's own tick-cost figures (its last /diagnostics window).
        'tick_diagnostics': {k: v for k, v in after.items() if k.startswith(TICK_KEYS)}})
    return figures


# --------------------------------------------------------------------------- table

KEYS = (('jitter_ms', 'p50'), ('jitter_ms', 'p99'), ('jitter_ms', 'max'),
        ('missed_periods',), ('missed_share',), ('rate_share',), ('latency_ms', 'p50'),
        ('latency_ms', 'p99'), ('publish_latency_ms', 'p50'))
SYSTEM_KEYS = KEYS + (('safe_zero_share',), ('cpu_share',), ('involuntary_switches',))


def summarize(runs, keys) -> dict:
    """Medians over repeats, keyed 'a/b'."""
    return {'/'.join(k): common.median_of(runs, k) for k in keys}


def pooled(system, baseline) -> dict:
    """Return the sums over the repeats of the system and its bare timer, and their ratios.

    ``missed``: missed periods, the target's unit, with the 95 % interval of their rate
    ratio that counts a burst as one event of many periods (``rate_ratio.burst_rate_ratio``
    over the late gaps' sizes), ``published`` at the publisher, ``missed`` as received;
    ``late``: the publisher's late publications (gaps of more than 1.5 periods), one per
    cause, with the exact interval (``rate_ratio.rate_ratio``).
    Exposures: the nominal periods of the windows.
    """
    out = {'repeats': len(system)}
    exposure = (sum(r['nominal'] for r in system), sum(r['nominal'] for r in baseline))

    def sizes(runs, key):
        return [int(k) for r in runs for k, n in r.get(key, {}).items() for _ in range(n)]

    names = [('published', 'missed_published', 'late_gap_periods_published'),
             ('missed', 'missed_periods', 'late_gap_periods'),
             ('late', 'late_published', None)]
    if all('missed_outside_stalls' in r for r in system + baseline):
        names.append(('outside_stalls', 'missed_outside_stalls',
                      'late_gap_periods_outside_stalls'))
    for name, key, gaps in names:
        a, b = sum(r.get(key, 0) for r in system), sum(r.get(key, 0) for r in baseline)
        interval = rate_ratio.burst_rate_ratio(sizes(system, gaps), sizes(baseline, gaps),
                                               *exposure) \
            if gaps else rate_ratio.rate_ratio(a, b, *exposure)
        out[name] = {'per_repeat': [r[key] for r in system],
                     'bare_per_repeat': [r[key] for r in baseline], **interval,
                     'system': a, 'bare': b}
    for name in ('listener_lost', 'steal_ms', 'machine_stalls', 'missed_in_stalls',
                 'measured_wait_ms'):
        if all(name in r for r in system + baseline):
            out[name] = {'system': sum(r[name] for r in system),
                         'bare': sum(r[name] for r in baseline)}
    name = 'missed_in_stalls_by_cpu'
    if all(name in r for r in system + baseline):
        out[name] = {side: {cpu: sum(r[name].get(cpu, 0) for r in runs)
                            for cpu in sorted({c for r in runs for c in r[name]})}
                     for side, runs in (('system', system), ('bare', baseline))}
    return out


def label(cfg) -> str:
    """Row label of a configuration."""
    extra = {'flood': f' +{cfg["odom_hz"] / 1000:g}kHz odom', 'hogs': ' +2 hogs'}
    pin = '' if cfg.get('pin') is None else f' cpu {cfg["pin"]}'
    feeder = f' feeder {cfg["feeder_priority"]}' if cfg.get('feeder_priority') else ''
    return (f'{cfg["case"]}{extra.get(cfg["case"], "")} {cfg["rate"]:g}Hz prio '
            f'{cfg["priority"]}{pin}{feeder}')


def print_table(results, duration, repeats):
    """Print one line per configuration: bare timer, system, safe zero, FIFO, CPU."""
    print(f'\n{duration:g} s per run, median of {repeats} run(s); jitter in ms; '
          'bare = bare rclpy timer of the same run')
    head = (f'{"configuration":<34} {"bare p99":>8} {"bare miss":>9} {"p50":>6} {"p99":>6} '
            f'{"max":>6} {"missed":>7} {"miss %":>7} {"rate":>6} {"lat50":>6} {"lat99":>6} '
            f'{"zero %":>6} {"FIFO":>5} {"cpu":>5}')
    print(head)
    for res in results:
        m, b = res['median'], res['baseline_median']
        fifo = res['fifo']
        print(f'{res["label"]:<34} {b["jitter_ms/p99"]:>8.3f} {b["missed_periods"]:>9.0f} '
              f'{m["jitter_ms/p50"]:>6.3f} {m["jitter_ms/p99"]:>6.3f} {m["jitter_ms/max"]:>6.2f} '
              f'{m["missed_periods"]:>7.0f} {100 * m["missed_share"]:>7.2f} '
              f'{m["rate_share"]:>6.3f} {m["latency_ms/p50"]:>6.3f} {m["latency_ms/p99"]:>6.2f} '
              f'{100 * m["safe_zero_share"]:>6.2f} {fifo:>5} {m["cpu_share"]:>5.2f}')
    print('\nsums over the repeats (bare timer and system alternating, run by run); ratio of '
          'the rates with its exact 95 % interval')
    for res in results:
        pool = res['pooled']
        for name, what in (('published', 'missed, publisher'), ('missed', 'missed periods'),
                           ('late', 'late publications'), ('outside_stalls', 'outside stalls')):
            if name not in pool:
                continue
            c = pool[name]
            print(f'{res["label"]:<34} {what:<18} {c["system"]:>5} vs bare {c["bare"]:>5}: '
                  f'ratio {c["ratio"]:.2f} [{c["low"]:.2f}, {c["high"]:.2f}]; per repeat '
                  f'{c["per_repeat"]} vs {c["bare_per_repeat"]}')
        machine = [f'{name} {pool[name]["system"]:g} vs {pool[name]["bare"]:g}'
                   for name in ('listener_lost', 'steal_ms', 'machine_stalls', 'missed_in_stalls',
                                'measured_wait_ms') if name in pool]
        if 'missed_in_stalls_by_cpu' in pool:
            machine.append(f'missed in stalls by stalled CPU {pool["missed_in_stalls_by_cpu"]}')
        if machine:
            print(f'{"":<34} machine (system vs bare): {"; ".join(machine)}')


def check_targets(results) -> list:
    """Check the issue's targets against the median rows; one line each (met or not, figures)."""
    lines = []
    for res in results:
        cfg, m = res['config'], res['median']
        target = TARGETS.get(cfg['case'])
        if target is None or cfg['rate'] != target['rate']:
            continue
        checks = []
        if 'jitter_p99_ms' in target:
            checks.append((f'p99 jitter {m["jitter_ms/p99"]:.3f} <= {target["jitter_p99_ms"]} ms',
                           m['jitter_ms/p99'] <= target['jitter_p99_ms']))
        if 'missed_share' in target:
            checks.append((f'missed {100 * m["missed_share"]:.2f} % <= '
                           f'{100 * target["missed_share"]:g} %',
                           m['missed_share'] <= target['missed_share']))
        if 'vs_bare' in target:
            pool = res['pooled']
            c, raw, late = pool['published'], pool['missed'], pool['late']
            ok = rate_ratio.verdict(c, target['vs_bare'])
            checks.append((f'missed periods {c["system"]} <= {target["vs_bare"]}x bare '
                           f'{c["bare"]} (publisher side, sums over {pool["repeats"]} '
                           f'repeats): ratio {c["ratio"]:.2f}, 95 % [{c["low"]:.2f}, '
                           f'{c["high"]:.2f}]: {ok}; as received {raw["system"]} vs '
                           f'{raw["bare"]}: {rate_ratio.verdict(raw, target["vs_bare"])}; '
                           f'late publications {late["system"]} vs {late["bare"]}: '
                           f'{rate_ratio.verdict(late, target["vs_bare"])}',
                           {rate_ratio.MET: True, rate_ratio.NOT_MET: False}.get(ok)))
        if 'rate_error' in target:
            checks.append((f'torque rate {m["rate_share"]:.4f} of nominal within '
                           f'{100 * target["rate_error"]:g} %',
                           abs(m['rate_share'] - 1.0) <= target['rate_error']))
        if 'safe_zero_share' in target:
            checks.append((f'safe zero {100 * m["safe_zero_share"]:.2f} % <= '
                           f'{100 * target["safe_zero_share"]:g} %',
                           m['safe_zero_share'] <= target['safe_zero_share']))
        for text, ok in checks:
            mark = 'OPEN' if ok is None else 'MET ' if ok else 'MISS'
            lines.append(f'{mark} {res["label"]}: {text}')
    return lines


def configurations(args) -> list:
    """Every (case, rate, priority) the flags select, in run order."""
    cfgs = []
    for case in args.cases:
        if case == 'sim' and not (common.ROOT / 'omni_sim_plant' / 'sim_cli.py').exists():
            print('sim: omni_sim_plant/sim_cli.py does not exist yet: skipped')
            continue
        rates = args.rates if case in ('loop', 'sim') else [args.alone_rate]
        for rate in rates:
            for prio in args.priorities:
                for pin in args.pin:
                    odom = args.flood_hz if case == 'flood' else rate
                    cfgs.append({'case': case, 'rate': float(rate), 'priority': prio,
                                 'odom_hz': float(odom), 'witness': args.witness,
                                 'listener_priority': args.listener_priority,
                                 'feeder_priority': args.feeder_priority,
                                 'pin': None if pin < 0 else pin})
    return cfgs


def main(argv=None) -> int:
    """Run the selected configurations, baseline beside each; print the table and targets."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--role', choices=('bench', 'feeder', 'witness'), default='bench',
                        help='feeder: the odometry source; witness: the machine witness '
                        '(both started by the bench)')
    parser.add_argument('--cases', nargs='+', choices=CASES, default=list(CASES))
    parser.add_argument('--rates', type=float, nargs='+', default=[500.0, 1000.0],
                        help='Hz, for loop and sim')
    parser.add_argument('--alone-rate', type=float, default=1000.0,
                        help='Hz, for alone, flood and hogs')
    parser.add_argument('--priorities', type=int, nargs='+', default=[0, 80],
                        help='realtime_priority values (0: off)')
    parser.add_argument('--flood-hz', type=float, default=10000.0)
    parser.add_argument('--duration', type=float, default=20.0, help='s measured per run')
    parser.add_argument('--warmup', type=float, default=1.0,
                        help='s skipped after the stream starts')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--controller-module', default=common.CONTROLLER,
                        help='module run as the controller (an instrumented copy, say)')
    parser.add_argument('--controller-param', action='append', default=[],
                        metavar='NAME:=VALUE', help='extra controller parameter (repeatable), '
                        'e.g. executor:=single')
    parser.add_argument('--plant-param', action='append', default=[],
                        help='NAME:=VALUE for the plant of the loop case (repeatable), '
                             'e.g. plant.engine:=mujoco')
    parser.add_argument('--witness', action='store_true',
                        help='run the machine witness (one process per CPU, SCHED_FIFO 99, '
                        '1 kHz wake-ups) beside every run: stalls of the machine, and the '
                        'missed periods in them')
    parser.add_argument('--listener-priority', type=int, default=0,
                        help='SCHED_FIFO priority of this process (the listener) during each '
                        'run, below the measured ones (0: ordinary); the processes it starts '
                        'begin ordinary')
    parser.add_argument('--feeder-priority', type=int, default=0,
                        help='SCHED_FIFO priority of the odometry feeder, as a motor '
                        "driver's or an odometry node's real-time thread would have it "
                        '(0: ordinary); below the measured ones')
    parser.add_argument('--pin', type=int, nargs='+', default=[-1], metavar='CPU',
                        help='run the measured process (the controller, the bare timer alike; '
                        'all its threads) on this CPU and the feeder, the listener and the '
                        "loop's other nodes on the others (-1: no pinning); several: one "
                        'configuration each, interleaved; the witnesses stay one per CPU, '
                        'the hogs anywhere')
    parser.add_argument('--json', type=Path, help='also write every run to this file')
    parser.add_argument('--odom-hz', type=float, default=1000.0, help='feeder role: Hz')
    parser.add_argument('--horizon', type=float, default=120.0,
                        help='feeder role: s covered by the reference')
    parser.add_argument('--witness-out', help='witness role: file of its stalls')
    parser.add_argument('--witness-cpu', type=int, default=0, help='witness role: its CPU')
    args = parser.parse_args(argv)
    if args.role == 'feeder':
        return feed(args.odom_hz, args.horizon, args.feeder_priority)
    if args.role == 'witness':
        return witness(args.witness_out, args.witness_cpu)
    if args.duration <= 0 or args.repeats < 1 or args.warmup < 0 or any(
            r <= 0 for r in args.rates + [args.alone_rate, args.flood_hz]) or any(
            not 0 <= p <= 99
            for p in [*args.priorities, args.listener_priority, args.feeder_priority]):
        parser.error('--duration, --rates, --alone-rate, --flood-hz must be > 0, '
                     '--repeats >= 1, --warmup >= 0, --priorities, --listener-priority and '
                     '--feeder-priority in 0..99')
    for pin in args.pin:
        try:
            if pin >= 0:
                machine_counters.cpu_split(ALL_CPUS, pin)
        except ValueError as error:
            parser.error(f'--pin {pin}: {error}')
    common.claim_ros_domain()
    cfgs = configurations(args)
    env = None
    if args.controller_module != common.CONTROLLER:
        env = dict(os.environ)  # the copy may live outside the tree: keep PYTHONPATH
    extra = {'controller': {}, 'plant': {}}
    for role, rules in (('controller', args.controller_param), ('plant', args.plant_param)):
        for rule in rules:
            name, sep, value = rule.partition(':=')
            if not sep:
                parser.error(f'--{role}-param {rule!r}: expected NAME:=VALUE')
            extra[role][name] = value
    for cfg in cfgs:
        cfg['controller_params'], cfg['plant_params'] = extra['controller'], extra['plant']
        if args.controller_module != common.CONTROLLER:
            cfg['controller_module'], cfg['env'] = args.controller_module, env
    machine = {'load_before': load_average(), 'cpus': os.cpu_count(),
               'uptime_before': subprocess.run(['uptime'], capture_output=True,
                                               text=True).stdout.strip()}
    print(f'{len(cfgs)} configuration(s) x {args.repeats} repeat(s); {machine["uptime_before"]}',
          flush=True)
    runs = {label(c): {'config': c, 'system': [], 'baseline': []} for c in cfgs}
    for repeat in range(args.repeats):
        for cfg in cfgs:
            entry = runs[label(cfg)]
            load = load_average()
            try:
                # Bare timer first in repeats 1, 3, ..., second in 2, 4, ...: a drift of
                # the machine's load over the run favours neither.
                if repeat % 2 == 0:
                    bare = run_baseline(cfg, args.duration, args.warmup)
                    system = run_system(cfg, args.duration, args.warmup)
                else:
                    system = run_system(cfg, args.duration, args.warmup)
                    bare = run_baseline(cfg, args.duration, args.warmup)
            except (RuntimeError, KeyError, OSError) as error:
                print(f'  [{repeat + 1}/{args.repeats}] {label(cfg)}: failed: {error}',
                      flush=True)
                entry.setdefault('errors', []).append(str(error))
                continue
            system['load'] = load
            entry['system'].append(system)
            entry['baseline'].append(bare)
            print(f'  [{repeat + 1}/{args.repeats}] {label(cfg)}: p99 '
                  f'{system["jitter_ms"]["p99"]:.3f} ms, missed {system["missed_periods"]} '
                  f'(bare {entry["baseline"][-1]["missed_periods"]}; before the window '
                  f'{system["startup_missed"]}), zero '
                  f'{100 * system["safe_zero_share"]:.2f} %, fifo {system["fifo"]}, load '
                  f'{load[0]}, steal {system["steal_ms"]:.0f} ms (bare {bare["steal_ms"]:.0f})'
                  f', run-queue wait {system["measured_wait_ms"]:.0f} ms (bare '
                  f'{bare["measured_wait_ms"]:.0f})'
                  + (f', machine stalls {system["machine_stalls"]} (bare '
                     f'{bare["machine_stalls"]}), missed in them {system["missed_in_stalls"]} '
                     f'(bare {bare["missed_in_stalls"]}), by stalled CPU '
                     f'{system.get("missed_in_stalls_by_cpu")} (bare '
                     f'{bare.get("missed_in_stalls_by_cpu")})' if args.witness else ''),
                  flush=True)
    results = []
    for name, entry in runs.items():
        if not entry['system'] or len(entry['baseline']) != len(entry['system']):
            entry['baseline'] = entry['baseline'][:len(entry['system'])]
        if not entry['system']:
            print(f'{name}: no run succeeded: {entry.get("errors")}')
            continue
        fifo = [r['fifo'] for r in entry['system']]
        results.append({'label': name, 'config': {k: v for k, v in entry['config'].items()
                                                  if k != 'env'},
                        'system': entry['system'], 'baseline': entry['baseline'],
                        'median': summarize(entry['system'], SYSTEM_KEYS),
                        'baseline_median': summarize(entry['baseline'], KEYS),
                        'pooled': pooled(entry['system'], entry['baseline']),
                        'fifo': '-' if fifo[0] is None else
                        ('yes' if all(fifo) else 'NO' if not any(fifo) else 'some')})
    machine.update(load_after=load_average(), uptime_after=subprocess.run(
        ['uptime'], capture_output=True, text=True).stdout.strip())
    print_table(results, args.duration, args.repeats)
    targets = check_targets(results)
    print('\ntargets (issue 11; they assume a quiet machine):')
    for line in targets:
        print('  ' + line)
    print(f'\nmachine: {machine["cpus"]} CPUs; before: {machine["uptime_before"]}; after: '
          f'{machine["uptime_after"]}')
    if args.json:
        args.json.write_text(json.dumps({'args': {k: str(v) for k, v in vars(args).items()},
                                         'machine': machine, 'results': results,
                                         'targets': targets}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
