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

"""Errors of the bag CLIs: the exit status, exactly one line on stderr, no traceback.

One set of exit codes (docs/reference/bags.md): 2 usage or config error, 1 runtime or data error,
3 the deterministic replay differs (test_bag_replay.py checks 3). Each case runs the CLI
in a subprocess; the regression bag is only read.
"""

from pathlib import Path
import shutil
import subprocess
import sys

from bag_helpers import run_cli
import pytest

DATA = Path(__file__).parent / 'data' / 'section4_lockstep'


def _files(tmp_path):
    non_utf8 = tmp_path / 'latin1.yaml'
    # 'gains:' then a comment with a Latin-1 byte (0xe9 is not valid UTF-8 on its own).
    non_utf8.write_bytes(b'# r\xe9glage\ngains: {}\n')
    invalid = tmp_path / 'invalid.yaml'
    invalid.write_text('gains:\n  v: -1.0\n', encoding='utf-8')  # v must be > 0
    valid = tmp_path / 'valid.yaml'
    valid.write_text('simulation: {duration: 5.0}\n', encoding='utf-8')
    return {'NON_UTF8': non_utf8, 'INVALID': invalid, 'OUT': tmp_path / 'out',
            'MISSING': tmp_path / 'no_bag', 'BAG': DATA, 'EXISTING': tmp_path,
            'VALID': valid}


CASES = [
    # (tool, arguments, exit status, text expected in the one line)
    ('replay', ['BAG', '--start-offset', '1e300'], 2, '--start-offset'),
    ('replay', ['BAG', '--start-offset', 'nan'], 2, '--start-offset'),
    ('replay', ['BAG', '--start-offset', '-1'], 2, '--start-offset'),
    ('replay', ['BAG', '--deterministic', '--odom-timeout', '-1'], 2, '--odom-timeout'),
    ('replay', ['BAG', '--deterministic', '--odom-timeout', 'nan'], 2, '--odom-timeout'),
    # Exit 1 'odom_timeout_s must be finite and > 0, got 0' (1e-300 s rounds to 0 ns).
    ('replay', ['BAG', '--deterministic', '--odom-timeout', '1e-300'], 2,
     '--odom-timeout must be finite and >= 0.001'),
    ('replay', ['BAG', '--rate', '0'], 2, '--rate'),
    ('replay', ['BAG', '--clock', 'nan'], 2, '--clock'),
    ('replay', ['BAG', '--rate', 'fast'], 2, '--rate'),
    ('replay', ['BAG', '--deterministic', '--config', 'NON_UTF8'], 2, 'latin1.yaml'),
    ('replay', ['BAG', '--deterministic', '--config', 'INVALID'], 2, 'invalid.yaml'),
    ('replay', ['MISSING', '--deterministic'], 1, 'no bag at'),
    # --stats-json: a directory was exit 1 after the whole playback; with --deterministic
    # nothing was written, exit 0.
    ('replay', ['BAG', '--stats-json', 'OUT/no/such.json'], 2, '--stats-json: cannot write'),
    ('replay', ['BAG', '--deterministic', '--stats-json', 'OUT'], 2,
     '--stats-json: the timing of the timed playback'),
    ('analyze', ['BAG', '--config', 'NON_UTF8'], 2, 'latin1.yaml'),
    ('analyze', ['BAG', '--config', 'INVALID'], 2, 'invalid.yaml'),
    ('analyze', ['BAG', '--window', 'nan'], 2, '--window'),
    # The JSON overwrote the timing config, exit 0.
    ('analyze', ['BAG', '--timing-config', 'OUT', '--json', 'OUT'], 2, 'name the same file'),
    # The JSON overwrote the config it was read with, exit 0 (or the bag's metadata.yaml).
    ('analyze', ['BAG', '--config', 'VALID', '--json', 'VALID'], 2, 'names the --config'),
    ('analyze', ['MISSING'], 1, 'no bag at'),
    # 'EXISTING exists; pass --overwrite to replace it', an option it has not, after the
    # whole analysis.
    ('analyze', ['BAG', '--write-recovered', 'EXISTING'], 1, 'exists; name a new folder'),
    ('record', ['/x', '-o', 'OUT', '--config', 'NON_UTF8'], 2, 'latin1.yaml'),
    ('record', ['/x', '-o', 'OUT', '--config', 'INVALID'], 2, 'invalid.yaml'),
    ('record', ['/x', '-o', 'OUT', '--duration', 'nan'], 2, '--duration'),
    ('record', ['/x', '-o', 'OUT', '--storage', 'tape'], 2, '--storage'),
]


