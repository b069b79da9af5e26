#!/usr/bin/env python3
"""Ctrl-C as a terminal and ``ros2 launch`` deliver it, at topic level, without launch.

Per run: the four node executables (allocator, driver, estimator, markers) with
config/sauvim.yaml in one new process group, commands at ``--rate`` on ``cmd_wrench`` from
this process (the load), then SIGINT (or SIGTERM) to the whole group, as a terminal's
Ctrl-C does, and the same signal again to each process after a short random delay, as
launch does. The moment of the first signal cycles through the runs: during start-up
(0.3-3 s after the start: the imports and the nodes' construction; before the interpreter
has run its first statement, about 30 ms on a quiet machine and more on a loaded one, no
Python process can handle a signal: docs/runtime.md), while every node spins under
load, and with the second signal
landing inside the shutdown (a few ms after the first). A run passes when every process
exits 0, none prints a traceback, and the driver stopped with every amplifier input at
0 V: it says so, and the last shaft_speed this process received carries 0 V in effort.

    . scripts/ros_env.sh   # after make build
    python benchmarks/ctrl_c_check.py --runs 20
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import PeriodicPublisher

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'sauvim.yaml'
NODES = ('allocator_node', 'thruster_driver_node', 'estimator_node', 'thruster_markers_node')
MOMENTS = ('start-up', 'spinning', 'shutdown')
READY = 'ready: config'
STOPPED_AT_0V = 'stopped: every amplifier input at 0 V'


def start_group(log_dir: Path, env: dict) -> list[tuple[str, subprocess.Popen, Path]]:
    procs = []
    pgid = 0  # the first process leads a new group; the others join it
    for name in NODES:
        log = log_dir / f'{name}.log'
        with open(log, 'wb') as out:
            proc = subprocess.Popen([name, '--ros-args', '--params-file', str(CONFIG)],
                                    stdout=out, stderr=subprocess.STDOUT, env=env,
                                    process_group=pgid)
        pgid = pgid or proc.pid
        procs.append((name, proc, log))
    return procs


class Load(PeriodicPublisher):
    """Commands at a rate from a thread; records the shaft speeds' applied voltages."""

    def __init__(self, rate: float):
        import rclpy
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import JointState
        msg = WrenchStamped()
        msg.header.frame_id = 'base_link'
        msg.wrench.force.x = 200.0
        super().__init__(rclpy, f'ctrl_c_load_{os.getpid()}', WrenchStamped, 'cmd_wrench', msg,
                         rate, spin_timeout=0.02)
        self.last_applied = None
        self.node.create_subscription(JointState, 'thrusters/shaft_speed', self._speed, 100)
        self.start()

    def _speed(self, msg) -> None:
        self.last_applied = list(msg.effort)


def wait_ready(procs, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(READY in log.read_text(errors='replace') for _, _, log in procs):
            return True
        if any(p.poll() is not None for _, p, _ in procs):
            return False
        time.sleep(0.05)
    return False


def one_run(index: int, moment: str, sig: int, load: Load, env: dict, rng: random.Random,
            keep_logs: Path | None) -> tuple[bool, str]:
    with tempfile.TemporaryDirectory(prefix='ctrl_c_') as tmp:
        log_dir = Path(keep_logs or tmp)
        if keep_logs:
            log_dir = keep_logs / f'run{index:02d}'
            log_dir.mkdir(parents=True, exist_ok=True)
        load.last_applied = None
        procs = start_group(log_dir, env)
        pgid = procs[0][1].pid
        if moment == 'start-up':
            time.sleep(rng.uniform(0.3, 3.0))
            second = rng.uniform(0.0, 0.5)
        else:
            if not wait_ready(procs, 60.0):
                os.killpg(pgid, signal.SIGKILL)
                return False, 'the nodes did not come up: ' + ' | '.join(
                    log.read_text(errors='replace')[-300:] for _, _, log in procs)
            # the driver's speeds reach this process (discovery can take 3 s: docs/runtime.md)
            deadline = time.monotonic() + 15.0
            while load.last_applied is None and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(rng.uniform(0.5, 1.5))  # spinning under the load
            second = rng.uniform(0.0, 0.3) if moment == 'spinning' else rng.uniform(
                0.001, 0.03)
        os.killpg(pgid, sig)  # the terminal's Ctrl-C
        time.sleep(second)
        for _, proc, _ in procs:  # launch's own signal to each process
            if proc.poll() is None:
                try:
                    os.kill(proc.pid, sig)
                except ProcessLookupError:
                    pass
        problems = []
        for name, proc, log in procs:
            try:
                code = proc.wait(20.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
                problems.append(f'{name} did not stop within 20 s')
            text = log.read_text(errors='replace')
            if code != 0:
                problems.append(f'{name} exit code {code}')
            if 'Traceback' in text:
                where = text.index('Traceback')
                problems.append(f'{name} printed a traceback: {text[where:where + 400]}')
            if name == 'thruster_driver_node' and READY in text and STOPPED_AT_0V not in text:
                problems.append('the driver did not report every amplifier input at 0 V')
        if moment != 'start-up':
            time.sleep(0.1)
            applied = load.last_applied
            if applied is None or any(v != 0.0 for v in applied):
                problems.append(f'the last applied voltages received were {applied}')
        return not problems, '; '.join(problems)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=20)
    parser.add_argument('--rate', type=float, default=500.0, help='commands per second')
    parser.add_argument('--signal', choices=('SIGINT', 'SIGTERM', 'both'), default='both',
                        help='SIGINT, SIGTERM or alternate (default)')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--keep-logs', type=Path, default=None, help='folder for the logs')
    parser.add_argument('--domain', type=int, default=None)
    args = parser.parse_args(argv)

    if args.domain is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env = dict(os.environ)
    import rclpy
    rclpy.init()
    load = Load(args.rate)
    rng = random.Random(args.seed)
    passed = 0
    print(f'ctrl_c_check: {args.runs} runs, load {args.rate:g} Hz, load average '
          f'{" ".join(f"{v:.2f}" for v in os.getloadavg())}', flush=True)
    try:
        for i in range(args.runs):
            moment = MOMENTS[i % len(MOMENTS)]
            sig = {'SIGINT': signal.SIGINT, 'SIGTERM': signal.SIGTERM}.get(
                args.signal, (signal.SIGINT, signal.SIGTERM)[(i // 3) % 2])
            ok, why = one_run(i, moment, sig, load, env, rng, args.keep_logs)
            passed += ok
            print(f'run {i + 1:2d}: {moment:9s} {signal.Signals(sig).name}: '
                  f'{"ok" if ok else "FAILED: " + why}', flush=True)
    finally:
        load.close()
        rclpy.try_shutdown()
    print(f'{passed} of {args.runs} runs clean (exit 0, no traceback, driver at 0 V)')
    return 0 if passed == args.runs else 1


if __name__ == '__main__':
    sys.exit(main())
