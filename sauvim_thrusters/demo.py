"""sauvim_demo: the whole pipeline on SAUVIM, step by step.

Starts allocator_node, thruster_driver_node and estimator_node (the installed
executables, found as ``ros2 run`` finds them) with a params file, commands a
scenario of wrenches, and prints per step the commanded, achieved and
estimated wrench and the per-thruster voltages. With matplotlib installed it
also draws the run to a PNG. Stops every node and exits 0 when all went well.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState

from .config import load_config
from .geometry import AXES
from .node_support import fill_wrench, wrench_to_array

NODES = ('allocator_node', 'thruster_driver_node', 'estimator_node')


@dataclass
class Step:
    title: str
    wrench: tuple[float, ...]
    center_of_mass: tuple[float, float, float] | None = None  # set before the step
    expect_exact: bool = True


SCENARIO = (
    Step('pure surge 200 N', (200, 0, 0, 0, 0, 0)),
    Step('pure sway 80 N', (0, 80, 0, 0, 0, 0)),
    Step('pure heave 150 N', (0, 0, 150, 0, 0, 0)),
    Step('pure yaw 60 N m', (0, 0, 0, 0, 0, 60)),
    Step('combined: surge, heave, pitch, yaw', (120, -30, 60, 5, -20, 25)),
    Step('beyond the limits: surge 700 N', (700, 0, 0, 0, 0, 0), expect_exact=False),
    Step('heave 150 N, centre of mass 0.35 m forward (manipulator out)', (0, 0, 150, 0, 0, 0),
         center_of_mass=(0.40, 0.0, 0.1)),
    Step('surge 200 N, centre of mass back', (200, 0, 0, 0, 0, 0),
         center_of_mass=(0.05, 0.0, 0.1)),
)


@dataclass
class Recorder:
    """Time series of everything the demo listens to (thread-safe appends)."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    series: dict = field(default_factory=dict)

    def add(self, key: str, values) -> None:
        with self.lock:
            self.series.setdefault(key, []).append((time.monotonic(), np.asarray(values)))

    def window(self, key: str, t0: float, t1: float) -> np.ndarray:
        with self.lock:
            rows = [v for t, v in self.series.get(key, []) if t0 <= t <= t1]
        return np.array(rows)


def executables_dir() -> Path:
    from ament_index_python.packages import get_package_prefix
    return Path(get_package_prefix('sauvim_thrusters')) / 'lib' / 'sauvim_thrusters'


def start_nodes(params_file: str, log_dir: Path) -> dict[str, subprocess.Popen]:
    procs = {}
    for name in NODES:
        log = open(log_dir / f'{name}.log', 'wb')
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


def format_row(label: str, values) -> str:
    return f'  {label:<12}' + ''.join(f'{v:>9.1f}' for v in values)


def run(args) -> int:
    cfg = load_config(args.params_file)
    names = list(cfg.names)
    log_dir = Path(tempfile.mkdtemp(prefix='sauvim_demo_'))
    print(f'sauvim_demo: {len(names)} thrusters from {args.params_file}; node logs in {log_dir}')
    procs = start_nodes(args.params_file, log_dir)
    rclpy.init()
    node = rclpy.create_node('sauvim_demo')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinning = threading.Event()
    spinning.set()

    def spin():
        while spinning.is_set():
            executor.spin_once(timeout_sec=0.05)
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    rec = Recorder()
    node.create_subscription(WrenchStamped, 'allocation/achieved_wrench',
                             lambda m: rec.add('achieved', wrench_to_array(m.wrench)), 10)
    node.create_subscription(WrenchStamped, 'estimated_wrench',
                             lambda m: rec.add('estimated', wrench_to_array(m.wrench)), 10)
    node.create_subscription(JointState, 'thrusters/cmd_voltage',
                             lambda m: rec.add('voltage', m.effort), 10)
    pub = node.create_publisher(WrenchStamped, 'cmd_wrench', 5)
    clients = {n: AsyncParameterClient(node, n) for n in ('allocator_node', 'estimator_node')}
    failures = []
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() == 0 or not all(
                c.services_are_ready() for c in clients.values()):
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs.values()):
                raise RuntimeError('the nodes did not come up; see the logs in ' + str(log_dir))
            time.sleep(0.1)
        for number, step in enumerate(SCENARIO, 1):
            if step.center_of_mass is not None:
                for client in clients.values():
                    future = client.set_parameters([Parameter(
                        'center_of_mass', Parameter.Type.DOUBLE_ARRAY,
                        [float(c) for c in step.center_of_mass])])
                    while not future.done():
                        time.sleep(0.01)
                    if not future.result().results[0].successful:
                        raise RuntimeError(future.result().results[0].reason)
            t_start = time.monotonic()
            t_end = t_start + args.step_time
            while time.monotonic() < t_end:
                msg = WrenchStamped()
                msg.header.frame_id = cfg.frame_id
                msg.header.stamp = node.get_clock().now().to_msg()
                fill_wrench(msg, step.wrench)
                pub.publish(msg)
                rec.add('commanded', step.wrench)
                time.sleep(1.0 / args.rate)
            t_avg = t_end - 0.5
            achieved = rec.window('achieved', t_avg, t_end).mean(axis=0)
            estimated = rec.window('estimated', t_avg, t_end).mean(axis=0)
            voltage = rec.window('voltage', t_avg, t_end)[-1]
            cmd = np.array(step.wrench, dtype=float)
            reference = cmd if step.expect_exact else achieved
            tolerance = 0.03 * np.linalg.norm(reference) + 2.0
            ok = bool(np.all(np.abs(estimated - reference) <= tolerance))
            if step.expect_exact:
                ok = ok and bool(np.allclose(achieved, cmd, atol=1e-3))
            else:
                ok = ok and bool(np.linalg.norm(achieved) < np.linalg.norm(cmd))
            if not ok:
                failures.append(step.title)
            com = '' if step.center_of_mass is None else f'  [center_of_mass -> ' \
                f'{list(step.center_of_mass)}]'
            print(f'\nstep {number}/{len(SCENARIO)}: {step.title}{com}')
            print('  ' + ' ' * 12 + ''.join(f'{a:>9}' for a in AXES) + '   (N, N m)')
            print(format_row('commanded', cmd))
            print(format_row('achieved', achieved))
            print(format_row('estimated', estimated))
            print('  voltages V  ' + '  '.join(f'{n} {v:+.2f}'
                                               for n, v in zip(names, voltage, strict=True)))
            print(f'  -> {"ok" if ok else "CHECK FAILED"}: estimate within 3 % + 2 of '
                  f'{"the command" if step.expect_exact else "the achieved (saturated) wrench"}')
        if args.plot:
            write_plot(rec, names, Path(args.plot))
    finally:
        codes = stop_nodes(procs)
        spinning.clear()
        spinner.join(2)
        node.destroy_node()
        rclpy.try_shutdown()
    bad_exit = {n: c for n, c in codes.items() if c != 0}
    if bad_exit:
        print(f'\nnodes exited non-zero: {bad_exit} (logs in {log_dir})')
    if failures:
        print(f'\nchecks failed: {failures}')
    print('\nsauvim_demo: ' + ('all steps ok, every node stopped cleanly'
                               if not failures and not bad_exit else 'FAILED'))
    return 0 if not failures and not bad_exit else 1


