"""The demo's node processes: an isolated ROS network, the params file checked as the nodes
will check it, the installed executables started and stopped, and why one died.

Shared by ``sauvim_demo`` and its battery-sag scenario.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from ..vehicle.config import ConfigError, SystemConfig
from ..vehicle.params_file import (ParamsFileError, check_params_file as check_ros_syntax,
                                   read_params_file, unknown_key_message, unknown_keys)

NODES = ('allocator_node', 'thruster_driver_node', 'estimator_node')


class DemoError(Exception):
    """Ends the demo with a message and an exit status, without a traceback."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


class NodeLogs:
    """A temporary folder for the nodes' output, as a context. Removed when the run ends with
    every node stopped cleanly or is interrupted; kept when a node failed (``keep()``, or an
    error ends the run), and then named, so that the node's whole output can be read."""

    def __init__(self, prefix: str):
        self.path = Path(tempfile.mkdtemp(prefix=prefix))
        self.kept = False

    def keep(self) -> str:
        self.kept = True
        return f'the nodes\' output is kept in {self.path}'

    def __enter__(self) -> NodeLogs:
        return self

    def __exit__(self, kind, error, traceback) -> None:
        if kind is not None and not issubclass(kind, KeyboardInterrupt):
            if str(self.path) not in str(error):
                print(f'sauvim_demo: {self.keep()}', file=sys.stderr)
            self.kept = True
        if not self.kept:
            shutil.rmtree(self.path, ignore_errors=True)


def isolate_ros_network(environ=os.environ) -> str:
    """Own domain and localhost discovery unless the user set them (before rclpy.init and the
    nodes start, which inherit it); the line that says which."""
    notes = []
    if environ.get('ROS_DOMAIN_ID', '').strip():
        notes.append(f"ROS_DOMAIN_ID={environ['ROS_DOMAIN_ID']} (yours)")
    else:
        environ['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 101)  # 1-101: valid Fast DDS ports
        notes.append(f"ROS_DOMAIN_ID={environ['ROS_DOMAIN_ID']} (the demo's own; set it to "
                     'choose)')
    if environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '').strip():
        notes.append(f"ROS_AUTOMATIC_DISCOVERY_RANGE={environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
                     ' (yours)')
    else:
        environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        notes.append("ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (the demo's own: no other "
                     'machine hears or drives it)')
    return ', '.join(notes)


def check_params_file(path: str):
    """The config the nodes will get, validated as they will validate it, plus every unknown
    key as an error (a node refuses only a typo of a key it uses, and warns about the others
    in its log). DemoError (exit 2) names the problem."""
    from ..nodes.thruster_driver_node import fault_param
    try:
        check_ros_syntax(path)  # as the nodes do before rclpy.init
    except ParamsFileError as err:
        raise DemoError(f'configuration error: {err}') from None
    try:
        per_node = {node: read_params_file(path, node) for node in NODES}
    except (ConfigError, OSError) as err:
        raise DemoError(f'configuration error in {path}: {err}') from None
    names = per_node['thruster_driver_node'].get('thruster_names')
    names = names if isinstance(names, list) else []
    faults = [fault_param(str(n), f) for n in names for f in ('kind', 'value')]
    unknown: dict[str, str | None] = {}
    known_somewhere = set()
    for node, params in per_node.items():
        flagged = dict(unknown_keys(params, faults if node == 'thruster_driver_node' else ()))
        known_somewhere |= set(params) - set(flagged)
        unknown.update(flagged)
    errors = [unknown_key_message(k, s) for k, s in unknown.items() if k not in known_somewhere]
    if errors:  # first: a misspelled required key is also reported missing below
        raise DemoError(f'configuration error in {path}: ' + '; '.join(errors))
    try:
        return SystemConfig.from_parameters(per_node['allocator_node'])  # = load_config(path)
    except ConfigError as err:
        raise DemoError(f'configuration error in {path}: {err}') from None


def executables_dir() -> Path:
    from ament_index_python.packages import get_package_prefix
    return Path(get_package_prefix('sauvim_thrusters')) / 'lib' / 'sauvim_thrusters'


def start_nodes(params_file: str, log_dir: Path) -> dict[str, subprocess.Popen]:
    procs = {}
    for name in NODES:
        with open(log_dir / f'{name}.log', 'wb') as log:
            procs[name] = subprocess.Popen(
                [str(executables_dir() / name), '--ros-args', '--params-file', params_file],
                stdout=log, stderr=subprocess.STDOUT)
    return procs


def stop_nodes(procs: dict[str, subprocess.Popen]) -> dict[str, int]:
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    codes = {}
    for name, p in procs.items():
        try:
            codes[name] = p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            codes[name] = p.wait()
    return codes


def node_reason(log_dir: Path, name: str) -> str:
    """What a node said about why it stopped: its error lines, else its last lines."""
    try:
        lines = [ln.strip() for ln in
                 (log_dir / f'{name}.log').read_text(errors='replace').splitlines() if ln.strip()]
    except OSError:
        return '(no output)'
    errors = [ln for ln in lines if 'error' in ln.lower()]
    return ' | '.join(errors[-3:] or lines[-3:]) or '(no output)'


def dead_node_error(procs, log_dir: Path, when: str) -> DemoError | None:
    for name, p in procs.items():
        code = p.poll()
        if code is not None:
            return DemoError(f'{name} exited with status {code} {when}: '
                             f'{node_reason(log_dir, name)} (its whole output: '
                             f'{log_dir / f"{name}.log"})', code=2 if code == 2 else 1)
    return None
