"""A node of the measuring process that publishes one message at a fixed rate.

Shared by the scripts that start node processes against a load from this process
(``bench_startup.py``, ``ctrl_c_check.py``): one thread publishes, stamping each message
with the node's clock; another spins the node, so the script's own subscriptions are
served; ``close`` stops both and destroys the node. Subclasses add their subscriptions
and then call ``start``; ``stamped`` is told every stamp sent.
"""

from __future__ import annotations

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
