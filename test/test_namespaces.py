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

"""Two robots in /robot1 and /robot2, one domain, side by side without hearing each other.

Each robot is a plant, a controller and a reference, started with
`--ros-args -r __ns:=/robotN` and different references and initial errors, in real
time (lockstep would have both plants publish the global /clock). The listener checks
the graph (every topic of the contract is namespaced, none is left global) and that
each controller's engaged commands carry only its own plant's odometry stamps: the
plants stamp odometry with their own wall clocks, so the two stamp sets are disjoint
and a command answering the other robot's odometry would show.
"""

from pathlib import Path
import sys
import time

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'bench'))
import common  # noqa: E402, I100  (bench/common.py: node launcher, monitor)

from omni_msgs_config import contract, decoding  # noqa: E402
from omni_msgs_config.ros import qos  # noqa: E402

RATE = 100.0  # Hz: six node processes share two cores with the listener
ROBOTS = {
    '/robot1': {'reference.radius': 0.5, 'simulation.initial_error': [0.3, -0.2, 0.3]},
    '/robot2': {'reference.radius': 1.0, 'simulation.initial_error': [-0.4, 0.1, -0.2]},
}
#: Engaged answers each controller must give: the run lasts until both have them (a
#: count, not a wall-clock span, so that a busy machine only makes the run longer).
ENGAGED_ANSWERS = 100
# A deep history, so that the listener (sharing the cores) records every sample.
LISTENER_QOS = type(qos.CONTROL_QOS)(
    depth=10000, history=qos.CONTROL_QOS.history,
    reliability=qos.CONTROL_QOS.reliability, durability=qos.CONTROL_QOS.durability)


@pytest.fixture(scope='module')
def two_robots():
    """Run both robots for RUN_S s once both controllers are engaged; return records."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    procs = []
    odometry = {ns: set() for ns in ROBOTS}
    commands = {ns: [] for ns in ROBOTS}
    with common.Monitor('test_namespaces_monitor') as monitor:
        node = monitor.node
        for ns in ROBOTS:
            node.create_subscription(
                Odometry, f'{ns}/{contract.ODOM_TOPIC}',
                lambda m, ns=ns: odometry[ns].add(decoding.stamp_to_ns(m.header.stamp)),
                LISTENER_QOS)
            node.create_subscription(
                JointState, f'{ns}/{contract.WHEEL_TORQUES_TOPIC}',
                lambda m, ns=ns: commands[ns].append(
                    (decoding.stamp_to_ns(m.header.stamp), tuple(m.effort))),
                LISTENER_QOS)
        try:
            for ns, params in ROBOTS.items():
                reference = {'reference.radius': params['reference.radius']}
                procs.append(common.start_node(common.REFERENCE, reference, namespace=ns))
                procs.append(common.start_node(common.CONTROLLER, {
                    'trigger': 'timer', 'control_rate': RATE, 'odom_timeout': 0.1,
                    **reference}, namespace=ns))
                procs.append(common.start_node(common.PLANT, {
                    'time_mode': 'realtime', 'simulation.control_rate': RATE, **params},
                    namespace=ns))

            def answers(ns):
                # Samples answered engaged, of those the listener saw too (it discovers the
                # topics one by one, so its first samples come after some commands).
                if not odometry[ns]:
                    return 0
                first = min(odometry[ns])
                return len({stamp for stamp, effort in commands[ns]
                            if stamp >= first and any(e != 0.0 for e in effort)})

            try:
                monitor.wait_for(lambda: all(answers(ns) >= ENGAGED_ANSWERS
                                             for ns in ROBOTS), 180.0,
                                 f'{ENGAGED_ANSWERS} engaged answers from each controller')
            except RuntimeError as error:
                raise AssertionError('\n'.join([str(error)] + [
                    common.node_log(p) for p in procs])) from None
            # The last answers' odometry may still be on its way to the listener.
            monitor.spin_for(0.2)
            # The listener learns the graph from discovery traffic, which a loaded machine
            # delays: once seen, a node stays until stopped. A bounded wait for all six
            # (seen missing in one suite run at load 6); the test asserts on what is seen.
            expected = {(name, ns) for ns in ROBOTS
                        for name in ('controller', 'plant', 'reference')}
            try:
                monitor.wait_for(
                    lambda: expected <= set(node.get_node_names_and_namespaces()), 30.0,
                    'the six nodes in the graph')
            except RuntimeError:
                pass
            topics = dict(node.get_topic_names_and_types())
            nodes = set(node.get_node_names_and_namespaces())
        finally:
            codes = common.stop_nodes(procs)
            common.remove_logs(procs)
    return {'odometry': odometry, 'commands': commands, 'topics': topics, 'nodes': nodes,
            'exit_codes': codes}


def test_graph_is_namespaced(two_robots):
    topics, nodes = two_robots['topics'], two_robots['nodes']
    for ns in ROBOTS:
        for name in ('controller', 'plant', 'reference'):
            assert (name, ns) in nodes, (name, ns, sorted(nodes))
        for topic in (contract.ODOM_TOPIC, contract.WHEEL_TORQUES_TOPIC,
                      contract.REFERENCE_TOPIC, contract.CONTROLLER_STATE_TOPIC):
            assert f'{ns}/{topic}' in topics, sorted(topics)
    for topic in (contract.ODOM_TOPIC, contract.WHEEL_TORQUES_TOPIC,
                  contract.REFERENCE_TOPIC, contract.CONTROLLER_STATE_TOPIC):
        assert f'/{topic}' not in topics, f'/{topic} is global: {sorted(topics)}'
    assert all(code == 0 for code in two_robots['exit_codes']), two_robots['exit_codes']


def test_each_controller_answers_only_its_own_plant(two_robots):
    odometry, commands = two_robots['odometry'], two_robots['commands']
    one, two = ROBOTS
    assert odometry[one] and odometry[two]
    assert not odometry[one] & odometry[two], 'plant stamps must be distinguishable'
    for ns, other in ((one, two), (two, one)):
        engaged = [stamp for stamp, effort in commands[ns] if any(e != 0.0 for e in effort)]
        stamps = set(engaged)
        assert not stamps & odometry[other], f'{ns} answered {other}\'s odometry'
        # From the first odometry the listener recorded on (discovery of the listener is
        # not simultaneous for all topics), every command answers a sample of its own plant.
        seen = {stamp for stamp in stamps if stamp >= min(odometry[ns])}
        assert len(seen) >= ENGAGED_ANSWERS
        # The newest answers may answer samples still in flight to the listener.
        settled = {stamp for stamp in seen if stamp <= max(odometry[ns])}
        assert settled <= odometry[ns], (ns, sorted(settled - odometry[ns])[:5])


def test_stamps_are_wall_clock_close(two_robots):
    # Real time: both plants stamp with the system clock, so the stamps of the run
    # lie within a few seconds of now (guards the disjointness check above against
    # plants that would both count from zero).
    now = time.time_ns()
    for stamps in two_robots['odometry'].values():
        assert now - 120e9 < min(stamps) <= max(stamps) < now + 1e9
