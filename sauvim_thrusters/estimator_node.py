"""estimator_node: measured shaft speeds -> thrusts -> body wrench (paper Fig. 7)."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from .config import SystemConfig
from .estimation import WrenchEstimator
from .node_support import (MEASUREMENT_QOS, JointStateReader, ThrusterNode, fill_wrench,
                           joint_state, main_for)


class EstimatorNode(ThrusterNode):
    def __init__(self, **kwargs):
        super().__init__('estimator_node', **kwargs)
        self.wrench_pub = self.create_publisher(WrenchStamped, 'estimated_wrench',
                                                MEASUREMENT_QOS)
        self.thrust_pub = self.create_publisher(JointState, 'thrusters/estimated_thrust',
                                                MEASUREMENT_QOS)
        self.create_subscription(JointState, 'thrusters/shaft_speed', self.on_speed,
                                 MEASUREMENT_QOS)
        self.estimates = 0
        self._last_arrival = None
        self.on_config(self.config)

    def on_config(self, cfg: SystemConfig) -> None:
        self.estimator = WrenchEstimator(cfg)
        self.names = list(cfg.names)
        self.speed_reader = JointStateReader(self.names, 'velocity')

    def on_speed(self, msg: JointState) -> None:
        speed = self.speed_reader.read(msg)
        if isinstance(speed, str):
            self.rejects.reject('thrusters/shaft_speed', speed)
            return
        thrust = self.estimator.thrusts(speed)
        frame = self.config.frame_id
        self.thrust_pub.publish(joint_state(self.names, msg.header.stamp, frame, 'effort',
                                            thrust))
        ws = WrenchStamped()
        ws.header.stamp = msg.header.stamp
        ws.header.frame_id = frame
        fill_wrench(ws, self.estimator.wrench(thrust))
        self.wrench_pub.publish(ws)
        self.estimates += 1
        self._last_arrival = self.steady_clock.now().nanoseconds

    def diagnostic_statuses(self):
        now = self.steady_clock.now().nanoseconds
        stale = (self._last_arrival is None
                 or now - self._last_arrival > self.config.stale_timeout * 1e9)
        level = DiagnosticStatus.WARN if stale else DiagnosticStatus.OK
        message = 'stale: no fresh shaft speeds' if stale else 'estimating'
        return [self.status('wrench estimate', level, message, {
            'estimates': self.estimates, 'rejected_messages': self.rejects.total})]


main = main_for(EstimatorNode)

if __name__ == '__main__':
    main()
