"""Helpers of the bag tests: a publisher node in the test process, a recorder subprocess."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run_cli(module: str, *args, timeout: float = 60.0, **kwargs) -> subprocess.CompletedProcess:
    """Run ``python -m omni_relay_controller.bags.<module>`` from the source tree."""
    return subprocess.run([sys.executable, '-m', f'omni_relay_controller.bags.{module}',
                           *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, env=_env(), **kwargs)


def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = str(ROOT) + os.pathsep + env.get('PYTHONPATH', '')
    env['PYTHONUNBUFFERED'] = '1'
    return env


class RecorderProcess:
    """``record`` in a subprocess; ``wait_ready`` blocks until it is recording."""

    def __init__(self, *args):
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'omni_relay_controller.bags.record', *map(str, args)],
            cwd=ROOT, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=_env())
        self.lines: list[str] = []
        self._ready = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line.rstrip('\n'))
            if 'recording to' in line:
                self._ready.set()
        self._ready.set()

    def wait_ready(self, timeout: float = 30.0) -> None:
        assert self._ready.wait(timeout), 'recorder did not start: ' + '\n'.join(self.lines)
        assert self.proc.poll() is None, 'recorder exited: ' + '\n'.join(self.lines)

    def stop(self, sig=signal.SIGINT, timeout: float = 30.0) -> int:
        self.proc.send_signal(sig)
        code = self.proc.wait(timeout)
        self._reader.join(5)
        return code

    def wait(self, timeout: float = 60.0) -> int:
        code = self.proc.wait(timeout)
        self._reader.join(5)
        return code

    @property
    def log(self) -> str:
        return '\n'.join(self.lines)


class Publishers:
    """An rclpy node in the test process publishing on a few topics."""

    def __init__(self, name='bag_test_publisher'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.publishers = {}

    def add(self, topic, msg_class, depth=1000, reliable=True, transient_local=False):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE if reliable
                         else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                         else DurabilityPolicy.VOLATILE)
        self.publishers[topic] = self.node.create_publisher(msg_class, topic, qos)
        return self.publishers[topic]

    def wait_subscribed(self, topics, timeout=20.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(self.publishers[t].get_subscription_count() > 0 for t in topics):
                return
            time.sleep(0.02)
        raise AssertionError(f'no subscriber on {topics}')

    def close(self):
        import rclpy
        self.node.destroy_node()
        rclpy.try_shutdown()


def odometry(k: int):
    """Build an Odometry whose fields encode ``k`` (so each message can be checked)."""
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.stamp.sec = k // 1000
    msg.header.stamp.nanosec = (k % 1000) * 1_000_000
    msg.header.frame_id = 'odom'
    msg.child_frame_id = 'base_link'
    msg.pose.pose.position.x = k * 0.001
    msg.pose.pose.position.y = -k * 0.5
    msg.twist.twist.angular.z = float(k)
    return msg


def send_signal_later(proc, sig, delay):
    """Send ``sig`` to ``proc`` after ``delay`` seconds, in a thread."""
    timer = threading.Timer(delay, lambda: proc.send_signal(sig))
    timer.start()
    return timer
