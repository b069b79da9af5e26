"""Session set-up for the ROS tests: an isolated domain, localhost discovery and a
temporary log folder, set before rclpy starts; one rclpy context for the session."""

import os
import tempfile

_LOG_DIR = tempfile.mkdtemp(prefix='sauvim_test_logs_')
# Unique non-zero domain per session: other processes on the machine may use 0.
os.environ['ROS_DOMAIN_ID'] = os.environ.get('SAUVIM_TEST_DOMAIN_ID',
                                             str(1 + os.getpid() % 200))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['ROS_LOG_DIR'] = _LOG_DIR

import pytest  # noqa: E402
import rclpy  # noqa: E402

from support import Probe  # noqa: E402


@pytest.fixture(scope='session')
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.fixture
def probe(ros):
    p = Probe()
    yield p
    p.close()


@pytest.fixture
def log_dir(tmp_path):
    return tmp_path
