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

"""Entry points of the controller side's executables (setup.py's console_scripts).

Each imports its module only when called, through ``omni_msgs_config.ros.startup.run_main``,
so that Ctrl-C during the imports is one line and exit 130.
"""

from omni_msgs_config.ros.startup import run_main

#: Executable name -> the module whose ``main()`` it runs.
MODULES = {
    'check_gains': 'omni_relay_controller.check_gains',
    'controller': 'omni_relay_controller.controller_node',
    'record': 'omni_relay_controller.bags.record',
    'replay': 'omni_relay_controller.bags.replay_cli',
    'analyze_bag': 'omni_relay_controller.bags.analyze',
}


def check_gains() -> int:
    """Run ``check_gains`` (Theorem 1 and each law's condition)."""
    return run_main('check_gains', MODULES['check_gains'])


def controller() -> int:
    """Run the controller node."""
    return run_main('controller', MODULES['controller'])


def record() -> int:
    """Run ``record`` (bags of the contract topics)."""
    return run_main('record', MODULES['record'])


def replay() -> int:
    """Run ``replay`` (timed playback, deterministic check)."""
    return run_main('replay', MODULES['replay'])


def analyze_bag() -> int:
    """Run ``analyze_bag`` (metrics of a recorded run)."""
    return run_main('analyze_bag', MODULES['analyze_bag'])
