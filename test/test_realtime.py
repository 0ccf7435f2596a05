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

"""apply_realtime: each setting applied, or refused with one warning naming it.

The refusals are produced for real: a child process whose capability bounding set lacks
CAP_SYS_NICE and CAP_IPC_LOCK (dropped before exec) with RLIMIT_RTPRIO and
RLIMIT_MEMLOCK at zero is refused by the kernel like an unprivileged user.
"""

import ctypes
import json
import os
import resource
import subprocess
import sys

import pytest

from omni_msgs_config.ros.realtime import apply_realtime

PR_CAPBSET_DROP, CAP_IPC_LOCK, CAP_SYS_NICE = 24, 14, 23
CHILD = ('import json, os; from omni_msgs_config.ros.realtime import apply_realtime; '
         'w = apply_realtime({p}, {m}, {c}); '
         'print(json.dumps([w, os.sched_getscheduler(0), sorted(os.sched_getaffinity(0))]))')


def _unprivileged():
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (CAP_IPC_LOCK, CAP_SYS_NICE):
        if libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), 'prctl(PR_CAPBSET_DROP)')
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    resource.setrlimit(resource.RLIMIT_MEMLOCK, (0, 0))


def _child(priority, lock, cpu, preexec=None):
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, '-c', CHILD.format(p=priority, m=lock, c=cpu)],
                          capture_output=True, text=True, timeout=60, cwd=root,
                          preexec_fn=preexec)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_nothing_requested_nothing_done():
    assert apply_realtime() == []


@pytest.mark.skipif(os.geteuid() != 0, reason='the refusal is produced by dropping root')
def test_unprivileged_process_gets_one_warning_per_refused_setting():
    warnings, policy, _ = _child(50, True, -1, _unprivileged)
    assert len(warnings) == 2 and policy == os.SCHED_OTHER
    assert warnings[0].startswith('lock_memory refused') and 'memlock' in warnings[0]
    assert warnings[1].startswith('realtime_priority 50 refused') and 'rtprio' in warnings[1]


@pytest.mark.skipif(os.geteuid() != 0, reason='needs CAP_SYS_NICE to grant SCHED_FIFO')
def test_privileged_process_gets_fifo_and_the_cpu():
    warnings, policy, cpus = _child(10, False, 0)
    assert warnings == [] and policy == os.SCHED_FIFO and cpus == [0]


PINNED = ('import json, os, threading, time; '
          'from omni_msgs_config.ros.realtime import apply_realtime; '
          'ev = threading.Event(); t = threading.Thread(target=ev.wait); t.start(); '
          'time.sleep(0.05); w = apply_realtime(0, False, {c}); '
          'later = threading.Thread(target=ev.wait); later.start(); time.sleep(0.05); '
          'out = [sorted(os.sched_getaffinity(x)) for x in (0, t.native_id, later.native_id)]; '
          'ev.set(); print(json.dumps([w, out]))')


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason='needs two CPUs to move threads')
def test_cpu_affinity_pins_the_threads_already_running_and_those_started_later():
    cpu = max(os.sched_getaffinity(0))
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, '-c', PINNED.format(c=cpu)], capture_output=True,
                          text=True, timeout=60, cwd=root)
    assert done.returncode == 0, done.stderr
    warnings, (caller, running, later) = json.loads(done.stdout.strip().splitlines()[-1])
    assert warnings == [] and caller == running == later == [cpu]


def test_a_cpu_that_does_not_exist_is_a_warning():
    warnings, _, cpus = _child(0, False, 1023)
    assert len(warnings) == 1 and warnings[0].startswith('cpu_affinity 1023 refused')
    assert cpus == sorted(os.sched_getaffinity(0))


HELPERS = ('import json, os, threading, time; '
           'from omni_msgs_config.ros.realtime import raise_helper_threads; '
           'ev = threading.Event(); '
           'ts = [threading.Thread(target=ev.wait) for _ in range(2)]; '
           '[t.start() for t in ts]; time.sleep(0.05); '
           'w = raise_helper_threads({p}, exclude={{ts[1].native_id}}); '
           'out = [(os.sched_getscheduler(t.native_id), '
           'os.sched_getparam(t.native_id).sched_priority) for t in ts]; '
           'me = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority); '
           'ev.set(); print(json.dumps([w, out, me]))')


def _helpers(priority, preexec=None):
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, '-c', HELPERS.format(p=priority)],
                          capture_output=True, text=True, timeout=60, cwd=root,
                          preexec_fn=preexec)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(os.geteuid() != 0, reason='needs CAP_SYS_NICE to grant SCHED_FIFO')
def test_helper_threads_get_fifo_one_below_the_excluded_and_the_caller_stay():
    warnings, (helper, excluded), caller = _helpers(80)
    assert warnings == []
    assert helper == [os.SCHED_FIFO, 79]
    assert excluded == [os.SCHED_OTHER, 0] and caller == [os.SCHED_OTHER, 0]


def test_no_priority_no_helper_changed():
    warnings, (helper, excluded), _ = _helpers(0)
    assert warnings == [] and helper == excluded == [os.SCHED_OTHER, 0]


@pytest.mark.skipif(os.geteuid() != 0, reason='the refusal is produced by dropping root')
def test_refused_helper_priority_is_one_warning():
    warnings, (helper, _), _ = _helpers(50, _unprivileged)
    assert len(warnings) == 1 and warnings[0].startswith('realtime_priority 49 for')
    assert 'refused' in warnings[0] and helper == [os.SCHED_OTHER, 0]
