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

"""A warning logged once per cause: :class:`OncePerCause`.

A node at 1 kHz that rejects every message for the same reason (the controller's
samples, the plant's wheel commands) must not write a thousand lines a second: the first
occurrence of each cause (a key such as ``odom.future_stamp`` or ``watchdog``) is logged,
the rest only counted (in ``/diagnostics``). A key can be forgotten (``discard``), so
that the cause is said again the next time it occurs (the horizon warning after a new
reference). No rclpy: the logger is any object with ``warning(text)`` (and ``error(text)``
for :meth:`OncePerCause.error`).
"""

from __future__ import annotations

#: What every warning ends with: where the occurrences after the first are.
SUFFIX = ' (logged once per cause; counted in /diagnostics)'


class OncePerCause:
    """Log ``warning(text + SUFFIX)`` for the first ``warn(key, text)`` of each key."""

    def __init__(self, logger):
        self._logger = logger
        self._said = set()

    def warn(self, key: str, text: str):
        """Log ``text`` unless ``key`` was already said (and not discarded since)."""
        if key not in self._said:
            self._said.add(key)
            self._logger.warning(f'{text}{SUFFIX}')

    def error(self, key: str, text: str):
        """Log ``text`` at error level unless ``key`` was already said (as :meth:`warn`)."""
        if key not in self._said:
            self._said.add(key)
            self._logger.error(f'{text}{SUFFIX}')

    def discard(self, key: str):
        """Forget ``key``: its next ``warn`` is logged again."""
        self._said.discard(key)

    def __contains__(self, key: str) -> bool:
        return key in self._said

    def __iter__(self):
        return iter(self._said)
