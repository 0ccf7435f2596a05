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

"""The one way the offline tools run many cases: in process, on a local Dask cluster, remotely.

The Monte Carlo (``simulate --monte-carlo``), ``compare`` and ``robustness`` cut their
work into independent cases (a chunk of drawn runs, one law at one rate, one map) and
hand them to :func:`run_cases`, which calls ``function(*shared, *case)`` for each and
returns the results **in case order**, wherever they ran:

* ``workers=None, scheduler=None`` (the default): one after another in this process, no
  Dask needed;
* ``workers=N``: on a ``LocalCluster`` of N single-threaded worker *processes* on the
  loopback interface, started for the call and closed after it (a case is numpy-bound
  Python: threads would share one GIL);
* ``scheduler=ADDRESS`` (e.g. ``tcp://127.0.0.1:8786``): on a running Dask scheduler,
  whose workers must be able to import this package.

A case's result depends on its own arguments only (the callers draw their random numbers
up front, or per case from a seed), so the assembled results are the same bits in every
placement: tested in test/test_batch_runner.py.

Also here, written once for every tool: the bound on the worker count
(:func:`check_process_count`: not above the cases, the CPUs, what memory holds), the
connection to a scheduler (:class:`SchedulerUnreachable` within ``connect_timeout``) and
the one progress bar (:class:`ProgressBar`).
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import math
import os
import signal
import sys
import threading
import uuid
import warnings

from tqdm import tqdm

from omni_msgs_config.params import ConfigError

#: Default seconds to wait for a cluster to start, a client to connect, the cases to finish.
CONNECT_TIMEOUT_S = 60.0
#: Memory one worker process is counted at: a Dask worker with this package imported was
#: 68 MB resident and its nanny process about as much (measured, Python 3.11, Linux); a
#: batch's own arrays come on top, so the bound rounds up.
PROCESS_BYTES = 200e6
#: How a local cluster starts its worker processes, by default: forked from this one, which
#: has numpy and this package imported already (a spawned worker imports them again, about
#: 1 s each here) and hands the workers the SIGINT it holds while they start (a spawned
#: worker hears a Ctrl-C itself and dies with a traceback). Fork only when it is safe:
#: :func:`worker_start_method` decides per run.
WORKER_START_METHOD = 'fork' if sys.platform.startswith('linux') else 'spawn'
#: Where fork is not safe: a process that has loaded the ROS 2 middleware (rclpy, or any
#: rmw / DDS library: a test process after ROS tests, a tool that made a node) holds
#: Fast DDS's native threads (event, receive, shared-memory watchdog threads) and their
#: locks and shared-memory segments; a forked child has none of the threads but the locks
#: as they were, and its workers died of signal 11 ("Nanny failed to start worker
#: process", the full test suite). Such a process starts its workers from a fork server
#: instead: a clean process started (fork + exec) for the purpose, with numpy, Dask and
#: the case's module imported once (:data:`FORKSERVER_PRELOAD`), which then forks each
#: worker. Other native threads are not a reason: numpy's OpenBLAS pool (one thread per
#: further CPU, in every process here) re-creates itself after a fork (pthread_atfork).
FORK_UNSAFE_MODULES = ('rclpy', 'rosbag2_py')
#: Names of mapped libraries (/proc/self/maps) that mark the middleware as loaded.
FORK_UNSAFE_LIBRARIES = ('librmw', 'librcl.', 'libfastrtps', 'libfastdds', 'libddsc',
                         'librti_connext', 'libnddscore', 'libzenohc')
#: Modules a fork server imports before it forks a worker (besides Dask's own and the
#: module of the case's function, when it is this package's).
FORKSERVER_PRELOAD = ('numpy', 'omni_msgs_config.params')
#: Top-level packages of this project: a case function from one of them is preloaded.
PACKAGES = ('omni_msgs_config', 'omni_relay_controller', 'omni_sim_plant')
#: Dask settings of a local cluster: the start method, and workers that wake up their event
#: loop less often. A case is numpy-bound Python holding the GIL; every wake-up of the
#: worker's loop thread takes it away, and on a busy machine each hand-over waits for the
#: OS to schedule the other thread (a worker ran at half speed beside other jobs). So no
#: statistical profiler sampling the case's stack every 10 ms (for a dashboard nobody sees
#: here), the loop's health tick every 2 s instead of 20 ms, the system monitor every 2 s
#: instead of 0.5 s, the memory monitor every 1 s instead of 0.1 s.
LOCAL_CLUSTER_CONFIG = {'distributed.worker.multiprocessing-method': WORKER_START_METHOD,
                        'distributed.worker.profile.enabled': False,
                        'distributed.admin.tick.interval': '2s',
                        'distributed.admin.tick.limit': '30s',
                        'distributed.admin.system-monitor.interval': '2s',
                        'distributed.worker.memory.monitor-interval': '1s'}
#: Show a progress bar on a non-terminal stderr only once a run has taken this long (s).
PROGRESS_DELAY_S = 3.0


# --------------------------------------------------------------------------- checks

def middleware_loaded(modules=None, maps_path: str = '/proc/self/maps') -> bool:
    """Return whether this process has loaded the ROS 2 middleware (fork is then unsafe).

    True when a module of :data:`FORK_UNSAFE_MODULES` is imported (``modules``: default
    ``sys.modules``) or a library of :data:`FORK_UNSAFE_LIBRARIES` is mapped (``maps_path``;
    a file that cannot be read counts as nothing mapped).
    """
    modules = sys.modules if modules is None else modules
    if any(name in modules for name in FORK_UNSAFE_MODULES):
        return True
    try:
        with open(maps_path, encoding='ascii', errors='replace') as stream:
            for line in stream:
                library = line.rpartition('/')[2]
                if library.startswith(FORK_UNSAFE_LIBRARIES):
                    return True
    except OSError:
        pass
    return False


def worker_start_method() -> str:
    """Return how a local cluster starts its workers now: fork when safe (comment above)."""
    if WORKER_START_METHOD == 'fork' and middleware_loaded():
        return 'forkserver'
    return WORKER_START_METHOD


def available_memory_bytes() -> float | None:
    """Return the memory the system can still give (MemAvailable), bytes; None if unknown."""
    try:
        with open('/proc/meminfo', encoding='ascii') as stream:
            for line in stream:
                if line.startswith('MemAvailable:'):
                    return float(line.split()[1]) * 1024.0
    except (OSError, ValueError, IndexError):
        pass
    try:
        return float(os.sysconf('SC_AVPHYS_PAGES') * os.sysconf('SC_PAGE_SIZE'))
    except (AttributeError, OSError, ValueError):
        return None


def process_limit(tasks: int, what: str, cpus: int | None = None,
                  available_bytes: float | None = None) -> tuple:
    """Return (the most worker processes that make sense, why) for ``tasks`` tasks.

    More processes than tasks (``what``: "chunks", "batches") sit idle; more than CPUs
    (``os.cpu_count()``) only take turns on them; more than the available memory holds at
    :data:`PROCESS_BYTES` each swap or die. Pure when ``cpus`` and ``available_bytes``
    are given (the tests); by default this machine's.
    """
    cpus = (os.cpu_count() or 1) if cpus is None else int(cpus)
    available_bytes = available_memory_bytes() if available_bytes is None else available_bytes
    bounds = [(int(tasks), f'{int(tasks)} {what}'), (max(1, cpus), f'{cpus} CPUs')]
    if available_bytes is not None:
        fits = max(1, int(available_bytes // PROCESS_BYTES))
        bounds.append((fits, f'memory for {fits} at about {PROCESS_BYTES / 1e6:g} MB each'))
    limit = min(bound for bound, _ in bounds)
    return limit, ', '.join(text for _, text in bounds)


def check_process_count(flag: str, count: int, tasks: int, what: str, cpus=None,
                        available_bytes=None) -> int:
    """Return ``count``, or raise ConfigError when it is < 1 or above :func:`process_limit`."""
    if count < 1:
        raise ConfigError(f'{flag}: must be >= 1, got {count}')
    limit, why = process_limit(tasks, what, cpus, available_bytes)
    if count > limit:
        raise ConfigError(f'{flag}: at most {limit} process{"es" if limit > 1 else ""} '
                          f'make{"" if limit > 1 else "s"} sense here ({why}), got {count}')
    return count


def check_placement(workers, scheduler, timeout: float, connect_timeout: float) -> None:
    """Refuse workers and scheduler together, workers < 1, a timeout that is not > 0 s."""
    if workers is not None and scheduler is not None:
        raise ValueError('give workers or scheduler, not both')
    if workers is not None and int(workers) < 1:
        raise ValueError(f'workers must be >= 1, got {workers}')
    for name, value in (('timeout', timeout), ('connect_timeout', connect_timeout)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'{name} must be a finite number > 0 s, got {value}')


class SchedulerUnreachable(OSError):
    """No Dask scheduler answered at the address within the connection timeout."""


# --------------------------------------------------------------------------- progress

class ProgressBar:
    """The progress bar of every offline tool: tqdm on stderr, ``update(n)`` of ``total``.

    On a terminal it shows at once and redraws every 0.2 s; on a file or pipe (a log) it
    waits :data:`PROGRESS_DELAY_S` and redraws every 5 s, so short runs write nothing.
    ``enabled=False`` makes every method a no-op.
    """

    def __init__(self, total: int, unit: str, enabled: bool = True, desc: str | None = None):
        self._bar = None
        if enabled:
            tty = sys.stderr.isatty()
            self._bar = tqdm(total=total, unit=unit, file=sys.stderr, desc=desc,
                             delay=0.0 if tty else PROGRESS_DELAY_S,
                             mininterval=0.2 if tty else 5.0, leave=False)

    def update(self, n) -> None:
        """Advance by ``n`` units."""
        if self._bar is not None and n:
            self._bar.update(n)

    def close(self) -> None:
        """Remove the bar (it is not left on the screen)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()


