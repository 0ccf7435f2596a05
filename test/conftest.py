"""Test-wide settings: DDS traffic stays on this machine and in a domain of its own.

Every pytest run takes a ROS_DOMAIN_ID that no other run on this machine holds (an
exclusive lock file per domain), and sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
before anything imports rclpy. Subprocesses started by tests inherit both.
"""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from omni_msgs_config.ros_env import claim_ros_domain  # noqa: E402 (after the path)


claim_ros_domain()
os.environ.setdefault('MPLBACKEND', 'Agg')


@pytest.fixture
def context():
    """Yield a private, initialised rclpy Context; shut it down after the test."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    yield ctx
    rclpy.shutdown(context=ctx)


@pytest.fixture
def repo_root() -> Path:
    """Return the repository root (configs, bench scripts)."""
    return ROOT
