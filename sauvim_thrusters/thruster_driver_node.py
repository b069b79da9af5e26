"""thruster_driver_node: simulated amplifiers and thrusters.

Subscribes thrusters/cmd_voltage; publishes the Hall-sensor shaft speeds, the
true thrusts and the motor currents at ``publish_rate``. The simulation steps
at its fixed ``simulation_rate`` up to the node clock's time (so ``use_sim_time``
is honoured), whenever a command arrives and before every publish.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import JointState

from .config import SystemConfig
from .node_support import (COMMAND_QOS, MEASUREMENT_QOS, JointStateReader, ThrusterNode,
                           joint_state, main_for)
from .simulation import ThrusterSimulation

MAX_CATCH_UP = 1.0  # s of simulation at most per wake-up (after a pause or a clock jump)


class ThrusterDriverNode(ThrusterNode):
    def __init__(self, **kwargs):
        super().__init__('thruster_driver_node', **kwargs)
        cfg = self.config
        self.sim = ThrusterSimulation(cfg.require_plants(), step=1.0 / cfg.simulation_rate,
                                      speed_window=cfg.speed_window, seed=cfg.seed)
        self._max_steps = int(MAX_CATCH_UP * cfg.simulation_rate)
        self._t0 = None  # node-clock ns that simulation time 0 corresponds to
        self.on_config(cfg)
        self.speed_pub = self.create_publisher(JointState, 'thrusters/shaft_speed',
                                               MEASUREMENT_QOS)
        self.thrust_pub = self.create_publisher(JointState, 'thrusters/true_thrust',
                                                MEASUREMENT_QOS)
        self.current_pub = self.create_publisher(JointState, 'thrusters/motor_current',
                                                 MEASUREMENT_QOS)
        self.create_subscription(JointState, 'thrusters/cmd_voltage', self.on_voltage,
                                 COMMAND_QOS)
        self.commands = 0
        self.create_timer(1.0 / cfg.publish_rate, self.on_tick)

    def on_config(self, cfg: SystemConfig) -> None:
        self.names = list(cfg.names)
        self.voltage_reader = JointStateReader(self.names, 'effort')

    def _advance(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self._t0 is None or now < self._t0 + self.sim.time * 1e9 - 1e9:
            # first call, or the clock went back (sim time reset): restart the time base
            self._t0 = now - int(self.sim.time * 1e9)
        target = (now - self._t0) * 1e-9
        steps = self.sim.advance_to(target, self._max_steps)
        if steps == self._max_steps:  # too far behind: skip ahead instead of stalling
            self._t0 = now - int(self.sim.time * 1e9)

    def on_voltage(self, msg: JointState) -> None:
        voltage = self.voltage_reader.read(msg)
        if isinstance(voltage, str):
            self.rejects.reject('thrusters/cmd_voltage', voltage)
            return
        self._advance()
        self.sim.set_voltage(voltage)
        self.commands += 1

    def on_tick(self) -> None:
        self._advance()
        stamp = self.get_clock().now().to_msg()
        frame = self.config.frame_id
        self.speed_pub.publish(joint_state(self.names, stamp, frame, 'velocity',
                                           self.sim.measured_speed))
        self.thrust_pub.publish(joint_state(self.names, stamp, frame, 'effort', self.sim.thrust))
        self.current_pub.publish(joint_state(self.names, stamp, frame, 'effort',
                                             self.sim.current))

    def diagnostic_statuses(self):
        return [self.status('simulation', DiagnosticStatus.OK, 'running', {
            'commands': self.commands, 'simulated_time': f'{self.sim.time:.3f}',
            'rejected_messages': self.rejects.total})]


main = main_for(ThrusterDriverNode)

if __name__ == '__main__':
    main()
