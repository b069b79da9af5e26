"""Helpers for topic-level tests: node executables as subprocesses and a probe node.

The nodes are the real executables of the installed package, found as ``ros2 run`` finds them:
``<prefix>/lib/sauvim_thrusters`` of the prefix the ament index (``AMENT_PREFIX_PATH``, which
sourcing a workspace or ``scripts/ros_env.sh`` sets) gives, whatever the workspace layout.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import rclpy
from ament_index_python.packages import PackageNotFoundError, get_package_prefix
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'sauvim_thrusters'
try:
    INSTALL_BIN: Path | None = Path(get_package_prefix(PACKAGE)) / 'lib' / PACKAGE
except (PackageNotFoundError, OSError):  # not in the index, or no AMENT_PREFIX_PATH
    INSTALL_BIN = None
CONFIG = ROOT / 'config' / 'sauvim.yaml'
HEAVY = ROOT / 'config' / 'bluerov2_heavy.yaml'
# The workplace's shared data (rig runs, the Blue Robotics T200 tables) beside the checkout, or
# where SAUVIM_SHARED points (a standard workspace's copy of the package has no ../shared).
SHARED = Path(os.environ.get('SAUVIM_SHARED', ROOT.parent / 'shared'))
RIG_DATA = SHARED / 'rig-data'
THRUSTER_DATA = SHARED / 'thruster-data'
NODES = ('allocator_node', 'thruster_driver_node', 'estimator_node')
# A real third-party robot description (CentraleNantes BlueROV2, shared/urdf/README.md).
REAL_DESCRIPTION = SHARED / 'urdf' / 'bluerov2_description' / 'urdf' / 'bluerov2.xacro'


def launch_unavailable() -> str | None:
    """Why ``ros2 launch`` cannot run here, or None (the ROS 2 CLI is an optional extra)."""
    if shutil.which('ros2') is None:
        return 'the ros2 CLI is not installed (bash ../shared/ros2-cli/install.sh .venv)'
    try:
        import launch  # noqa: F401
        import launch_ros  # noqa: F401
    except ImportError as err:
        return f'launch is not installed ({err}; bash ../shared/ros2-cli/install.sh .venv)'
    return None


def executable(name: str) -> str:
    if INSTALL_BIN is None:
        raise RuntimeError(f'{PACKAGE} is not in the ament index (AMENT_PREFIX_PATH): build and '
                           'source it first (make build and . scripts/ros_env.sh, or colcon '
                           'build and source install/setup.bash)')
    path = INSTALL_BIN / name
    if not path.exists():
        raise RuntimeError(f'{path} is missing: rebuild (make build, or colcon build)')
    return str(path)


class NodeProcess:
    """One node executable run as a subprocess; ``stop()`` sends SIGINT and waits."""

    def __init__(self, name: str, params_file=CONFIG, params: dict | None = None,
                 namespace: str | None = None, log_dir: Path | None = None,
                 extra_ros_args: list[str] | None = None, env: dict | None = None):
        self.name = name
        args = [executable(name), '--ros-args']
        if params_file is not None:
            args += ['--params-file', str(params_file)]
        for key, value in (params or {}).items():
            args += ['-p', f'{key}:={_ros_value(value)}']
        if namespace:
            args += ['-r', f'__ns:={namespace}']
        args += extra_ros_args or []
        self.log_path = Path(log_dir or os.environ.get('ROS_LOG_DIR', '/tmp')) / (
            f'{name}-{(namespace or "").strip("/").replace("/", "_")}-{time.time_ns()}.log')
        self._log = open(self.log_path, 'w+b')
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                     env={**os.environ, **(env or {})})

    def stop(self, sig=signal.SIGINT, timeout: float = 10.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors='replace')

    def wait(self, timeout: float) -> int:
        return self.proc.wait(timeout)


def _ros_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_ros_value(v) for v in value) + ']'
    return str(value)


class Pipeline:
    """The three nodes (or a subset) of one vehicle; a context manager."""

    def __init__(self, nodes=NODES, **kwargs):
        self.processes = {name: NodeProcess(name, **kwargs) for name in nodes}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def stop(self) -> dict[str, int]:
        return {name: p.stop() for name, p in self.processes.items()}

    def __getitem__(self, name) -> NodeProcess:
        return self.processes[name]


class Probe:
    """An in-test rclpy node spun in a background thread; records the last messages."""

    def __init__(self, name: str = 'probe', namespace: str | None = None):
        self.node: Node = rclpy.create_node(f'{name}_{os.getpid()}_{time.time_ns() % 10**9}',
                                            namespace=namespace)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.messages: dict[str, list] = {}
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._command_pubs = {}
        self._running = True
        self._thread.start()

    def _spin(self):
        while self._running and rclpy.ok():
            self.executor.spin_once(timeout_sec=0.02)

    def subscribe(self, msg_type, topic: str, qos=10, keep: int = 100000):
        store = self.messages.setdefault(topic, [])

        def callback(msg):
            with self.lock:
                store.append((time.monotonic(), msg))
                if len(store) > keep:
                    del store[:len(store) - keep]
        self.node.create_subscription(msg_type, topic, callback, qos)
        return store

    def publisher(self, msg_type, topic: str, qos=5):
        return self.node.create_publisher(msg_type, topic, qos)

    def last(self, topic: str):
        with self.lock:
            store = self.messages.get(topic, [])
            return store[-1][1] if store else None

    def all(self, topic: str) -> list:
        with self.lock:
            return [m for _, m in self.messages.get(topic, [])]

    def since(self, topic: str, t: float) -> list:
        with self.lock:
            return [m for ts, m in self.messages.get(topic, []) if ts >= t]

    def clear(self, topic: str | None = None):
        with self.lock:
            for key in ([topic] if topic else list(self.messages)):
                self.messages.get(key, []).clear()

    def wait_for(self, topic: str, predicate=lambda m: True, timeout: float = 10.0,
                 since: float | None = None):
        """First message on ``topic`` (received after ``since``) matching ``predicate``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                for ts, m in self.messages.get(topic, []):
                    if (since is None or ts >= since) and predicate(m):
                        return m
            time.sleep(0.01)
        return None

    def command(self, values, duration: float, rate: float = 50.0, topic: str = 'cmd_wrench',
                frame_id: str = 'base_link'):
        """Publish the same wrench at ``rate`` for ``duration`` seconds, stamped now."""
        from geometry_msgs.msg import WrenchStamped
        if topic not in self._command_pubs:
            self._command_pubs[topic] = self.publisher(WrenchStamped, topic)
        pub = self._command_pubs[topic]
        end = time.monotonic() + duration
        while time.monotonic() < end:
            pub.publish(wrench_msg(values, frame_id, self.node.get_clock().now().to_msg()))
            time.sleep(1.0 / rate)

    def close(self):
        self._running = False
        self._thread.join(2.0)
        self.executor.remove_node(self.node)
        self.node.destroy_node()


