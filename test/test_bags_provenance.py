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

"""Tests of the machine provenance of bags (omni_relay_controller/bags/provenance.py)."""

import os
import platform
import subprocess
import sys

from bag_helpers import ROOT
import numpy

from omni_relay_controller.bags import provenance
from omni_relay_controller.bags.deterministic_replay import BIT_EXACT, comparison_mode, TOLERANT
from omni_relay_controller.bags.provenance import (cpu_model, MACHINE_IDENTITY_KEYS,
                                                   machine_info, recorded_machine,
                                                   run_metadata, same_machine)

X86_CPUINFO = '''processor\t: 0
vendor_id\t: AuthenticAMD
model name\t: AMD EPYC 7B13 64-Core Processor
flags\t\t: fpu avx2 fma

processor\t: 1
model name\t: AMD EPYC 7B13 64-Core Processor
'''
ARM_CPUINFO = '''processor\t: 0
BogoMIPS\t: 243.75
Features\t: fp asimd evtstrm
CPU implementer\t: 0x41
CPU part\t: 0xd0c
'''


def test_cpu_model_reads_x86_and_aarch64_cpuinfo():
    assert cpu_model(X86_CPUINFO) == 'AMD EPYC 7B13 64-Core Processor'
    assert cpu_model(ARM_CPUINFO) == 'CPU implementer 0x41 part 0xd0c'
    assert cpu_model('Model\t: Raspberry Pi 4 Model B Rev 1.4\n') == \
        'Raspberry Pi 4 Model B Rev 1.4'
    assert cpu_model('') == (platform.processor() or 'unknown')


def test_machine_info_says_what_numpy_and_the_interpreter_report():
    info = machine_info()
    simd = numpy.show_config(mode='dicts')['SIMD Extensions']
    # numpy leaves 'found' out where it dispatches nothing above its baseline.
    assert info['numpy_simd_found'] == (' '.join(simd.get('found', ())) or 'none')
    assert info['numpy_simd_baseline'] == ' '.join(simd['baseline'])
    assert info['numpy_version'] == numpy.__version__
    assert info['python_version'] == platform.python_version()
    assert info['machine'] == platform.machine()
    assert set(MACHINE_IDENTITY_KEYS) <= set(info)
    assert all(isinstance(v, str) and v for v in info.values()), info
    # Usable from a plain `python -m` (the CI prints it first): no rclpy needed.
    result = subprocess.run([sys.executable, '-c', 'import sys; '
                             'from omni_relay_controller.bags.provenance import machine_info; '
                             'machine_info(); print("rclpy" in sys.modules)'],
                            cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.strip() == 'False', result.stderr


def test_run_metadata_records_the_machine():
    data = run_metadata()
    run = provenance.run_info(data)
    assert recorded_machine(run) == {k: v for k, v in machine_info().items()
                                     if k not in ('package_version', 'git_commit',
                                                  'rosbags_version')}
    assert run['package_version'] and run['git_commit']


def test_same_machine_compares_the_identity_keys_only():
    here = machine_info()
    assert same_machine(dict(here), here)[0]
    assert same_machine({**here, 'rclpy_version': 'other'}, here)[0]  # not an identity key
    other = {**here, 'numpy_simd_found': 'X86_V3 X86_V4'}
    same, why = same_machine(other, here)
    assert not same and 'numpy_simd_found' in why and 'X86_V3 X86_V4' in why
    same, why = same_machine({}, here)
    assert not same and 'no machine provenance' in why
    same, why = same_machine({'cpu_model': here['cpu_model']}, here)
    assert not same and 'does not record' in why


class _FakeBag:
    def __init__(self, run):
        self.run = run


def test_comparison_mode_follows_the_provenance():
    here = {provenance.MACHINE_PREFIX + k: v for k, v in machine_info().items()}
    assert comparison_mode(_FakeBag(here))[0] == BIT_EXACT
    assert comparison_mode(_FakeBag({}))[0] == TOLERANT
    other = {**here, provenance.MACHINE_PREFIX + 'cpu_model': 'another CPU'}
    mode, why = comparison_mode(_FakeBag(other))
    assert mode == TOLERANT and 'another CPU' in why
    assert comparison_mode(_FakeBag(other), bit_exact=True) == (BIT_EXACT,
                                                                '--bit-exact asked for it')


def test_an_installed_copy_reads_the_commit_setup_py_wrote(monkeypatch, tmp_path):
    # An installed copy has no .git next to it: the commit comes from _build_info.
    monkeypatch.setattr(provenance, '_repo_root', lambda: tmp_path)
    monkeypatch.setattr(provenance, 'BUILD_INFO_MODULE', 'fake_build_info')
    (tmp_path / 'fake_build_info.py').write_text("GIT_COMMIT = 'abc123+dirty'\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert provenance.git_commit() == 'abc123+dirty'
    monkeypatch.setattr(provenance, 'BUILD_INFO_MODULE', 'no_such_build_info')
    assert provenance.git_commit() == 'unknown'


def test_no_dispatched_simd_is_none_not_unknown():
    # numpy drops the 'found' key when every dispatched feature is disabled: a subprocess
    # with NPY_DISABLE_CPU_FEATURES covering what this CPU has above numpy's baseline.
    # What this environment disables already stays disabled (a run with them all off).
    found = numpy.show_config(mode='dicts')['SIMD Extensions'].get('found', [])
    disabled = os.environ.get('NPY_DISABLE_CPU_FEATURES', '').split()
    env = {**os.environ, 'NPY_DISABLE_CPU_FEATURES': ' '.join([*disabled, *found])}
    code = ('from omni_relay_controller.bags.provenance import numpy_simd; '
            'print(numpy_simd()["numpy_simd_found"])')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'none'