@pytest.mark.parametrize('tool, arguments, status, text', CASES,
                         ids=[f'{c[0]} {" ".join(c[1])}' for c in CASES])
def test_cli_error_is_one_line(tmp_path, tool, arguments, status, text):
    files = _files(tmp_path)
    result = run_cli(tool, *[files.get(a, a) for a in arguments], timeout=120)
    lines = result.stderr.splitlines()
    assert result.returncode == status, result.stderr
    assert len(lines) == 1, result.stderr
    assert text in lines[0] and 'error' in lines[0], lines
    assert 'Traceback' not in result.stderr + result.stdout
    if tool == 'record':
        assert not files['OUT'].exists()  # refused before anything was written


@pytest.mark.skipif(not Path('/dev/full').exists(), reason='no /dev/full')
@pytest.mark.parametrize('module, arguments',
                         [('analyze', []), ('replay_cli', ['--deterministic'])])
def test_a_full_standard_output_is_one_line(module, arguments, repo_root):
    # It was ': No space left on device' (naming nothing); a short report failed only in
    # Python's flush at exit: 'Exception ignored ...' and exit 120.
    with open('/dev/full', 'w') as full:
        result = subprocess.run([sys.executable, '-m', f'omni_relay_controller.bags.{module}',
                                 str(DATA), *arguments], stdout=full, stderr=subprocess.PIPE,
                                text=True, timeout=120, cwd=repo_root)
    errors = [line for line in result.stderr.splitlines() if ': error: ' in line]
    assert result.returncode == 1, result.stderr
    assert len(errors) == 1 and errors[0].endswith(
        'error: cannot write to standard output: No space left on device'), result.stderr
    assert 'Traceback' not in result.stderr and 'Exception ignored' not in result.stderr


@pytest.mark.parametrize('tool', ['analyze_bag', 'replay'])
def test_ctrl_c_is_one_line_and_exit_130(tool, monkeypatch, capsys):
    # Ctrl-C during the analysis or the deterministic replay was a KeyboardInterrupt
    # traceback. The work is interrupted where SIGINT lands, as KeyboardInterrupt.
    from omni_relay_controller.bags import analyze, replay_cli

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt
    if tool == 'analyze_bag':
        monkeypatch.setattr(analyze, 'analyze', interrupted)
        status = analyze.main([str(DATA)])
    else:
        monkeypatch.setattr(replay_cli, 'deterministic_replay', interrupted)
        status = replay_cli.main([str(DATA), '--deterministic'])
    assert status == 130
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == f'{tool}: interrupted'
    assert not [line for line in err if 'error' in line or 'Traceback' in line]


def test_an_output_naming_a_file_of_the_bag_is_refused(tmp_path):
    # analyze_bag BAG --json BAG/metadata.yaml replaced the bag's metadata with the report
    # (replay --stats-json with its timing, after the playback).
    bag = tmp_path / 'bag'
    shutil.copytree(DATA, bag)
    before = (bag / 'metadata.yaml').read_bytes()
    for tool, flag in (('analyze', '--json'), ('replay', '--stats-json')):
        result = run_cli(tool, bag, flag, bag / 'metadata.yaml', timeout=120)
        assert result.returncode == 2, result.stderr
        assert result.stderr.count('\n') == 1 and 'names the bag file' in result.stderr
        assert (bag / 'metadata.yaml').read_bytes() == before
