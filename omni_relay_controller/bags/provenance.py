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

"""The run a bag records: package version, git commit, config, command (``custom_data``).

Also the machine it ran on (:func:`machine_info`: CPU model, the SIMD level numpy
dispatches to, numpy/Python/libc/rclpy/rosbags versions; plain Python, no rclpy import,
so that other tools can print it: ``python -m omni_relay_controller.bags.provenance``),
and the config of a run for the tools that re-run or analyse it: ``--config`` (checked,
a usage error when invalid) or the YAML stored in the bag.
"""

from __future__ import annotations

import functools
import importlib.metadata
from pathlib import Path
import platform
import re
import subprocess
import sys
import time
from typing import Sequence

import numpy
import yaml

from omni_msgs_config.params import Config, ConfigError, drop_retired, load_config
from omni_relay_controller.bags.errors import BagError, one_line, UsageError

#: Prefix of this package's keys in the bag's ``custom_data``.
CUSTOM_PREFIX = 'omni_relay_controller.'
#: Name of the MCAP metadata record that repeats custom_data at the start of the file,
#: so that a bag whose recorder was killed (no metadata.yaml) still says what run it is.
RUN_RECORD = 'omni_relay_controller.run'
#: Prefix, after :data:`CUSTOM_PREFIX`, of the :func:`machine_info` entries of a bag.
MACHINE_PREFIX = 'machine.'
#: The :func:`machine_info` keys that must be equal for two machines to compute the same
#: bits (see :func:`same_machine`): the CPU (numpy picks its SIMD kernels and glibc its
#: libm variants by it), numpy's SIMD dispatch, and the versions of numpy, Python and
#: the C library (libm's sin/cos/atan2).
MACHINE_IDENTITY_KEYS = ('cpu_model', 'machine', 'numpy_simd_found', 'numpy_version',
                         'python_version', 'libc')
#: Written into the wheel at build time by setup.py (git-ignored): the commit of the
#: checkout it was built from.
BUILD_INFO_MODULE = 'omni_relay_controller._build_info'


def _repo_root() -> Path:
    return Path(__file__).resolve().parents[2]


def package_version() -> str:
    """Installed distribution version, else the source tree's package.xml version."""
    try:
        return importlib.metadata.version('omni_relay_controller')
    except importlib.metadata.PackageNotFoundError:
        pass
    try:
        text = (_repo_root() / 'package.xml').read_text(encoding='utf-8')
    except OSError:
        return 'unknown'
    match = re.search(r'<version>([^<]+)</version>', text)
    return match.group(1).strip() if match else 'unknown'


def git_commit() -> str:
    """Commit of the source tree this module runs from, ``+dirty`` if modified.

    An installed copy (its directory is not a git work tree of this package) gives the
    commit setup.py wrote into it at build time (:data:`BUILD_INFO_MODULE`), else
    ``unknown``, as when git is unavailable.
    """
    root = _repo_root()
    if not (root / '.git').exists():
        return _built_commit()
    return _tree_commit(root)


# Asked once per process and tree: the code this process runs is what it imported, and two
# git processes per call were ~6 ms of CPU for each bag a tool or test analyses.
@functools.lru_cache(maxsize=None)
def _tree_commit(root: Path) -> str:
    try:
        commit = subprocess.run(['git', '-C', str(root), 'rev-parse', 'HEAD'],
                                capture_output=True, text=True, timeout=5, check=True)
        dirty = subprocess.run(['git', '-C', str(root), 'status', '--porcelain',
                                '--untracked-files=no'], capture_output=True, text=True,
                               timeout=5, check=True)
    except (OSError, subprocess.SubprocessError):
        return 'unknown'
    return commit.stdout.strip() + ('+dirty' if dirty.stdout.strip() else '')


def _built_commit() -> str:
    try:
        commit = importlib.import_module(BUILD_INFO_MODULE).GIT_COMMIT
    except (ImportError, AttributeError):
        return 'unknown'
    return commit if isinstance(commit, str) and commit else 'unknown'


def _version(distribution: str) -> str:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return 'unknown'


