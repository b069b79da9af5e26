"""allocator_node: cmd_wrench -> per-thruster thrusts and amplifier voltages."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from .allocation import make_allocator
from .config import SystemConfig
from .node_support import (COMMAND_QOS, ThrusterNode, fill_wrench, is_finite_and_plausible,
                           joint_state, main_for, wrench_to_array)
from .thruster_model import ThrusterModels

WATCHDOG_PERIOD = 0.1  # s: how often the watchdog checks and, while tripped, republishes zeros


class AllocatorNode(ThrusterNode):
    def __init__(self, **kwargs):
        super().__init__('allocator_node', **kwargs)
        self.voltage_pub = self.create_publisher(JointState, 'thrusters/cmd_voltage', COMMAND_QOS)
        self.thrust_pub = self.create_publisher(JointState, 'thrusters/cmd_thrust', COMMAND_QOS)
        self.achieved_pub = self.create_publisher(WrenchStamped, 'allocation/achieved_wrench',
                                                  COMMAND_QOS)
        self.create_subscription(WrenchStamped, 'cmd_wrench', self.on_wrench, COMMAND_QOS)
        self.commands = 0
        self.saturated = 0
        self.watchdog_trips = 0
        self._last_command = None  # steady-clock ns of the last accepted command
        self._tripped = True  # nothing commanded yet: outputs are zero
        self.on_config(self.config)
        self.create_timer(WATCHDOG_PERIOD, self._watchdog)

    def on_config(self, cfg: SystemConfig) -> None:
        self.allocator = make_allocator(cfg)
        self.models = ThrusterModels.from_config(cfg)
        self.names = list(cfg.names)

    def on_wrench(self, msg: WrenchStamped) -> None:
        frame = msg.header.frame_id
        if frame and frame != self.config.frame_id:
            self.rejects.reject('cmd_wrench', f"frame_id '{frame}' is not "
                                              f"'{self.config.frame_id}'")
            return
        wrench = wrench_to_array(msg.wrench)
        if not is_finite_and_plausible(wrench):
            self.rejects.reject('cmd_wrench', 'non-finite or implausibly large component')
            return
        result = self.allocator.allocate(wrench)
        self.commands += 1
        self.saturated += int(result.saturated)
        self._last_command = self.steady_clock.now().nanoseconds
        self._tripped = False
        stamp = msg.header.stamp
        if stamp.sec == 0 and stamp.nanosec == 0:
            stamp = self.get_clock().now().to_msg()
        self._publish(stamp, result.thrust, result.achieved)

    def _publish(self, stamp, thrust: np.ndarray, achieved: np.ndarray) -> None:
        voltage = self.models.thrust_to_voltage(thrust)
        frame = self.config.frame_id
        self.voltage_pub.publish(joint_state(self.names, stamp, frame, 'effort', voltage))
        self.thrust_pub.publish(joint_state(self.names, stamp, frame, 'effort', thrust))
        ws = WrenchStamped()
        ws.header.stamp = stamp
        ws.header.frame_id = frame
        fill_wrench(ws, achieved)
        self.achieved_pub.publish(ws)

    def _watchdog(self) -> None:
        now = self.steady_clock.now().nanoseconds
        timed_out = (self._last_command is None
                     or now - self._last_command > self.config.command_timeout * 1e9)
        if not timed_out:
            return
        if not self._tripped:
            self.watchdog_trips += 1
            self.get_logger().warning(
                f'no command for {self.config.command_timeout:g} s: zero voltages')
        self._tripped = True
        n = len(self.names)
        self._publish(self.get_clock().now().to_msg(), np.zeros(n), np.zeros(6))

    def diagnostic_statuses(self):
        level = DiagnosticStatus.WARN if self._tripped else DiagnosticStatus.OK
        message = 'watchdog: no fresh command, outputs zero' if self._tripped else 'allocating'
        return [self.status('allocation', level, message, {
            'commands': self.commands, 'saturated_commands': self.saturated,
            'watchdog_trips': self.watchdog_trips, 'rejected_messages': self.rejects.total})]


main = main_for(AllocatorNode)

if __name__ == '__main__':
    main()