def _case_progress(bar: ProgressBar, weight: int):
    """Return the ``progress(k)`` callback of one in-process case: k of ``weight`` done."""
    done = [0]

    def callback(k):
        k = min(int(k), weight)
        if k > done[0]:
            bar.update(k - done[0])
            done[0] = k

    callback.finish = lambda: callback(weight)
    return callback


# --------------------------------------------------------------------------- running

def run_cases(function, cases, *, shared=(), weights=None, workers: int | None = None,
              scheduler: str | None = None, timeout: float = CONNECT_TIMEOUT_S,
              connect_timeout: float | None = None, show_progress: bool = False,
              unit: str = 'case', desc: str | None = None, on_done=None,
              name: str = 'case') -> list:
    """Return ``[function(*shared, *case) for case in cases]``, run where asked.

    ``shared``: arguments every case takes first (sent to a cluster once, not per case).
    ``workers`` / ``scheduler`` / ``timeout`` / ``connect_timeout``: where (module
    docstring) and how long (s) a cluster may take to start and a client to connect
    (``connect_timeout``, default ``timeout``, for the scheduler alone:
    :class:`SchedulerUnreachable` after it) and the cases to finish. ``weights``: each
    case's size in ``unit`` (default 1) for the progress bar (``show_progress``): in
    process the function is called with ``progress=callback`` and reports ``callback(k)``
    with k of its weight done; on a cluster a case counts when it is done.
    ``on_done(index, result)``, when given, is called as each case finishes.
    """
    cases = list(cases)
    weights = [1] * len(cases) if weights is None else [int(w) for w in weights]
    if len(weights) != len(cases):
        raise ValueError(f'{len(weights)} weights for {len(cases)} cases')
    connect_timeout = timeout if connect_timeout is None else connect_timeout
    check_placement(workers, scheduler, timeout, connect_timeout)
    with ProgressBar(sum(weights), unit, show_progress, desc) as bar:
        if workers is None and scheduler is None:
            return _run_in_process(function, cases, shared, weights, bar, on_done)
        return _run_on_dask(function, cases, shared, weights, bar, on_done, workers,
                            scheduler, timeout, connect_timeout, name)


