"""Ctrl-C as users deliver it: every node exits 0 without a traceback and the driver leaves
every amplifier input at 0 V.

At topic level (benchmarks/ctrl_c_check.py: the four node processes in one process group
under a command load, SIGINT or SIGTERM to the group and then to each process, at
start-up, while spinning and inside the shutdown), and with the real ``ros2 launch`` as a
terminal's Ctrl-C reaches it (SIGINT to launch's process group; launch then signals each
node again). The benchmark-length runs: ``ctrl_c_check.py --runs 20`` and
``--launch-runs`` below (docs/runtime.md).
"""

import os
import signal
import subprocess
import sys
import time

import pytest

from support import INSTALL_BIN, ROOT, launch_unavailable

LAUNCH_RUNS = int(os.environ.get('SAUVIM_LAUNCH_RUNS', '1'))
NODE_NAMES = ('allocator_node', 'thruster_driver_node', 'estimator_node',
              'thruster_markers_node')


def _env():
    return {**os.environ, 'PATH': f'{INSTALL_BIN}{os.pathsep}{os.environ["PATH"]}'}


def test_ctrl_c_at_start_up_while_spinning_and_during_shutdown(ros):
    run = subprocess.run(
        [sys.executable, str(ROOT / 'benchmarks' / 'ctrl_c_check.py'), '--runs', '3',
         '--signal', 'SIGINT', '--seed', str(os.getpid())],
        capture_output=True, text=True, timeout=240, env=_env())
    assert run.returncode == 0, run.stdout + run.stderr
    assert '3 of 3 runs clean' in run.stdout


@pytest.mark.skipif(launch_unavailable() is not None, reason=str(launch_unavailable()))
@pytest.mark.parametrize('attempt', range(LAUNCH_RUNS))
def test_ctrl_c_on_ros2_launch_is_clean(tmp_path, attempt):
    log = tmp_path / 'launch.log'
    with open(log, 'wb') as out:
        # a terminal's foreground job: its own process group, SIGINT to all of it
        proc = subprocess.Popen(['ros2', 'launch', 'sauvim_thrusters',
                                 'sauvim_thrusters.launch.py'], stdout=out,
                                stderr=subprocess.STDOUT, env=_env(), process_group=0)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            if log.read_text(errors='replace').count('ready: config') >= 4:
                break
            assert proc.poll() is None, log.read_text(errors='replace')
            time.sleep(0.1)
        else:
            pytest.fail('the nodes did not come up:\n' + log.read_text(errors='replace'))
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(30) == 0, log.read_text(errors='replace')
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    text = log.read_text(errors='replace')
    assert 'Traceback' not in text, text
    assert 'process has died' not in text, text
    for name in NODE_NAMES:
        assert f'[{name}-' in text and 'process has finished cleanly' in text, text
    assert text.count('process has finished cleanly') == 4, text
    assert 'stopped: every amplifier input at 0 V' in text, text
