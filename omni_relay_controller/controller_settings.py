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

"""The controller node's own parameters: :class:`ControllerSettings` and its sections.

The top-level (sectionless) parameters of ``controller``: trigger, rate, stale-odometry
limits, what it publishes, lifecycle and executor settings. A frozen dataclass with
``spec(...)`` metadata (``omni_msgs_config.params``); the ROS descriptors, ``--help`` and
the params-file check are generated from it.
"""

from __future__ import annotations

from dataclasses import dataclass

from omni_msgs_config import contract
from omni_msgs_config.node_settings import (cpu_affinity_spec, diagnostics_period_spec,
                                            executor_spec, lock_memory_spec,
                                            realtime_priority_spec)
from omni_msgs_config.params import ParameterSection, spec
from omni_relay_controller.odometry_freshness import DEFAULT_GRACE_PERIODS, grace_ns_of

#: Config sections the controller uses: the robot's geometry, its gains and what
#: Theorem 1 needs (uncertainty bounds, region, reference bounds).
CONTROLLER_SECTIONS = ('robot', 'wheels', 'uncertainty', 'gains', 'theorem', 'reference', 'law')
#: Smallest odom_timeout (s). In odometry trigger the watchdog timer wakes every
#: odom_timeout / 2: a timeout of 1e-12 s would give a 0 ns period and a timer that spins
#: a core; 1 ms (a 0.5 ms watchdog) is below any control period the node runs at.
MIN_ODOM_TIMEOUT_S = 0.001
#: controller_state's rate in trigger timer with controller_state_every 0 (Hz): a
#: monitoring rate, as ros2_controllers publish controller state below the update rate.
CONTROLLER_STATE_AUTO_RATE_HZ = 100.0


def controller_state_every(every: int, trigger: str, control_rate: float) -> int:
    """Commands per controller_state: ``every``, or for 0 the automatic choice.

    Automatic: 1 in trigger odometry, else control_rate / CONTROLLER_STATE_AUTO_RATE_HZ
    rounded, at least 1 (trigger is the resolved one: 'timer' or 'odometry').
    """
    if every > 0:
        return every
    if trigger == 'odometry':
        return 1
    return max(1, round(control_rate / CONTROLLER_STATE_AUTO_RATE_HZ))


@dataclass(frozen=True)
class ControllerSettings(ParameterSection):
    """Parameters of the controller node itself (top-level names)."""

    SECTION = ''
    control_rate: float = spec(500.0, 'Rate of the control timer (trigger timer), the one '
                               'control rate online: the law integrates over the stamp '
                               'difference of the samples it runs on (no law.control_rate)',
                               'Hz', minimum=0.0, exclusive_minimum=True, maximum=10000.0,
                               read_only=True)
    trigger: str = spec('auto', 'What runs the law: timer (control_rate), odometry (each '
                        'sample), auto (odometry under use_sim_time, else timer)',
                        choices=('auto', 'timer', 'odometry'), read_only=True)
    odom_timeout: float = spec(0.5, 'Odometry whose stamp or receipt is older than this is '
                               'gone: zero torques, reason odometry_timeout, diagnostics '
                               'ERROR (as ros2_controllers\' 0.5 s command timeouts; at least '
                               '1 ms: in odometry trigger the watchdog wakes every '
                               'min(grace, odom_timeout) / 2)', 's',
                               minimum=MIN_ODOM_TIMEOUT_S, maximum=3600.0)
    odom_grace_periods: int = spec(DEFAULT_GRACE_PERIODS, 'Odometry up to this many control '
                                   'periods (1/control_rate) old still drives the law (the '
                                   'newest sample held: a zero-order hold); older, the robot '
                                   'is stopped: zero torques, reason odometry_late, until '
                                   'odom_timeout. A grace of odom_timeout or more is capped '
                                   'at it (no late regime)', minimum=1, maximum=100000)
    max_clock_skew: float = spec(0.05, 'Odometry stamped further ahead of the node clock '
                                 'is rejected (future_stamp); must exceed the plant\'s '
                                 'clock_period in lockstep', 's', minimum=0.0, maximum=3600.0)
    max_reference_points: int = spec(10000, 'A reference with more points is rejected '
                                     'before it is decoded (too_many_points)', minimum=2,
                                     maximum=1000000, read_only=True)
    wheel_names: tuple = spec(contract.DEFAULT_WHEEL_NAMES, 'Joint names of the wheels, in '
                              'the order of the wheel angles', read_only=True)
    controller_state_every: int = spec(0, 'Publish controller_state (monitoring) with every '
                                       'Nth command. 0: automatic, every command in trigger '
                                       'odometry (lockstep: a bag keeps every state), about '
                                       f'{CONTROLLER_STATE_AUTO_RATE_HZ:g} Hz in trigger timer '
                                       '(every 10th command at 1 kHz: each message costs about '
                                       '0.03 ms of the period)', minimum=0, maximum=10000,
                                       read_only=True)
    publish_wheel_commands: bool = spec(False, 'Also publish Float64MultiArray on '
                                        'wheel_commands (ros2_control forward effort '
                                        'controller)', read_only=True)
    strict_theorem: bool = spec(False, 'Refuse to configure (and refuse a parameter change) '
                                'when the selected law\'s condition fails at control_rate '
                                '(law.condition: Theorem 1 for the relay)', read_only=True)
    autostart: bool = spec(True, 'Configure and activate at start; false: wait for the '
                           'lifecycle services (ros2 lifecycle set)', read_only=True)
    reference_durability: str = spec(
        'transient_local', 'QoS durability of the reference subscription. transient_local: '
        'a controller that starts late still gets the reference in force; a hand-published '
        'reference must then say so: ros2 topic pub --once --qos-durability transient_local '
        'reference trajectory_msgs/msg/MultiDOFJointTrajectory "{...}". volatile: also '
        'matches a publisher with default QoS (plain ros2 topic pub), but misses what was '
        'published before the controller started', choices=('transient_local', 'volatile'),
        read_only=True)
    executor: str = executor_spec()
    diagnostics_period: float = diagnostics_period_spec()
    realtime_priority: int = realtime_priority_spec()
    lock_memory: bool = lock_memory_spec()
    cpu_affinity: int = cpu_affinity_spec()


