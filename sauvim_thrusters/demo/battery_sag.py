"""sauvim_demo --battery-sag: a BlueROV2 Heavy dive on a sagging battery, with and without
supply compensation, side by side.

Runs two BlueROV2 Heavy pipelines (allocator_node, thruster_driver_node, estimator_node) side
by side in two namespaces on the same params file, one with ``supply.compensation`` true and
one false, and commands the same steps of body wrenches to both. The driver's battery is made
small (``battery.capacity`` CAPACITY_AH) so that it runs from 16.8 V down to 13 V within the
run. Per step it prints the command, the battery voltage, and the error of the estimated
wrench (the mean over the last AVERAGE_WINDOW s of the step) against the command for both,
with the tolerance 3 % + 2 N (N m on the moments) per axis, and one verdict per pipeline in
the words the closing summary counts: within the tolerance; unattainable, the best the
thrusters can give (the compensated allocator reports a shortfall: the battery has sagged
below what the step needs); or outside the tolerance, which fails the check with compensation
and is what the uncompensated loop shows.

    sauvim_demo --battery-sag [--config config/bluerov2_heavy.yaml] [--step-time 1.4]
        [--plot out/sauvim_battery_sag.png]

Exit 0 when no step of the compensated loop is outside the tolerance (each is within it or
unattainable) and every node stopped cleanly, 1 otherwise. The plot shows, per pipeline, the
commanded and the estimated wrench on every axis the steps command, and the battery voltage.
"""

from __future__ import annotations

import os
import subprocess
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
TOLERANCE = f'{RELATIVE_TOLERANCE:.0%} + {ABSOLUTE_TOLERANCE:g} N'.replace('%', ' %')
# A step's verdict per pipeline, one vocabulary for the table and the summary.
WITHIN = f'within {TOLERANCE}'
UNATTAINABLE = 'unattainable: the best the thrusters can give'
OUTSIDE = f'outside {TOLERANCE}'


def commanded_axes(steps=STEPS) -> list[int]:
    """The axes some step commands (what the plot shows)."""
    return [i for i in range(6) if any(step[i] for step in steps)]


