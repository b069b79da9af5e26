"""estimator_node: shaft speeds -> thrusts -> body wrench (paper Fig. 7), with fault
detection and isolation of every thruster (fault_detection.FaultDetector).

Subscribes ``thrusters/shaft_speed`` (Hall readings in ``velocity``, timed by their
stamps). The detector judges each thruster against the amplifier input the driver
reports as applied in the same message (``effort``); for a driver that does not report
it, against ``thrusters/cmd_voltage`` (what the amplifiers were told; a command counts
from when the middleware received it).
Publishes, per reading, ``thrusters/estimated_thrust`` and ``estimated_wrench`` (a
thruster whose sensor is faulty contributes the thrust its command implies, so a dead
Hall sensor does not make the estimate jump); ``thrusters/availability`` (JointState,
effort = capacity 0..1 per thruster: 1 ok or sensor fault, the efficiency estimate when
degraded, 0 failed or reversed) on every change and at AVAILABILITY_PERIOD, transient
local so a late allocator gets it at once; and ``/diagnostics``: 'wrench estimate'
(stale shaft speeds), 'thruster <name>' per thruster and 'allocation' for the whole set,
published at once when a decision changes.

With ESC thrusters it also subscribes ``battery_state`` (BatteryState, raw, read as the
allocator reads it: ``ThrusterNode.take_battery_reading`` into a ``supply.SupplyTracker``):
the detector expects their speeds at that supply (the nominal ``supply_voltage`` until a
plausible reading arrives and after it goes stale, ``supply.stale_timeout``); bad readings
are rejected and counted ('supply' status).
It follows the battery whatever ``supply.compensation`` says: the real rotors run on it.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState, JointState

from ..vehicle.config import SystemConfig
from ..estimation.wrench import WrenchEstimator
from ..estimation.fault_detection import DECISION_NAMES, FaultDetector
from ..ros.messages import JointStateReader
from ..ros.node_runtime import main_for
from ..ros.node_support import ThrusterNode
from ..ros.qos import MEASUREMENT_QOS, STREAM_INPUT_QOS
from ..allocation.supply import SupplyTracker, plausible_range
from ..ros.wire import JointStateDecoder, JointStateEncoder, WrenchEncoder

# The node's topics, for --help (entry_points reads this literal from the source).
TOPICS = {
    'subscribes': {
        'robot_description': 'std_msgs/String (latched): URDF, with geometry.source '
                             'robot_description',
        'thrusters/shaft_speed': 'sensor_msgs/JointState: velocity = shaft speed (rad/s)',
        'thrusters/cmd_voltage': 'sensor_msgs/JointState: effort = amplifier input (V), used '
                                 'while the speeds carry no applied input',
        'battery_state': 'sensor_msgs/BatteryState: voltage = supply of the ESC thrusters (V), '
                         'for their expected speed',
    },
    'publishes': {
        'thrusters/estimated_thrust': 'sensor_msgs/JointState: effort = thrust (N)',
        'estimated_wrench': 'geometry_msgs/WrenchStamped: body wrench from the speeds',
        'thrusters/availability': 'sensor_msgs/JointState: effort = capacity 0..1 (latched)',
        '/diagnostics': 'diagnostic_msgs/DiagnosticArray: estimate, each thruster, allocation',
    },
}

AVAILABILITY_PERIOD = 1.0  # s between availability messages when nothing changes (a heartbeat)
AVAILABILITY_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL,
                              history=HistoryPolicy.KEEP_LAST)
# A reading stamped (or a command received) further than this from the node clock is
# timed by when this node handles it (another clock: sim time, a remote driver).
STAMP_TRUST = 1.0  # s
SUPPLY_CHECK_PERIOD = 0.1  # s between checks that battery_state is still fresh
LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)


class EstimatorNode(ThrusterNode):
    def __init__(self, **kwargs):
        super().__init__('estimator_node', **kwargs)
        self.wrench_pub = self.create_publisher(WrenchStamped, 'estimated_wrench',
                                                MEASUREMENT_QOS)
        self.thrust_pub = self.create_publisher(JointState, 'thrusters/estimated_thrust',
                                                MEASUREMENT_QOS)
        self.availability_pub = self.create_publisher(JointState, 'thrusters/availability',
                                                      AVAILABILITY_QOS)
        # raw: bytes, read by wire's decoders
        self._voltage_sub = self.create_subscription(
            JointState, 'thrusters/cmd_voltage', self.on_voltage, STREAM_INPUT_QOS, raw=True)
        self.create_subscription(JointState, 'thrusters/shaft_speed', self.on_speed,
                                 STREAM_INPUT_QOS, raw=True)
        self.estimates = 0
        self.commands = 0
        self._applied_reported = False  # the driver reports its applied amplifier input
        self._last_arrival = None
        self._origin_ns = None  # detector time 0 on the node clock
        self.detector = FaultDetector(self.config)
        self._published_capacity = None
        self.supply: SupplyTracker | None = None
        self.on_config(self.config)
        self.create_timer(AVAILABILITY_PERIOD, self._publish_availability)
        self.has_esc = any(t.esc is not None for t in self.config.thrusters)  # read-only
        if self.has_esc:
            self.create_subscription(BatteryState, 'battery_state', self.on_battery,
                                     MEASUREMENT_QOS, raw=True)  # bytes: see wire
            self.create_timer(SUPPLY_CHECK_PERIOD, self._check_supply)

    def on_config(self, cfg: SystemConfig) -> None:
        self.estimator = WrenchEstimator(cfg)
        self.names = list(cfg.names)
        self.speed_reader = JointStateReader(self.names, 'velocity')
        self.voltage_reader = JointStateReader(self.names, 'effort')
        self.speed_decoder = JointStateDecoder()
        self.voltage_decoder = JointStateDecoder()
        # JointState effort per thruster: the estimated thrusts and the availability
        self.effort_encoder = JointStateEncoder(self.names, cfg.frame_id)
        self.wrench_encoder = WrenchEncoder(cfg.frame_id)
        self.detector.reconfigure(cfg)
        low, high = plausible_range(cfg.supply, self.detector.models.esc_curves)
        supply_cfg = replace(cfg.supply, compensation=True)  # the rotors run on the battery
        if self.supply is None:
            self.supply = SupplyTracker(supply_cfg, low, high)
        else:
            self.supply.reconfigure(supply_cfg, low, high)
            self._check_supply()

    def on_battery(self, data: bytes) -> None:
        if self.take_battery_reading(data, self.supply):
            self.detector.set_supply(self.supply.supply)

    def _check_supply(self) -> None:
        if self.supply.check(time.monotonic()):
            self.get_logger().warning(
                f'battery_state older than {self.config.supply.stale_timeout:g} s: ESC '
                'thrusters expected at their nominal supply_voltage')
            self.detector.set_supply(None)

    def _seconds(self, ns: int) -> float:
        if self._origin_ns is None:
            self._origin_ns = ns
        return (ns - self._origin_ns) * 1e-9

    def on_voltage(self, data: bytes, info) -> None:
        if self._applied_reported:
            return  # judged against what the amplifiers applied, which the speeds carry
        voltage = self.voltage_reader.read(self.voltage_decoder.decode(data))
        if isinstance(voltage, str):
            self.rejects.reject('thrusters/cmd_voltage', voltage)
            return
        # When the middleware received it, not when this callback got round to it: the
        # driver applies the command about then, whatever backlog this executor has.
        now = self.now_ns()
        received = info.get('received_timestamp') or 0
        arrival = received if abs(now - received) <= STAMP_TRUST * 1e9 else now
        self.detector.command(self._seconds(arrival), voltage)
        self.commands += 1

    def on_speed(self, data: bytes) -> None:
        msg = self.speed_decoder.decode(data)
        speed = self.speed_reader.read(msg)
        if isinstance(speed, str):
            self.rejects.reject('thrusters/shaft_speed', speed)
            return
        now = self.now_ns()
        stamp = msg.stamp_ns
        sampled = self._seconds(stamp if abs(now - stamp) <= STAMP_TRUST * 1e9 else now)
        if len(msg.effort):
            applied = self.voltage_reader.read(msg)
            if isinstance(applied, str):
                self.rejects.reject('thrusters/shaft_speed', f'applied voltage: {applied}')
                return
            if not self._applied_reported:
                self._applied_reported = True
                # cmd_voltage is ignored from now on: stop receiving it (each message would
                # still wake the executor, a third of a core at 2 kHz commands)
                self.destroy_subscription(self._voltage_sub)
            self.detector.command(sampled, applied)
            self.commands += 1
        changed = self.detector.update(sampled, speed)
        thrust = self.detector.thrust
        # volatile topics: skipped while nobody subscribes (see qos.MEASUREMENT_QOS)
        if self.thrust_pub.get_subscription_count():
            self.thrust_pub.publish(self.effort_encoder.encode(msg.sec, msg.nanosec, thrust))
        if self.wrench_pub.get_subscription_count():
            self.wrench_pub.publish(self.wrench_encoder.encode(msg.sec, msg.nanosec,
                                                               self.estimator.wrench(thrust)))
        self.estimates += 1
        self._last_arrival = time.monotonic_ns()
        if changed:
            self._report_changes()
        # With every thruster OK and no change the capacity is all ones, as published when
        # the last one turned OK: only a degraded one's efficiency can move it otherwise.
        if changed or (np.count_nonzero(self.detector.decision) and np.any(
                self.detector.capacity != self._published_capacity)):
            self._publish_availability()

    def _report_changes(self) -> None:
        for i in np.flatnonzero(self.detector.changed):
            level, message, _ = self.detector.describe(int(i))
            text = f'thruster {self.names[i]}: {message}'
            # one call site per severity (rclpy requires it)
            if level == 2:
                self.get_logger().error(text)
            elif level == 1:
                self.get_logger().warning(text)
            else:
                self.get_logger().info(text)
        self._publish_diagnostics()

    def _publish_availability(self) -> None:
        capacity = self.detector.capacity
        sec, nanosec = divmod(self.now_ns(), 1_000_000_000)
        self.availability_pub.publish(self.effort_encoder.encode(sec, nanosec, capacity))
        self._published_capacity = capacity

    def diagnostic_statuses(self):
        now = time.monotonic_ns()
        stale = (self._last_arrival is None
                 or now - self._last_arrival > self.config.stale_timeout * 1e9)
        level = DiagnosticStatus.WARN if stale else DiagnosticStatus.OK
        message = 'stale: no fresh shaft speeds' if stale else 'estimating'
        statuses = [self.status('wrench estimate', level, message, {
            'estimates': self.estimates, 'commands': self.commands,
            'rejected_messages': self.rejects.total})]
        worst = 0
        for i, name in enumerate(self.names):
            level, message, values = self.detector.describe(i)
            worst = max(worst, level)
            statuses.append(self.status(f'thruster {name}', LEVELS[level], message, values))
        statuses.append(self._allocation_status(worst))
        if self.has_esc:
            statuses.append(self._supply_status())
        return statuses

    def _supply_status(self) -> DiagnosticStatus:
        fresh, message, values = self.supply.report('expecting ESC speeds at',
                                                    self.detector.supply)
        return self.status('supply', DiagnosticStatus.OK if fresh else DiagnosticStatus.WARN,
                           message, {**values,
                                     'rejected_readings': self.rejects.counts['battery_state'],
                                     'supply_updates': self.detector.supply_updates})

    def _allocation_status(self, worst: int) -> DiagnosticStatus:
        det = self.detector
        capacity = det.capacity
        flagged = {}
        for i in np.flatnonzero(det.decision):
            flagged.setdefault(DECISION_NAMES[det.decision[i]].replace('_', ' '),
                               []).append(self.names[i])
        usable = int(np.count_nonzero(capacity > 0.0))
        message = (f'{usable} of {len(self.names)} thrusters available'
                   + ''.join(f'; {kind}: {", ".join(names)}' for kind, names in flagged.items()))
        tcm = self.estimator.tcm
        # the redundant body-force data: wrench from the speeds minus what the commands imply
        residual = tcm @ (det.thrust - det.expected_thrust)
        values = {f'capacity {name}': f'{c:.2f}' for name, c in zip(self.names, capacity)}
        values.update({
            'available_thrusters': usable,
            'expected_wrench': _vector(tcm @ det.expected_thrust),
            'wrench_residual': _vector(residual),
            'wrench_residual_norm': f'{np.linalg.norm(residual):.2f}',
        })
        return self.status('allocation', LEVELS[worst], message, values)


def _vector(values) -> str:
    return '[' + ', '.join(f'{v:.2f}' for v in values) + ']'


main = main_for(EstimatorNode, 'estimator_node')

if __name__ == '__main__':
    main()
