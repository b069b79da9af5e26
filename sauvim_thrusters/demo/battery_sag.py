"""sauvim_demo --battery-sag: a BlueROV2 Heavy dive on a sagging battery, with and without
supply compensation, side by side (issue 14, done-when 2 and item 6).

Runs two BlueROV2 Heavy pipelines (allocator_node, thruster_driver_node, estimator_node) side
by side in two namespaces on the same params file, one with ``supply.compensation`` true and
one false, and commands the same steps of body wrenches to both. The driver's battery is made
small (``battery.capacity`` CAPACITY_AH) so that it runs from 16.8 V down to 13 V within the
run. Per step it prints the command, the battery voltage, whether the compensated allocator
could attain the step, and the error of the estimated wrench (the mean over the last
AVERAGE_WINDOW s of the step) against the command for both, with the tolerance 3 % + 2 N
(N m on the moments) per axis.

    sauvim_demo --battery-sag [--config config/bluerov2_heavy.yaml] [--step-time 1.4]
        [--plot out/sauvim_battery_sag.png]

Exit 0 when every attainable step of the compensated loop is within tolerance and every
node stopped cleanly, 1 otherwise. The plot shows, per pipeline, the commanded and the
estimated wrench over the run and the battery voltage.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

# Steps (surge, sway, heave N; roll, pitch, yaw N m): mixed axes, both directions; the last
# ones are attainable on a full battery and near or past full throttle on an empty one.
STEPS = (
    (40.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 80.0, 0.0, 0.0, 0.0),
    (60.0, 30.0, 0.0, 0.0, 0.0, 5.0),
    (0.0, 0.0, -90.0, 0.0, 0.0, 0.0),
    (90.0, 0.0, 50.0, 0.0, 0.0, 0.0),
    (-60.0, 0.0, 0.0, 0.0, 0.0, -8.0),
    (0.0, 50.0, -60.0, 2.0, 0.0, 0.0),
    (115.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 120.0, 0.0, 0.0, 0.0),
    (120.0, 0.0, 0.0, 0.0, 0.0, 0.0),
)
CAPACITY_AH = 0.25  # drains 16.8 -> 13 V over the run (14 s at 30-80 A)
BATTERY_RATE = 20.0  # Hz
AVERAGE_WINDOW = 0.5  # s
RELATIVE_TOLERANCE, ABSOLUTE_TOLERANCE = 0.03, 2.0
NAMESPACES = {'compensated': '/comp', 'uncompensated': '/nocomp'}
NODES = ('allocator_node', 'thruster_driver_node', 'estimator_node')
AXIS_NAMES = ('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw')


def wrench_values(msg) -> np.ndarray:
    f, t = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def start(config: str, namespace: str, compensation: bool, log_dir: Path) -> list:
    from .processes import executables_dir
    procs = []
    for name in NODES:
        args = [str(executables_dir() / name), '--ros-args', '--params-file', config,
                '-r', f'__ns:={namespace}', '-p', f'battery.capacity:={CAPACITY_AH}',
                '-p', f'battery.publish_rate:={BATTERY_RATE}',
                '-p', f'supply.compensation:={"true" if compensation else "false"}']
        log = open(log_dir / f'{name}{namespace.replace("/", "_")}.log', 'wb')
        procs.append(subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT))
    return procs


def stop(procs) -> list[int]:
    for p in procs:
        if p.poll() is None:
            p.send_signal(2)
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(10))
        except subprocess.TimeoutExpired:
            p.kill()
            codes.append(p.wait())
    return codes


class Listener:
    """Records estimated_wrench, allocation/saturated, allocation/shortfall and battery_state
    of both pipelines (monotonic s)."""

    def __init__(self, node):
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import BatteryState
        from std_msgs.msg import Bool
        self.lock = threading.Lock()
        self.series: dict[str, list] = {}
        self.pubs = {}
        for key, ns in NAMESPACES.items():
            for topic, kind, value in (
                    ('estimated_wrench', WrenchStamped, wrench_values),
                    ('allocation/shortfall', WrenchStamped, wrench_values),
                    ('allocation/saturated', Bool, lambda m: float(m.data)),
                    ('battery_state', BatteryState, lambda m: m.voltage)):
                node.create_subscription(kind, f'{ns}/{topic}',
                                         self._recorder(f'{key}:{topic}', value), 10)
            self.pubs[key] = node.create_publisher(WrenchStamped, f'{ns}/cmd_wrench', 5)

    def _recorder(self, key, value):
        def callback(msg):
            with self.lock:
                self.series.setdefault(key, []).append((time.monotonic(), value(msg)))
        return callback

    def window(self, key: str, t0: float, t1: float) -> list:
        with self.lock:
            return [v for t, v in self.series.get(key, []) if t0 <= t <= t1]


def wrench_msg(values, stamp):
    from geometry_msgs.msg import WrenchStamped
    msg = WrenchStamped()
    msg.header.frame_id = 'base_link'
    msg.header.stamp = stamp
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in values)
    return msg


def run_nodes(config: str, step_time: float, listener_out: list | None = None
              ) -> tuple[list[dict], dict]:
    """The run, in an rclpy context already initialised: (rows, exit codes); the Listener
    with the time series is appended to ``listener_out`` (for the plot)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    log_dir = Path(tempfile.mkdtemp(prefix='sauvim_battery_sag_'))
    procs = {key: start(config, ns, key == 'compensated', log_dir)
             for key, ns in NAMESPACES.items()}
    node = rclpy.create_node(f'sauvim_battery_sag_{os.getpid()}_{time.time_ns() % 10**9}')
    listener = Listener(node)
    if listener_out is not None:
        listener_out.append(listener)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinning = [True]
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.02)
                                               for _ in iter(lambda: spinning[0], False)],
                               daemon=True)
    spinner.start()
    rows = []
    try:
        deadline = time.monotonic() + 30.0
        while not all(listener.window(f'{k}:{t}', 0, np.inf)
                      for k in NAMESPACES for t in ('estimated_wrench', 'battery_state')):
            if time.monotonic() > deadline:
                raise RuntimeError(f'the pipelines did not start (logs in {log_dir})')
            time.sleep(0.05)
        while not all(node.count_subscribers(f'{ns}/cmd_wrench') for ns in NAMESPACES.values()):
            time.sleep(0.05)
        t_start = time.monotonic()
        for number, step in enumerate(STEPS, 1):
            t0 = time.monotonic()
            with listener.lock:
                listener.series.setdefault('command', []).append((t0, np.array(step)))
            while time.monotonic() - t0 < step_time:
                stamp = node.get_clock().now().to_msg()
                for pub in listener.pubs.values():
                    pub.publish(wrench_msg(step, stamp))
                time.sleep(0.02)
            t1 = time.monotonic()
            row = {'step': number, 'command': list(step), 't': round(t1 - t_start, 2)}
            for key in NAMESPACES:
                estimates = listener.window(f'{key}:estimated_wrench', t1 - AVERAGE_WINDOW, t1)
                saturated = listener.window(f'{key}:allocation/saturated',
                                            t1 - AVERAGE_WINDOW, t1)
                shortfall = listener.window(f'{key}:allocation/shortfall',
                                            t1 - AVERAGE_WINDOW, t1)
                volts = listener.window(f'{key}:battery_state', t1 - AVERAGE_WINDOW, t1)
                error = np.mean(estimates, axis=0) - np.array(step)
                row[key] = {
                    'battery_V': float(np.mean(volts)),
                    'attainable': not any(saturated),
                    'shortfall': np.round(np.mean(shortfall, axis=0), 2).tolist(),
                    'error': error.round(3).tolist(),
                    'within': bool(np.all(np.abs(error) <= RELATIVE_TOLERANCE
                                          * np.abs(step) + ABSOLUTE_TOLERANCE))}
            rows.append(row)
    finally:
        spinning[0] = False
        spinner.join(2.0)
        executor.remove_node(node)
        codes = {key: stop(p) for key, p in procs.items()}
        node.destroy_node()
    return rows, codes


