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

"""Errors of the bag tools and the exit status each one means.

One set of exit codes for ``record``, ``replay`` and ``analyze_bag``:

- 0: done;
- 1 (:data:`EXIT_ERROR`): a runtime or data error (missing, damaged or unreadable bag,
  no publisher, a write that failed);
- 2 (:data:`EXIT_USAGE`): a usage or config error (a bad argument, an invalid or
  unreadable ``--config`` file);
- 3 (:data:`EXIT_MISMATCH`): ``replay --deterministic`` found a difference;
- 130 (:data:`EXIT_INTERRUPTED`): Ctrl-C (SIGINT) during ``analyze_bag`` or
  ``replay --deterministic`` (one line, ``<tool>: interrupted``).
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_MISMATCH = 3
EXIT_INTERRUPTED = 130


class BagError(Exception):
    """A user-facing bag problem; the message is one line and says what to do."""

    exit_code = EXIT_ERROR


class UsageError(BagError):
    """A bad argument or config file: exit status 2."""

    exit_code = EXIT_USAGE


def one_line(error) -> str:
    """Return the first non-empty line of an exception's (or a string's) text."""
    text = [line for line in str(error).strip().splitlines() if line.strip()]
    if text:
        return text[0].strip()
    return type(error).__name__ if isinstance(error, BaseException) else ''
