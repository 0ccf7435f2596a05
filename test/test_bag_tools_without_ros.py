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

"""``analyze_bag`` and ``replay --deterministic`` run without ROS: no rclpy, no message package.

Both read a bag with rosbags and decode with the pure ``omni_msgs_config.decoding``, so
they work on a machine without a ROS installation. The check runs both entry points on
the regression bag in a fresh interpreter and then lists what ``sys.modules`` holds: a
static import test (test_layers.py) cannot see an import made through a function at run
time, this can.
"""

import json
import os
import subprocess
import sys

from bag_helpers import ROOT

BAG = ROOT / 'test' / 'data' / 'section4_lockstep'

#: Runs both tools through their console-script entry points, then prints the loaded
#: modules that belong to ROS (the roots of test_layers.ROS_ROOTS and the interface
#: packages' suffixes) as JSON on the last line.
SCRIPT = '''
import contextlib, io, json, sys
from omni_relay_controller import executables
codes = []
with contextlib.redirect_stdout(io.StringIO()):
    sys.argv = ['analyze_bag', {bag!r}]
    codes.append(executables.analyze_bag())
    sys.argv = ['replay', {bag!r}, '--deterministic']
    codes.append(executables.replay())
ros = sorted(name for name in sys.modules
             if name.split('.')[0] in {roots!r}
             or name.split('.')[0].startswith('rosidl')
             or name.split('.')[0].endswith(('_msgs', '_interfaces', '_srvs')))
print(json.dumps({{'codes': codes, 'ros': ros}}))
'''

ROOTS = ('rclpy', 'rcl_interfaces', 'builtin_interfaces', 'launch', 'launch_ros',
         'ament_index_python', 'rosbag2_py', 'tf2_ros', 'message_filters', 'rpyutils')


def test_analyze_bag_and_deterministic_replay_load_no_ros_module():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    done = subprocess.run([sys.executable, '-c', SCRIPT.format(bag=str(BAG), roots=ROOTS)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result['codes'] == [0, 0], done.stderr  # both ran to the end on the bag
    assert result['ros'] == [], f'{len(result["ros"])} ROS modules loaded: {result["ros"][:10]}'
