"""sauvim_demo: the whole loop of the paper's Fig. 7 on SAUVIM, step by step.

Starts allocator_node, thruster_driver_node and estimator_node (the installed executables,
as `ros2 run` finds them) with one params file and commands a scenario of body wrenches.
Per step it prints the commanded, achieved (A T of the allocation) and estimated wrench,
and per thruster the commanded thrust, the measured shaft speed, the thrust estimated from
it and the amplifier voltage; why thrusters the command does not name run (the coupling the
TCM compensates); how long the estimate took to settle, and the transients. A step is held
until the estimate has settled (at least --step-time). With matplotlib it draws the run to a
PNG; with --bag DIR it records every topic as a rosbag2 (MCAP).

The demo runs in its own ROS domain with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless you
set them, so it neither hears nor drives another vehicle. Exit status: 0 all checks passed,
1 a check failed, 2 a configuration the demo or a node rejects (the reason is printed).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from .processes import (DemoError, NodeLogs, check_params_file, dead_node_error,
                        isolate_ros_network, start_nodes, stop_nodes)
from .report import (AVERAGE_WINDOW, SCENARIO, StepResult, coupling_line, find_transients,
                     format_step, judge, parse_steps, settling_table, settling_time,
                     slowest_thruster, tcm)

START_TIMEOUT = 30.0
# Per-thruster JointState streams the demo analyses: topic -> (key, field).
THRUSTER_STREAMS = {
    'thrusters/cmd_voltage': ('voltage', 'effort'),
    'thrusters/cmd_thrust': ('cmd_thrust', 'effort'),
    'thrusters/shaft_speed': ('shaft_speed', 'velocity'),
    'thrusters/estimated_thrust': ('estimated_thrust', 'effort'),
}


class Recorder:
    """Time series (monotonic s) of everything the demo listens to; thread-safe."""

    def __init__(self):
        self.lock = threading.Lock()
        self.series: dict[str, list] = {}

    def add(self, key: str, values) -> None:
        with self.lock:
            self.series.setdefault(key, []).append((time.monotonic(), np.asarray(values, float)))

    def arrays(self, key: str, t0: float = -np.inf, t1: float = np.inf):
        with self.lock:
            rows = [(t, v) for t, v in self.series.get(key, []) if t0 <= t <= t1]
        if not rows:
            return np.zeros(0), np.zeros((0, 0))
        return np.array([t for t, _ in rows]), np.array([v for _, v in rows])

    def mean(self, key: str, t0: float, t1: float, size: int) -> np.ndarray:
        _, values = self.arrays(key, t0, t1)
        return values.mean(axis=0) if len(values) else np.full(size, np.nan)


class Demo:
    """The demo node: publishes cmd_wrench, listens to the loop, sets center_of_mass."""

    def __init__(self, cfg, args, log_dir: Path):
        import rclpy
        from geometry_msgs.msg import WrenchStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient
        from sensor_msgs.msg import JointState

        from rclpy.signals import SignalHandlerOptions

        from ..ros.messages import wrench_to_array
        self.cfg, self.args, self.log_dir = cfg, args, log_dir
        self.names = list(cfg.names)
        self.index = {n: i for i, n in enumerate(self.names)}
        # Ctrl-C is the demo's to handle (KeyboardInterrupt, then the nodes are stopped):
        # rclpy's handler would shut the context down under a publish in progress.
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('sauvim_demo')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.rec = Recorder()
        self.bag = None
        self.subscriptions = [
            self.node.create_subscription(
                WrenchStamped, topic,
                lambda m, key=key: self.rec.add(key, wrench_to_array(m.wrench)), 100)
            for topic, key in (('allocation/achieved_wrench', 'achieved'),
                               ('estimated_wrench', 'estimated'))]
        for topic, (key, attr) in THRUSTER_STREAMS.items():
            self.subscriptions.append(self.node.create_subscription(
                JointState, topic,
                lambda m, key=key, attr=attr: self._add_joint_state(key, m, attr), 100))
        self.pub = self.node.create_publisher(WrenchStamped, 'cmd_wrench', 10)
        self.clients = {n: AsyncParameterClient(self.node, n)
                        for n in ('allocator_node', 'estimator_node')}
        self.spinning = threading.Event()
        self.spinning.set()
        self.spinner = threading.Thread(target=self._spin, daemon=True)
        self.spinner.start()

    def _spin(self):
        while self.spinning.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def _add_joint_state(self, key, msg, attr):
        values = getattr(msg, attr)
        if list(msg.name) == self.names:
            self.rec.add(key, values)
        elif len(values) == len(msg.name) and set(msg.name) == set(self.names):
            ordered = np.empty(len(self.names))
            ordered[[self.index[n] for n in msg.name]] = values
            self.rec.add(key, ordered)

    def start_bag(self, path: Path) -> None:
        from .bag import BagRecorder
        path.parent.mkdir(parents=True, exist_ok=True)
        self.bag = BagRecorder(self.node, path)
        self.bag.discover()

    def wait_until_connected(self, procs) -> None:
        deadline = time.monotonic() + START_TIMEOUT

        def live(key):  # the driver runs its first simulation steps (numba) a while after
            t, _ = self.rec.arrays(key, time.monotonic() - 0.2)  # it has connected
            return len(t) > 0

        while not (self.pub.get_subscription_count() > 0
                   and all(s.get_publisher_count() > 0 for s in self.subscriptions)
                   and all(c.services_are_ready() for c in self.clients.values())
                   and live('shaft_speed') and live('estimated')):
            err = dead_node_error(procs, self.log_dir, 'before the demo could start')
            if err:
                raise err
            if time.monotonic() > deadline:
                raise DemoError(f'the nodes did not connect within {START_TIMEOUT:.0f} s; their '
                                f'output is in {self.log_dir}', code=1)
            time.sleep(0.1)

    def set_center_of_mass(self, com) -> None:
        from rclpy.parameter import Parameter
        for name, client in self.clients.items():
            future = client.set_parameters([Parameter(
                'center_of_mass', Parameter.Type.DOUBLE_ARRAY, [float(c) for c in com])])
            deadline = time.monotonic() + 5.0
            while not future.done():
                if time.monotonic() > deadline:
                    raise DemoError(f'{name} did not answer set_parameters within 5 s', code=1)
                time.sleep(0.01)
            result = future.result().results[0]
            if not result.successful:
                raise DemoError(f'{name} rejected center_of_mass {list(com)}: {result.reason}')

    def publish(self, wrench) -> None:
        from geometry_msgs.msg import WrenchStamped

        from ..ros.messages import fill_wrench
        msg = WrenchStamped()
        msg.header.frame_id = self.cfg.frame_id
        msg.header.stamp = self.node.get_clock().now().to_msg()
        fill_wrench(msg, wrench)
        self.pub.publish(msg)
        self.rec.add('commanded', wrench)

    def run_step(self, number, step, center_of_mass) -> StepResult:
        """Command the step for at least --step-time, then until the estimate has stayed in
        the check band for AVERAGE_WINDOW (at most --settle-timeout); measure it."""
        args, n = self.args, len(self.names)
        cmd = np.array(step.wrench, dtype=float)
        t_start = time.monotonic()
        settling = None
        next_discovery = t_start
        while True:
            self.publish(step.wrench)
            now = time.monotonic()
            if self.bag is not None and now >= next_discovery:
                self.bag.discover()  # a topic that appears late is recorded from then on
                next_discovery = now + 1.0
            if now - t_start >= args.step_time:
                t, est = self.rec.arrays('estimated', t_start, now)
                ref = cmd
                if not step.expect_exact:
                    ref = self.rec.mean('achieved', t_start, now, 6)
                settling = settling_time(t, est, ref, t_start) if len(t) else None
                if settling is not None and now - t_start - settling >= AVERAGE_WINDOW:
                    break
                if now - t_start >= args.settle_timeout:
                    settling = None
                    break
            time.sleep(1.0 / args.rate)
        t_end = time.monotonic()
        t_avg = t_end - AVERAGE_WINDOW
        voltage_t, voltage = self.rec.arrays('voltage', t_avg, t_end)
        result = StepResult(
            number=number, step=step, t_start=t_start, t_end=t_end,
            center_of_mass=tuple(center_of_mass), commanded=cmd,
            achieved=self.rec.mean('achieved', t_avg, t_end, 6),
            estimated=self.rec.mean('estimated', t_avg, t_end, 6),
            cmd_thrust=self.rec.mean('cmd_thrust', t_avg, t_end, n),
            shaft_speed=self.rec.mean('shaft_speed', t_avg, t_end, n),
            estimated_thrust=self.rec.mean('estimated_thrust', t_avg, t_end, n),
            voltage=voltage[-1] if len(voltage_t) else np.full(n, np.nan),
            settling=settling,
            series={k: self.rec.arrays(k, t_start, t_end)
                    for k in ('estimated', 'estimated_thrust')})
        return result

    def close(self) -> None:
        import rclpy
        self.spinning.clear()
        self.spinner.join(2)
        if self.bag is not None:
            self.bag.close()
        self.node.destroy_node()
        rclpy.try_shutdown()


def run(args) -> int:
    cfg = check_params_file(args.params_file)
    network = isolate_ros_network()
    with NodeLogs('sauvim_demo_') as logs:
        print(f'sauvim_demo: {len(cfg.names)} thrusters from {args.params_file}\n'
              f'  {network}\n  node output in {logs.path} (removed at the end unless a node '
              'fails)')
        return run_steps(args, cfg, logs)


def run_steps(args, cfg, logs: NodeLogs) -> int:
    log_dir = logs.path
    steps = [(number, SCENARIO[number - 1]) for number in args.steps]
    procs = start_nodes(args.params_file, log_dir)
    demo = None
    results: list[StepResult] = []
    try:
        demo = Demo(cfg, args, log_dir)
        demo.wait_until_connected(procs)
        if args.bag:
            demo.start_bag(Path(args.bag))
        center_of_mass = cfg.center_of_mass
        previous = None
        for number, step in steps:
            if step.center_of_mass is not None:
                demo.set_center_of_mass(step.center_of_mass)
                center_of_mass = step.center_of_mass
            result = demo.run_step(number, step, center_of_mass)
            err = dead_node_error(procs, log_dir, 'during the run')
            if err:
                raise err
            judge(result)
            slowest_thruster(cfg, result, demo.names)
            result.transients = find_transients(cfg, result, previous, demo.names)
            coupling = coupling_line(tcm(cfg, center_of_mass), result.reference,
                                     result.cmd_thrust, demo.names)
            print(format_step(result, len(SCENARIO), demo.names, args.step_time, coupling),
                  flush=True)
            results.append(result)
            previous = result
        print(settling_table(results))
        if args.plot:
            from .plot import write_plot
            print(write_plot(demo.rec, results, demo.names, Path(args.plot), cfg))
    finally:
        # Ctrl-C reaches the nodes too (one process group); a second one must not cut the
        # clean-up short.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        codes = stop_nodes(procs)
        if demo is not None:
            demo.close()
    if demo.bag is not None:
        print(f'\nbag written to {demo.bag.path} (rosbag2, MCAP storage; open it with '
              "Foxglove, PlotJuggler or 'ros2 bag info'): messages per topic")
        for topic, count in sorted(demo.bag.counts.items()):
            print(f'  {topic:<32}{count:>7}')
        for topic, why in demo.bag.skipped.items():
            print(f'  {topic}: not recorded, {why}')
    bad_exit = {n: c for n, c in codes.items() if c != 0}
    if bad_exit:
        print(f'\nnodes exited non-zero: {bad_exit}; {logs.keep()}')
    failures = [r.number for r in results if not r.ok]
    if failures:
        print(f'\nchecks failed in step(s) {failures}')
    ok = not failures and not bad_exit
    print('\nsauvim_demo: ' + ('all steps ok, every node stopped cleanly' if ok else 'FAILED'))
    return 0 if ok else 1


def without_ros_args(argv: list[str]) -> list[str]:
    """Drop a ``--ros-args ... [--]`` section (as ``ros2 run`` may pass one)."""
    out, inside = [], False
    for arg in argv:
        if arg == '--ros-args':
            inside = True
        elif inside and arg == '--':
            inside = False
        elif not inside:
            out.append(arg)
    return out


def default_params_file(name: str = 'sauvim.yaml') -> str:
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory('sauvim_thrusters'), 'config', name)
    except (ImportError, LookupError):
        return os.path.join(os.path.dirname(__file__), '..', '..', 'config', name)


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='sauvim_demo', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--params-file', '--config', dest='params_file', default=None,
                        help='ROS 2 parameters file for the three nodes (default: the '
                             "package's config/sauvim.yaml; with --battery-sag "
                             'config/bluerov2_heavy.yaml)')
    parser.add_argument('--battery-sag', action='store_true',
                        help='an ESC vehicle on a battery that sags from 16.8 V over the run, '
                             'with and without supply compensation side by side '
                             '(docs/supply_compensation.md)')
    parser.add_argument('--step-time', type=float, default=None,
                        help='least seconds per step; a step is held longer until the estimate '
                             'has settled (default: 3; with --battery-sag 1.4, fixed)')
    parser.add_argument('--settle-timeout', type=float, default=10.0,
                        help='most seconds per step: a check fails if the estimate has not '
                             'settled by then (default: %(default)s)')
    parser.add_argument('--rate', type=float, default=50.0,
                        help='command rate in Hz (default: %(default)s)')
    parser.add_argument('--steps', default=f'1-{len(SCENARIO)}',
                        help='scenario steps to run, e.g. 1,7-8 (default: %(default)s)')
    parser.add_argument('--plot', default='out/sauvim_demo.png',
                        help='PNG to write when matplotlib is installed; "" for none '
                             '(default: %(default)s)')
    parser.add_argument('--bag', default=None, metavar='DIR',
                        help='record every topic of the run to this new rosbag2 folder (MCAP)')
    args = parser.parse_args(without_ros_args(argv))
    if args.battery_sag and (args.bag or args.steps != f'1-{len(SCENARIO)}'):
        parser.error('--battery-sag runs its own ten steps and records no bag; --steps and '
                     '--bag are for the step scenario')
    if args.step_time is None:
        args.step_time = 1.4 if args.battery_sag else 3.0
    if args.battery_sag and args.plot == 'out/sauvim_demo.png':
        args.plot = 'out/sauvim_battery_sag.png'
    if args.step_time <= 0 or args.rate <= 0:
        parser.error('--step-time and --rate must be positive')
    if args.settle_timeout < args.step_time:
        parser.error('--settle-timeout must be at least --step-time')
    try:
        args.steps = parse_steps(args.steps)
    except ValueError as err:
        parser.error(f'--steps: {err}')
    if args.bag and os.path.exists(args.bag):
        parser.error(f'--bag {args.bag}: exists; give a new folder')
    if args.bag:
        try:
            import rosbags  # noqa: F401
        except ImportError:
            parser.error('--bag needs the rosbags library: pip install rosbags==0.11.9')
    args.params_file = args.params_file or default_params_file(
        'bluerov2_heavy.yaml' if args.battery_sag else 'sauvim.yaml')
    return args


def _terminate(signum, frame):
    raise KeyboardInterrupt  # SIGTERM ends the demo as Ctrl-C does


def main(argv=None) -> None:
    args = parse_args(list(sys.argv[1:] if argv is None else argv))
    signal.signal(signal.SIGTERM, _terminate)
    try:
        if args.battery_sag:
            from .battery_sag import run as run_battery_sag
            sys.exit(run_battery_sag(args))
        sys.exit(run(args))
    except DemoError as err:
        print(f'sauvim_demo: {err}', file=sys.stderr)
        sys.exit(err.code)
    except KeyboardInterrupt:
        print('\nsauvim_demo: interrupted; every node stopped', file=sys.stderr)
        sys.exit(130)


if __name__ == '__main__':
    main()
