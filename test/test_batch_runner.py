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

"""The one runner (omni_sim_plant.batch_runner): same bits anywhere, the checks, the tools.

* a tiny sweep of Monte Carlo chunks gives the same bits in process and on 2 local worker
  processes, in case order;
* the worker-count bound, the placement arguments and the scheduler connection;
* fork only where it is safe: a process that has loaded the ROS middleware (rclpy, an
  rmw / DDS library) starts its workers from a fork server, gives the same bits and
  keeps the one-line Ctrl-C (exit 130);
* the progress bar counts every case's weight once;
* structural: the Monte Carlo, ``compare`` and ``robustness`` each run their cases
  through :func:`batch_runner.run_cases` (a spy replaces it and must be called).
"""

import importlib.util
from pathlib import Path
import subprocess
import sys

from interrupt_helpers import interrupt_robustness
import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_sim_plant import batch_runner
from omni_sim_plant.batch_runner import process_limit, run_cases, SchedulerUnreachable

HAVE_DASK = all(importlib.util.find_spec(name) is not None for name in ('dask', 'distributed'))
needs_dask = pytest.mark.skipif(not HAVE_DASK, reason='dask / distributed not installed')
TIMEOUT_S = 60.0


def _tiny_sweep():
    """Four chunks of Monte Carlo draws (3, 1, 2, 2 runs) of 0.3 s at 1 kHz."""
    from omni_sim_plant.monte_carlo import draw_runs
    draws = draw_runs(Config(), 8, np.random.default_rng(21))
    cuts = ((0, 3), (3, 4), (4, 6), (6, 8))
    return [(draws.delta_mass[a:b], draws.delta_inertia[a:b], draws.initial_error[a:b],
             draws.initial_velocity_error[a:b], 0.3, 1000.0, 0.1) for a, b in cuts]


@needs_dask
def test_in_process_and_two_local_workers_give_the_same_bits_in_case_order():
    from omni_sim_plant.monte_carlo import METRICS, simulate_chunk
    cases = _tiny_sweep()
    here = run_cases(simulate_chunk, cases, shared=(Config(),))
    there = run_cases(simulate_chunk, cases, shared=(Config(),), workers=2,
                      timeout=TIMEOUT_S)
    assert [len(r['rms_position_error']) for r in there] == [3, 1, 2, 2]  # case order
    for a, b in zip(here, there):
        for name in METRICS:
            assert np.array_equal(a[name], b[name]), name
    # And each case is its own batch: the in-process results are not all alike.
    assert here[0]['max_position_error'][0] != here[2]['max_position_error'][0]


def _fail_on_two(offset, value, progress=None):
    if value == 2:
        raise ValueError(f'case {value} failed')
    return offset + value


@needs_dask
def test_a_failing_case_on_a_worker_raises_here():
    with pytest.raises(ValueError, match='^case 2 failed$'):
        run_cases(_fail_on_two, [(1,), (2,), (3,)], shared=(0,), workers=2,
                  timeout=TIMEOUT_S)


ROOT = Path(__file__).resolve().parent.parent


def test_the_middleware_is_seen_by_module_or_by_mapped_library(tmp_path):
    maps = tmp_path / 'maps'
    openblas = '7f00-7f10 r-xp 0 08:01 12 /venv/numpy.libs/libopenblas64_p-r0.so\n'
    maps.write_text(openblas)
    assert not batch_runner.middleware_loaded({'numpy': None}, str(maps))
    assert batch_runner.middleware_loaded({'rclpy': None}, str(maps))
    for library in ('/opt/ros/jazzy/lib/libfastrtps.so.2.14', '/venv/lib/librmw_implementation.so',
                    '/opt/ros/jazzy/lib/libddsc.so.0'):
        maps.write_text(openblas + f'7f20-7f30 r-xp 0 08:01 13 {library}\n')
        assert batch_runner.middleware_loaded({}, str(maps)), library
    assert not batch_runner.middleware_loaded({}, str(tmp_path / 'absent'))