def _run_in_process(function, cases, shared, weights, bar, on_done) -> list:
    results = []
    for index, (case, weight) in enumerate(zip(cases, weights)):
        callback = _case_progress(bar, weight)
        results.append(function(*shared, *case, progress=callback))
        callback.finish()
        if on_done is not None:
            on_done(index, results[-1])
    return results


def _dask():
    """Return (dask, distributed), imported here on first use: Dask is optional.

    Only a run on a cluster needs it (the in-process default does not), and importing
    distributed costs most of a second: this is its one import place.
    """
    import dask
    import distributed
    return dask, distributed


def _run_on_client(client, function, cases, shared, weights, bar, on_done, timeout, name):
    """Submit every case to ``client``; return the results in case order."""
    _, distributed = _dask()
    # One copy of the shared arguments on the cluster instead of one per case.
    shared_futures = client.scatter(list(shared), broadcast=True) if shared else []
    # Keys unique to this call: on a shared scheduler another run's "case-0" is not ours.
    token = uuid.uuid4().hex[:12]
    futures = [client.submit(function, *shared_futures, *case, pure=False,
                             key=f'{name}-{token}-{index}')
               for index, case in enumerate(cases)]
    index_of = {future.key: index for index, future in enumerate(futures)}
    results = [None] * len(cases)
    for future in distributed.as_completed(futures, timeout=timeout):
        index = index_of[future.key]
        results[index] = future.result()  # re-raises a case's exception here
        bar.update(weights[index])
        if on_done is not None:
            on_done(index, results[index])
    return results


