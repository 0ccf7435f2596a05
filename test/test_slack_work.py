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

"""SlackWork on synthetic times: work waits for the next command, never for one that is gone.

The expected runs are derived by hand from the rule (2 ms period, patience 3 periods =
6 ms): submitted while a command came within 6 ms -> run at the next command; otherwise
-> at once; pending for more than 6 ms at a tick -> run then. And the plant node in real
time publishes its visualization right after a command's receipt, not on its timer.
"""

import pytest

from omni_sim_plant.slack_work import SlackWork

MS = 1_000_000


def _recorder():
    runs = []

    def work(name):
        return lambda: runs.append(name)
    return runs, work


def test_work_runs_at_once_until_commands_flow():
    slack = SlackWork(2 * MS)
    runs, work = _recorder()
    assert slack.submit(work('a'), 0) is True  # no command ever: lockstep, controller off
    assert runs == ['a']
    slack.command(10 * MS)
    assert slack.submit(work('b'), 11 * MS) is False  # 1 ms after a command: waits
    assert runs == ['a'] and slack.pending == 1
    slack.command(12 * MS)
    assert runs == ['a', 'b'] and slack.pending == 0
    assert (slack.run_at_once, slack.deferred) == (1, 1)


def test_commands_gone_for_longer_than_the_patience_run_work_at_once():
    slack = SlackWork(2 * MS)
    runs, work = _recorder()
    slack.command(0)
    assert slack.submit(work('within'), 6 * MS) is False  # exactly 3 periods: flowing
    assert slack.submit(work('gone'), 6 * MS + 1) is True  # past them: not flowing
    assert runs == ['gone']
    # A command before the submission time (clock going back) is not taken as flowing.
    slack2 = SlackWork(2 * MS)
    slack2.command(10 * MS)
    assert slack2.submit(work('back'), 9 * MS) is True


def test_pending_work_no_command_came_for_runs_at_a_tick():
    slack = SlackWork(2 * MS)
    runs, work = _recorder()
    slack.command(0)
    slack.submit(work('x'), 1 * MS)
    slack.tick(7 * MS)  # pending 6 ms: not yet (more than the patience is needed)
    assert runs == []
    slack.tick(7 * MS + 1)
    assert runs == ['x'] and slack.pending == 0
    slack.command(8 * MS)  # nothing runs twice
    assert runs == ['x']


def test_the_same_work_submitted_twice_runs_once_in_order():
    slack = SlackWork(2 * MS)
    runs, work = _recorder()
    a, b = work('a'), work('b')
    slack.command(0)
    for when, item in ((1, a), (2, b), (3, a)):
        slack.submit(item, when * 100_000)
    slack.command(2 * MS)
    assert runs == ['a', 'b']


def test_work_submitting_work_waits_for_the_next_command():
    slack = SlackWork(2 * MS)
    runs = []

    def first():
        runs.append('first')
        slack.submit(second, 2 * MS)

    def second():
        runs.append('second')
    slack.command(0)
    slack.submit(first, 1 * MS)
    slack.command(2 * MS)
    assert runs == ['first']
    slack.command(4 * MS)
    assert runs == ['first', 'second']


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        SlackWork(0)
    with pytest.raises(ValueError):
        SlackWork(2 * MS, patience_periods=0)


def test_the_realtime_plant_publishes_its_visualization_after_a_command(context):
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message

    from omni_msgs_config import contract
    from omni_msgs_config.ros import conversions
    from omni_sim_plant.plant_node import PlantNode

    plant = PlantNode(context=context, parameter_overrides=[
        Parameter('time_mode', value='realtime')])
    try:
        now = [0]
        plant._wall_ns = lambda: now[0]  # a synthetic clock: no wall time in the test
        published = []
        plant.publish_visualization = lambda: published.append(now[0])
        plant.run_in_slack(plant.publish_visualization)
        assert published == [0]  # no command yet: at once
        command = serialize_message(conversions.torques_to_joint_state(
            0, (0.1, 0.2, 0.3), contract.DEFAULT_WHEEL_NAMES))
        now[0] = 5 * MS
        plant._on_command(command)
        now[0] = 6 * MS
        plant.run_in_slack(plant.publish_visualization)  # 1 ms after it: waits
        assert published == [0]
        now[0] = 6 * MS + 500_000
        plant._on_command(command)  # the next command's receipt: published now
        assert published == [0, 6 * MS + 500_000]
        assert plant.last_torques == (0.1, 0.2, 0.3)
    finally:
        plant.destroy_node()


@pytest.mark.parametrize('time_mode', ['realtime', 'lockstep'])
def test_sim_gives_the_reference_the_plants_slack_in_real_time_only(context, time_mode):
    from omni_sim_plant.in_process import InProcessNodes

    nodes = InProcessNodes({'plant': {'time_mode': time_mode}}, context=context)
    try:
        expected = nodes.plant.run_in_slack if time_mode == 'realtime' else None
        assert nodes.reference.run_in_slack == expected
    finally:
        nodes.close()
