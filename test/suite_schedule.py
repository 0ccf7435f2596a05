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


"""The order the suite runs in: its slowest modules first, so no worker ends on a long tail.

``make test`` runs ``pytest -n 3 --dist worksteal``: xdist gives each worker a contiguous
share of the collected items by count (``len // workers``, the rest split again) and, when
one runs dry, moves the last half of the longest queue (by count, not by time) to it. In
file-name order a module of long tests could start near the end of a queue and run alone
while the other workers waited. :func:`order` lays the items out as one block per worker,
each block of exactly the size xdist will hand out: whole modules, slowest first by
:data:`SHARE` (their share of the suite's test time, in per mille), each going to the block
with the least time so far, so every block holds about a third of the time and starts with
its slow modules and ends with quick ones; what is stolen is then the quick tail. A module
stays together and in pytest's order (its fixtures set up once per worker) unless it is
the one that fills a block, whose rest starts another block. A module missing from
:data:`SHARE` (new) counts as 0, among the quickest. Every item still runs: only the order
changes.

:data:`SHARE` was measured from a full ``-n 3`` run (each test's setup + call + teardown,
summed per module; 2026-12-17, load 7). A stale figure only costs time, never a test.
"""

#: Module (file name under test/) -> its share of the suite's test time, per mille.
SHARE = {
    'test_bag_analyze.py': 111.9,
    'test_controller_node.py': 93.2,
    'test_bag_replay.py': 84.9,
    'test_monte_carlo.py': 78.5,
    'test_bag_record.py': 74.4,
    'test_lint.py': 46.5,
    'test_cli_errors.py': 45.3,
    'test_robustness.py': 44.7,
    'test_sim_cli.py': 43.0,
    'test_bags_integrity.py': 42.5,
    'test_warm_cli.py': 34.0,
    'test_system_processes.py': 30.6,
    'test_mujoco_frames.py': 23.4,
    'test_laws.py': 21.8,
    'test_colcon_build.py': 21.2,
    'test_bags_run_config.py': 20.6,
    'test_node_main.py': 15.4,
    'test_cdr_reference.py': 13.3,
    'test_namespaces.py': 10.4,
    'test_simulate_cli.py': 10.2,
    'test_batch_runner.py': 8.5,
    'test_bags_record_failures.py': 7.3,
    'test_plant_node.py': 7.1,
    'test_harness.py': 7.0,
    'test_bags_record_schedule.py': 6.3,
    'test_trajectory_cdr.py': 6.0,
    'test_params_files.py': 5.7,
    'test_bags_jazzy_layout.py': 4.7,
    'test_bag_timing.py': 4.5,
    'test_demo.py': 4.4,
    'test_launch.py': 4.2,
    'test_compare.py': 4.2,
    'test_offline_simulator.py': 3.7,
    'test_timed_run.py': 3.5,
    'test_mujoco_engine.py': 3.5,
    'test_reference_node.py': 3.4,
    'test_layers.py': 3.3,
    'test_reproducibility.py': 3.3,
    'test_tracking.py': 3.2,
    'test_recorded_start.py': 3.2,
    'test_law_conditions.py': 3.1,
    'test_timing_defects.py': 3.1,
    'test_check_gains.py': 2.9,
    'test_bag_tools_without_ros.py': 2.6,
    'test_defects.py': 2.3,
    'test_theorem1.py': 2.1,
    'test_compare_cli.py': 2.0,
    'test_realtime.py': 1.9,
    'test_dynamics.py': 1.9,
    'test_suite_timeout.py': 1.7,
    'test_cdr.py': 1.5,
    'test_copyright.py': 1.4,
    'test_docs_links.py': 1.3,
    'test_odometry_freshness.py': 1.1,
    'test_reference_qos.py': 1.1,
    'test_bags_cli_errors.py': 0.9,
    'test_conversions.py': 0.9,
    'test_plant_core.py': 0.7,
    'test_in_process.py': 0.7,
    'test_bags_provenance.py': 0.5,
    'test_ros_parameters.py': 0.5,
    'test_traction.py': 0.4,
    'test_slack_work.py': 0.3,
    'test_params.py': 0.3,
    'test_trajectory.py': 0.3,
    'test_reference_intake.py': 0.3,
    'test_references.py': 0.2,
    'test_control_step.py': 0.2,
    'test_wheels.py': 0.2,
    'test_bags_rosbags_adapter.py': 0.2,
    'test_law_gate.py': 0.2,
    'test_ros_env.py': 0.2,
    'test_clock_offset.py': 0.1,
    'test_control_cycle.py': 0.1,
    'test_tick_statistics.py': 0.0,
    'test_numerics.py': 0.0,
    'test_startup.py': 0.0,
    'test_rclpy_adapter.py': 0.0,
    'test_laws_relay.py': 0.0,
    'test_controller_settings.py': 0.0,
    'test_metrics.py': 0.0,
    'test_markers.py': 0.0,
    'test_theorem1_feedforward.py': 0.0,
    'test_zero_on_error.py': 0.0,
    'test_reference_start.py': 0.0,
    'test_compare_report.py': 0.0,
    'test_once_per_cause.py': 0.0,
}


def _name(item) -> str:
    return item.nodeid.split('::')[0].rsplit('/', 1)[-1]


def order(items, workers: int = 1):
    """Return ``items`` in one block per worker (see above); slowest modules first if 1."""
    modules = {}
    for item in items:
        modules.setdefault(_name(item), []).append(item)
    ranked = sorted(modules, key=lambda name: -SHARE.get(name, 0.0))
    if workers <= 1:
        return [item for name in ranked for item in modules[name]]
    sizes, rest = [], len(items)
    for k in range(workers):  # what xdist's worksteal scheduler hands out, in turn
        sizes.append(rest // (workers - k))
        rest -= sizes[-1]
    blocks = [[] for _ in sizes]
    time = [0.0] * workers
    for name in ranked:
        pending = modules[name]
        per_item = SHARE.get(name, 0.0) / len(pending)
        while pending:
            k = min((k for k in range(workers) if len(blocks[k]) < sizes[k]),
                    key=lambda k: time[k])
            room = sizes[k] - len(blocks[k])
            taken, pending = pending[:room], pending[room:]
            blocks[k].extend(taken)
            time[k] += per_item * len(taken)
    return [item for block in blocks for item in block]
