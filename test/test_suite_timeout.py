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


"""The suite's hang guard: setup.cfg's pytest-timeout fails a hung test with the stacks.

Beside two CPU hogs a test's teardown once hung in Fast DDS (``destroy_node`` ->
``destroy_participant`` -> ``DomainParticipant::set_listener`` spinning), and CI waited
forever. The guard uses the thread method, since such a hang is in C code where a signal
never reaches Python. Checked here by running pytest on a test that blocks in C
(``time.sleep``) with the suite's ini and a 1 s limit.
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