def unit(axis: int) -> str:
    return 'N m' if axis >= 3 else 'N'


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
        with open(log_dir / f'{name}{namespace.replace("/", "_")}.log', 'wb') as log:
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
        self.t_end = None  # when the last step ended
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
    with the time series is appended to ``listener_out`` (for the plot). The nodes' output
    goes to a temporary folder, removed at the end unless a node failed."""
    from .processes import NodeLogs
    with NodeLogs('sauvim_battery_sag_') as logs:
        rows, codes = _run(config, step_time, listener_out, logs.path)
        if any(any(c) for c in codes.values()):
            print(f'nodes exited non-zero: {codes}; {logs.keep()}')
    return rows, codes


def _run(config, step_time, listener_out, log_dir: Path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from .processes import DemoError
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
                raise DemoError(f'the pipelines did not start within 30 s; the nodes\' output '
                                f'is in {log_dir}', code=1)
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
            t1 = listener.t_end = time.monotonic()
            rows.append(measure_step(listener, number, step, t1, round(t1 - t_start, 2)))
    finally:
        spinning[0] = False
        spinner.join(2.0)
        executor.remove_node(node)
        codes = {key: stop(p) for key, p in procs.items()}
        node.destroy_node()
    return rows, codes


def measure_step(listener: Listener, number: int, step, t1: float, t: float) -> dict:
    row = {'step': number, 'command': list(step), 't': t}
    for key in NAMESPACES:
        def window(topic):
            return listener.window(f'{key}:{topic}', t1 - AVERAGE_WINDOW, t1)
        error = np.mean(window('estimated_wrench'), axis=0) - np.array(step)
        row[key] = {
            'battery_V': float(np.mean(window('battery_state'))),
            'attainable': not any(window('allocation/saturated')),
            'shortfall': np.round(np.mean(window('allocation/shortfall'), axis=0), 2).tolist(),
            'error': error.round(3).tolist(),
            'within': bool(np.all(np.abs(error) <= RELATIVE_TOLERANCE * np.abs(step)
                                  + ABSOLUTE_TOLERANCE))}
    return row


def worst(error, command) -> str:
    e, c = np.abs(error), np.abs(np.array(command))
    i = int(np.argmax(e - RELATIVE_TOLERANCE * c))
    axis = AXIS_NAMES[i]
    rel = f' ({100 * e[i] / c[i]:.1f} %)' if c[i] else ''
    return f'{e[i]:.2f} {axis}{rel}'


def verdict(side: dict) -> str:
    """WITHIN, UNATTAINABLE or OUTSIDE: within the tolerance first (a step the allocator
    just reached counts as reached)."""
    if side['within']:
        return WITHIN
    return OUTSIDE if side['attainable'] else UNATTAINABLE


def verdict_text(side: dict) -> str:
    """The verdict as the table prints it: an unattainable step says by how much."""
    words = verdict(side)
    if words == UNATTAINABLE:
        shortfall = np.abs(side['shortfall'])
        i = int(np.argmax(shortfall))
        words += f' (short {shortfall[i]:.1f} {unit(i)} {AXIS_NAMES[i]})'
    return words


def print_table(rows) -> None:
    print('| step | command (N, N m) | battery V | compensated: worst axis error | compensated '
          '| uncompensated: worst axis error | uncompensated |')
    print('|---|---|---|---|---|---|---|')
    for r in rows:
        c, u = r['compensated'], r['uncompensated']
        cmd = ', '.join(f'{v:g}' for v in r['command'])
        print(f"| {r['step']} | {cmd} | {c['battery_V']:.2f} | "
              f"{worst(c['error'], r['command'])} | {verdict_text(c)} | "
              f"{worst(u['error'], r['command'])} | {verdict(u)} |")


def summary(rows, bad_exit: dict) -> tuple[bool, str]:
    """(passed, the closing lines), counting the table's verdicts in the table's words."""
    verdicts = [verdict(r['compensated']) for r in rows]
    unattainable = [r['step'] for r, v in zip(rows, verdicts) if v == UNATTAINABLE]
    outside = [r['step'] for r, v in zip(rows, verdicts) if v == OUTSIDE]
    reached = [r for r, v in zip(rows, verdicts) if v != UNATTAINABLE]
    without = sum(verdict(r['uncompensated']) == WITHIN for r in reached)
    lines = [f'with compensation: {verdicts.count(WITHIN)} of {len(rows)} steps {WITHIN}, '
             f'{len(unattainable)} {UNATTAINABLE}'
             + (f' (step {", ".join(map(str, unattainable))}: the battery had sagged below '
                'what the step needs; the shortfall is in the table)' if unattainable else '')
             + f', {len(outside)} {OUTSIDE}'
             + (f' (step {", ".join(map(str, outside))})' if outside else ''),
             f'without compensation: {without} of those {len(reached)} steps {WITHIN}']
    passed = not outside and not bad_exit
    if bad_exit:
        lines.append(f'nodes exited non-zero: {bad_exit}')
    lines.append('sauvim_demo --battery-sag: ' + (
        f'passed: no step with compensation {OUTSIDE}, every node stopped cleanly'
        if passed else 'FAILED'))
    return passed, '\n'.join(lines)


def draw(series: dict, t_end: float):
    """The figure: per pipeline (columns), the commanded and estimated wrench on each axis a
    step commands, then the battery; time from the first step to the end of the last."""
    import matplotlib.pyplot as plt
    commands = series['command']
    t_start = commands[0][0]
    axes_shown = commanded_axes([c for _, c in commands])
    fig, axes = plt.subplots(len(axes_shown) + 1, 2, figsize=(13, 2.3 * len(axes_shown) + 3),
                             sharex=True, squeeze=False)

    def in_run(key):
        return [(t - t_start, v) for t, v in series.get(key, []) if t_start <= t <= t_end]

    for col, key in enumerate(NAMESPACES):
        estimated = in_run(f'{key}:estimated_wrench')
        for row, axis in enumerate(axes_shown):
            ax = axes[row][col]
            ct = [t - t_start for t, _ in commands] + [t_end - t_start]
            cv = [c[axis] for _, c in commands]
            ax.step(ct, cv + cv[-1:], where='post', color='k', label='commanded')
            ax.plot([t for t, _ in estimated], [e[axis] for _, e in estimated],
                    color='tab:blue' if col == 0 else 'tab:red', label='estimated')
            ax.set_ylabel(f'{AXIS_NAMES[axis]} ({unit(axis)})')
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title(f'supply compensation {"on" if col == 0 else "off"}')
                ax.legend(loc='upper left')
        ax = axes[-1][col]
        battery = in_run(f'{key}:battery_state')
        ax.plot([t for t, _ in battery], [v for _, v in battery], color='tab:green')
        ax.set_ylabel('battery (V)')
        ax.set_xlabel('time (s)')
        ax.grid(alpha=0.3)
    fig.suptitle('BlueROV2 Heavy on a sagging battery: the estimated wrench with and without '
                 'supply compensation')
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    return fig


def write_plot(listener: Listener, path: Path) -> str:
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return 'no plot: matplotlib is not installed'
    with listener.lock:
        series = {k: list(v) for k, v in listener.series.items()}
    if not series.get('command') or listener.t_end is None:
        return 'no plot: nothing was commanded'
    fig = draw(series, listener.t_end)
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
    passed, text = summary(rows, {k: c for k, c in codes.items() if any(c)})
    print(text)
    return 0 if passed else 1
