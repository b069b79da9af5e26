"""``--help`` of every executable and script: exit 0 with its usage, and no ROS started
(rclpy.init writes a log file into ROS_LOG_DIR: the folder stays empty)."""

import ast
import os
import subprocess
import sys

import pytest

from support import INSTALL_BIN, ROOT


def _console_scripts() -> list[str]:
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return [entry.split('=')[0].strip() for entry in ast.literal_eval(value)]
    raise AssertionError('setup.py declares no console_scripts')


EXECUTABLES = sorted(_console_scripts() + [p.name for p in (ROOT / 'bin').iterdir()])
SCRIPTS = sorted(f'{folder}/{p.name}' for folder in ('scripts', 'benchmarks')
                 for p in (ROOT / folder).iterdir() if p.suffix in ('.py', '.sh'))
NODES = ('allocator_node', 'thruster_driver_node', 'estimator_node',
         'thruster_markers_node', 'sauvim_pipeline', 'robot_description_publisher',
         'ardusub_bridge')


def _run(args, tmp_path):
    log_dir = tmp_path / 'ros_logs'
    log_dir.mkdir()
    env = {**os.environ, 'ROS_LOG_DIR': str(log_dir),
           'PATH': f'{INSTALL_BIN}{os.pathsep}{os.environ["PATH"]}'}
    run = subprocess.run(args, capture_output=True, text=True, timeout=60, env=env,
                         cwd=ROOT)
    return run, sorted(p.name for p in log_dir.rglob('*'))


@pytest.mark.parametrize('name', EXECUTABLES)
def test_every_executable_answers_help_without_starting_ros(name, tmp_path):
    run, logs = _run([str(INSTALL_BIN / name), '--help'], tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.lower().startswith('usage:'), run.stdout
    assert logs == [], f'{name} --help started ROS: {logs}'
    if name in NODES:
        assert '--ros-args --params-file' in run.stdout
        assert 'Topics' in run.stdout and 'example configs are in' in run.stdout


@pytest.mark.parametrize('name', SCRIPTS)
def test_every_script_answers_help_without_starting_ros(name, tmp_path):
    path = ROOT / name
    interpreter = 'bash' if name.endswith('.sh') else sys.executable
    args = [interpreter, str(path), '--help']
    run, logs = _run(args, tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.lower().startswith('usage:'), run.stdout
    assert logs == [], f'{name} --help started ROS: {logs}'


def test_a_node_that_starts_well_says_so_in_one_line(ros):
    from support import NodeProcess, wait_until
    node = NodeProcess('allocator_node')
    try:
        assert wait_until(lambda: 'ready:' in node.output(), 30), node.output()
    finally:
        assert node.stop() == 0
    (line,) = [text for text in node.output().splitlines() if 'ready:' in text]
    assert 'config ' in line and 'sauvim.yaml' in line
    assert '8 thrusters' in line and 'EventsExecutor' in line
