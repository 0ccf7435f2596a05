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

"""The settings fields every node shares: executor, diagnostics period, real time.

Plain parameter schema (``spec`` fields of the nodes' frozen settings dataclasses), so a
settings class is importable without rclpy: the offline runs build the controller's
settings too. What the fields do at run time is the ROS shell's:
``omni_msgs_config.ros.node_main`` builds the executor, ``omni_msgs_config.ros.realtime``
applies the real-time settings.
"""

from __future__ import annotations

from omni_msgs_config.params import spec

#: rclpy executors a node's executable can spin (``node_main.EXECUTORS`` maps them).
EXECUTOR_NAMES = ('single', 'events')


def executor_spec():
    """Field of every node's settings: the rclpy executor its executable spins."""
    # events is the default: the lockstep loop of three processes runs at 1.4x the
    # two-process ping-pong floor with it and at 0.6x with single, whose Python wait set is
    # rebuilt over every entity of a lifecycle node on each spin (bench/bench_lockstep.py).
    return spec('events', 'rclpy executor of the executable: events (rclpy.experimental.'
                'EventsExecutor, several times faster per callback) or single '
                '(SingleThreadedExecutor)', choices=EXECUTOR_NAMES, read_only=True)


def diagnostics_period_spec():
    """Field of the node settings that publish /diagnostics.

    Bounded both ways: 1e-300 s made a 0 ns timer that spun a core, 1e300 s a period
    rclpy cannot hold (OverflowError at start instead of the one-line refusal).
    """
    return spec(1.0, 'Period of /diagnostics (wall clock)', 's', minimum=0.01,
                maximum=3600.0, read_only=True)


#: The lowest rate of a rate parameter where 0 means off (a visualization timer): its
#: period at most 1000 s. 1e-300 Hz gave a period rclpy cannot hold (OverflowError).
MIN_RATE_WHEN_ON_HZ = 1e-3


def rate_or_off_problem(name: str, rate_hz: float) -> str | None:
    """Return why ``rate_hz`` (0: off) is no valid timer rate for ``name``, or None."""
    if rate_hz != 0.0 and rate_hz < MIN_RATE_WHEN_ON_HZ:
        return f'{name}: must be 0 (off) or at least {MIN_RATE_WHEN_ON_HZ:g} Hz, got {rate_hz:g}'
    return None


def realtime_priority_spec():
    """Return the settings field: SCHED_FIFO priority of the executor thread (0: off)."""
    return spec(0, 'SCHED_FIFO priority of the executor thread (0: off)', minimum=0,
                maximum=99, read_only=True)


def lock_memory_spec():
    """Return the settings field: mlockall at start."""
    return spec(False, 'mlockall the process memory at start', read_only=True)


def cpu_affinity_spec():
    """Return the settings field: the CPU to pin the process to (-1: any)."""
    return spec(-1, 'CPU to pin the process to (-1: any)', minimum=-1, maximum=1023,
                read_only=True)