def _start_method_in_a_new_process(first: str) -> str:
    code = (f'{first}from omni_sim_plant import batch_runner; '
            'print(batch_runner.worker_start_method())')
    return subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                          text=True, check=True, timeout=TIMEOUT_S).stdout.strip()


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='fork is used on Linux only')
def test_fork_only_in_a_process_without_the_ros_middleware():
    assert _start_method_in_a_new_process('import numpy; ') == 'fork'
    assert _start_method_in_a_new_process('import rclpy; ') == 'forkserver'


@needs_dask
def test_after_a_ros_node_two_local_workers_give_the_same_bits(context):
    # The full suite: an xdist worker that had run ROS tests forked its Dask workers and
    # they died of signal 11 ("Nanny failed to start worker process").
    # A plant node publishing odometry to a probe, as the ROS tests do (a bare node that
    # published once did not make a forked worker crash; this did, with fork).
    import time

    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from omni_msgs_config import contract
    from omni_msgs_config.ros import qos
    from omni_sim_plant.plant_node import PlantNode
    plant = PlantNode(context=context)
    probe = rclpy.create_node('batch_runner_fork_probe', context=context)
    got = []
    probe.create_subscription(Odometry, contract.ODOM_TOPIC, got.append, qos.CONTROL_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(plant)
    executor.add_node(probe)
    deadline = time.monotonic() + 10.0  # a bound on a hang, not a timing assertion
    while len(got) < 5 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    assert len(got) >= 5
    executor.shutdown()
    plant.destroy_node()
    probe.destroy_node()
    if sys.platform.startswith('linux'):
        assert batch_runner.worker_start_method() == 'forkserver'
    test_in_process_and_two_local_workers_give_the_same_bits_in_case_order()


@needs_dask
def test_ctrl_c_is_one_line_and_exit_130_with_workers_from_a_fork_server():
    # As test_robustness's Ctrl-C test, in a process that has imported rclpy first: its
    # workers come from a fork server (test above), which must hold SIGINT as fork does.
    returncode, out, err = interrupt_robustness('2', preamble='rclpy, ')
    assert returncode == 130
    assert err == 'robustness: interrupted\n' and out == ''


def _echo(offset, value, progress=None):
    if progress is not None:
        progress(1)
        progress(5)  # more than its weight: counted as the weight
    return offset + value


def test_in_process_runs_in_case_order_with_shared_arguments_and_progress(monkeypatch):
    updates, done = [], []

    class Bar:
        def __init__(self, total, unit, enabled=True, desc=None):
            updates.append(('total', total, unit))

        def update(self, n):
            updates.append(n)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            pass

    monkeypatch.setattr(batch_runner, 'ProgressBar', Bar)
    got = run_cases(_echo, [(1,), (2,), (3,)], shared=(10,), weights=[2, 3, 4],
                    show_progress=True, unit='period',
                    on_done=lambda index, result: done.append((index, result)))
    assert got == [11, 12, 13]
    assert done == [(0, 11), (1, 12), (2, 13)]
    assert updates[0] == ('total', 9, 'period')
    assert sum(updates[1:]) == 9 and updates[1:] == [1, 1, 1, 2, 1, 3]


def test_disabled_progress_bar_writes_nothing(capsys):
    with batch_runner.ProgressBar(10, 'run', enabled=False) as bar:
        bar.update(4)
    assert capsys.readouterr().err == ''


@pytest.mark.parametrize('tasks, cpus, available, expected', [
    (4, 24, 100e9, 4),  # more workers than chunks sit idle
    (1000, 2, 100e9, 2),  # more than CPUs take turns
    (1000, 64, 1.0e9, 5),  # 1 GB holds 5 processes of 200 MB
    (1000, 64, 1.0e6, 1),  # always one
])
def test_process_limit_is_the_smallest_bound(tasks, cpus, available, expected):
    limit, why = process_limit(tasks, 'chunks', cpus=cpus, available_bytes=available)
    assert limit == expected
    assert f'{tasks} chunks' in why and f'{cpus} CPUs' in why


def test_check_process_count_messages():
    from omni_msgs_config.params import ConfigError
    with pytest.raises(ConfigError, match='^--workers: must be >= 1, got 0$'):
        batch_runner.check_process_count('--workers', 0, 4, 'chunks')
    with pytest.raises(ConfigError, match=r'^--jobs: at most 2 processes make sense here '
                       r'\(4 chunks, 2 CPUs, memory for 5 at about 200 MB each\), got 3$'):
        batch_runner.check_process_count('--jobs', 3, 4, 'chunks', cpus=2,
                                         available_bytes=1e9)
    assert batch_runner.check_process_count('--jobs', 2, 4, 'chunks', cpus=2,
                                            available_bytes=1e9) == 2


def test_bad_placement_is_refused_before_anything_runs():
    for kwargs, match in (({'workers': 2, 'scheduler': 'tcp://127.0.0.1:1'}, 'not both'),
                          ({'workers': 0}, 'workers must be >= 1'),
                          ({'timeout': float('nan')}, 'timeout'),
                          ({'connect_timeout': 0.0}, 'connect_timeout')):
        with pytest.raises(ValueError, match=match):
            run_cases(_echo, [(1,)], shared=(0,), **kwargs)


@needs_dask
def test_unreachable_scheduler_fails_within_its_timeout():
    """No scheduler on the loopback port: an OSError after the timeout, not a hang."""
    with pytest.raises(OSError, match='127.0.0.1:1'):
        run_cases(_echo, [(1,)], shared=(0,), scheduler='tcp://127.0.0.1:1', timeout=2.0)


@needs_dask
def test_unreachable_scheduler_is_bounded_by_the_connect_timeout():
    """Issue 15, item 13: an hour's sweep timeout must not be the connection's."""
    with pytest.raises(SchedulerUnreachable, match='no Dask scheduler answered at '
                       'tcp://127.0.0.1:1 within 1 s'):
        run_cases(_echo, [(1,)], shared=(0,), scheduler='tcp://127.0.0.1:1', timeout=3600.0,
                  connect_timeout=1.0)
    with pytest.raises(ValueError, match='connect_timeout'):
        run_cases(_echo, [(1,)], shared=(0,), scheduler='tcp://127.0.0.1:1',
                  connect_timeout=0.0)


# --- structural: every tool's cases go through run_cases -------------------------------

@pytest.fixture
def spy(monkeypatch):
    """Replace run_cases by a recorder that runs the cases with the real one."""
    calls = []
    real = batch_runner.run_cases

    def recorder(function, cases, **kwargs):
        cases = list(cases)
        calls.append((function.__module__, function.__name__, len(cases)))
        return real(function, cases, **kwargs)

    monkeypatch.setattr(batch_runner, 'run_cases', recorder)
    return calls


def test_the_monte_carlo_runs_through_the_runner(spy):
    from omni_sim_plant.monte_carlo import run_monte_carlo
    run_monte_carlo(Config(), 4, seed=1, duration=0.2, window=0.1, chunk_size=2)
    assert spy == [('omni_sim_plant.monte_carlo', 'simulate_chunk', 2)]


def test_compare_runs_through_the_runner(spy):
    from omni_sim_plant import compare
    options = {'conditions': ('ideal',), 'references': ('circle',), 'duration': 0.2,
               'window': 0.1, 'noise': compare.DEFAULT_NOISE, 'lag': compare.DEFAULT_LAG,
               'friction': compare.DEFAULT_FRICTION}
    out = compare.run_matrix(Config(), ['relay', 'boundary_layer'], [200.0], options)
    assert spy == [('omni_sim_plant.compare', 'run_batch', 2)]
    assert len(out['cells']) == 2 * 9


def test_robustness_runs_through_the_runner(spy):
    from omni_sim_plant import robustness
    out = robustness.robustness(Config(), laws=('relay',), rates=(500.0, 200.0), ks=(1.0,),
                                ss=(0.5,), duration=0.2, window=0.1)
    assert spy == [('omni_sim_plant.robustness', 'run_map', 2)]
    assert [m['rate_hz'] for m in out['maps']] == [500.0, 200.0]
