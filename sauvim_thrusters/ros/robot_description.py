"""The thruster geometry from the ``robot_description`` topic (geometry.source
robot_description).

``robot_state_publisher`` publishes the URDF once, latched (std_msgs/String, transient
local, reliable, depth 1): a node that starts later still gets it. A node with neither the
``robot_description`` parameter nor ``geometry.urdf_file`` waits for it at start-up
(``wait_for_description``); afterwards every new description is validated by building a
whole new config, as a parameter change is (``DescriptionFollower``): a good one replaces
the geometry, a bad one is rejected with the reason (logged, counted on /diagnostics) and
the old geometry stays in force.
"""

from __future__ import annotations

import time
from typing import Callable

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rclpy.wait_for_message import wait_for_message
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


def wait_for_description(node: Node, build: Callable[[str], SystemConfig],
                         rejected: Callable[[str], None]) -> SystemConfig:
    """The config built from the first good description on the topic (bad ones are
    ``rejected`` with the reason); StartupStopped on a stop request."""
    waited = 0.0
    refused = None  # the latched description last rejected: each new subscription gets it
    while True:
        if stop_signals.STOP.requested:
            raise StartupStopped()
        if waited % WAIT_LOG_PERIOD < WAIT_SLICE / 2:  # at once, then every WAIT_LOG_PERIOD
            node.get_logger().info(f'waiting for a description on {TOPIC} '
                                   '(geometry.source robot_description)')
        ok, msg = wait_for_message(String, node, TOPIC, qos_profile=DESCRIPTION_QOS,
                                   time_to_wait=WAIT_SLICE)
        if ok and msg.data != refused:
            try:
                return build(msg.data)
            except ConfigError as err:
                rejected(str(err))
                refused = msg.data
                continue
        if ok:
            time.sleep(WAIT_SLICE)  # still the refused one: wait for another
        waited += WAIT_SLICE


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

    def follow(self) -> None:
        """Subscribe: from now on a new description rebuilds the geometry."""
        self._node.create_subscription(String, TOPIC, self.on_description, DESCRIPTION_QOS)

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
        cfg = self._config()
        if msg.data == cfg.received_description:
            return  # the one in force (the start-up wait already read it)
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
