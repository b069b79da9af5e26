#!/usr/bin/env python3
"""Start-up and memory of each node executable, next to the naive allocator, in one run.

Per node and repeat: the executable is started as ``ros2 run`` would (``--ros-args
--params-file config/sauvim.yaml``, the node's own Fast DDS profile in force unless
``--profile`` says otherwise) while this process already publishes its input at 100 Hz
from one Fast DDS participant that lives for the whole run, as a running load generator's
does (``--fresh-peer``: a new one 0.3 s before each start, the earlier design);
the start-up time is from the start of the process to the first answer: for the allocator
(and the naive one, and the composed pipeline) the first ``thrusters/cmd_voltage`` carrying
the stamp of a command sent, for the estimator the first ``estimated_wrench`` carrying the
stamp of a shaft-speed message sent, for the driver and the marker node their first
``thrusters/shaft_speed`` / ``thrusters/markers``. Then, after ``--settle`` s more at 100 Hz,
the memory of the process from /proc/<pid>/smaps_rollup: resident (RSS) and unique to the
process (private pages: what stopping it frees; shared libraries count once per machine)
and its CPU over those seconds. Medians of ``--repeats`` starts, and how many of them
were slower than ``--target`` (a start whose discovery answer is lost waits for the running
participant's next periodic announcement: docs/runtime.md, start-up).

    . scripts/ros_env.sh   # after make build
    python benchmarks/bench_startup.py                      # every node, 5 starts each
    python benchmarks/bench_startup.py --profile both       # also with Fast DDS's defaults
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import cpu_seconds, memory_mb, temporary_ros_log_dir
from harness import PeriodicPublisher

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'sauvim.yaml'
NAIVE = ROOT / 'benchmarks' / 'naive_allocator.py'
PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
# node -> (input topic, input kind, output topic, answer: 'stamp' = carries a sent stamp)
NODES = {
    'allocator_node': ('cmd_wrench', 'wrench', 'thrusters/cmd_voltage', 'stamp'),
    'naive_allocator': ('cmd_wrench', 'wrench', 'thrusters/cmd_voltage', 'stamp'),
    'thruster_driver_node': ('thrusters/cmd_voltage', 'voltage', 'thrusters/shaft_speed', 'any'),
    'estimator_node': ('thrusters/shaft_speed', 'speed', 'estimated_wrench', 'stamp'),
    'thruster_markers_node': ('thrusters/cmd_thrust', 'thrust', 'thrusters/markers', 'any'),
    'sauvim_pipeline': ('cmd_wrench', 'wrench', 'thrusters/cmd_voltage', 'stamp'),
}


def command(name: str) -> list[str]:
    if name == 'naive_allocator':
        return [sys.executable, str(NAIVE)]
    path = shutil.which(name)
    if path is None:
        raise SystemExit(f'{name} not found: make build and . scripts/ros_env.sh first')
    return [path]


class Probe(PeriodicPublisher):
    """Publishes one input at 100 Hz; records when the first answer arrived."""

    def __init__(self, rclpy, topic: str, kind: str, output: str, answer: str, names):
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import JointState
        from visualization_msgs.msg import MarkerArray
        msg_type = WrenchStamped if kind == 'wrench' else JointState
        msg = msg_type()
        msg.header.frame_id = 'base_link'
        if kind == 'wrench':
            msg.wrench.force.x = 100.0
        else:
            msg.name = list(names)
            if kind == 'speed':
                msg.velocity = [10.0] * len(names)
                msg.effort = [1.0] * len(names)
            else:
                msg.effort = [1.0] * len(names)
        super().__init__(rclpy, f'startup_probe_{os.getpid()}_{time.time_ns() % 10**6}',
                         msg_type, topic, msg, 100.0)
        out_type = {'thrusters/markers': MarkerArray, 'estimated_wrench': WrenchStamped}.get(
            output, JointState)
        self.sent: set[tuple[int, int]] = set()
        self.answer = answer
        self.first: float | None = None
        self.node.create_subscription(out_type, output, self._on_output, 10)
        self.start()

    def _on_output(self, msg) -> None:
        if self.first is not None:
            return
        if self.answer == 'stamp':
            stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            if stamp not in self.sent:
                return
        self.first = time.monotonic()

    def stamped(self, stamp) -> None:
        self.sent.add((stamp.sec, stamp.nanosec))


def one_start(rclpy, name: str, env: dict, settle: float, timeout: float, names) -> dict:
    topic, kind, output, answer = NODES[name]
    probe = Probe(rclpy, topic, kind, output, answer, names)
    time.sleep(0.3)  # the probe's endpoints are up before the node starts
    log = tempfile.TemporaryFile()
    t0 = time.monotonic()
    proc = subprocess.Popen(command(name) + ['--ros-args', '--params-file', str(CONFIG)],
                            stdout=log, stderr=subprocess.STDOUT, env=env)
    try:
        while probe.first is None and time.monotonic() - t0 < timeout:
            if proc.poll() is not None:
                log.seek(0)
                raise RuntimeError(f'{name} exited: {log.read().decode(errors="replace")}')
            time.sleep(0.005)
        first = None if probe.first is None else probe.first - t0
        cpu0, c0 = cpu_seconds(proc.pid), time.monotonic()
        time.sleep(settle)
        cpu = (cpu_seconds(proc.pid) - cpu0) / (time.monotonic() - c0) * 100.0
        rss, unique = memory_mb(proc.pid)
    finally:
        probe.close()
        proc.send_signal(2)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return {'first': first, 'rss': rss, 'unique': unique, 'cpu': cpu}


def fmt(values, unit='') -> str:
    good = [v for v in values if v is not None]
    if not good:
        return 'no answer'
    text = f'{statistics.median(good):.2f}{unit}'
    if len(good) > 1:
        text += f' ({min(good):.2f}-{max(good):.2f})'
    missing = len(values) - len(good)
    return text + (f', {missing} without answer' if missing else '')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--nodes', nargs='+', default=list(NODES), choices=list(NODES))
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--settle', type=float, default=3.0, help='s at 100 Hz before '
                        'the memory is read (CPU over them)')
    parser.add_argument('--profile', choices=('node', 'defaults', 'both'), default='node',
                        help="the nodes' own Fast DDS profile, Fast DDS's defaults, or both")
    parser.add_argument('--timeout', type=float, default=20.0)
    parser.add_argument('--each', action='store_true', help='also print every start')
    parser.add_argument('--target', type=float, default=1.2,
                        help='s: each row counts the starts slower than this (the target: 1.2)')
    parser.add_argument('--discovery-range', choices=('SUBNET', 'LOCALHOST'), default='SUBNET',
                        help="ROS_AUTOMATIC_DISCOVERY_RANGE (default SUBNET, ROS's default, "
                        'on a domain of its own; LOCALHOST: see docs/runtime.md, start-up)')
    parser.add_argument('--domain', type=int, default=None)
    parser.add_argument('--probe-profile', default=None, metavar='XML',
                        help='a Fast DDS profile for this measuring process (default: Fast '
                        "DDS's defaults); the nodes keep theirs (docs/runtime.md, start-up)")
    parser.add_argument('--fresh-peer', action='store_true',
                        help="a new participant in this process for every start, 0.3 s before "
                        "it (the earlier design); default: one participant for the whole run, "
                        "as a load generator that is already running")
    parser.add_argument('--node-profile', default=None, metavar='XML',
                        help='a Fast DDS profile for the started executables instead of '
                        "their own (the naive one included; with --profile node only)")
    args = parser.parse_args(argv)

    os.environ['ROS_DOMAIN_ID'] = str(args.domain if args.domain is not None
                                      else random.randint(201, 232))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = args.discovery_range
    temporary_ros_log_dir('sauvim_bench_logs_')
    os.environ.pop(PROFILE_ENV, None)  # this process: Fast DDS defaults
    child_environ = dict(os.environ)
    if args.node_profile:
        child_environ[PROFILE_ENV] = str(Path(args.node_profile).resolve())
    if args.probe_profile:
        os.environ[PROFILE_ENV] = str(Path(args.probe_profile).resolve())
    sys.path.insert(0, str(ROOT))
    from sauvim_thrusters.vehicle.config import load_config
    names = load_config(str(CONFIG)).names
    import rclpy
    rclpy.init()
    # rmw destroys a context's participant with its last node: this one keeps it for the run
    anchor = None if args.fresh_peer else rclpy.create_node(f'startup_bench_{os.getpid()}')
    profiles = {'node': ['node'], 'defaults': ['defaults'],
                'both': ['node', 'defaults']}[args.profile]
    load_before = ' '.join(f'{v:.2f}' for v in os.getloadavg())
    results: dict[tuple[str, str], list[dict]] = {}
    try:
        for _ in range(args.repeats):  # interleaved: the machine's load hits all alike
            for profile in profiles:
                env = dict(child_environ)
                if profile == 'defaults':
                    env[PROFILE_ENV] = ''  # the nodes then run on Fast DDS's defaults
                for name in args.nodes:
                    results.setdefault((name, profile), []).append(
                        one_start(rclpy, name, env, args.settle, args.timeout, names))
    finally:
        if anchor is not None:
            anchor.destroy_node()
        rclpy.try_shutdown()
    load_after = ' '.join(f'{v:.2f}' for v in os.getloadavg())
    print(f'{os.cpu_count()} cores; load average before {load_before}, after {load_after}; '
          f'{args.repeats} starts per row, medians (range); ROS_AUTOMATIC_DISCOVERY_RANGE='
          f'{args.discovery_range}, ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}; measuring '
          f'process: {args.probe_profile or "Fast DDS defaults"}, '
          f'{"a new participant per start" if args.fresh_peer else "one participant"}'
          + (f'; the executables on {args.node_profile}' if args.node_profile else '') + '\n')
    print('| executable | Fast DDS profile | start to first answer (s); starts over target '
          '| resident MB | '
          'unique MB | CPU at 100 Hz (% of a core) |')
    print('|---|---|---|---|---|---|')
    for (name, profile), rows in results.items():
        label = ("the node's own" if name != 'naive_allocator' else 'defaults (none)') \
            if profile == 'node' else "Fast DDS's defaults"
        firsts = [r['first'] for r in rows]
        over = sum(1 for v in firsts if v is not None and v > args.target)
        print(f'| {name} | {label} | {fmt(firsts)}; {over} over {args.target:g} s | '
              f'{fmt([r["rss"] for r in rows])} | {fmt([r["unique"] for r in rows])} | '
              f'{fmt([r["cpu"] for r in rows])} |')
    if args.each:
        print('\nstart to first answer, s, in the order started:')
        for (name, profile), rows in results.items():
            print(f'  {name} ({profile}): ' + ' '.join(
                'none' if r['first'] is None else f'{r["first"]:.2f}' for r in rows))
    naive = results.get(('naive_allocator', profiles[0]))
    alloc = results.get(('allocator_node', profiles[0]))
    if naive and alloc:
        def med(rows, key):
            return statistics.median([r[key] for r in rows if r[key] is not None] or [0.0])
        print(f'\nallocator_node / naive_allocator, same run: start-up '
              f'{med(alloc, "first") / max(med(naive, "first"), 1e-9):.2f} x, resident '
              f'{med(alloc, "rss") / med(naive, "rss"):.2f} x, unique '
              f'{med(alloc, "unique") / med(naive, "unique"):.2f} x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
