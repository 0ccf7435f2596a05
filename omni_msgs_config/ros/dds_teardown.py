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

"""Tear a Context's nodes down without Fast DDS's deletion deadlock or exit crash (issue 14).

With rmw_fastrtps a Context has one DDS participant, deleted by the ``destroy_node`` of its
last node: ``destroy_participant`` first calls ``DomainParticipant::set_listener(nullptr)``
with its default, infinite timeout, which waits until no participant-listener (discovery)
callback is running. In the pinned wheels (Fast DDS 2.14.5 built against glibc 2.17, so
``condition_variable`` waits on ``system_clock``) that infinite deadline overflows to a
negative ``timespec``; ``pthread_cond_timedwait`` returns ``EINVAL`` at once without
releasing the mutex, so the wait spins holding the listener's mutex (cf.
eProsima/Fast-DDS#6513). A discovery callback in flight at that moment (another
participant's endpoint or participant appearing or leaving; more often beside CPU hogs,
which preempt the DDS thread inside it) then blocks forever in its guard's destructor on
that mutex, and the spin never ends -- with the GIL held (rclpy keeps it in
``destroy_node``), so no Python thread, pytest-timeout's included, runs again.

:func:`detach_discovery_listener` makes that call first, with a finite timeout: the wait
then sleeps on the condition variable (the mutex released), the callback in flight
finishes, and the listener is off, so rmw's own call returns at once. It talks to the
libraries the process already loaded, through ctypes and the functions they export
(``rcl_node_get_rmw_handle``, ``rmw_fastrtps_cpp::get_domain_participant``, Fast DDS's
``DomainParticipant::set_listener(listener, seconds)``), and does nothing under another
rmw or where a symbol is missing. The participant serves the whole Context, so the graph
of every node of it stops updating: call it only when the whole Context goes, as
:func:`close_node` and :func:`close_context` do.

:func:`destroy_node` is the second half (the exit-time race of issue 14): rclpy's
``LifecycleNode.destroy_node`` (rclpy 7.1) destroys the node's entities but not its
``_state_machine``, which holds the rcl node, so rmw never deletes the node nor the
Context's participant: it outlives ``rclpy.shutdown`` and is deleted by Fast DDS's
``DomainParticipantFactory`` destructor, a static object's, which ``exit()`` runs with
the participant's receive threads still running. That destructor first disables the
participant: ``DataWriterImpl::disable`` sets each RTPS writer's listener to null, unlocked.
A receive thread matching a remote reader (``StatefulWriter::matched_reader_add``, on a
reader's discovery data, new or repeated) tests that listener under the writer's mutex,
unlocks, reads it again and calls it: null by then, SIGSEGV at address 0. Destroying the
state machine too lets the rcl node go, so the last node's ``destroy_node`` deletes the
participant through rmw: rmw deletes each DataWriter first (``delete_datawriter``, which
unregisters the RTPS writer under the participant's endpoint lock, the one a matching
holds, and never nulls its listener), and the participant's own ``disable`` then finds
no writer left; the static destructor at exit finds no participant.
"""

from __future__ import annotations

import ctypes
import os

import rclpy
from rclpy.lifecycle import LifecycleNode

#: rmw implementation -> (its library, the mangled ``get_domain_participant(rmw_node_t *)``).
_PARTICIPANT_GETTERS = {
    'rmw_fastrtps_cpp': (
        'librmw_fastrtps_cpp.so',
        '_ZN16rmw_fastrtps_cpp22get_domain_participantEP10rmw_node_s'),
    'rmw_fastrtps_dynamic_cpp': (
        'librmw_fastrtps_dynamic_cpp.so',
        '_ZN24rmw_fastrtps_dynamic_cpp22get_domain_participantEP10rmw_node_s'),
}
#: ``ReturnCode_t eprosima::fastdds::dds::DomainParticipant::set_listener(
#: DomainParticipantListener *, std::chrono::seconds)`` (Fast DDS 2.x).
_SET_LISTENER = ('_ZN8eprosima7fastdds3dds17DomainParticipant12set_listenerEPNS1_'
                 '25DomainParticipantListenerENSt6chrono8durationIlSt5ratioILl1ELl1EEEE')
_RETCODE_OK = 0
#: ``DomainParticipantFactory::get_instance()`` and its ``lookup_participant(DomainId_t) const``.
_GET_FACTORY = '_ZN8eprosima7fastdds3dds24DomainParticipantFactory12get_instanceEv'
_LOOKUP_PARTICIPANT = ('_ZNK8eprosima7fastdds3dds24DomainParticipantFactory18'
                       'lookup_participantEj')
