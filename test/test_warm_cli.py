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

"""test/warm_cli.py gives what a real process gives: exit status, stdout, stderr, byte for byte.

Each case runs once through ``subprocess.run`` and once through ``warm_cli.run`` (a child
forked from a warm interpreter) and the two (returncode, stdout, stderr) must be equal:
our tools' errors and output, and probe modules that end in a traceback, in ``sys.exit`` with
a message, killed by a signal, by an unhandled Ctrl-C, with output only an atexit handler or a
non-daemon thread writes, and one that outlives its time-out.
"""

import os
from pathlib import Path
import subprocess
import sys

import pytest

import warm_cli

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable

PROBES = {
    'probe_traceback': 'import json\n\ndef f(x):\n    return json.loads(x)\n\nf("{")\n',
    'probe_exit_text': 'import sys\nprint("partial", end="")\nsys.exit("probe: bad thing")\n',
    'probe_signal': 'import os, signal, sys\nprint("before", flush=True)\n'
                    'print("err", file=sys.stderr)\nos.kill(os.getpid(), signal.SIGTERM)\n',
    # Python's own SIGINT handler first: a process started from a shell's background job
    # inherits SIGINT ignored, and Python then installs none (the kill would do nothing).
    'probe_ctrl_c': 'import os, signal\nsignal.signal(signal.SIGINT, signal.default_int_handler)'
                    '\nos.kill(os.getpid(), signal.SIGINT)\n',
    'probe_at_exit': 'import atexit, sys, threading, time\n'
                     'atexit.register(print, "atexit", sys.argv[1:], __name__)\n'
                     'def late():\n    time.sleep(0.2)\n    print("thread", flush=True)\n'
                     'threading.Thread(target=late).start()\nprint(sys.argv[0].endswith('
                     '"probe_at_exit.py"), sys.path[0] == __import__("os").getcwd())\n'
                     'raise SystemExit(7)\n',
    'probe_env': 'import os, sys\nprint(os.environ["PROBE_VALUE"], os.getcwd(), '
                 'sys.stdin.read() == "", sys.orig_argv, sys.argv)\n',
    'probe_sleep': 'import time\nprint("started", flush=True)\ntime.sleep(30)\n',
    'probe_closed': 'import os, time\nos.close(1)\nos.close(2)\ntime.sleep(30)\n',
}


@pytest.fixture(scope='module')
def probes(tmp_path_factory):
    """Probe modules on PYTHONPATH, a run folder without modules, the environment."""
    base = tmp_path_factory.mktemp('warm_cli')
    (base / 'mods').mkdir()
    (base / 'run').mkdir()
    for name, code in PROBES.items():
        (base / 'mods' / f'{name}.py').write_text(code)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(base / 'mods'), str(ROOT)]),
               MPLBACKEND='Agg', PROBE_VALUE='42')
    return {'cwd': str(base / 'run'), 'env': env}


def both(args, probes, **kwargs):
    """(returncode, stdout, stderr) of a real process and of a warm fork, and the fork's."""
    kwargs = dict(capture_output=True, text=True, timeout=60, cwd=probes['cwd'],
                  env=probes['env'], **kwargs)
    real = subprocess.run(args, **kwargs)
    warm = warm_cli.run(args, **kwargs)
    return ((real.returncode, real.stdout, real.stderr),
            (warm.returncode, warm.stdout, warm.stderr))


CASES = [
    pytest.param([PY, '-m', 'omni_relay_controller.check_gains', '--bogus'], 2, id='argparse'),
    pytest.param([PY, '-m', 'omni_relay_controller.check_gains'], 0, id='check_gains'),
    pytest.param([PY, '-m', 'omni_sim_plant.simulate_cli', '--duration', 'nan'], 2,
                 id='simulate-error'),
    pytest.param([PY, '-m', 'omni_sim_plant.demo', '--duration', '91'], 2, id='demo-error'),
    pytest.param([PY, '-m', 'omni_relay_controller.bags.analyze', '--help'], 0,
                 id='analyze-help'),
    pytest.param([PY, '-m', 'probe_traceback'], 1, id='traceback'),
    pytest.param([PY, '-m', 'probe_exit_text'], 1, id='exit-text'),
    pytest.param([PY, '-m', 'probe_signal'], -15, id='sigterm'),
    pytest.param([PY, '-m', 'probe_ctrl_c'], -2, id='ctrl-c'),
    pytest.param([PY, '-m', 'probe_at_exit', 'a', 'b'], 7, id='atexit-thread'),
    pytest.param([PY, '-m', 'probe_env'], 0, id='env-cwd-stdin'),
    pytest.param([PY, '-m', 'no_such_module_here'], 1, id='no-module'),
]