def cpu_model(cpuinfo: str | None = None) -> str:
    """Name the CPU as /proc/cpuinfo does (``platform.processor()`` without it).

    Its ``model name`` (x86), else ``Model`` / ``Hardware`` or ``CPU implementer`` /
    ``CPU part`` (aarch64). ``cpuinfo``: the text of /proc/cpuinfo (read when None).
    """
    if cpuinfo is None:
        try:
            cpuinfo = Path('/proc/cpuinfo').read_text(encoding='utf-8', errors='replace')
        except OSError:
            cpuinfo = ''
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        key, sep, value = line.partition(':')
        if sep and key.strip() not in fields:
            fields[key.strip()] = value.strip()
    for key in ('model name', 'Model', 'Hardware'):
        if fields.get(key):
            return fields[key]
    if fields.get('CPU implementer') or fields.get('CPU part'):
        return (f'CPU implementer {fields.get("CPU implementer", "?")} part '
                f'{fields.get("CPU part", "?")}')
    return platform.processor() or 'unknown'


def numpy_simd() -> dict[str, str]:
    """SIMD extensions numpy was built for and found here (``numpy.show_config``).

    ``baseline`` (always used), ``found`` (dispatched to at run time) and ``not found``,
    each a space-separated list; ``unknown`` where numpy does not say (numpy < 2).
    """
    out = {'numpy_simd_baseline': 'unknown', 'numpy_simd_found': 'unknown',
           'numpy_simd_not_found': 'unknown'}
    try:
        simd = numpy.show_config(mode='dicts')['SIMD Extensions']
    except Exception:  # noqa: B902 - numpy < 2 has no mode='dicts'; any failure: unknown
        return out
    for key, name in (('baseline', 'numpy_simd_baseline'), ('found', 'numpy_simd_found'),
                      ('not found', 'numpy_simd_not_found')):
        # numpy leaves a key out when its list is empty (e.g. found, with every dispatched
        # feature disabled by NPY_DISABLE_CPU_FEATURES): that is none, not unknown.
        value = simd.get(key, ()) if isinstance(simd, dict) else None
        if isinstance(value, (list, tuple)):
            out[name] = ' '.join(map(str, value)) or 'none'
    return out


def machine_info() -> dict[str, str]:
    """Describe the machine a run is recorded or replayed on (every value a string).

    Keys: ``cpu_model`` (:func:`cpu_model`), ``machine`` (``platform.machine()``,
    e.g. x86_64, aarch64), ``numpy_simd_baseline`` / ``numpy_simd_found`` /
    ``numpy_simd_not_found`` (:func:`numpy_simd`), ``numpy_version``,
    ``python_version``, ``libc`` (e.g. ``glibc 2.36``), ``rclpy_version``,
    ``rosbags_version``, ``package_version``, ``git_commit``. Plain Python: no rclpy
    import, no side effect but reading /proc/cpuinfo and asking git.
    """
    libc = ' '.join(part for part in platform.libc_ver() if part) or 'unknown'
    return {'cpu_model': cpu_model(), 'machine': platform.machine() or 'unknown',
            **numpy_simd(), 'numpy_version': numpy.__version__,
            'python_version': platform.python_version(), 'libc': libc,
            'rclpy_version': _version('rclpy'), 'rosbags_version': _version('rosbags'),
            'package_version': package_version(), 'git_commit': git_commit()}


def recorded_machine(run: dict[str, str]) -> dict[str, str]:
    """Return the :func:`machine_info` a bag recorded (``run``: ``Bag.run``); {} if none."""
    return {key[len(MACHINE_PREFIX):]: value for key, value in run.items()
            if key.startswith(MACHINE_PREFIX)}


def same_machine(recorded: dict[str, str], here: dict[str, str]) -> tuple[bool, str]:
    """Tell whether two :func:`machine_info` dicts compute the same bits, and why (one line).

    Equal when every :data:`MACHINE_IDENTITY_KEYS` entry is present in ``recorded`` and
    equal in both (a bag without machine provenance is never the same machine).
    """
    if not recorded:
        return False, 'the bag records no machine provenance'
    missing = [key for key in MACHINE_IDENTITY_KEYS if key not in recorded]
    if missing:
        return False, f'the bag does not record {", ".join(missing)}'
    differ = [f'{key} {recorded[key]!r} (recorded) vs {here.get(key)!r} (here)'
              for key in MACHINE_IDENTITY_KEYS if recorded[key] != here.get(key)]
    if differ:
        return False, 'the machine differs: ' + '; '.join(differ)
    return True, 'the recording machine matches this one (' + ', '.join(
        f'{key} {recorded[key]}' for key in MACHINE_IDENTITY_KEYS[:3]) + ')'


