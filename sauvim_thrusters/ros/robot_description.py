"""The thruster geometry from the ``robot_description`` topic (geometry.source
robot_description).

``robot_state_publisher`` publishes the URDF once, latched (std_msgs/String, transient
local, reliable, depth 1): a node that starts later still gets it. A node with neither the
``robot_description`` parameter nor ``geometry.urdf_file`` waits for it at start-up
(``DescriptionFollower.wait``, on the subscription it keeps); afterwards every new
description is validated by building a whole new config, as a parameter change is: a good
one replaces the geometry, a bad one is rejected with the reason (logged, counted on /diagnostics) and
the old geometry stays in force.
"""

from __future__ import annotations

import time
from typing import Callable

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from ..vehicle.config import ConfigError, SystemConfig
from . import stop_signals
from .qos import LATCHED_QOS

TOPIC = 'robot_description'
DESCRIPTION_QOS = LATCHED_QOS  # as robot_state_publisher publishes it
WAIT_SLICE = 0.5  # s: how often the start-up wait looks at a stop request
WAIT_LOG_PERIOD = 5.0  # s


class StartupStopped(Exception):
    """A stop was requested while the node waited for its description."""


def needs_topic(values: dict) -> bool:
    """Whether the config can only be built from the topic (nothing else describes it)."""
    return (values.get('geometry.source') == 'robot_description'
            and not values.get('robot_description') and not values.get('geometry.urdf_file'))


class DescriptionFollower:
    """Keeps a node's geometry on the latest good description of the topic."""

    def __init__(self, node: Node, config: Callable[[], SystemConfig],
                 apply: Callable[[SystemConfig], None]):
        self._node = node
        self._config = config
        self._apply = apply
        self.applied = 0
        self.rejected = 0
        self.last_rejection = ''
        self._subscription = None
        self._arrived: list[str] | None = None  # while waiting at start-up

    def follow(self) -> None:
        """Subscribe: from now on a new description rebuilds the geometry."""
        if self._subscription is None:
            self._subscription = self._node.create_subscription(
                String, TOPIC, self.on_description, DESCRIPTION_QOS)

    def wait(self, build: Callable[[str], SystemConfig]) -> SystemConfig:
        """At start-up: the config ``build`` makes of the first good description on the
        topic (bad ones rejected with the reason); StartupStopped on a stop request. The
        node is spun alone meanwhile (it has no timers yet)."""
        self._arrived = []
        self.follow()
        executor = SingleThreadedExecutor(context=self._node.context)
        executor.add_node(self._node)
        next_log = time.monotonic()
        try:
            while True:
                if stop_signals.STOP.requested:
                    raise StartupStopped()
                if time.monotonic() >= next_log:
                    self._node.get_logger().info(f'waiting for a description on {TOPIC} '
                                                 '(geometry.source robot_description)')
                    next_log += WAIT_LOG_PERIOD
                executor.spin_once(timeout_sec=WAIT_SLICE)
                while self._arrived:
                    try:
                        return build(self._arrived.pop(0))
                    except ConfigError as err:
                        self.reject(str(err))
        finally:
            self._arrived = None
            executor.remove_node(self._node)
            executor.shutdown()

    def reject(self, reason: str) -> None:
        self.rejected += 1
        self.last_rejection = reason
        self._node.get_logger().error(f'rejected {TOPIC}: {reason}; the geometry in force '
                                      'stays')

    def started(self, cfg: SystemConfig) -> None:
        if cfg.received_description is not None:
            self.applied += 1
        for note in cfg.geometry_notes:
            self._node.get_logger().info(f'{TOPIC}: {note}')

    def on_description(self, msg: String) -> None:
        if self._arrived is not None:  # the start-up wait takes it
            self._arrived.append(msg.data)
            return
        cfg = self._config()
        if msg.data == cfg.received_description:
            return  # the one in force
        try:
            new = cfg.with_description(msg.data)
        except ConfigError as err:
            self.reject(str(err))
            return
        self.started(new)
        self._node.get_logger().info(f'new {TOPIC}: thruster geometry rebuilt')
        self._apply(new)

    def status(self, make_status) -> DiagnosticStatus:
        cfg = self._config()
        source = ('robot_description topic' if cfg.received_description is not None else
                  'robot_description parameter'
                  if cfg.geometry_parameters.get('robot_description') else 'geometry.urdf_file')
        level = DiagnosticStatus.WARN if self.rejected else DiagnosticStatus.OK
        message = (f'geometry from the {source}' if not self.rejected else
                   f'geometry from the {source}; last description rejected: '
                   f'{self.last_rejection}')
        return make_status('robot description', level, message, {
            'source': source, 'descriptions_applied': self.applied,
            'descriptions_rejected': self.rejected,
            'last_rejection': self.last_rejection or 'none'})
