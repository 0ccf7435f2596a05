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


"""The controller's own settings: controller_state decimation, trigger, timer period, grace."""

import pytest

from omni_relay_controller.controller_settings import (changes_config,
                                                       control_timer_period_s,
                                                       CONTROLLER_STATE_AUTO_RATE_HZ,
                                                       controller_state_every,
                                                       ControllerSettings,
                                                       grace_capped_warning,
                                                       resolved_trigger)


def test_controller_state_every_is_automatic_by_default():
    assert ControllerSettings().controller_state_every == 0
    assert CONTROLLER_STATE_AUTO_RATE_HZ == 100.0


def test_automatic_controller_state_every_by_hand():
    # Odometry trigger: every command (lockstep bags keep every state).
    assert controller_state_every(0, 'odometry', 1000.0) == 1
    # Timer trigger: about 100 Hz: 1000 / 100 = 10, 500 / 100 = 5, 50 / 100 -> at least 1.
    assert controller_state_every(0, 'timer', 1000.0) == 10
    assert controller_state_every(0, 'timer', 500.0) == 5
    assert controller_state_every(0, 'timer', 50.0) == 1
    assert controller_state_every(0, 'timer', 10000.0) == 100


def test_a_chosen_controller_state_every_is_kept():
    assert controller_state_every(3, 'timer', 1000.0) == 3
    assert controller_state_every(1, 'timer', 1000.0) == 1
    assert controller_state_every(7, 'odometry', 1000.0) == 7


@pytest.mark.parametrize('trigger, use_sim_time, resolved', [
    ('auto', True, 'odometry'), ('auto', False, 'timer'),  # lockstep under /clock
    ('timer', True, 'timer'), ('odometry', False, 'odometry'),  # a chosen one is kept
])
def test_resolved_trigger(trigger, use_sim_time, resolved):
    settings = ControllerSettings.from_mapping({'trigger': trigger})
    assert resolved_trigger(settings, use_sim_time) == resolved


def test_control_timer_period_by_hand():
    # Timer trigger: one control period, 1 / 500 Hz = 2 ms; 1 / 10 kHz = 0.1 ms.
    assert control_timer_period_s(ControllerSettings(), 'timer') == 0.002
    fast = ControllerSettings.from_mapping({'control_rate': 10000.0})
    assert control_timer_period_s(fast, 'timer') == pytest.approx(1e-4, rel=1e-15)
    # Odometry trigger (watchdog): the grace is 25 periods of 2 ms = 50 ms, shorter than
    # odom_timeout 0.5 s: 50 ms / 2 = 25 ms.
    assert control_timer_period_s(ControllerSettings(), 'odometry') == 0.025
    # odom_timeout 10 ms is below the 50 ms grace: 10 ms / 2 = 5 ms.
    short = ControllerSettings.from_mapping({'odom_timeout': 0.01})
    assert control_timer_period_s(short, 'odometry') == 0.005
    # The smallest odom_timeout, 1 ms: a 0.5 ms watchdog, never a 0 ns timer.
    least = ControllerSettings.from_mapping({'odom_timeout': 0.001})
    assert control_timer_period_s(least, 'odometry') == 0.0005


def test_grace_capped_warning_names_both_settings():
    settings = ControllerSettings.from_mapping({'odom_timeout': 0.01})
    key, text = grace_capped_warning(settings)
    assert key == 'grace_capped.25.0.01'
    # 25 periods at 500 Hz: 25 * 2 ms = 0.05 s.
    assert text == ('odom_grace_periods 25 at 500 Hz (0.05 s) is not shorter than '
                    'odom_timeout 0.01 s: the grace is odom_timeout (zero torques past it, '
                    'no odometry_late stop)')
    other = ControllerSettings.from_mapping({'odom_timeout': 0.02, 'odom_grace_periods': 30})
    assert grace_capped_warning(other)[0] == 'grace_capped.30.0.02'


def test_changes_config_is_a_sectioned_name():
    assert changes_config(['gains.v'])
    assert changes_config(['odom_timeout', 'robot.mass'])
    assert not changes_config(['odom_timeout', 'max_clock_skew'])
    assert not changes_config([])
