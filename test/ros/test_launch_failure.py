"""``ros2 launch`` with a config a node refuses ends with that node's reason and a non-zero
exit, and stops the nodes that did start, so that a script can tell; a healthy launch still
ends 0 on Ctrl-C (test_signals.py)."""

import os
import subprocess

import pytest

from support import CONFIG, INSTALL_BIN, launch_unavailable

pytestmark = pytest.mark.skipif(launch_unavailable() is not None,
                                reason=str(launch_unavailable()))
NODE_NAMES = ('allocator_node', 'thruster_driver_node', 'estimator_node',
              'thruster_markers_node')


def _launch(params_file, namespace: str) -> subprocess.CompletedProcess:
    env = {**os.environ, 'PATH': f'{INSTALL_BIN}{os.pathsep}{os.environ["PATH"]}'}
    return subprocess.run(['ros2', 'launch', 'sauvim_thrusters', 'sauvim_thrusters.launch.py',
                           f'params_file:={params_file}', f'namespace:={namespace}'],
                          capture_output=True, text=True, timeout=90, env=env)


def _config_with(tmp_path, old: str, new: str):
    text = CONFIG.read_text()
    assert old in text
    path = tmp_path / 'refused.yaml'
    path.write_text(text.replace(old, new, 1))
    return path


def test_a_config_every_node_refuses_ends_the_launch_with_the_reason(tmp_path):
    path = _config_with(tmp_path, 'command_timeout: 0.5', 'command_timeout: -1.0')
    run = _launch(path, f'/refused_{os.getpid()}')
    text = run.stdout + run.stderr
    assert run.returncode == 1, text
    reasons = [ln for ln in text.splitlines() if '[launch]' in ln and 'exited with status 2' in ln]
    assert len(reasons) == 1, text  # the first node's; the others die in the shutdown
    assert 'sauvim_thrusters: configuration error:' in reasons[0], reasons
    assert "command_timeout" in reasons[0] and any(n in reasons[0] for n in NODE_NAMES)
    assert 'Traceback' not in text, text


def test_a_node_that_refuses_stops_the_nodes_that_started(tmp_path):
    """A typo of a key the allocator and the driver use; the estimator and the markers node
    do not use it (they warn and start, unless the launch stops them first), and the launch
    stops them: they do not run on without the allocator and the driver."""
    path = _config_with(tmp_path, 'command_timeout:', 'command_timout:')
    run = _launch(path, f'/typo_{os.getpid()}')
    text = run.stdout + run.stderr
    assert run.returncode == 1, text
    reason = next(ln for ln in text.splitlines() if '[launch]' in ln and 'exited with' in ln)
    assert "unknown parameter 'command_timout'; did you mean 'command_timeout'?" in reason
    for name in ('estimator_node', 'thruster_markers_node'):
        assert f"sending signal 'SIGINT' to process[{name}-" in text, text
    assert text.count('process has finished cleanly') == 2, text