#: Seconds the detach waits for the discovery callbacks in flight (they take microseconds).
DETACH_TIMEOUT_S = 10


def _loaded(soname: str):
    """Return the already loaded library ``soname`` (never load one), or None."""
    try:
        return ctypes.CDLL(soname, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
    except OSError:
        return None


def detach_discovery_listener(node, timeout_s: int = DETACH_TIMEOUT_S) -> bool:
    """Take the DDS participant listener of ``node``'s Context off, waiting at most ``timeout_s``.

    Return True when Fast DDS took it off (the participant's deletion cannot then wait
    for a callback); False under another rmw, without the symbols, or when callbacks
    were still running after ``timeout_s`` (then nothing changed).
    """
    getter = _PARTICIPANT_GETTERS.get(rclpy.get_rmw_implementation_identifier())
    rcl = _loaded('librcl.so')
    rmw = getter and _loaded(getter[0])
    if rcl is None or not rmw:
        return False
    try:
        get_rmw_handle = rcl.rcl_node_get_rmw_handle
        get_participant = getattr(rmw, getter[1])
        # dlsym on the rmw library's handle searches its dependencies: Fast DDS.
        set_listener = getattr(rmw, _SET_LISTENER)
    except AttributeError:
        return False
    get_rmw_handle.restype = ctypes.c_void_p
    get_rmw_handle.argtypes = [ctypes.c_void_p]
    get_participant.restype = ctypes.c_void_p
    get_participant.argtypes = [ctypes.c_void_p]
    set_listener.restype = ctypes.c_uint32
    set_listener.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long]
    rcl_node = node.handle.pointer
    rmw_node = rcl_node and get_rmw_handle(rcl_node)   # 0 once the node is destroyed
    participant = rmw_node and get_participant(rmw_node)
    if not participant:
        return False
    # ctypes releases the GIL for the call: Python threads run while it waits.
    return set_listener(participant, None, int(timeout_s)) == _RETCODE_OK


def participant_alive(domain_id: int) -> bool | None:
    """Return whether this process still has a Fast DDS participant in ``domain_id``.

    None under another rmw or without the symbols. A process whose nodes are all closed
    (:func:`close_node`) has none: nothing is left for the factory's destructor at exit.
    """
    getter = _PARTICIPANT_GETTERS.get(rclpy.get_rmw_implementation_identifier())
    rmw = getter and _loaded(getter[0])
    if not rmw:
        return None
    try:
        get_factory = getattr(rmw, _GET_FACTORY)
        lookup = getattr(rmw, _LOOKUP_PARTICIPANT)
    except AttributeError:
        return None
    get_factory.restype = ctypes.c_void_p
    get_factory.argtypes = []
    lookup.restype = ctypes.c_void_p
    lookup.argtypes = [ctypes.c_void_p, ctypes.c_uint32]
    return bool(lookup(get_factory(), domain_id))


def destroy_node(node) -> None:
    """Destroy ``node`` now, in rmw too: a LifecycleNode's state machine with it.

    After it, rmw has deleted the node and, for its Context's last node, the DDS
    participant (module docstring): nothing of it is left for Fast DDS's static
    destructor at exit. A plain Node's ``destroy_node`` does that already.
    """
    node.destroy_node()
    state_machine = getattr(node, '_state_machine', None) \
        if isinstance(node, LifecycleNode) else None
    if state_machine is not None:
        state_machine.destroy_when_not_in_use()


def close_nodes(nodes) -> bool:
    """Destroy ``nodes``, all of their Context's: listener detached, then :func:`destroy_node`.

    The participant is deleted here, neither hanging in ``set_listener`` nor left to the
    exit-time destructor. Return what the detach returned (False for no nodes).
    """
    nodes = list(nodes)
    detached = bool(nodes) and detach_discovery_listener(nodes[0])
    for node in nodes:
        destroy_node(node)
    return detached


def close_node(node) -> bool:
    """Destroy ``node``, its Context's only one (:func:`close_nodes`)."""
    return close_nodes([node])


def close_context(context, nodes, executor=None) -> bool:
    """Shut ``executor`` down, destroy ``nodes`` (all of ``context``'s) and shut ``context`` down.

    The participant's listener is detached first (:func:`detach_discovery_listener`), so
    the last ``destroy_node`` cannot hang in Fast DDS; each node goes through
    :func:`destroy_node`, so the participant is deleted here, not at exit. Return what
    the detach returned.
    """
    if executor is not None:
        executor.shutdown(timeout_sec=1.0)
    detached = close_nodes(nodes)
    if context.ok():
        rclpy.shutdown(context=context)
    return detached