def worst(error, command) -> str:
    e, c = np.abs(error), np.abs(np.array(command))
    i = int(np.argmax(e - RELATIVE_TOLERANCE * c))
    axis = AXIS_NAMES[i]
    rel = f' ({100 * e[i] / c[i]:.1f} %)' if c[i] else ''
    return f'{e[i]:.2f} {axis}{rel}'


def print_table(rows) -> None:
    print('| step | command (N, N m) | battery V | attainable | compensated: worst axis error '
          '| within 3 % + 2 | uncompensated: worst axis error | within |')
    print('|---|---|---|---|---|---|---|---|')
    for r in rows:
        c, u = r['compensated'], r['uncompensated']
        cmd = ', '.join(f'{v:g}' for v in r['command'])
        print(f"| {r['step']} | {cmd} | {c['battery_V']:.2f} | "
              f"{'yes' if c['attainable'] else 'no: shortfall ' + str(c['shortfall'])} | "
              f"{worst(c['error'], r['command'])} | {'yes' if c['within'] else 'NO'} | "
              f"{worst(u['error'], r['command'])} | {'yes' if u['within'] else 'no'} |")


def write_plot(listener: Listener, path: Path) -> str:
    """Commanded and estimated surge, heave and yaw of both pipelines and the battery."""
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return 'no plot: matplotlib is not installed'
    commands = listener.series.get('command', [])
    if not commands:
        return 'no plot: nothing was commanded'
    t_start = commands[0][0]
    fig, axes = plt.subplots(4, 2, figsize=(13, 10), sharex=True)
    for col, key in enumerate(NAMESPACES):
        for row, axis in enumerate((0, 2, 5)):
            ax = axes[row][col]
            ct = [t - t_start for t, _ in commands] + [time.monotonic() - t_start]
            cv = [c[axis] for _, c in commands]
            ax.step(ct, cv + cv[-1:], where='post', color='k', label='commanded')
            est = listener.window(f'{key}:estimated_wrench', t_start, np.inf)
            times = [t - t_start for t, _ in listener.series.get(f'{key}:estimated_wrench', [])
                     if t >= t_start]
            ax.plot(times, [e[axis] for e in est], color='tab:blue' if col == 0 else 'tab:red',
                    label='estimated')
            unit = 'N m' if axis >= 3 else 'N'
            ax.set_ylabel(f'{AXIS_NAMES[axis]} ({unit})')
            if row == 0:
                ax.set_title(f'supply compensation {"on" if col == 0 else "off"}')
                ax.legend(loc='upper left')
        ax = axes[3][col]
        battery = [(t - t_start, v) for t, v in listener.series.get(f'{key}:battery_state', [])
                   if t >= t_start]
        ax.plot([t for t, _ in battery], [v for _, v in battery], color='tab:green')
        ax.set_ylabel('battery (V)')
        ax.set_xlabel('time (s)')
    fig.suptitle('BlueROV2 Heavy on a sagging battery: the estimated wrench with and without '
                 'supply compensation')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return f'plot written to {path}'


