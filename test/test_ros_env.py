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

"""Tests of ros_env: two processes never get the same domain."""

import os
import subprocess
import sys

from ros_env import claim_ros_domain

SNIPPET = ('import sys; sys.path.insert(0, {root!r}); '
           'from ros_env import claim_ros_domain; '
           'print(claim_ros_domain({highest!r}), flush=True); sys.stdin.read()')


def test_this_run_holds_its_domain(repo_root):
    # conftest claimed one at start-up; a second call returns the same one.
    assert claim_ros_domain() == int(os.environ['ROS_DOMAIN_ID'])
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_concurrent_processes_get_different_domains(repo_root):
    # Two more processes that hold their locks at the same time as this one: three
    # distinct domains (the lock is per domain, exclusive).
    procs = [subprocess.Popen([sys.executable, '-c', SNIPPET.format(root=str(repo_root / 'test'),
                                                                    highest=False)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              env={k: v for k, v in os.environ.items()
                                   if k != 'ROS_DOMAIN_ID'})
             for _ in range(2)]
    try:
        domains = [int(p.stdout.readline()) for p in procs]
    finally:
        for p in procs:
            p.stdin.close()
            p.wait(timeout=30)
    assert len({*domains, int(os.environ['ROS_DOMAIN_ID'])}) == 3
