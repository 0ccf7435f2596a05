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

r"""The controller with a recorder inside: what happened around each late tick (diagnosis).

Run as the controller of bench_realtime.py (``bench/`` on PYTHONPATH, the module by name)::

    PYTHONPATH=bench .venv/bin/python bench/bench_realtime.py --cases alone \
        --priorities 80 --duration 10 --repeats 2 --controller-module tick_recorder
    .venv/bin/python bench/tick_recorder.py /tmp/tick_recorder_*.json   # the late gaps

Recorded in the controller process, written at exit to ``$TICK_RECORDER_DIR`` (default
/tmp) as ``tick_recorder_<pid>.json``: every control tick's start (perf_counter ns) and
duration, and the control thread's minor page faults and voluntary and involuntary
context switches after it (getrusage of the thread, about 2 us a tick); every garbage
collector pass (start, duration, generation, thread); the reference worker's decode spans
and each reference received; each odometry callback; spin slices; /diagnostics reports
longer than 0.1 ms; each
thread's policy, priority and counters at exit. ``wall_offset_ns`` maps the recorder's
clock to the system clock (the witness's and the DDS source timestamps').
The analysis lists each gap between tick starts longer than 1.5 periods with what
overlapped it. Diagnosis only: the controller's behaviour is unchanged but for the cost.
"""

import gc
import json
import os
from pathlib import Path
import resource
import sys
import threading
import time
from time import perf_counter_ns

CAPACITY = 400_000  # ticks recorded (400 s at 1 kHz)


def install(state: dict):
    """Wrap the controller's callbacks and the worker's decode to record into ``state``."""
    from omni_msgs_config.ros import node_main
    from omni_relay_controller import control_cycle, reference_intake, status_publisher

    ticks, events, passes, started = state['ticks'], state['events'], state['gc'], [0]

    def on_gc(phase, info):
        if phase == 'start':
            started[0] = perf_counter_ns()
        else:
            passes.append((started[0], perf_counter_ns() - started[0], info['generation'],
                           threading.get_native_id()))

    gc.callbacks.append(on_gc)

    def timed(kind, call, threshold_ns=0):
        def wrapper(*args, **kwargs):
            t = perf_counter_ns()
            try:
                return call(*args, **kwargs)
            finally:
                if perf_counter_ns() - t >= threshold_ns:
                    events.append((kind, t, perf_counter_ns(), threading.get_native_id()))
        return wrapper

    on_timer = control_cycle.ControlCycle.on_timer

    def tick(self):
        t = perf_counter_ns()
        on_timer(self)
        if len(ticks) < CAPACITY:
            use = resource.getrusage(resource.RUSAGE_THREAD)
            ticks.append((t, perf_counter_ns() - t, use.ru_minflt, use.ru_nvcsw, use.ru_nivcsw))

    control_cycle.ControlCycle.on_timer = tick
    control_cycle.ControlCycle.keep_newest_odometry = timed(
        'odometry', control_cycle.ControlCycle.keep_newest_odometry)
    intake_init = reference_intake.ReferenceIntake.__init__

    def init(self, decode, wake=None, decode_priority=0):
        intake_init(self, timed('decode', decode), wake, decode_priority)

    reference_intake.ReferenceIntake.__init__ = init
    reference_intake.ReferenceIntake.submit = timed('reference received',
                                                    reference_intake.ReferenceIntake.submit)
    node_main.spin_slice = timed('spin slice', node_main.spin_slice)
    status_publisher.StatusPublisher.after_tick = timed(
        'diagnostics report', status_publisher.StatusPublisher.after_tick, 100_000)


def _threads() -> list:
    out = []
    for tid in os.listdir('/proc/self/task'):
        try:
            head, tail = Path(f'/proc/self/task/{tid}/stat').read_text().rsplit(')', 1)
            f = tail.split()
            out.append({'tid': int(tid), 'name': head.split('(', 1)[1], 'minflt': int(f[7]),
                        'majflt': int(f[9]), 'rtprio': int(f[37]), 'policy': int(f[38])})
        except (OSError, IndexError, ValueError):
            pass
    return out


def record_main() -> int:
    """Run the controller's main with the recorder; write the record at exit."""
    from omni_relay_controller import controller_node

    state = {'ticks': [], 'events': [], 'gc': [],
             'wall_offset_ns': time.time_ns() - perf_counter_ns()}
    install(state)
    try:
        return controller_node.main()
    finally:
        state.update(threads=_threads(), main_tid=threading.main_thread().native_id)
        out = Path(os.environ.get('TICK_RECORDER_DIR', '/tmp'))
        (out / f'tick_recorder_{os.getpid()}.json').write_text(json.dumps(state))


def analyze(path: str, period_ns: int = 1_000_000) -> list:
    """Return one line per late gap of a record: when, how long, what overlapped it."""
    state = json.loads(Path(path).read_text())
    ticks = state['ticks']
    lines = [f'{path}: {len(ticks)} ticks']
    if not ticks:
        return lines
    t0 = ticks[0][0]
    for prev, nxt in zip(ticks, ticks[1:]):
        start, end = prev[0], nxt[0]
        if end - start <= 1.5 * period_ns:
            continue
        inside = [(k, a, b) for k, a, b, _ in state['events'] if a < end and b > start]
        odometry = [b - a for k, a, b in inside if k == 'odometry']
        seen = [f'{k} {(b - a) / 1e6:.2f} ms' for k, a, b in inside
                if k not in ('spin slice', 'odometry')]
        if odometry:
            seen.append(f'{len(odometry)} odometry callbacks, {sum(odometry) / 1e3:.0f} us')
        seen += [f'gc gen{g} {d / 1e6:.2f} ms' for a, d, g, _ in state['gc']
                 if a < end and a + d > start - period_ns]
        lines.append(f'  {(start - t0) * 1e-9:8.3f} s: gap {(end - start) / 1e6:6.2f} ms, '
                     f'tick before {prev[1] / 1e3:.0f} us, faults {nxt[2] - prev[2]}, '
                     f'switches {nxt[3] - prev[3]} + {nxt[4] - prev[4]} involuntary; '
                     f'{", ".join(seen) or "nothing recorded"}')
    return lines


if __name__ == '__main__':
    if __spec__ is not None:  # python -m tick_recorder: the controller
        sys.exit(record_main())
    for name in sys.argv[1:]:
        print('\n'.join(analyze(name)))
