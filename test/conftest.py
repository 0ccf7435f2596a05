"""Test-wide settings: DDS traffic stays on this machine and in a domain of its own.

Every pytest run takes a ROS_DOMAIN_ID that no other run on this machine holds (an
exclusive lock file per domain), and sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
before anything imports rclpy. Subprocesses started by tests inherit both.
"""

import fcntl
import os
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

_DOMAIN_LOCK = None


def _claim_domain_id() -> int:
    """Lock the first free domain id in 1..100 for the life of this process."""
    global _DOMAIN_LOCK
    lock_dir = Path(tempfile.gettempdir()) / 'omni_relay_controller_domains'
    lock_dir.mkdir(exist_ok=True)
    for domain in range(1, 101):
        handle = open(lock_dir / f'{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _DOMAIN_LOCK = handle
        return domain
    raise RuntimeError('no free ROS_DOMAIN_ID in 1..100 on this machine')


os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['ROS_DOMAIN_ID'] = str(_claim_domain_id())
os.environ.setdefault('MPLBACKEND', 'Agg')


@pytest.fixture
def repo_root() -> Path:
    """Return the repository root (configs, bench scripts)."""
    return ROOT
