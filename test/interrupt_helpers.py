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

"""Helper of the Ctrl-C tests: a ``robustness`` run interrupted the way a terminal does."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent


def interrupt_robustness(jobs: str, preamble: str = '') -> tuple:
    """Start ``robustness`` with ``jobs`` workers, SIGINT its group once it has started.

    ``preamble``: Python run before (e.g. ``import rclpy, ``), in the child's first
    statement. A shell starts a foreground program with SIGINT at its default; an ignored
    SIGINT is inherited through exec (and Python then installs no KeyboardInterrupt), so
    the child puts Python's handler back first, whatever this process's disposition is.
    SIGINT goes to the process group (what Ctrl-C does, the pool's workers included) once
    the run has said it started: the wait is on its output, never on a time; 1000 s of
    simulated time per run keeps it running far longer than the signal takes to arrive.
    Returns (exit status, stdout, stderr).
    """
    start = (f'import {preamble}runpy, signal, sys; signal.signal(signal.SIGINT, '
             'signal.default_int_handler); sys.argv[0] = "robustness"; '
             'runpy.run_module("omni_sim_plant.robustness", run_name="__main__")')
    proc = subprocess.Popen(
        [sys.executable, '-c', start, '--rates', '1000', '--duration', '1000',
         '--uncertainty', '1', '--initial', '1', '--jobs', jobs],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        cwd=ROOT)
    try:
        first = proc.stderr.readline()
        assert first.startswith('robustness: 2 maps (2 laws x 1 rates)'), first
        os.killpg(proc.pid, signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            status = Path(f'/proc/{proc.pid}/status').read_text()
            pytest.fail('no exit 120 s after SIGINT; ' + ' '.join(
                line for line in status.splitlines() if line.startswith(('Sig', 'Shd'))))
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err
