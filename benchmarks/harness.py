"""What every benchmark shares: the nodes under test as processes, what /proc says of them
and of the machine, and a load published from the measuring process.

- ``NodeSet`` starts and stops the installed executables (or naive_allocator.py and
  floor_nodes.py) on a params file; ``cpu_seconds`` and ``memory_mb`` read /proc of a
  process; ``HoldUpWatch`` records the machine's hold-ups and steal time over a run;
  ``machine_description`` is the benchmarks' one machine line.
- ``PeriodicPublisher``: a node of the measuring process that publishes one message at a
  fixed rate from a thread, while another thread spins it (bench_startup.py,
  ctrl_c_check.py).

Run alone, it prints the machine line and the command each node would be started with (a
check of the environment before a benchmark):

    python benchmarks/harness.py
"""

from __future__ import annotations

import argparse
import atexit
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'sauvim.yaml'
NAIVE = ROOT / 'benchmarks' / 'naive_allocator.py'
FLOOR = ROOT / 'benchmarks' / 'floor_nodes.py'
# the floor's processes (floor_nodes.py): executable name -> shape
FLOOR_SHAPES = {'floor_allocator': 'allocator', 'floor_driver': 'driver',
                'floor_estimator': 'estimator'}
NODE_EXECUTABLES = ('allocator_node', 'thruster_driver_node', 'estimator_node')
# The watchdogs must not trip during the pauses (a tripped allocator republishes zeros,
# which would blur the driver's command count).
BENCH_PARAMS = {'command_timeout': 10.0}
CLK_TCK = os.sysconf('SC_CLK_TCK')
PAGE = os.sysconf('SC_PAGE_SIZE')
HOLD_UP_PERIOD = 0.001  # s the watch's thread sleeps at a time
HOLD_UP_FLOOR = 0.002  # s: a wake-up later than this is a hold-up


def temporary_ros_log_dir(prefix: str, environ=os.environ) -> None:
    """ROS_LOG_DIR, unless it is set, to a new folder in the temporary directory that is
    removed when this process exits: the ROS log files of a benchmark's processes (what a
    failing node printed is in its NodeSet log, which is kept)."""
    if not environ.get('ROS_LOG_DIR', '').strip():
        path = tempfile.mkdtemp(prefix=prefix)
        atexit.register(shutil.rmtree, path, True)
        environ['ROS_LOG_DIR'] = path


def cpu_seconds(pid: int) -> float:
    """utime + stime of the whole process (every thread), s."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def memory_mb(pid: int) -> tuple[float, float]:
    """(resident, unique) MB of a process, from /proc/<pid>/smaps_rollup; unique: its
    private pages, what stopping it frees (shared libraries count once per machine)."""
    fields = {}
    with open(f'/proc/{pid}/smaps_rollup') as f:
        for line in f:
            parts = line.split()
            if len(parts) >= 2 and parts[0].endswith(':') and parts[1].isdigit():
                fields[parts[0][:-1]] = int(parts[1])
    unique = fields.get('Private_Clean', 0) + fields.get('Private_Dirty', 0)
    return fields['Rss'] / 1024.0, unique / 1024.0


def rss_bytes(pid: int) -> int:
    with open(f'/proc/{pid}/statm') as f:
        return int(f.read().split()[1]) * PAGE


def thruster_names(params_file: Path) -> list[str]:
    """A params file's thruster_names, read as the nodes read it."""
    from sauvim_thrusters.vehicle.params_file import read_params_file
    return list(read_params_file(str(params_file), 'ardusub_bridge')['thruster_names'])


def machine_description() -> str:
    model = 'unknown CPU'
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return f'{model}, {os.cpu_count()} cores, Linux {os.uname().release}'


def load_average() -> str:
    return ', '.join(f'{v:.2f}' for v in os.getloadavg())


def _ros_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


def _executable(name: str) -> list[str]:
    if name == 'naive_allocator':
        return [sys.executable, str(NAIVE)]
    if name in FLOOR_SHAPES:
        return [sys.executable, str(FLOOR), '--shape', FLOOR_SHAPES[name]]
    path = shutil.which(name)
    if path is None:
        install = Path(os.environ.get('SAUVIM_INSTALL', ROOT / 'install'))
        path = install / 'sauvim_thrusters' / 'lib' / 'sauvim_thrusters' / name
        if not path.exists():
            raise SystemExit(f'{name} not found: build (make build) and source '
                             'scripts/ros_env.sh first')
    return [str(path)]


def steal_seconds() -> float:
    """CPU time the hypervisor gave to others while this VM wanted it, all CPUs (s)."""
    with open('/proc/stat') as f:
        fields = f.readline().split()
    return int(fields[8]) / CLK_TCK if len(fields) > 8 else 0.0


