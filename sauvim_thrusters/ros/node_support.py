"""The base of the package's nodes (``ThrusterNode``): the config as parameters, rejection
counters, /diagnostics, the clocks of the hot paths, and what a node does when it stops."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from ..vehicle.config import SystemConfig
from .diagnostics import DIAGNOSTICS_PERIOD, RejectCounter, status
from .parameters import ConfigParameters
from .robot_description import DescriptionFollower
from ..allocation.supply import SupplyTracker
from .wire import decode_battery_voltage


class ThrusterNode(Node):
    """Base of the nodes: owns the config and its parameters."""

    def __init__(self, node_name: str, **kwargs):
        super().__init__(node_name, **kwargs)
        self.rejects = RejectCounter(self.get_logger())
        # Watchdogs time arrivals on the steady clock, wall or sim time may jump: read as
        # time.monotonic_ns() (CLOCK_MONOTONIC, as this clock's) where a rclpy Time object
        # per call would cost more than the callback's own work.
        self.steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._clock_handle = self.get_clock().handle
        # geometry.source robot_description: the geometry follows the robot_description topic
        self.description_follower = DescriptionFollower(self, lambda: self.config,
                                                        self._description_changed)
        self._parameters_of_config = ConfigParameters(self, self._config_changed, node_name,
                                                      self.description_follower)
        self.config: SystemConfig = self._parameters_of_config.config
        if self.config.geometry_source == 'robot_description':
            self.description_follower.started(self.config)
            self.description_follower.follow()
        else:
            self.description_follower = None
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)

    def _description_changed(self, cfg: SystemConfig) -> None:
        self._parameters_of_config.config = cfg
        self._config_changed(cfg)

    def _config_changed(self, cfg: SystemConfig) -> None:
        self.config = cfg
        self.on_config(cfg)

    def now_ns(self) -> int:
        """The node clock (ROS or simulated time) in ns: ``get_clock().now()`` without the
        rclpy Time it builds, a quarter of the cost on the hot paths."""
        with self._clock_handle:
            return self._clock_handle.get_now().nanoseconds

    def take_battery_reading(self, data: bytes, supply: SupplyTracker) -> bool:
        """A raw ``battery_state`` (only its voltage is read, see wire): validated and given
        to ``supply``, or rejected and counted; whether the supply in force changed."""
        voltage = decode_battery_voltage(data)
        reason = ('not a BatteryState (undecodable message)' if voltage is None else
                  supply.validate(voltage))
        if reason is not None:
            self.rejects.reject('battery_state', reason)
            return False
        return supply.reading(voltage, time.monotonic())

    def on_config(self, cfg: SystemConfig) -> None:
        """A new validated configuration is in force (override to rebuild)."""

    def on_stop(self) -> None:
        """The node is stopping (SIGINT/SIGTERM) and can still publish: override to leave
        the outputs in a safe state."""

    def diagnostic_statuses(self) -> list[DiagnosticStatus]:
        """Statuses for /diagnostics (override to add the node's own)."""
        return []

    def status(self, task: str, level: bytes, message: str, values: dict) -> DiagnosticStatus:
        return status(self.get_name(), self.get_fully_qualified_name(), task, level, message,
                      values)

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = self.diagnostic_statuses()
        if self.description_follower is not None:
            msg.status.append(self.description_follower.status(self.status))
        self.diagnostics_pub.publish(msg)
