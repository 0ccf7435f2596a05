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

"""Lint gates: flake8 with ament_flake8's settings and pep257 docstrings with ament's ignores.

setup.cfg carries ament_flake8's configuration (max line 99, its extend-ignore list).
The docstring check uses pydocstyle's pep257 convention minus ament_pep257's ignore
list (D100-D107, D203, D212, D404). Note: the `ament_pep257` CLI passes that list as
`--ignore`, which re-enables every code outside it, notably D213 (summary on the second
line); this repository follows D212's opposite (summary on the first line), which
`ament_flake8` + flake8-docstrings accept, so D213 is not enforced here.
"""

from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
TARGETS = ('omni_relay_controller', 'omni_sim_plant', 'omni_msgs_config', 'test', 'bench',
           'launch', 'setup.py')
AMENT_PEP257_IGNORE = ('D100', 'D101', 'D102', 'D103', 'D104', 'D105', 'D106', 'D107',
                       'D203', 'D212', 'D404')
# A file that breaks one pycodestyle rule (E501), one pyflakes rule (F401) and one
# pep257 rule (D401): proves the checkers below are live, so the gates can fail.
_BAD_SOURCE = '"""Module."""\n\nimport os\n\n\ndef f():\n    """Returns one."""\n' \
    '    return 1  # ' + 'x' * 90 + '\n'


def _flake8(paths, cwd):
    return subprocess.run([sys.executable, '-m', 'flake8', *paths], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


#: ``python -m pydocstyle`` with its debug records off: its command line sets its logger to
#: DEBUG and lets the handlers drop what is below WARNING, so the parser built a log record
#: for every token, two thirds of its CPU time (10.2 s -> 3.5 s on this repository,
#: measured). The output without --debug or --verbose is the same: only warnings and the
#: violations, which it writes to stdout itself.
_PYDOCSTYLE = ('import logging; logging.disable(logging.INFO); '
               'from pydocstyle.cli import main; main()')


def _pydocstyle(paths, cwd):
    return subprocess.run(
        [sys.executable, '-c', _PYDOCSTYLE, '--convention=pep257',
         '--add-ignore=' + ','.join(AMENT_PEP257_IGNORE), '--match=.*\\.py',
         '--match-dir=[^\\._].*', *paths],
        cwd=cwd, capture_output=True, text=True, timeout=300)


def _existing(paths):
    return [p for p in paths if (ROOT / p).exists()]


def test_checkers_catch_a_known_bad_file(tmp_path):
    (tmp_path / 'setup.cfg').write_text((ROOT / 'setup.cfg').read_text())
    (tmp_path / 'bad.py').write_text(_BAD_SOURCE)
    flake8_out = _flake8(['bad.py'], tmp_path).stdout
    for code in ('E501', 'F401', 'D401'):
        assert code in flake8_out, flake8_out
    pep257 = _pydocstyle(['bad.py'], tmp_path)
    assert pep257.returncode != 0 and 'D401' in pep257.stdout + pep257.stderr


@pytest.mark.parametrize('checker', [_flake8, _pydocstyle], ids=['flake8', 'pep257'])
def test_repository_is_clean(checker):
    result = checker(_existing(TARGETS), ROOT)
    report = (result.stdout + result.stderr).strip()
    assert result.returncode == 0, report[-6000:]
