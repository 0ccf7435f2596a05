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

"""colcon builds the package into an install tree that `ros2 run` and ament_index can use.

No apt ROS here: colcon-core + colcon-ros from PyPI build an ament_python package with
nothing more than catkin_pkg (package.xml parsing) and setuptools; ament_package is
not needed. The repository is copied (not linked) into a temporary workspace so that
the build writes nothing into the source tree.
"""

import os
from pathlib import Path
import shutil
import signal
import stat
import subprocess
import sys
import time

import pytest

PACKAGE = 'omni_relay_controller'
# Every console script declared in setup.py; `ros2 run PACKAGE NAME` looks for
# <prefix>/lib/PACKAGE/NAME, which setup.cfg's install_scripts puts there.
EXECUTABLES = ('check_gains', 'simulate', 'compare', 'robustness', 'controller', 'plant',
               'reference', 'sim', 'record', 'replay', 'analyze_bag', 'demo')
_IGNORE = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', 'out',
                                 '__pycache__', '*.pyc', '.pytest_cache', '*.egg-info')


def _sourced_env(install_base: Path) -> dict:
    """Return the environment after `. install/setup.sh` (colcon's own script)."""
    script = f'. "{install_base}/setup.sh" && env -0'
    # A clean environment shows that the setup script alone supplies the paths.
    clean = {'PATH': os.environ['PATH'], 'HOME': os.environ.get('HOME', '/tmp'),
             'ROS_DOMAIN_ID': os.environ['ROS_DOMAIN_ID'],
             'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    out = subprocess.run(['sh', '-c', script], env=clean, check=True,
                         capture_output=True, timeout=60).stdout
    pairs = (item.split('=', 1) for item in out.decode().split('\0') if '=' in item)
    return dict(pairs)


@pytest.fixture(scope='module')
def workspace(tmp_path_factory) -> Path:
    """Build the package with colcon into <ws>/install (once per module); return <ws>."""
    root = Path(__file__).resolve().parent.parent
    ws = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(root, ws / 'src' / PACKAGE, ignore=_IGNORE)
    colcon = Path(sys.executable).parent / 'colcon'
    result = subprocess.run(
        [str(colcon), '--log-base', str(ws / 'log'), 'build',
         '--base-paths', str(ws / 'src'), '--build-base', str(ws / 'build'),
         '--install-base', str(ws / 'install')],
        cwd=ws, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return ws


def test_install_tree_has_executables_share_and_index_marker(workspace):
    prefix = workspace / 'install' / PACKAGE
    for name in EXECUTABLES:
        exe = prefix / 'lib' / PACKAGE / name
        assert exe.is_file(), f'{exe} missing: `ros2 run {PACKAGE} {name}` would fail'
        assert exe.stat().st_mode & stat.S_IXUSR, f'{exe} is not executable'
    share = prefix / 'share' / PACKAGE
    assert (share / 'package.xml').is_file()
    # Every shipped YAML config is installed.
    shipped = sorted(p.name for p in (workspace / 'src' / PACKAGE / 'config').glob('*.yaml'))
    assert shipped and sorted(p.name for p in (share / 'config').glob('*.yaml')) == shipped
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    assert marker.is_file()


def test_ament_index_finds_the_installed_package(workspace):
    env = _sourced_env(workspace / 'install')
    prefix = workspace / 'install' / PACKAGE
    assert env['AMENT_PREFIX_PATH'].split(os.pathsep)[0] == str(prefix)
    # What `ros2 run` does: ament_index -> <prefix>/lib/<package>/<executable>; and the
    # Python packages must come from the install tree, not from the source tree or venv.
    probe = (
        'from ament_index_python.packages import get_package_prefix, '
        'get_package_share_directory\n'
        'import omni_relay_controller.laws.relay, omni_sim_plant.dynamics\n'
        'import omni_msgs_config.params\n'
        f'print(get_package_prefix("{PACKAGE}"))\n'
        f'print(get_package_share_directory("{PACKAGE}"))\n'
        'print(omni_relay_controller.laws.relay.__file__)\n'
        'print(omni_sim_plant.dynamics.__file__)\n'
        'print(omni_msgs_config.params.__file__)\n')
    out = subprocess.run([sys.executable, '-c', probe], env=env, cwd=workspace,
                         capture_output=True, text=True, timeout=60, check=True).stdout
    lines = out.split()
    assert lines[0] == str(prefix)
    assert lines[1] == str(prefix / 'share' / PACKAGE)
    for module_file in lines[2:]:
        assert module_file.startswith(str(prefix / 'lib')), module_file


def test_installed_controller_help(workspace):
    env = _sourced_env(workspace / 'install')
    exe = workspace / 'install' / PACKAGE / 'lib' / PACKAGE / 'controller'
    result = subprocess.run([str(exe), '--help'], env=env, cwd=workspace,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert 'usage' in result.stdout.lower()


def test_installed_controller_starts_and_stops_on_sigint(workspace):
    # What `ros2 run omni_relay_controller controller` runs: the installed script, with
    # the installed share/ config (config_file parameter). Up, then exit 0 on SIGINT.
    env = _sourced_env(workspace / 'install')
    prefix = workspace / 'install' / PACKAGE
    log = workspace / 'controller.log'
    with open(log, 'w') as out:
        proc = subprocess.Popen(
            [str(prefix / 'lib' / PACKAGE / 'controller'), '--ros-args', '-p',
             f'config_file:={prefix / "share" / PACKAGE / "config" / "default.yaml"}'],
            env=env, cwd=workspace, stdout=out, stderr=subprocess.STDOUT,
            start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while 'controller up' not in log.read_text() and proc.poll() is None and \
                time.monotonic() < deadline:
            time.sleep(0.1)
        assert 'controller up' in log.read_text(), log.read_text()[-3000:]
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=30) == 0, log.read_text()[-3000:]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
