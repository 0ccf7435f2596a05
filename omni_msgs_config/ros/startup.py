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

"""Start an executable so that Ctrl-C while it is still importing is one line, not a traceback.

A console script imports its module before it calls ``main``; a node's module imports
rclpy and the message packages, which takes seconds on a loaded machine. A SIGINT in
that window (Ctrl-C, or ``ros2 launch`` stopping a system that has just started) raised
KeyboardInterrupt out of an import, and Python printed a traceback. The executables'
entry points (``omni_relay_controller.executables``, ``omni_sim_plant.executables``) call
:func:`run_main`, which imports the module inside the guard; once ``main`` runs, its own
signal handling (``node_main``) takes over. A terminal's Ctrl-C under ``ros2 launch``
reaches a node twice (the terminal's SIGINT, then launch's own): after the first, SIGINT
is ignored, so the second cannot kill the exiting process by signal (exit -2, not 130)
once Python has given SIGINT back to its default action at finalization.
"""

from __future__ import annotations

import importlib
import signal
import sys

#: Exit status of an executable stopped by Ctrl-C (128 + SIGINT), as in docs/reference/cli.md.
INTERRUPTED = 130


def run_main(name: str, module: str) -> int:
    """Import ``module`` and return its ``main()``; Ctrl-C before ``main`` runs exits 130.

    ``name`` is the executable's name for the one stderr line.
    """
    try:
        main = importlib.import_module(module).main
    except KeyboardInterrupt:
        # The process only exits from here on: a second Ctrl-C must not change that.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print(f'{name}: interrupted while starting', file=sys.stderr)
        return INTERRUPTED
    return main()
