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

"""dds_teardown: the participant listener really goes off before the Context's last node.

The hang itself (a discovery callback in flight when rmw's infinite ``set_listener`` spins)
needs a widened callback to show on demand and is reproduced outside the suite
(docs/guide/install.md). Here: the detach reaches the real participant -- a node whose
listener is off no longer learns of a remote publisher that a control participant sees --,
``close_context`` leaves nothing alive, a LifecycleNode's close deletes it in rmw (not
at exit, issue 14's crash), and under another rmw the detach does nothing.
Each participant has a private Context; waits are bounded.
"""

import time
import types

import pytest
import rclpy
from rclpy._rclpy_pybind11 import InvalidHandle
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Bool

from omni_msgs_config.ros import dds_teardown

FASTRTPS = rclpy.get_rmw_implementation_identifier().startswith('rmw_fastrtps')


def _context():
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    return ctx


def _wait(done, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, 'bounded wait expired'
        time.sleep(0.02)


@pytest.fixture
def contexts():
    made = []

    def make(name):
        ctx = _context()
        made.append((ctx, rclpy.create_node(name, context=ctx)))
        return made[-1][1]
    yield make
    for ctx, node in made:
        dds_teardown.close_context(ctx, [node])


@pytest.mark.skipif(not FASTRTPS, reason='the detach is for rmw_fastrtps')
def test_a_detached_participant_no_longer_learns_of_remote_publishers(contexts):
    observed, control, remote = contexts('observed'), contexts('control'), contexts('remote')
    remote.create_publisher(Bool, 'before_detach', 1)
    _wait(lambda: observed.count_publishers('/before_detach') == 1)

    assert dds_teardown.detach_discovery_listener(observed) is True
    remote.create_publisher(Bool, 'after_detach', 1)
    _wait(lambda: control.count_publishers('/after_detach') == 1)
    # As long again as the control took, and a little more: the observed never hears.
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        assert observed.count_publishers('/after_detach') == 0
        time.sleep(0.02)
    assert observed.count_publishers('/before_detach') == 1   # what it knew stays


def test_close_context_destroys_the_nodes_and_shuts_the_context_down():
    from rclpy.executors import SingleThreadedExecutor

    ctx = _context()
    nodes = [rclpy.create_node(name, context=ctx) for name in ('first', 'second')]
    executor = SingleThreadedExecutor(context=ctx)
    for node in nodes:
        executor.add_node(node)
    executor.spin_once(timeout_sec=0.01)

    assert dds_teardown.close_context(ctx, nodes, executor) is FASTRTPS
    assert not ctx.ok()
    for node in nodes:
        with pytest.raises(InvalidHandle), node.handle:
            pass


def test_under_another_rmw_the_detach_does_nothing(contexts, monkeypatch):
    observed, remote = contexts('observed'), contexts('remote')
    monkeypatch.setattr(rclpy, 'get_rmw_implementation_identifier',
                        lambda: 'rmw_cyclonedds_cpp')
    assert dds_teardown.detach_discovery_listener(observed) is False
    monkeypatch.undo()
    remote.create_publisher(Bool, 'still_heard', 1)
    _wait(lambda: observed.count_publishers('/still_heard') == 1)


def test_an_executables_node_is_destroyed_after_the_detach(monkeypatch):
    from omni_msgs_config.ros import node_main

    assert node_main.close_node is dds_teardown.close_node   # one helper for every main
    calls = []
    monkeypatch.setattr(dds_teardown, 'detach_discovery_listener',
                        lambda node: calls.append(('detach', node)))

    class Node:
        def destroy_node(self):
            calls.append(('destroy', self))
    node = Node()
    node_main.close_node(node)
    assert calls == [('detach', node), ('destroy', node)]


@pytest.mark.parametrize('close', ['close_node', 'close_context'])
def test_a_lifecycle_nodes_close_deletes_it_in_rmw_not_at_exit(contexts, close):
    # rclpy's LifecycleNode.destroy_node leaves its state machine, which holds the rcl
    # node: rmw never deleted the node (nor the participant, left to Fast DDS's static
    # destructor at exit, where it crashed a receive thread: issue 14). A peer sees the
    # node leave the graph as soon as rmw deletes it, while the Python object lives on.
    from rclpy.lifecycle import LifecycleNode

    control = contexts('control')
    ctx = _context()
    node = LifecycleNode('lifecycle_closed', context=ctx)
    try:
        _wait(lambda: 'lifecycle_closed' in control.get_node_names())
        if close == 'close_node':
            dds_teardown.close_node(node)
        else:
            dds_teardown.close_context(ctx, [node])
        _wait(lambda: 'lifecycle_closed' not in control.get_node_names())
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.skipif(not FASTRTPS, reason='the detach is for rmw_fastrtps')
def test_the_detach_of_a_destroyed_node_does_nothing():
    ctx = _context()
    node, kept = (rclpy.create_node(name, context=ctx) for name in ('gone', 'kept'))
    node.destroy_node()
    try:
        assert dds_teardown.detach_discovery_listener(node) is False
    finally:
        assert dds_teardown.close_context(ctx, [kept]) is True   # the listener was still on


def test_the_in_process_nodes_close_after_the_detach(monkeypatch):
    from omni_sim_plant import in_process

    calls = []
    monkeypatch.setattr(dds_teardown, 'detach_discovery_listener',
                        lambda node: calls.append(('detach', node)))
    monkeypatch.setattr(dds_teardown, 'destroy_node',
                        lambda node: calls.append(('destroy', node)))
    plant = object()
    composer = types.SimpleNamespace(executor=None, nodes={'plant': plant, 'reference': 1})
    in_process.InProcessNodes.close(composer)
    assert calls == [('detach', plant), ('destroy', plant), ('destroy', 1)]
    assert composer.nodes == {}
