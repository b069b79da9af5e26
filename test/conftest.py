"""Session set-up for the ROS tests: an isolated domain, localhost discovery and a
temporary log folder, set before rclpy starts; one rclpy context for the session. The log
folder is removed when every test passed and named when one failed."""

import os
import shutil
import tempfile

_LOG_DIR = tempfile.mkdtemp(prefix='sauvim_test_logs_')
# Unique non-zero domain per session, and per worker of a parallel session (pytest-xdist:
# the workers share the session's parent process): other processes may use 0.
_WORKER = os.environ.get('PYTEST_XDIST_WORKER', '')
if _WORKER.startswith('gw'):
    _DOMAIN = 1 + (os.getppid() % 50) * 4 + int(_WORKER[2:]) % 4
else:
    _DOMAIN = 1 + os.getpid() % 200
os.environ['ROS_DOMAIN_ID'] = os.environ.get('SAUVIM_TEST_DOMAIN_ID', str(_DOMAIN))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['ROS_LOG_DIR'] = _LOG_DIR

import pytest  # noqa: E402
import rclpy  # noqa: E402
from hypothesis import settings  # noqa: E402

from sauvim_thrusters.ros.fastdds import FASTDDS_PROFILE, FASTDDS_PROFILE_ENV  # noqa: E402
from support import Probe  # noqa: E402


# CI draws the same examples of the property tests on every run, so that a run says what
# the change did; elsewhere each run draws new ones and may find a new case.
settings.register_profile('ci', derandomize=True, database=None)
if os.environ.get('CI'):
    settings.load_profile('ci')


def pytest_sessionfinish(session, exitstatus):
    if exitstatus == 0:
        shutil.rmtree(_LOG_DIR, ignore_errors=True)


def pytest_terminal_summary(terminalreporter, exitstatus):
    if exitstatus != 0 and os.path.isdir(_LOG_DIR):
        terminalreporter.write_line(f'ROS and node logs of this run: {_LOG_DIR}')


@pytest.fixture(scope='session')
def ros():
    # The tests' participant is the running one that the node executables start into. A
    # starting participant loses the running one's first discovery answer in about half the
    # starts (Fast DDS 2.14, docs/runtime.md) and then waits for that one's next periodic
    # announcement: 3 s on Fast DDS's defaults, 0.5 s with the package's profile, which the
    # README tells a deployment's other processes to use; so this process uses it too. Fast
    # DDS reads the file when the process creates its first participant; the variable then
    # goes, so that the executables pick the profile themselves, as they do in use.
    os.environ[FASTDDS_PROFILE_ENV] = str(FASTDDS_PROFILE)
    rclpy.init()
    rclpy.create_node('sauvim_test_profile_loader').destroy_node()
    del os.environ[FASTDDS_PROFILE_ENV]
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
