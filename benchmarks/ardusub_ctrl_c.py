#!/usr/bin/env python3
"""Ctrl-C of ardusub_bridge as a terminal and ``ros2 launch`` deliver it, ``--runs`` times.

Per run: the installed ardusub_bridge (config/bluerov2_heavy_ardusub.yaml) in a new process
group against the loopback ArduSub peer (test/ardusub_peer.py, armed), cmd_pwm at 50 Hz from
this process once the outputs are on passthrough, then SIGINT to the group and SIGINT again
after a random 0-50 ms. A run passes when the bridge exits 0 without a traceback, the last
two overrides the peer received are neutral then the release, and every output function is
back to its saved motor function (33..40), confirmed (the bridge logs it only after the
PARAM_VALUEs). Prints the count of runs that passed.

    . scripts/ros_env.sh   # after make build
    python benchmarks/ardusub_ctrl_c.py --runs 20
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'bluerov2_heavy_ardusub.yaml'
sys.path.insert(0, str(ROOT / 'test'))
from harness import thruster_names  # noqa: E402

NAMES = thruster_names(CONFIG)
RELEASED = (0,) * 8 + (65535,) * 10


def one_run(peer, pub, msg, home: Path, rng) -> str | None:
    """None if the run passed, else what went wrong."""
    log_path = home / f'bridge-{time.time_ns()}.log'
    with open(log_path, 'wb') as log:
        proc = subprocess.Popen(['ardusub_bridge', '--ros-args', '--params-file', str(CONFIG),
                                 '-p', f'ardusub.url:=udpin:127.0.0.1:{peer.port}'],
                                stdout=log, stderr=subprocess.STDOUT,
                                env={**os.environ, 'ROS_HOME': str(home)},
                                start_new_session=True)
    from support import wait_until
    if not wait_until(lambda: all(peer.function(c) == 50 + c for c in range(1, 9)), 20):
        proc.kill()
        return 'outputs never configured'
    done = threading.Event()

    def load():
        while not done.is_set():
            pub.publish(msg)
            done.wait(0.02)
    thread = threading.Thread(target=load, daemon=True)
    thread.start()
    time.sleep(rng.uniform(0.2, 1.0))
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(rng.uniform(0.0, 0.05))
    try:
        os.killpg(proc.pid, signal.SIGINT)
    except ProcessLookupError:
        pass
    try:
        code = proc.wait(15)
    except subprocess.TimeoutExpired:
        proc.kill()
        return 'did not exit within 15 s'
    finally:
        done.set()
        thread.join()
    output = log_path.read_text(errors='replace')
    problems = []
    if code != 0:
        problems.append(f'exit code {code}')
    if 'Traceback' in output:
        problems.append('a traceback')
    last = [f for _, f in peer.overrides[-2:]]
    if len(last) < 2 or last[-1] != RELEASED or last[-2][:8] != (1500,) * 8:
        problems.append(f'last overrides {last}')
    functions = [peer.function(c) for c in range(1, 9)]
    if functions != list(range(33, 41)) or 'restored output functions' not in output:
        problems.append(f'functions {functions} not restored and confirmed')
    return '; '.join(problems) or None


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=20)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', '61')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import rclpy
    from sensor_msgs.msg import JointState
    from ardusub_peer import ArduSubPeer, free_udp_port

    rng = random.Random(args.seed)
    home = Path(tempfile.mkdtemp(prefix='ardusub_ctrl_c_'))
    rclpy.init()
    node = rclpy.create_node('ardusub_ctrl_c')
    pub = node.create_publisher(JointState, 'thrusters/cmd_pwm', 10)
    msg = JointState()
    msg.name = NAMES
    msg.effort = [1600.0] * 8
    passed = 0
    peer = ArduSubPeer(free_udp_port(), armed=True)
    try:
        for run in range(args.runs):
            problem = one_run(peer, pub, msg, home, rng)
            passed += problem is None
            print(f'run {run + 1}: ' + ('ok' if problem is None else problem), flush=True)
    finally:
        peer.close()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f'{passed} of {args.runs} runs: exit 0, no traceback, neutral sent, released, '
          'functions restored and confirmed')
    sys.exit(0 if passed == args.runs else 1)


if __name__ == '__main__':
    main()