@contextlib.contextmanager
def _sigint_held():
    """Hold SIGINT in this thread while the cluster starts; Ctrl-C arrives after it.

    A Ctrl-C reaches the whole process group. The cluster's event-loop thread and the
    worker processes it forks inherit the held signal, so only this process hears it
    and closes the cluster (a worker that heard it too shut itself down half-way and the
    close ended in a traceback); a Ctrl-C in the start window is delivered on leaving.
    """
    if threading.current_thread() is not threading.main_thread() or \
            not hasattr(signal, 'pthread_sigmask'):
        yield
        return
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


def _preload_forkserver(function) -> None:
    """Have the fork server import numpy, Dask and ``function``'s module before it forks.

    Dask sets its own list (itself, numpy, pandas, ...) on its first forkserver context;
    this one keeps it and adds :data:`FORKSERVER_PRELOAD` and the case function's module
    when it is this package's (a test's or ``__main__`` may not import there). It counts
    when the fork server starts: once per process.
    """
    import multiprocessing
    from distributed.versions import optional_packages, required_packages
    preload = ['distributed', *required_packages, *optional_packages, *FORKSERVER_PRELOAD]
    module = getattr(function, '__module__', None) or ''
    if module.partition('.')[0] in PACKAGES:
        preload.append(module)
    dask, distributed = _dask()
    with dask.config.set({'distributed.worker.multiprocessing-method': 'forkserver'}):
        distributed.utils.get_mp_context()  # Dask's list first, or it replaces ours later
    multiprocessing.get_context('forkserver').set_forkserver_preload(
        [name for name in dict.fromkeys(preload) if importlib.util.find_spec(name)])


def _run_on_dask(function, cases, shared, weights, bar, on_done, workers, scheduler,
                 timeout, connect_timeout, name):
    dask, distributed = _dask()
    cluster = client = None
    try:
        if scheduler is not None:
            try:
                client = distributed.Client(scheduler, timeout=connect_timeout)
            except OSError as error:  # TimeoutError and refused connections
                raise SchedulerUnreachable(
                    f'no Dask scheduler answered at {scheduler} within {connect_timeout:g} s '
                    f'({" ".join(str(error).split())}); start one (dask scheduler) or give '
                    f'its address') from None
        else:
            # Everything on the loopback interface: with no dashboard the scheduler's HTTP
            # server (health routes) binds to 127.0.0.1 too, on 8787 or, when another
            # cluster holds that port, on a free one (a warning not worth showing).
            method = worker_start_method()
            if method == 'forkserver':
                _preload_forkserver(function)
            config = dict(LOCAL_CLUSTER_CONFIG)
            config['distributed.worker.multiprocessing-method'] = method
            # The fork server, when one starts, starts in the SIGINT-held window too (from
            # the cluster's thread): it and the workers it forks inherit the held signal.
            with warnings.catch_warnings(), _sigint_held(), dask.config.set(config):
                warnings.filterwarnings('ignore', message='Port .* is already in use')
                # Warnings of the cluster's own life (a worker killed after Ctrl-C, a
                # cancelled task) are no news to the user: errors still show.
                cluster = distributed.LocalCluster(
                    n_workers=int(workers), threads_per_worker=1, processes=True,
                    dashboard_address=None, host='127.0.0.1', timeout=timeout,
                    silence_logs=logging.ERROR)
                client = distributed.Client(cluster, timeout=timeout)
        return _run_on_client(client, function, cases, shared, weights, bar, on_done,
                              timeout, name)
    finally:
        if client is not None:
            client.close(timeout=timeout)
        if cluster is not None:
            cluster.close(timeout=timeout)
