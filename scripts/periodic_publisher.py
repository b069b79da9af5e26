"""A node of the measuring process that publishes one message at a fixed rate.

Shared by the scripts that start node processes against a load from this process
(``bench_startup.py``, ``ctrl_c_check.py``): one thread publishes, stamping each message
with the node's clock; another spins the node, so the script's own subscriptions are
served; ``close`` stops both and destroys the node. Subclasses add their subscriptions
and then call ``start``; ``stamped`` is told every stamp sent.

Run alone, it is that load: ``python scripts/periodic_publisher.py --rate 100 --duration 10``
publishes a zero ``cmd_wrench`` (geometry_msgs/WrenchStamped) at the rate (after
``. scripts/ros_env.sh``), on ROS_DOMAIN_ID as set.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time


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
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rate', type=float, default=100.0, help='Hz (default 100)')
    parser.add_argument('--duration', type=float, default=10.0, help='s (default 10)')
    parser.add_argument('--topic', default='cmd_wrench')
    args = parser.parse_args(argv)
    if not args.rate > 0.0 or not args.duration >= 0.0:
        parser.error('--rate must be > 0 and --duration >= 0')
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    rclpy.init()
    load = PeriodicPublisher(rclpy, 'periodic_publisher', WrenchStamped, args.topic,
                             WrenchStamped(), args.rate)
    try:
        load.start()
        time.sleep(args.duration)
    finally:
        load.close()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
