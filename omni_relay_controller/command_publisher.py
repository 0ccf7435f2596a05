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


"""The controller's per-command messages: wheel_torques, wheel_commands, controller_state.

Each is laid out once as CDR (``omni_msgs_config.ros.cdr``) when the controller is
configured; a command then writes only its stamp and its numbers into the bytes, and the
bytes go to ``publish()`` (rclpy's message conversion cost far more per tick). The
publishers are the node's lifecycle publishers, made and destroyed by the node; this
class only lays out and sends. controller_state is monitoring: every ``state_every``-th
command (``controller_settings.controller_state_every``).
"""

from __future__ import annotations

from omni_msgs_config import contract
from omni_msgs_config.ros import cdr


class CommandPublisher:
    """Send one command's messages through the node's publishers (see the module docstring).

    ``torque_pub``: wheel_torques (JointState of ``wheel_names``, frame base_link);
    ``commands_pub``: wheel_commands (Float64MultiArray of the torques) or None when the
    node does not publish them; ``state_pub``: controller_state, every ``state_every``-th
    command. ``state_count``: commands since the last controller_state (carried over
    from the node's previous configuration).
    """

    def __init__(self, torque_pub, commands_pub, state_pub, wheel_names, state_every: int,
                 state_count: int = 0):
        self.torque_pub, self.commands_pub, self.state_pub = torque_pub, commands_pub, state_pub
        self._torques = cdr.JointStateEncoder(wheel_names, contract.BASE_FRAME)
        self._commands = cdr.Float64ArrayEncoder(len(wheel_names)) \
            if commands_pub is not None else None
        self._state = cdr.Float64ArrayEncoder(
            cdr.CONTROLLER_STATE_SIZE, ' '.join(contract.CONTROLLER_STATE_FIELDS))
        self.state_every = state_every
        self.state_count = state_count

    def send_torques(self, command):
        """Publish the command's torques: wheel_torques, and wheel_commands if made."""
        self.torque_pub.publish(self._torques.encode(command.stamp_ns, command.torques))
        if self.commands_pub is not None:
            self.commands_pub.publish(self._commands.encode(command.torques))

    def publish(self, command):
        """Publish the torques, and controller_state if this command's turn."""
        self.send_torques(command)
        self.state_count += 1
        if self.state_count >= self.state_every:
            self.state_count = 0
            self.state_pub.publish(self._state.encode(cdr.controller_state_values(command)))
