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

"""Every use of rclpy beyond its public API, in one place, pinned to one version.

rclpy (Jazzy, ``ros-jazzy-rclpy`` 7.1.6 in constraints.txt) has no public way to

- catch the error that ``rclpy.utilities.remove_ros_args`` raises for a bad
  ``--params-file`` (``RCLError`` lives in the private pybind11 module), or
- read the parameter overrides a node was given before it declares its parameters
  (``Node._parameter_overrides``): the schema needs them to validate the config as a
  whole, and replaces each raw override by its validated value so that
  ``declare_parameter`` declares what the descriptor says (a YAML ``500`` as 500.0).

``test/test_rclpy_adapter.py`` exercises both against the installed rclpy, so an upgrade
that moves them fails there, not in a node.
"""

from __future__ import annotations

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

#: rcl's error type (e.g. an unreadable ``--params-file``).
RCLError = _rclpy.RCLError


def parameter_overrides(node) -> dict:
    """Return the node's parameter overrides by name (mutable: entries may be replaced)."""
    return node._parameter_overrides