@pytest.mark.parametrize('args, status', CASES)
def test_a_warm_run_gives_what_a_real_process_gives(args, status, probes):
    real, warm = both(args, probes, stdin=subprocess.DEVNULL)
    assert real[0] == status, real
    assert warm == real


def test_it_forks_rather_than_falls_back(probes, monkeypatch):
    # A fork is seen by its parent: the process that ran the probe is a child of a server,
    # the same server each time (numpy's OpenBLAS pool stops at the first fork).
    code = 'import os\nimport numpy\nnumpy.ones((64, 64)) @ numpy.ones((64, 64))\n' \
        'print(os.getppid())\n'
    (Path(probes['env']['PYTHONPATH'].split(os.pathsep)[0]) / 'probe_ppid.py').write_text(code)
    parents = {warm_cli.run([PY, '-m', 'probe_ppid'], capture_output=True, text=True,
                            cwd=probes['cwd'], env=probes['env']).stdout for _ in range(3)}
    assert len(parents) == 1 and int(parents.pop()) != os.getpid()
    monkeypatch.setattr(warm_cli, 'ENABLED', False)
    plain = warm_cli.run([PY, '-m', 'probe_ppid'], capture_output=True, text=True,
                         cwd=probes['cwd'], env=probes['env'])
    assert int(plain.stdout) == os.getpid()


def test_the_traceback_names_the_same_frames(probes):
    real, warm = both([PY, '-m', 'probe_traceback'], probes)
    assert 'Traceback (most recent call last):' in warm[2]
    assert '<frozen runpy>' in warm[2] and 'json.decoder.JSONDecodeError' in warm[2]
    assert 'warm_cli.py' not in warm[2]
    assert warm == real


def test_a_console_script_runs_as_the_script(probes):
    script = Path(PY).parent / 'check_gains'
    if not script.exists():
        pytest.skip('check_gains is not installed in this interpreter')
    real, warm = both([str(script), '--delta1', 'nan'], probes)
    assert real[0] == 2
    assert warm == real


@pytest.mark.parametrize('probe', ['probe_sleep', 'probe_closed'])
def test_a_time_out_kills_the_run_as_subprocess_does(probes, probe):
    # probe_closed closes its stdout and stderr and keeps running: the wait times out. Both
    # probes sleep 30 s, so any time-out well below that is a time-out of the sleep (1 s,
    # against the 3 s this test waited four times before).
    for runner in (subprocess.run, warm_cli.run):
        with pytest.raises(subprocess.TimeoutExpired) as caught:
            runner([PY, '-m', probe], capture_output=True, timeout=1,
                   cwd=probes['cwd'], env=probes['env'])
        assert 0 < caught.value.timeout <= 1
    # The warm run is gone: the server answers the next request.
    real, warm = both([PY, '-m', 'probe_exit_text'], probes)
    assert warm == real


def test_a_module_put_in_the_run_folder_later_is_imported_as_for_real(probes, tmp_path):
    # sys.path[0] of a -m run is its cwd: a json.py there shadows the standard library's
    # json, which the server had imported before the file came.
    args = [PY, '-m', 'probe_traceback']
    kwargs = dict(capture_output=True, text=True, cwd=tmp_path, env=probes['env'])
    assert warm_cli.run(args, **kwargs).returncode == 1
    (tmp_path / 'json.py').write_text('print("shadowed")\n\ndef loads(text):\n    pass\n')
    real, warm = subprocess.run(args, **kwargs), warm_cli.run(args, **kwargs)
    assert (real.returncode, real.stdout) == (0, 'shadowed\n')
    assert (warm.returncode, warm.stdout, warm.stderr) == (0, 'shadowed\n', '')
