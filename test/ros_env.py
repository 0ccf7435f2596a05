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

"""Keep DDS traffic of tests and benchmarks on this machine, in a domain of their own.

:func:`claim_ros_domain` locks a ROS_DOMAIN_ID that no other process on this machine
holds (one lock file per domain, released when the process ends) and exports it with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, so that two test runs, or a test run and a
benchmark, never hear each other. Call it before any rclpy Context is initialised;
subprocesses inherit both variables. No rclpy import here.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import tempfile

LOCK_DIR = Path(tempfile.gettempdir()) / 'omni_relay_controller_domains'
_held = None


def claim_ros_domain(highest_first: bool = False) -> int:
    """Lock a free ROS_DOMAIN_ID in 1..100 for this process and export it; return it.

    Tests take from 1 up and benchmarks from 100 down, so both rarely probe each
    other's locks. A second call in the same process returns the domain already held.
    """
    global _held
    if _held is not None:
        return int(os.environ['ROS_DOMAIN_ID'])
    LOCK_DIR.mkdir(exist_ok=True)
    domains = range(100, 0, -1) if highest_first else range(1, 101)
    for domain in domains:
        handle = open(LOCK_DIR / f'{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _held = handle
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        return domain
    raise RuntimeError('no free ROS_DOMAIN_ID in 1..100 on this machine')