def run(args) -> int:
    """sauvim_demo --battery-sag (args from demo.parse_args)."""
    import rclpy
    from .processes import check_params_file, isolate_ros_network
    check_params_file(args.params_file)
    print(f'sauvim_demo --battery-sag: {args.params_file}, two pipelines (supply '
          f'compensation on in {NAMESPACES["compensated"]}, off in '
          f'{NAMESPACES["uncompensated"]}), battery.capacity {CAPACITY_AH} Ah so that it '
          f'sags from 16.8 V within the run\n  {isolate_ros_network()}', flush=True)
    rclpy.init()
    listeners: list = []
    try:
        rows, codes = run_nodes(args.params_file, args.step_time, listeners)
    finally:
        rclpy.try_shutdown()
    print_table(rows)
    if args.plot and listeners:
        print(write_plot(listeners[0], Path(args.plot)))
    bad_exit = {k: c for k, c in codes.items() if any(c)}
    if bad_exit:
        print(f'nodes exited non-zero: {bad_exit}')
    ok = all(r['compensated']['within'] for r in rows if r['compensated']['attainable'])
    print('sauvim_demo --battery-sag: ' + (
        'every attainable step within 3 % + 2 N with compensation' if ok and not bad_exit
        else 'FAILED'))
    return 0 if ok and not bad_exit else 1
