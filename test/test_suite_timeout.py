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


"""The suite's hang guards: a hung test fails with the stacks instead of blocking CI.

Beside two CPU hogs a test's teardown once hung in Fast DDS (``destroy_node`` ->
``destroy_participant`` -> ``DomainParticipant::set_listener`` spinning), and CI waited
forever. Two guards in setup.cfg, checked here by running pytest on a blocked test with
the suite's ini and the limits shortened:

- pytest-timeout, thread method, for a hang in C code that released the GIL
  (``time.sleep``): a signal never reaches Python there, a thread does;
- faulthandler with exit, for a hang in C code that holds the GIL, as that teardown
  spin does (rclpy keeps the GIL through ``destroy_node``): no Python thread runs again,
  pytest-timeout's neither, but faulthandler's watchdog is a C thread.
"""

from pathlib import Path
import subprocess
import sys
import textwrap

ROOT = Path(__file__).resolve().parent.parent


def test_setup_cfg_arms_the_thread_timeout():
    import configparser
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / 'setup.cfg')
    assert cfg['tool:pytest']['timeout_method'] == 'thread'
    assert 60 <= int(cfg['tool:pytest']['timeout']) <= 3600
    # The GIL guard fires only where pytest-timeout could not: later than it.
    assert cfg['tool:pytest'].getboolean('faulthandler_exit_on_timeout')
    assert int(cfg['tool:pytest']['timeout']) < float(cfg['tool:pytest']['faulthandler_timeout'])


def test_a_test_blocked_in_c_code_fails_with_its_stack(tmp_path):
    (tmp_path / 'test_blocked.py').write_text(textwrap.dedent("""
        import time


        def test_blocked():
            time.sleep(60)
    """))
    # The suite's ini, with only the limit shortened; no xdist, no cache.
    done = subprocess.run(
        [sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', '-c',
         str(ROOT / 'setup.cfg'), '--rootdir', str(tmp_path), '-o', 'timeout=1',
         str(tmp_path / 'test_blocked.py')],
        capture_output=True, text=True, timeout=50)
    out = done.stdout + done.stderr
    assert done.returncode != 0, out
    assert 'Timeout' in out and 'time.sleep(60)' in out, out


def test_a_test_blocked_in_c_code_holding_the_gil_ends_its_process_with_the_stack(tmp_path):
    # ctypes.PyDLL keeps the GIL through the call: libc's sleep(60) stands for the spin.
    (tmp_path / 'test_gil.py').write_text(textwrap.dedent("""
        import ctypes


        def test_holding_the_gil():
            ctypes.PyDLL(None).sleep(60)
    """))
    done = subprocess.run(
        [sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', '-c',
         str(ROOT / 'setup.cfg'), '--rootdir', str(tmp_path), '-o', 'timeout=1',
         '-o', 'faulthandler_timeout=2', str(tmp_path / 'test_gil.py')],
        capture_output=True, text=True, timeout=50)
    out = done.stdout + done.stderr
    # Without the exit the sleep returns after 60 s, past this run's 50 s bound, and the
    # test passes: subprocess.run raises TimeoutExpired instead of returning.
    assert done.returncode != 0, out
    assert 'Timeout (0:00:02)!' in out and 'test_holding_the_gil' in out, out
