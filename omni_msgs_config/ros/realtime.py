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

"""Real-time settings of a node process, as ros2_control's controller manager has them.

- ``realtime_priority`` (0: off, 1-99): SCHED_FIFO for the thread that spins the node's
  executor, so that the control timer preempts ordinary processes;
- ``lock_memory``: ``mlockall(MCL_CURRENT | MCL_FUTURE)``, so that no page of the
  process is swapped out or faulted in during a control period;
- ``cpu_affinity`` (-1: any CPU): pin the process to one CPU: every thread it has (the
  DDS threads started with the node too) and, inherited, every thread it starts later.
  ros2_control pins only its control thread; pinning the whole process is what measured
  better here (bench/bench_realtime.py ``--pin``, docs/reference/performance.md): the
  control thread then waits for no thread of its own that a stall of another CPU holds.

Each is applied once at start; one the OS refuses (no root, no RT limits) gives one
warning line saying what to change, and the node runs on without it. The lines a user
needs (Linux, PAM limits)::

    # /etc/security/limits.conf (or a file in /etc/security/limits.d/), then log in again
    @realtime  -  rtprio   98
    @realtime  -  memlock  unlimited
    # and: sudo groupadd -f realtime && sudo usermod -aG realtime $USER
    # check with: ulimit -r (rtprio), ulimit -l (memlock)

No rclpy here. The settings fields are in ``omni_msgs_config.node_settings``.
"""

from __future__ import annotations

import ctypes
import errno
import os
import threading

_MCL_CURRENT, _MCL_FUTURE = 1, 2
_LIMITS_HINT = ('add "@realtime - rtprio 98" and "@realtime - memlock unlimited" to '
                '/etc/security/limits.conf and join the realtime group (see docs/guide/robot.md)')


def raise_helper_threads(priority: int, exclude=()) -> list:
    """Give the process's other threads SCHED_FIFO ``priority - 1`` (at least 1); warnings.

    The DDS threads (Fast DDS's event, shared-memory and writer threads) and the executor's
    helper threads do part of every publish and every receipt: left at normal priority, a
    FIFO control thread preempts them while they hold what its publish needs, and its tick
    waits (measured beside the odometry feeder at 1 kHz: 22-24 missed periods in 5 s,
    3-8 with them at FIFO 79; bench/bench_tick_cost.py). One below the control thread, so
    the tick still comes first. ``exclude``: native thread ids to leave alone (Python
    worker threads, which must not hold a core at FIFO). Threads started later inherit
    their creator's policy.
    """
    if priority <= 0:
        return []
    helper = max(1, priority - 1)
    skip, refused = set(exclude) | {threading.get_native_id()}, []
    try:
        tids = [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        return []
    for tid in tids:
        if tid in skip:
            continue
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(helper))
        except OSError as error:
            refused.append(os.strerror(error.errno))
    if refused:
        return [f'realtime_priority {helper} for {len(refused)} helper thread(s) refused '
                f'({refused[0]}); {_LIMITS_HINT}']
    return []


def pin_process(cpus) -> None:
    """Pin every thread of this process to ``cpus``; the threads it starts later inherit it.

    A thread that has just ended is skipped; any other refusal raises the OSError.
    """
    for tid in (int(t) for t in os.listdir('/proc/self/task')):
        try:
            os.sched_setaffinity(tid, cpus)
        except OSError as error:
            if error.errno != errno.ESRCH:
                raise


def apply_realtime(priority: int = 0, lock_memory: bool = False, cpu: int = -1) -> list:
    """Apply the settings to this process (priority: the calling thread); return warnings.

    Each refused setting gives one line naming it, the OS's reason and the fix.
    """
    warnings = []
    if cpu >= 0:
        try:
            pin_process({cpu})
        except OSError as error:
            warnings.append(f'cpu_affinity {cpu} refused ({os.strerror(error.errno)}); '
                            f'CPUs here: {sorted(os.sched_getaffinity(0))}')
    if lock_memory:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            code = ctypes.get_errno()
            warnings.append(f'lock_memory refused ({os.strerror(code)}): raise the memlock '
                            f'limit (ulimit -l unlimited); {_LIMITS_HINT}')
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except OSError as error:
            reason = os.strerror(error.errno)
            hint = _LIMITS_HINT if error.errno == errno.EPERM else 'check the priority'
            warnings.append(f'realtime_priority {priority} refused ({reason}); {hint}')
    return warnings
