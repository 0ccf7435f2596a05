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

"""Entry points of the simulated robot's executables (setup.py's console_scripts).

Each imports its module only when called, through ``omni_msgs_config.ros.startup.run_main``,
so that Ctrl-C during the imports is one line and exit 130.
"""

from omni_msgs_config.ros.startup import run_main

#: Executable name -> the module whose ``main()`` it runs.
MODULES = {
    'simulate': 'omni_sim_plant.simulate_cli',
    'compare': 'omni_sim_plant.compare_cli',
    'robustness': 'omni_sim_plant.robustness',
    'plant': 'omni_sim_plant.plant_node',
    'reference': 'omni_sim_plant.reference_node',
    'demo': 'omni_sim_plant.demo',
    'sim': 'omni_sim_plant.sim_cli',
}


def simulate() -> int:
    """Run ``simulate`` (offline runs and the Monte Carlo)."""
    return run_main('simulate', MODULES['simulate'])


def compare() -> int:
    """Run ``compare`` (every law on the scenario matrix)."""
    return run_main('compare', MODULES['compare'])


def robustness() -> int:
    """Run ``robustness`` (the robustness map)."""
    return run_main('robustness', MODULES['robustness'])


def plant() -> int:
    """Run the plant node."""
    return run_main('plant', MODULES['plant'])


def reference() -> int:
    """Run the reference node."""
    return run_main('reference', MODULES['reference'])


def demo() -> int:
    """Run ``demo`` (the three nodes in lockstep against the offline simulator)."""
    return run_main('demo', MODULES['demo'])


def sim() -> int:
    """Run ``sim`` (the three nodes in one process)."""
    return run_main('sim', MODULES['sim'])
