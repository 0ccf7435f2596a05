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


"""The controller's own settings: the automatic controller_state decimation."""

from omni_relay_controller.controller_settings import (CONTROLLER_STATE_AUTO_RATE_HZ,
                                                       controller_state_every,
                                                       ControllerSettings)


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