def wait_until(condition, timeout: float = 10.0, period: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(period)
    return bool(condition())


def wrench_msg(values, frame_id='base_link', stamp=None):
    from geometry_msgs.msg import WrenchStamped
    msg = WrenchStamped()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in values)
    return msg


def wrench_values(msg) -> list[float]:
    w = msg.wrench
    return [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]


def esc_supply(cfg) -> dict:
    """Driver parameters that run the ESC plants on a fixed supply at the thrusters' nominal
    supply_voltage: the loop is then checked without the battery's sag, which the allocator
    compensates with supply compensation (test_supply_compensation.py)."""
    supplies = {t.esc.supply_voltage for t in cfg.thrusters if t.esc is not None}
    return {'battery.fixed_voltage': supplies.pop()} if len(supplies) == 1 else {}


def real_bluerov2_params(**extra) -> dict:
    """Parameters of the real BlueROV2 description's vehicle: bluerov2_heavy.yaml's first
    six thrusters as its joints thruster1..6, frame bluerov2/base_link, five axes (this
    layout does not span pitch), the geometry from the description."""
    from sauvim_thrusters.vehicle.params_file import read_params_file
    heavy = read_params_file(str(HEAVY), 'allocator_node')
    names = [f'thruster{i}' for i in range(1, 7)]
    params = {k: v for k, v in heavy.items() if not k.startswith('thrusters.')}
    for new, old in zip(names, heavy['thruster_names']):
        prefix = f'thrusters.{old}.'
        for key, value in heavy.items():
            if key.startswith(prefix) and key[len(prefix):] not in ('position', 'direction'):
                params[f'thrusters.{new}.{key[len(prefix):]}'] = value
    params.update({'thruster_names': names, 'frame_id': 'bluerov2/base_link',
                   'controlled_axes': ['surge', 'sway', 'heave', 'roll', 'yaw'],
                   'geometry.source': 'robot_description', **extra})
    return params


def linprog_limits(cfg, lower, upper):
    """Each controlled axis's largest pure positive and negative value within the thrust
    bounds, by scipy's HiGHS (the independent reference of the wrench limits):
    (maximum, minimum), 0 on uncontrolled axes."""
    import numpy as np
    from scipy.optimize import linprog
    A = cfg.geometry.matrix
    maximum, minimum = np.zeros(6), np.zeros(6)
    for k, axis in enumerate(cfg.geometry.axis_index):
        others = np.delete(A, k, axis=0)
        for sign, out in ((1.0, maximum), (-1.0, minimum)):
            res = linprog(-sign * A[k], A_eq=others, b_eq=np.zeros(len(others)),
                          bounds=list(zip(lower, upper)), method='highs')
            assert res.status == 0, res.message
            out[axis] = A[k] @ res.x
    return maximum, minimum