def describe_machine(info: dict[str, str]) -> str:
    """One line: CPU, SIMD found, numpy/Python/libc versions (what decides the bits)."""
    if not info:
        return 'unknown (no machine provenance)'
    return (f'{info.get("cpu_model", "?")} ({info.get("machine", "?")}), numpy SIMD found '
            f'{info.get("numpy_simd_found", "?")}, numpy {info.get("numpy_version", "?")}, '
            f'Python {info.get("python_version", "?")}, {info.get("libc", "?")}')


def load_config_file(path):
    """Load and check a ``--config`` file; any problem is a one-line :class:`UsageError`.

    Missing, unreadable, not UTF-8, not YAML, or a value that breaks a rule
    (``omni_msgs_config.params.load_config``).
    """
    try:
        return load_config(path)
    except ConfigError as error:
        raise UsageError(one_line(error)) from None
    except (OSError, UnicodeError, ValueError) as error:
        raise UsageError(f'config {path}: {one_line(error)}') from None


def run_metadata(config_path: str | None = None, command: Sequence[str] | None = None
                 ) -> dict[str, str]:
    """``custom_data`` entries that record the run (all strings, as metadata v9 wants).

    The machine (:func:`machine_info`, keys ``machine.*``) is stored; the config is
    checked (:func:`load_config_file`) and stored as its YAML text (so the bag is
    self-contained) with its path.
    """
    machine = machine_info()
    data = {
        'package_version': machine['package_version'],
        'git_commit': machine['git_commit'],
        'rosbags_version': machine['rosbags_version'],
        'recorded_at_unix_ns': str(time.time_ns()),
        **{MACHINE_PREFIX + key: value for key, value in machine.items()
           if key not in ('package_version', 'git_commit', 'rosbags_version')},
    }
    if command is not None:
        data['command'] = ' '.join(command)
    if config_path is not None:
        load_config_file(config_path)
        try:
            data['config_yaml'] = Path(config_path).read_bytes().decode('utf-8')
        except (OSError, UnicodeError) as error:
            raise UsageError(f'cannot read config {config_path}: {one_line(error)}') from None
        data['config_path'] = str(Path(config_path).resolve())
    return {CUSTOM_PREFIX + key: value for key, value in data.items()}


def run_info(custom_data: dict | None) -> dict[str, str]:
    """Return this package's entries of a bag's ``custom_data``, without the prefix."""
    return {key[len(CUSTOM_PREFIX):]: value for key, value in (custom_data or {}).items()
            if key.startswith(CUSTOM_PREFIX)}


def config_of(bag, config_path=None, *, default_fallback: bool = False, warn=None):
    """Load the run's config: ``config_path`` if given, else the YAML stored in the bag.

    An invalid ``config_path`` is a usage error (exit 2); an invalid config inside the
    bag is a data error (1). A bag without a config asks for ``--config`` (also 2), or
    with ``default_fallback`` gives the package default config (``Config()``, what the
    nodes and ``simulate`` use without a config file) after one line to ``warn``.
    """
    if config_path is not None:
        return load_config_file(config_path)
    text = bag.run.get('config_yaml')
    if text is None:
        if not default_fallback:
            raise UsageError(f'{bag.path}: no config in the bag metadata; pass --config')
        if warn is not None:
            warn(f'{bag.path}: no config in the bag metadata; using the package default '
                 'config (pass --config to choose one)')
        return Config()
    try:
        # Recorded before a key was retired (law.control_rate): read the rest.
        return Config.from_mapping(drop_retired(yaml.safe_load(text))[0])
    except (ConfigError, yaml.YAMLError, TypeError, AttributeError) as error:
        raise BagError(f'{bag.path}: config in the bag metadata is invalid: '
                       f'{one_line(error)}') from None


if __name__ == '__main__':
    for _key, _value in machine_info().items():
        print(f'{_key}: {_value}')
    sys.exit(0)
