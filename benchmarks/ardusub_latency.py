#!/usr/bin/env python3
"""ardusub_bridge's latency: cmd_pwm published -> RC_CHANNELS_OVERRIDE at the vehicle.

The installed ardusub_bridge (config/bluerov2_heavy_ardusub.yaml) against the loopback ArduSub
peer (test/ardusub_peer.py, armed), cmd_pwm published from this process at ``--rate`` with
a new pulse every message; per message, the time from the publish to the first override
the peer receives that carries it. That is the bridge's own latency plus the DDS delivery
and the loopback UDP hop, so it bounds the bridge's own from above. Prints the median,
p99 and max, and how many messages never showed up in an override; and the bridge's own
latency alone, from its cmd_pwm callback to the override sent, as its /diagnostics report it.

    . scripts/ros_env.sh   # after make build
    python benchmarks/ardusub_latency.py --seconds 20
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'bluerov2_heavy_ardusub.yaml'
sys.path.insert(0, str(ROOT / 'test'))
from harness import thruster_names  # noqa: E402

NAMES = thruster_names(CONFIG)
CHANNEL = 2  # front_port's output: its field identifies the message


def percentile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(round(q / 100 * (len(values) - 1))))]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--rate', type=float, default=50.0, help='cmd_pwm rate (Hz)')
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', '61')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import rclpy
    from sensor_msgs.msg import JointState
    from ardusub_peer import ArduSubPeer, free_udp_port
    from support import wait_until

    peer = ArduSubPeer(free_udp_port(), armed=True)
    home = tempfile.mkdtemp(prefix='ardusub_latency_')
    log = open(Path(home) / 'bridge.log', 'w+b')
    bridge = subprocess.Popen(['ardusub_bridge', '--ros-args', '--params-file', str(CONFIG),
                               '-p', f'ardusub.url:=udpin:127.0.0.1:{peer.port}'],
                              stdout=log, stderr=subprocess.STDOUT,
                              env={**os.environ, 'ROS_HOME': home})
    rclpy.init()
    node = rclpy.create_node('ardusub_latency')
    pub = node.create_publisher(JointState, 'thrusters/cmd_pwm', 10)
    from diagnostic_msgs.msg import DiagnosticArray
    own = {}

    def on_diagnostics(msg):
        for status in msg.status:
            for kv in status.values:
                if kv.key.startswith('cmd_pwm_to_override'):
                    own[kv.key] = kv.value
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    import threading
    spinning = threading.Thread(target=rclpy.spin, args=(node,), daemon=True)
    spinning.start()
    published = []
    try:
        if not wait_until(lambda: all(peer.function(c) == 50 + c for c in range(1, 9)), 20):
            sys.exit('the bridge did not configure the outputs: see ' + log.name)
        wait_until(lambda: pub.get_subscription_count() > 0, 10)
        period = 1.0 / args.rate
        next_at = time.monotonic()
        k = 0
        end = next_at + args.seconds
        while time.monotonic() < end:
            value = 1501 + k % 390
            msg = JointState()
            msg.name = NAMES
            msg.effort = [float(value)] * 8
            t = time.monotonic()
            pub.publish(msg)
            published.append((t, value))
            k += 1
            next_at += period
            time.sleep(max(0.0, next_at - time.monotonic()))
        time.sleep(1.5)  # the bridge's next /diagnostics
    finally:
        bridge.send_signal(2)
        bridge.wait(15)
        node.destroy_node()
        rclpy.try_shutdown()
        peer.close()
    overrides = [(t, f[CHANNEL - 1]) for t, f in peer.overrides]
    latencies, missing, i = [], 0, 0
    for t_pub, value in published[5:]:  # the first few: discovery still settling
        while i < len(overrides) and overrides[i][0] < t_pub:
            i += 1
        j = next((j for j in range(i, min(i + 20, len(overrides)))
                  if overrides[j][1] == value), None)
        if j is None:
            missing += 1
        else:
            latencies.append((overrides[j][0] - t_pub) * 1e3)
    print(f'{len(latencies)} cmd_pwm at {args.rate:g} Hz: cmd_pwm published -> override at '
          f'the vehicle median {percentile(latencies, 50):.2f} ms, p99 '
          f'{percentile(latencies, 99):.2f} ms, max {max(latencies):.2f} ms; '
          f'{missing} never sent (superseded or lost)')
    print('the bridge itself, cmd_pwm callback -> override sent (its /diagnostics, last '
          f"3000): median {own.get('cmd_pwm_to_override_median_ms', '?')} ms, p99 "
          f"{own.get('cmd_pwm_to_override_p99_ms', '?')} ms")


if __name__ == '__main__':
    main()
