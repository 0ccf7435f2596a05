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

"""Tests of omni_msgs_config.ros.startup and of the executables' entry points.

A Ctrl-C that lands while an executable is still importing (rclpy takes seconds on a
loaded machine) must be one line and exit 130, not a KeyboardInterrupt traceback.
"""

import importlib
import os
from pathlib import Path
import re
import signal
import subprocess
import sys

import pytest

from omni_msgs_config.ros.startup import INTERRUPTED, run_main
from omni_relay_controller import executables as controller_side
from omni_sim_plant import executables as plant_side

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def fake_modules(tmp_path, monkeypatch):
    """Put two throwaway modules on sys.path: one interrupted while importing, one fine."""
    (tmp_path / 'interrupted_at_import.py').write_text('raise KeyboardInterrupt\n')
    (tmp_path / 'starts_fine.py').write_text('def main():\n    return 7\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    yield
    for name in ('interrupted_at_import', 'starts_fine'):
        sys.modules.pop(name, None)


@pytest.fixture(autouse=True)
def sigint_kept():
    """Give pytest back its SIGINT handler: run_main ignores SIGINT once interrupted."""
    handler = signal.getsignal(signal.SIGINT)
    yield
    signal.signal(signal.SIGINT, handler)


def test_ctrl_c_during_the_imports_is_one_line_and_130(fake_modules, capsys):
    assert run_main('plant', 'interrupted_at_import') == INTERRUPTED == 130
    err = capsys.readouterr().err
    assert err == 'plant: interrupted while starting\n'


def test_main_runs_once_imported_and_its_status_is_returned(fake_modules, capsys):
    assert run_main('tool', 'starts_fine') == 7
    assert capsys.readouterr().err == ''


def test_a_broken_module_is_not_hidden(fake_modules):
    # Only Ctrl-C is turned into one line; any other import error is a bug to see.
    with pytest.raises(ModuleNotFoundError):
        run_main('tool', 'no_such_module_here')


def test_every_console_script_starts_through_the_guard():
    text = (ROOT / 'setup.py').read_text(encoding='utf-8')
    scripts = re.findall(r"'(\w+) = ([\w.]+):(\w+)'", text)
    assert len(scripts) == 12, scripts
    tables = {'omni_relay_controller.executables': controller_side,
              'omni_sim_plant.executables': plant_side}
    for name, module, function in scripts:
        assert module in tables and function == name, (name, module, function)
        table = tables[module].MODULES
        assert name in table and callable(getattr(tables[module], name))
        assert callable(importlib.import_module(table[name]).main), name
    assert {n for n, _, _ in scripts} == set(controller_side.MODULES) | set(plant_side.MODULES)


# A terminal's Ctrl-C under ros2 launch reaches a node twice: the terminal's SIGINT to the
# whole foreground process group, then launch's own SIGINT to each of its processes.
SECOND_CTRL_C = """
import os, signal, sys, time
signal.signal(signal.SIGINT, signal.default_int_handler)  # a shell job may ignore it
from omni_msgs_config.ros.startup import run_main
status = run_main('plant', 'interrupted_at_import')
os.kill(os.getpid(), signal.SIGINT)  # launch's SIGINT, after the first one's line
time.sleep(0.2)
sys.exit(status)
"""


def test_a_second_ctrl_c_while_exiting_keeps_the_one_line_and_130(tmp_path):
    # Seen with ros2 launch (jazzy) stopped 2 s after start: the controller and the
    # reference printed their line, then died by the second SIGINT (exit -2, not 130).
    (tmp_path / 'interrupted_at_import.py').write_text(
        'import os, signal, time\nos.kill(os.getpid(), signal.SIGINT)\ntime.sleep(5)\n')
    env = {**os.environ,
           'PYTHONPATH': os.pathsep.join([str(tmp_path), str(ROOT)]
                                         + [p for p in [os.environ.get('PYTHONPATH')] if p])}
    result = subprocess.run([sys.executable, '-c', SECOND_CTRL_C], env=env,
                            capture_output=True, text=True, timeout=60)
    assert result.stderr == 'plant: interrupted while starting\n'
    assert result.returncode == INTERRUPTED