class HoldUpWatch:
    """The machine's hold-ups over a run: a thread of this process, which is otherwise idle
    while a load runs, sleeps HOLD_UP_PERIOD at a time and notes every wake-up later than
    HOLD_UP_FLOOR, (end of the hold-up, system clock ns, as the commands' stamps; how late,
    ns). A node under test is held up by the same things (both cores busy, the hypervisor),
    so a run's drops can be set beside them. ``steal``: the VM's steal time from ``start``
    to ``stop`` (s)."""

    def __init__(self):
        self.hold_ups: list[tuple[int, int]] = []
        self.steal = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)

    def _watch(self) -> None:
        period_ns = int(HOLD_UP_PERIOD * 1e9)
        floor_ns = int(HOLD_UP_FLOOR * 1e9)
        before = time.monotonic_ns()
        while not self._stop.is_set():
            time.sleep(HOLD_UP_PERIOD)
            now = time.monotonic_ns()
            late = now - before - period_ns
            if late > floor_ns:
                self.hold_ups.append((time.time_ns(), late))
            before = now

    def start(self) -> None:
        self._steal0 = steal_seconds()
        self._thread.start()

    def stop(self) -> None:
        if self._thread.is_alive():
            self._stop.set()
            self._thread.join()
            self.steal = steal_seconds() - self._steal0


class NodeSet:
    """Node executables as subprocesses (stdout/stderr to log files); a context manager.
    Without ``log_dir`` the logs go to a temporary folder, removed by ``stop`` when every node
    exited 0 and kept (and named on stderr) otherwise."""

    def __init__(self, names: list[str], env: dict, params: dict | None = None,
                 log_dir: Path | None = None, config: Path = CONFIG):
        self.own_log_dir = log_dir is None
        self.log_dir = Path(log_dir or tempfile.mkdtemp(prefix='sauvim_bench_'))
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs = {}
        for name in names:
            args = _executable(name) + ['--ros-args', '--params-file', str(config)]
            for key, value in (params or {}).items():
                args += ['-p', f'{key}:={_ros_value(value)}']
            log = open(self.log_dir / f'{name}.log', 'w+b')
            self._logs[name] = log
            self.procs[name] = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                                                env=env)

    def pids(self) -> dict[str, int]:
        return {name: p.pid for name, p in self.procs.items()}

    def check_running(self) -> None:
        for name, p in self.procs.items():
            if p.poll() is not None:
                raise RuntimeError(f'{name} exited with {p.returncode}:\n{self.output(name)}')

    def output(self, name: str) -> str:
        self._logs[name].flush()
        return (self.log_dir / f'{name}.log').read_text(errors='replace')[-3000:]

    def stop(self) -> dict[str, int]:
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        codes = {}
        for name, p in self.procs.items():
            try:
                codes[name] = p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[name] = p.wait()
        for log in self._logs.values():
            log.close()
        if self.own_log_dir and self.log_dir.exists():
            if any(codes.values()):
                print(f'node exit codes {codes}; their output is kept in {self.log_dir}',
                      file=sys.stderr)
            else:
                shutil.rmtree(self.log_dir, ignore_errors=True)
        return codes

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def ros_environment(domain: int | None = None) -> dict:
    """This process's environment on a domain of its own (tests use 1..200), localhost only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain if domain is not None else random.randint(201, 232))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    temporary_ros_log_dir('sauvim_bench_ros_logs_', env)
    return env


class PeriodicPublisher:
    """Publishes ``msg`` on ``topic`` at ``rate`` Hz from a thread once started."""

    def __init__(self, rclpy, node_name: str, msg_type, topic: str, msg, rate: float,
                 spin_timeout: float = 0.01):
        from rclpy.executors import SingleThreadedExecutor
        self._rclpy = rclpy
        self.node = rclpy.create_node(node_name)
        self.msg = msg
        self.pub = self.node.create_publisher(msg_type, topic, 10)
        self.period = 1.0 / rate
        self._spin_timeout = spin_timeout
        self.executor = SingleThreadedExecutor()
        self.running = False
        self.threads: list[threading.Thread] = []

    def start(self) -> None:
        self.executor.add_node(self.node)
        self.running = True
        self.threads = [threading.Thread(target=self._publish, daemon=True),
                        threading.Thread(target=self._spin, daemon=True)]
        for t in self.threads:
            t.start()

    def stamped(self, stamp) -> None:
        """Called with each stamp before its message is published."""

    def _publish(self) -> None:
        next_t = time.monotonic()
        while self.running:
            stamp = self.node.get_clock().now().to_msg()
            self.msg.header.stamp = stamp
            self.stamped(stamp)
            self.pub.publish(self.msg)
            next_t += self.period
            time.sleep(max(0.0, next_t - time.monotonic()))

    def _spin(self) -> None:
        while self.running and self._rclpy.ok():
            self.executor.spin_once(timeout_sec=self._spin_timeout)

    def close(self) -> None:
        self.running = False
        for t in self.threads:
            t.join(2.0)
        self.node.destroy_node()


def main(argv=None) -> int:
    argparse.ArgumentParser(description=__doc__.split('\n\n')[0]).parse_args(argv)
    print(f'Machine: {machine_description()}; load average {load_average()}')
    for name in (*NODE_EXECUTABLES, 'sauvim_pipeline', 'naive_allocator', *FLOOR_SHAPES):
        print(f'{name}: {" ".join(_executable(name))}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