def odom_grace_s(settings: ControllerSettings) -> float:
    """Return the grace (s) of ``settings``: odom_grace_periods control periods.

    Not capped here: the tracking core caps it at odom_timeout (and the node says so).
    """
    return grace_ns_of(settings.odom_grace_periods, settings.control_rate) / 1e9


def freshness_options(settings: ControllerSettings) -> dict:
    """Return the stale-odometry keyword arguments of ``TrackingController`` for ``settings``."""
    return {'odom_timeout_s': settings.odom_timeout, 'odom_grace_s': odom_grace_s(settings),
            'max_clock_skew_s': settings.max_clock_skew}


def resolved_trigger(settings: ControllerSettings, use_sim_time: bool) -> str:
    """Return what runs the law: ``settings.trigger``, ``auto`` resolved.

    ``auto`` is ``odometry`` under use_sim_time (lockstep with a simulated plant), else
    ``timer`` (``tracking.TRIGGER_ODOMETRY``, ``TRIGGER_TIMER``).
    """
    if settings.trigger != 'auto':
        return settings.trigger
    return 'odometry' if use_sim_time else 'timer'


def control_timer_period_s(settings: ControllerSettings, trigger: str) -> float:
    """Period (s) of the control timer: 1/control_rate, or the odometry watchdog's.

    Trigger ``timer``: one control period. Trigger ``odometry``: the timer only watches
    for stale odometry, twice per grace (capped at odom_timeout), so the late stop comes
    within 1.5 graces. At least 0.1 ms in timer trigger (control_rate <= 10 kHz) and
    0.05 ms in odometry trigger (a grace of at least one period, 0.1 ms, and
    odom_timeout >= 1 ms: 0.5 ms): never a 0 ns timer that spins a core.
    """
    if trigger == 'timer':
        return 1.0 / settings.control_rate
    return min(odom_grace_s(settings), settings.odom_timeout) / 2.0


def grace_capped_warning(settings: ControllerSettings) -> tuple:
    """Return (key, text) of the warning that the grace reaches odom_timeout (no late regime).

    The key names the two settings, so a change to either says it again.
    """
    return (f'grace_capped.{settings.odom_grace_periods}.{settings.odom_timeout}',
            f'odom_grace_periods {settings.odom_grace_periods} at '
            f'{settings.control_rate:g} Hz ({odom_grace_s(settings):g} s) is not '
            f'shorter than odom_timeout {settings.odom_timeout:g} s: the grace '
            f'is odom_timeout (zero torques past it, no odometry_late stop)')


def changes_config(names) -> bool:
    """Whether a parameter change names a config section's parameter (``gains.v``).

    Gains or geometry changed: the node builds a new tracking core; a change of its own
    (sectionless) parameters only retunes the one it has.
    """
    return any('.' in name for name in names)
