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

"""A gdb script that forces issue 14's exit-time interleaving instead of waiting for it.

Loaded into gdb (non-stop mode) around an executable, with readers coming and going
beside it (``bench/repro_exit_race.py --role churn``)::

    .venv/bin/python bench/repro_exit_race.py --role churn &      # kill it by PID after
    (sleep 60) | gdb -q -nx -x bench/gdb_exit_race.py --args .venv/bin/python -m
        omni_relay_controller.controller_node --ros-args -p trigger:=odometry   # one line
    # SIGINT the inferior (pgrep -P <gdb pid>) once it is up; read the REPRO: lines

When the process's exit reaches Fast DDS's ``DomainParticipantFactory`` destructor the
main thread is held there, and a breakpoint is armed on the two places where
``StatefulWriter::matched_reader_add`` (libfastrtps 2.14.5 of the pinned wheels) reads
the writer's listener again after unlocking (``mov 0x200(%rbx),%rdi``). The first
receive thread that gets there for a DataWriter's writer (a reader of the churn being
matched; builtin discovery writers, whose listeners stay, pass on) is held, the main
thread released; once it is in ``~DataWriterImpl`` (``DataWriterImpl::disable`` has set
every writer listener to null), the receive thread is released. With a participant
still alive at exit (before the fix of issue 14) that thread then dies with SIGSEGV at
+0x32613a, the kernel log's address. With the fix the destructor finds no participant
and no receive thread: after 10 s the main thread is released, the process exits 0.
"""

import threading

import gdb  # noqa: I900 (gdb's own module, only inside gdb)

MATCHED_READER_ADD = ("'eprosima::fastrtps::rtps::StatefulWriter::matched_reader_add("
                      "eprosima::fastrtps::rtps::ReaderProxyData const&)'")
#: Offsets in it of the listener's re-reads after the unlocks (the 2.14.5 wheel's build).
RELOAD_OFFSETS = (0x1be, 0x56b)
#: Seconds the main thread waits in the factory's destructor for a receive thread.
HOLD_S = 10.0

state = {'main': None, 'rx': None, 'released': False, 'reloads': []}


def _resume(num: int, show_listener: bool = False):
    def go():
        gdb.execute(f'thread {num}')
        if show_listener:
            gdb.execute('x/gx $rbx+0x200')  # the writer's mp_listener
        gdb.execute('continue &')
    return go


def _arm():
    for offset in RELOAD_OFFSETS:
        location = f'*({MATCHED_READER_ADD}+{offset})'
        text = gdb.execute(f'x/i {location[1:]}', to_string=True)
        if 'mov    0x200(%rbx),%rdi' not in text:
            print(f'REPRO: not the pinned libfastrtps build ({text.strip()})', flush=True)
            continue
        state['reloads'].append(Reload(location))
    dds = [t.name for t in gdb.selected_inferior().threads() if t.name.startswith('dds.')]
    print(f'REPRO: {len(dds)} DDS threads alive at the destructor', flush=True)

    def give_up():
        if state['rx'] is None:
            print(f'REPRO: no receive thread matched a reader within {HOLD_S:g} s; '
                  'releasing the main thread', flush=True)
            state['rx'] = 0
            gdb.post_event(_resume(state['main']))
    threading.Timer(HOLD_S, lambda: gdb.post_event(give_up)).start()


class Factory(gdb.Breakpoint):
    """``~DomainParticipantFactory``: hold the exiting main thread, arm the re-reads."""

    def stop(self):
        if state['main'] is not None:  # the PLT stub's hit came first
            return False
        state['main'] = gdb.selected_thread().num
        print(f'REPRO: thread {state["main"]} in ~DomainParticipantFactory (exit); held',
              flush=True)
        gdb.post_event(_arm)
        return True


class Reload(gdb.Breakpoint):
    """A receive thread past the listener check, about to re-read it: hold it."""

    def stop(self):
        if state['rx'] is not None:
            return False
        # A DataWriter's RTPS writer (its listener is the DataWriterImpl's inner one), not
        # a builtin discovery writer matching a new participant's endpoints.
        vtable = gdb.execute('x/a *(long*)($rbx+0x200)', to_string=True)
        if 'DataWriterImpl' not in vtable:
            return False
        thread = gdb.selected_thread()
        state['rx'] = thread.num
        print(f'REPRO: receive thread {thread.num} ({thread.name}) checked the writer '
              'listener non-null and unlocked; held before its re-read', flush=True)
        print(f'REPRO: listener {vtable.strip()}', flush=True)
        gdb.post_event(_resume(state['main']))
        return True


class WriterDtor(gdb.Breakpoint):
    """``~DataWriterImpl``: the writers' ``disable`` has run; release the receive thread."""

    def stop(self):
        if not state['rx'] or state['released']:
            return False
        state['released'] = True
        print('REPRO: main thread past DataWriterImpl::disable; releasing the receive thread',
              flush=True)
        gdb.post_event(_resume(state['rx'], show_listener=True))
        return False


def _on_stop(event):
    if isinstance(event, gdb.SignalEvent):
        thread = gdb.selected_thread()
        print(f'REPRO: {event.stop_signal} in thread {thread.num} ({thread.name})', flush=True)
        gdb.execute('bt 3')
        gdb.post_event(lambda: gdb.execute('kill'))


def _on_exit(event):
    print(f'REPRO: exited, code {getattr(event, "exit_code", None)}', flush=True)
    gdb.post_event(lambda: gdb.execute('quit'))


for command in ('set pagination off', 'set non-stop on', 'set breakpoint pending on',
                'set confirm off', 'handle SIGINT nostop pass noprint',
                'handle SIGPIPE nostop pass noprint'):
    gdb.execute(command)
gdb.events.stop.connect(_on_stop)
gdb.events.exited.connect(_on_exit)
Factory('eprosima::fastdds::dds::DomainParticipantFactory::~DomainParticipantFactory')
WriterDtor('eprosima::fastdds::dds::DataWriterImpl::~DataWriterImpl')
gdb.execute('run &')
