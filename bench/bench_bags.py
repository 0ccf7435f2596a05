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

"""Benchmark of record and replay: zero-loss throughput and replay timing error.

record: this process publishes Odometry on 4 reliable topics (depth 1000) at --rate Hz
each for --duration s while ``record`` runs in a subprocess; the bag's counts are
compared with the publishers' counts (the baseline measured in the same run), and the
throughput is messages written per second. replay: the bag is replayed and the
publish-time error vs the recorded timestamps (/ rate) is reported (p50, p99), as a
ratio of the recorded message period. Medians over --repeat runs.

    .venv/bin/python bench/bench_bags.py --rate 1000 --duration 60   # the issue's figure
    .venv/bin/python bench/bench_bags.py --rate 1000 --duration 5    # quick
"""

import argparse
import json
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '87')

from bag_helpers import _env, odometry, Publishers, RecorderProcess  # noqa: E402

from omni_relay_controller.bags.reader import open_bag  # noqa: E402
from omni_relay_controller.bags.writer import STORAGES  # noqa: E402

TOPICS = [f'/bench/odom{i}' for i in range(4)]


def record_once(out, rate, duration, storage):
    from nav_msgs.msg import Odometry
    pubs = Publishers('bench_publisher')
    for topic in TOPICS:
        pubs.add(topic, Odometry)
    rec = RecorderProcess(*TOPICS, '-o', out, '--storage', storage)
    rec.wait_ready()
    pubs.wait_subscribed(TOPICS)
    period = 1.0 / rate
    published = 0
    start = time.perf_counter()
    next_t = start
    k = 0
    while time.perf_counter() - start < duration:
        msg = odometry(k)
        for topic in TOPICS:
            pubs.publishers[topic].publish(msg)
            published += 1
        k += 1
        next_t += period
        delay = next_t - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    achieved = k / (time.perf_counter() - start)
    time.sleep(1.0)
    rec.stop(signal.SIGINT, timeout=60)
    pubs.close()
    bag = open_bag(out)
    return {'published': published, 'recorded': bag.message_count,
            'per_topic_rate_hz': achieved,
            'throughput_msgs_per_s': bag.message_count / duration}


def replay_once(bag, stats_path):
    result = subprocess.run([sys.executable, '-m', 'omni_relay_controller.bags.replay_cli',
                             str(bag), '--stats-json', str(stats_path)], cwd=ROOT,
                            env=_env(), capture_output=True, text=True, timeout=600)
    if result.returncode != 0:
        raise SystemExit(result.stderr)
    return json.loads(Path(stats_path).read_text())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rate', type=float, default=1000.0, help='Hz per topic')
    parser.add_argument('--duration', type=float, default=5.0, help='s per run')
    parser.add_argument('--repeat', type=int, default=1)
    parser.add_argument('--storage', default='mcap', choices=STORAGES)
    args = parser.parse_args()
    records, replays = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            out = Path(tmp) / f'bag{i}'
            records.append(record_once(out, args.rate, args.duration, args.storage))
            replays.append(replay_once(out, Path(tmp) / f'stats{i}.json'))
    period_us = 1e6 / (args.rate * len(TOPICS))
    summary = {
        'rate_hz_per_topic': args.rate, 'topics': len(TOPICS), 'duration_s': args.duration,
        'storage': args.storage, 'repeat': args.repeat,
        'achieved_rate_hz_per_topic_median': statistics.median(
            r['per_topic_rate_hz'] for r in records),
        'published_median': statistics.median(r['published'] for r in records),
        'recorded_median': statistics.median(r['recorded'] for r in records),
        'recorded_over_published_min': min(r['recorded'] / r['published'] for r in records),
        'throughput_msgs_per_s_median': statistics.median(
            r['throughput_msgs_per_s'] for r in records),
        'replay_timing_error_p50_us_median': statistics.median(
            r['timing_error_p50_us'] for r in replays),
        'replay_timing_error_p99_us_median': statistics.median(
            r['timing_error_p99_us'] for r in replays),
        'replay_p99_over_message_period': statistics.median(
            r['timing_error_p99_us'] for r in replays) / period_us,
    }
    print(json.dumps(summary, indent=2))


if __name__ == '__main__':
    main()
