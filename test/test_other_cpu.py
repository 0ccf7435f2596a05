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


"""Tests of test/other_cpu: the emulated CPU moves numpy's results, and only as a CPU would.

Each check runs in a fresh interpreter with the folder on PYTHONPATH, as
``make test-other-cpu`` runs the suite; the expected values are this machine's libm.
"""

import json
import os
from pathlib import Path
import subprocess
import sys

FOLDER = Path(__file__).resolve().parent / 'other_cpu'

PROBE = '''
import json, math
import numpy as np
from omni_msgs_config.numerics import ARRAY
x = np.linspace(0.1, 3.0, 200)
print(json.dumps({
    'moved': int((np.sin(x) != np.array([math.sin(v) for v in x])).sum()),
    'ulps': float(np.max(np.abs(np.sin(x) - np.array([math.sin(v) for v in x]))
                         / np.spacing(np.abs(np.sin(x))))),
    'repeatable': bool((np.sin(x) == np.sin(x.copy())).all()),
    'array_namespace': bool((ARRAY.cos(x) == np.cos(x)).all()
                            and (ARRAY.cos(x) != np.array([math.cos(v) for v in x])).any()),
    'exact': [float(np.sin(0.0)), float(np.cos(0.0)), float(np.exp(0.0)),
              float(np.arctan2(0.0, 1.0))],
    'scalar': type(np.sin(0.5)).__name__,
    'math_untouched': type(math.sin).__name__ == 'builtin_function_or_method',
    'ufunc': isinstance(np.sin, np.ufunc),
}))
'''


def _probe(with_folder: bool) -> dict:
    env = dict(os.environ)
    # make test-other-cpu has the folder on PYTHONPATH already: taken out, then put first.
    inherited = [p for p in env.get('PYTHONPATH', '').split(os.pathsep)
                 if p and Path(p).resolve() != FOLDER]
    env['PYTHONPATH'] = os.pathsep.join(
        [*([str(FOLDER)] if with_folder else []), str(FOLDER.parent.parent), *inherited])
    out = subprocess.run([sys.executable, '-c', PROBE], env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_the_emulated_cpu_moves_numpy_by_one_ulp_repeatably_and_keeps_exact_results():
    other = _probe(with_folder=True)
    # A hash picks the direction: about half up, half down, none left where it was.
    assert other['moved'] == 200
    assert other['ulps'] <= 1.0
    assert other['repeatable'] and other['array_namespace']
    assert other['exact'] == [0.0, 1.0, 1.0, 0.0]
    assert other['scalar'] == 'float64' and other['math_untouched'] and not other['ufunc']


def test_without_the_folder_numpy_is_left_alone():
    # Whether numpy's sin equals glibc's without it depends on the CPU: not asserted.
    here = _probe(with_folder=False)
    assert here['ufunc'] and here['repeatable'] and here['math_untouched']
