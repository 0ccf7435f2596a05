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

"""Tear a Context's nodes down without Fast DDS's participant-deletion deadlock (issue 14).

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
:func:`close_context` does.
"""

from __future__ import annotations

import ctypes
import os

import rclpy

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


def close_context(context, nodes, executor=None) -> bool:
    """Shut ``executor`` down, destroy ``nodes`` (all of ``context``'s) and shut ``context`` down.

    The participant's listener is detached first (:func:`detach_discovery_listener`), so
    the last ``destroy_node`` cannot hang in Fast DDS. Return what the detach returned.
    """
    if executor is not None:
        executor.shutdown(timeout_sec=1.0)
    detached = bool(nodes) and detach_discovery_listener(nodes[0])
    for node in nodes:
        node.destroy_node()
    if context.ok():
        rclpy.shutdown(context=context)
    return detached
