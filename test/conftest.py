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

"""Test-wide settings: DDS traffic stays on this machine and in a domain of its own.

Every pytest run takes a ROS_DOMAIN_ID that no other run on this machine holds (an
exclusive lock file per domain), and sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
before anything imports rclpy. Subprocesses started by tests inherit both.

Where PYTHONDONTWRITEBYTECODE is set (this sandbox, some CI images), each of the suite's
hundreds of subprocesses compiled every module it imported again, ours and the venv's: about
0.2 s of CPU per process (0.73 s -> 0.54 s for importing simulate_cli and analyze_bag,
measured). The run compiles them once into a cache outside the tree and the venv instead
(PYTHONPYCACHEPREFIX); the code that runs is the same.
"""

import os
from pathlib import Path
import sys
import tempfile

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ros_env import claim_ros_domain  # noqa: E402 (after the path)

claim_ros_domain()
os.environ.setdefault('MPLBACKEND', 'Agg')
if os.environ.pop('PYTHONDONTWRITEBYTECODE', None) is not None:
    os.environ.setdefault('PYTHONPYCACHEPREFIX', os.path.join(
        tempfile.gettempdir(), f'omni_relay_controller_pycache_{os.getuid()}'))
    sys.dont_write_bytecode = False
    sys.pycache_prefix = os.environ['PYTHONPYCACHEPREFIX']


@pytest.fixture
def context():
    """Yield a private, initialised rclpy Context; shut it down after the test."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    yield ctx
    rclpy.shutdown(context=ctx)


@pytest.fixture
def repo_root() -> Path:
    """Return the repository root (configs, bench scripts)."""
    return ROOT