def write_plot(rec: Recorder, names: list[str], path: Path) -> None:
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        print('\n(matplotlib is not installed: no plot; pip install matplotlib for one)')
        return
    with rec.lock:
        series = {k: list(v) for k, v in rec.series.items()}
    t0 = min(t for t, _ in series['commanded'])

    def arrays(key):
        rows = series.get(key, [])
        return np.array([t - t0 for t, _ in rows]), np.array([v for _, v in rows])

    t_cmd, cmd = arrays('commanded')
    t_ach, ach = arrays('achieved')
    t_est, est = arrays('estimated')
    fig, axes = plt.subplots(7, 1, figsize=(11, 15), sharex=True)
    for i, axis in enumerate(AXES):
        ax = axes[i]
        ax.plot(t_cmd, cmd[:, i], label='commanded', color='0.6', lw=3, ls='--')
        ax.plot(t_ach, ach[:, i], label='achieved (A T of the allocation)', color='tab:blue',
                lw=1.5)
        ax.plot(t_est, est[:, i], label='estimated from shaft speeds', color='tab:orange',
                lw=1)
        ax.set_ylabel(f'{axis}\n[{"N" if i < 3 else "N m"}]')
        ax.grid(alpha=0.3)
    axes[0].legend(loc='upper right', fontsize=8)
    t_v, v = arrays('voltage')
    for j, name in enumerate(names):
        axes[6].plot(t_v, v[:, j], label=name, lw=1)
    axes[6].set_ylabel('voltage [V]')
    axes[6].set_xlabel('time [s]')
    axes[6].legend(loc='upper right', fontsize=7, ncol=4)
    axes[6].grid(alpha=0.3)
    fig.suptitle('sauvim_demo: commanded/achieved vs estimated body wrench, amplifier voltages')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    print(f'\nplot written to {path}')


def main(argv=None) -> None:
    default_params = os.path.join(os.path.dirname(__file__), '..', 'config', 'sauvim.yaml')
    try:
        from ament_index_python.packages import get_package_share_directory
        default_params = os.path.join(get_package_share_directory('sauvim_thrusters'),
                                      'config', 'sauvim.yaml')
    except (ImportError, LookupError):
        pass
    parser = argparse.ArgumentParser(prog='sauvim_demo', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--params-file', default=default_params,
                        help='ROS 2 parameters file for all three nodes (default: %(default)s)')
    parser.add_argument('--step-time', type=float, default=3.0,
                        help='seconds per scenario step (default: %(default)s)')
    parser.add_argument('--rate', type=float, default=50.0,
                        help='command rate in Hz (default: %(default)s)')
    parser.add_argument('--plot', default='out/sauvim_demo.png',
                        help='PNG to write when matplotlib is installed; "" for none '
                             '(default: %(default)s)')
    args = parser.parse_args(rclpy.utilities.remove_ros_args(argv if argv is not None
                                                             else sys.argv)[1:])
    if args.step_time < 1.0 or args.rate <= 0:
        parser.error('--step-time must be >= 1 s and --rate positive')
    sys.exit(run(args))


if __name__ == '__main__':
    main()
