"""allocator_node: cmd_wrench -> per-thruster thrusts and amplifier voltages.

Per command it publishes the thrusts, the voltages, the wrench they produce
(``allocation/achieved_wrench``), the part of the command they cannot produce
(``allocation/shortfall``, zero when attainable) and ``allocation/saturated``,
all stamped with the command's stamp (the Bool has no header; it is published
right after the shortfall of the same command).

For ESC thrusters (``thrusters.<name>.model: esc``) it also publishes
``thrusters/cmd_pwm`` (JointState keyed by the ESC thrusters' names, ``effort`` = pulse width
in us on each one's ``pwm.*`` map, the command's stamp), which an ESC bridge (PCA9685 board,
Navigator, MAVLink servo outputs) takes as is; the watchdog's zero thrusts are exactly the
neutral pulse, never a stale one.

Supply compensation (supply.py, docs/supply_compensation.md): ESC thrusters' thrusts are
converted to inputs, and bounded, at the voltage of ``battery_state`` (BatteryState); the
nominal ``supply_voltage`` until a plausible reading arrives, after it goes stale
(``supply.stale_timeout``) and always with ``supply.compensation`` false. A new supply moves
the allocator's bounds in place; it does not rebuild the allocator.

The attainable wrench (``wrench_limits.py``): ``allocation/wrench_limits/max`` and ``.../min``
(WrenchStamped, latched) hold the largest pure positive and most negative force or torque per
axis within the present thrust bounds, republished whenever the geometry, the capacities or
the supply change them (a controller's anti-windup limits).

Thruster availability comes from ``thrusters.<name>.capacity`` and, when
``allocation.use_availability`` is true, from ``thrusters/availability``
(JointState, effort = available capacity 0..1; names not listed keep their last
value): effective capacity = min(parameter, topic). Any change of geometry,
objective or capacity builds a whole new allocator before it replaces the old one,
between two commands.
"""

from __future__ import annotations

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import serialize_message
from sensor_msgs.msg import BatteryState, JointState
from std_msgs.msg import Bool

from ..allocation.allocator import FALLBACK, make_allocator, thrust_bounds
from ..allocation.wrench_limits import WrenchLimits, WrenchLimitsError, wrench_limits
from ..vehicle.config import SystemConfig
from ..models import VOLTAGE_LIMIT
from ..ros.diagnostics import StaleCommands
from ..ros.messages import is_finite_and_plausible
from ..ros.node_runtime import main_for
from ..ros.node_support import ThrusterNode
from ..ros.qos import COMMAND_QOS, LATCHED_QOS, MEASUREMENT_QOS, STREAM_INPUT_QOS
from ..allocation.supply import SupplyTracker, plausible_range
from ..models.thruster_model import ThrusterModels
from ..ros.wire import JointStateEncoder, WrenchEncoder, decode_wrench

# The node's topics, for --help (entry_points reads this literal from the source).
TOPICS = {
    'subscribes': {
        'cmd_wrench': 'geometry_msgs/WrenchStamped: the body wrench to produce (N, N m)',
        'thrusters/availability': 'sensor_msgs/JointState: effort = capacity 0..1 per thruster',
        'battery_state': 'sensor_msgs/BatteryState: voltage = supply of the ESC thrusters (V)',
        'robot_description': 'std_msgs/String (latched): URDF, with geometry.source '
                             'robot_description',
    },
    'publishes': {
        'thrusters/cmd_voltage': 'sensor_msgs/JointState: effort = amplifier input (V)',
        'thrusters/cmd_thrust': 'sensor_msgs/JointState: effort = commanded thrust (N)',
        'thrusters/cmd_pwm': 'sensor_msgs/JointState: effort = ESC pulse width (us), ESC '
                             'thrusters only',
        'allocation/achieved_wrench': 'geometry_msgs/WrenchStamped: what the thrusts produce',
        'allocation/shortfall': 'geometry_msgs/WrenchStamped: the part they cannot produce',
        'allocation/saturated': 'std_msgs/Bool: a thrust is at its bound',
        'allocation/wrench_limits/max': 'geometry_msgs/WrenchStamped (latched): largest pure '
                                        'positive force/torque per axis (N, N m)',
        'allocation/wrench_limits/min': 'geometry_msgs/WrenchStamped (latched): most negative '
                                        'pure force/torque per axis (N, N m)',
        '/diagnostics': 'diagnostic_msgs/DiagnosticArray: allocation, thruster availability',
    },
}

WATCHDOG_PERIOD = 0.1  # s: how often the watchdog checks and, while tripped, republishes zeros
LOST_DOF_LOG_THROTTLE = 5.0  # s


def read_availability(msg: JointState, index: dict[str, int]
                      ) -> tuple[list[int], list[float]] | str:
    """Thruster indices and capacities of an availability message, or why it is rejected."""
    names = list(msg.name)
    values = list(msg.effort)
    if not names:
        return 'no thruster names'
    if len(values) != len(names):
        return f'{len(names)} names but {len(values)} effort values'
    if len(set(names)) != len(names):
        return 'duplicated thruster names'
    unknown = [n for n in names if n not in index]
    if unknown:
        return f'unknown thruster name(s): {", ".join(unknown[:4])}'
    for name, value in zip(names, values):
        if not (math.isfinite(value) and 0.0 <= value <= 1.0):
            return f"capacity of '{name}' is {value!r}, not within 0..1"
    return [index[n] for n in names], [float(v) for v in values]


class AllocatorNode(ThrusterNode):
    def __init__(self, **kwargs):
        super().__init__('allocator_node', **kwargs)
        self.voltage_pub = self.create_publisher(JointState, 'thrusters/cmd_voltage', COMMAND_QOS)
        self.thrust_pub = self.create_publisher(JointState, 'thrusters/cmd_thrust', COMMAND_QOS)
        self.achieved_pub = self.create_publisher(WrenchStamped, 'allocation/achieved_wrench',
                                                  COMMAND_QOS)
        self.shortfall_pub = self.create_publisher(WrenchStamped, 'allocation/shortfall',
                                                   COMMAND_QOS)
        self.saturated_pub = self.create_publisher(Bool, 'allocation/saturated', COMMAND_QOS)
        # ESC thrusters' pulse widths, for an ESC bridge (model kinds are read-only)
        self.pwm_pub = (self.create_publisher(JointState, 'thrusters/cmd_pwm', COMMAND_QOS)
                        if any(t.esc is not None for t in self.config.thrusters) else None)
        # serialised once (after rclpy.init: see wire.wire_layout_holds)
        self._saturated_bytes = {flag: serialize_message(Bool(data=flag))
                                 for flag in (False, True)}
        self.commands = 0
        self.stale = StaleCommands(self.get_logger(), 'cmd_wrench')
        self.saturated = 0
        self.fallbacks = 0
        self.deadband_unavoidable = 0
        self.watchdog_trips = 0
        self.availability_updates = 0
        self.rebuilds = 0
        self._last_command = None  # steady-clock ns of the last accepted command
        self._tripped = True  # nothing commanded yet: outputs are zero
        self.availability = np.ones(len(self.config.names))  # last topic values
        self.lost_directions: list[str] = []
        self.supply_updates = 0
        self.supply: SupplyTracker | None = None
        self.limits_pubs = {
            k: self.create_publisher(WrenchStamped, f'allocation/wrench_limits/{k}', LATCHED_QOS)
            for k in ('max', 'min')}
        self.wrench_limits: WrenchLimits | None = None
        self.wrench_limits_updates = 0
        self.on_config(self.config)
        self.create_subscription(WrenchStamped, 'cmd_wrench', self.on_wrench,
                                 STREAM_INPUT_QOS, raw=True)  # bytes: see wire
        # Reliable: a health monitor's "failed" must not be lost.
        self.create_subscription(JointState, 'thrusters/availability', self.on_availability,
                                 MEASUREMENT_QOS)
        if self.pwm_pub is not None:  # bytes: only the voltage is read (see wire)
            self.create_subscription(BatteryState, 'battery_state', self.on_battery,
                                     MEASUREMENT_QOS, raw=True)
        self.create_timer(WATCHDOG_PERIOD, self._watchdog)

    def on_config(self, cfg: SystemConfig) -> None:
        self.models = ThrusterModels.from_config(cfg)
        self.names = list(cfg.names)
        self.name_index = {n: i for i, n in enumerate(self.names)}
        self.joint_encoder = JointStateEncoder(self.names, cfg.frame_id)
        self.wrench_encoder = WrenchEncoder(cfg.frame_id)
        esc = [(i, t) for i, t in enumerate(cfg.thrusters) if t.esc is not None]
        # per ESC thruster: (index, neutral, forward span, reverse span), us, for pulse_widths
        self.pwm_maps = [(i, float(t.esc.pwm.neutral),
                          float(t.esc.pwm.forward - t.esc.pwm.neutral),
                          float(t.esc.pwm.neutral - t.esc.pwm.reverse)) for i, t in esc]
        self.pwm_encoder = JointStateEncoder([t.name for _, t in esc], cfg.frame_id)
        self.nominal_supply = self.models.supply_voltage.copy()
        low, high = plausible_range(cfg.supply, self.models.esc_curves)
        if self.supply is None:
            self.supply = SupplyTracker(cfg.supply, low, high)
        else:
            self.supply.reconfigure(cfg.supply, low, high)
            self.supply.check(time.monotonic())
        if self.supply.supply is not None:
            self.models.set_supply_voltage(self._supply_voltages())
        self._rebuild(cfg)

    def _supply_voltages(self) -> np.ndarray:
        measured = self.supply.supply
        return self.nominal_supply if measured is None else np.where(
            np.isnan(self.nominal_supply), np.nan, measured)

    def supply_bounds(self, capacity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Thrust bounds at the present supply (ESC thrusters' full throttle there); at the
        nominal supply the config's (the curve's full throttle rounded down to 0.1 N)."""
        if self.supply.supply is None:
            return thrust_bounds(self.config, capacity)
        reverse, forward = self.models.thrust_limits()
        return -reverse * capacity, forward * capacity

    def _apply_supply(self) -> None:
        """The models at the present supply and the allocator's bounds moved with them."""
        self.models.set_supply_voltage(self._supply_voltages())
        self.supply_updates += 1
        lower, upper = self.supply_bounds(self.capacity)
        if not self.allocator.set_bounds(lower, upper):
            self._rebuild(self.config)
        else:
            self._publish_wrench_limits(lower, upper)

    def _publish_wrench_limits(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """The attainable wrench within these bounds, latched, when it changed."""
        try:
            limits = wrench_limits(self.config.geometry.full, self.config.geometry.axis_index,
                                   lower, upper)
        except WrenchLimitsError as err:  # the last limits stay published
            self.get_logger().error(f'allocation/wrench_limits not updated: {err}')
            return
        if (self.wrench_limits is not None
                and np.array_equal(limits.maximum, self.wrench_limits.maximum)
                and np.array_equal(limits.minimum, self.wrench_limits.minimum)):
            return
        self.wrench_limits = limits
        self.wrench_limits_updates += 1
        sec, nanosec = divmod(self.now_ns(), 1_000_000_000)
        for key, values in (('max', limits.maximum), ('min', limits.minimum)):
            self.limits_pubs[key].publish(self.wrench_encoder.encode(sec, nanosec, values))

    def on_battery(self, data: bytes) -> None:
        if self.take_battery_reading(data, self.supply):
            self._apply_supply()

    def effective_capacity(self, cfg: SystemConfig) -> np.ndarray:
        capacity = cfg.column('capacity')
        if cfg.use_availability:
            capacity = np.minimum(capacity, self.availability)
        return capacity

    def _rebuild(self, cfg: SystemConfig) -> None:
        """Build the new allocator completely, then swap it in (no command sees half of it)."""
        capacity = self.effective_capacity(cfg)
        allocator = make_allocator(cfg, capacity)
        if self.supply.supply is not None:  # the ESC thrusters' bounds at the battery's supply
            allocator.set_bounds(*self.supply_bounds(capacity))
        self.capacity = capacity
        self.allocator = allocator
        self.rebuilds += 1
        self._publish_wrench_limits(*(self.supply_bounds(capacity)
                                      if self.supply.supply is not None
                                      else thrust_bounds(cfg, capacity)))
        lost = allocator.lost_directions
        if lost != self.lost_directions:
            if lost:
                self.get_logger().error(
                    'the available thrusters cannot produce: ' + '; '.join(lost)
                    + ' (allocating the best achievable wrench)',
                    throttle_duration_sec=LOST_DOF_LOG_THROTTLE)
            else:
                self.get_logger().info('the available thrusters span every controlled axis '
                                       'again')
        self.lost_directions = lost

    def on_availability(self, msg: JointState) -> None:
        parsed = read_availability(msg, self.name_index)
        if isinstance(parsed, str):
            self.rejects.reject('thrusters/availability', parsed)
            return
        indices, values = parsed
        availability = self.availability.copy()
        availability[indices] = values
        self.availability_updates += 1
        if np.array_equal(availability, self.availability):
            return
        self.availability = availability
        if self.config.use_availability:
            self._rebuild(self.config)

    def on_wrench(self, data: bytes, info: dict) -> None:
        if self.stale.skip(info, self.config.command_max_age):
            return
        decoded = decode_wrench(data)
        if decoded is None:
            self.rejects.reject('cmd_wrench', 'not a WrenchStamped (undecodable message)')
            return
        sec, nanosec, frame, wrench = decoded
        if frame and frame != self.config.frame_id:
            self.rejects.reject('cmd_wrench', f"frame_id '{frame}' is not "
                                              f"'{self.config.frame_id}'")
            return
        if not is_finite_and_plausible(wrench):
            self.rejects.reject('cmd_wrench', 'non-finite or implausibly large component')
            return
        result = self.allocator.allocate(wrench)
        self.commands += 1
        self.saturated += result.saturated
        self.fallbacks += result.method == FALLBACK
        self.deadband_unavoidable += result.deadband_unavoidable
        self._last_command = time.monotonic_ns()
        self._tripped = False
        if sec == 0 and nanosec == 0:
            sec, nanosec = divmod(self.now_ns(), 1_000_000_000)
        self._publish(sec, nanosec, result.thrust, result.achieved, result.shortfall,
                      result.saturated)

    def _publish(self, sec: int, nanosec: int, thrust: np.ndarray, achieved: np.ndarray,
                 shortfall: np.ndarray, saturated: bool) -> None:
        # volatile topics: skipped while nobody subscribes (see qos.MEASUREMENT_QOS)
        voltage = None
        if self.voltage_pub.get_subscription_count():
            voltage = self.models.thrust_to_voltage(thrust)
            self.voltage_pub.publish(self.joint_encoder.encode(sec, nanosec, voltage))
        if self.pwm_pub is not None and self.pwm_pub.get_subscription_count():
            if voltage is None:
                voltage = self.models.thrust_to_voltage(thrust)
            self.pwm_pub.publish(self.pwm_encoder.encode(sec, nanosec,
                                                         self.pulse_widths(thrust, voltage)))
        if self.thrust_pub.get_subscription_count():
            self.thrust_pub.publish(self.joint_encoder.encode(sec, nanosec, thrust))
        if self.achieved_pub.get_subscription_count():
            self.achieved_pub.publish(self.wrench_encoder.encode(sec, nanosec, achieved))
        if self.shortfall_pub.get_subscription_count():
            self.shortfall_pub.publish(self.wrench_encoder.encode(sec, nanosec, shortfall))
        if self.saturated_pub.get_subscription_count():
            self.saturated_pub.publish(self._saturated_bytes[bool(saturated)])

    def pulse_widths(self, thrust: np.ndarray, voltage: np.ndarray) -> list[float]:
        """ESC pulse widths (us) of the ESC thrusters: the input on the thruster's pwm map,
        and exactly neutral for zero thrust (so the watchdog's zeros are neutral pulses).

        On Python floats: for eight numbers numpy's clip and where cost more than the
        arithmetic (12.9 -> 4.9 us a call in a tight loop, the same values to the bit;
        about a seventh of the command callback on BlueROV2 Heavy before, py-spy).
        """
        t, v = thrust.tolist(), voltage.tolist()
        out = []
        for i, neutral, forward, reverse in self.pwm_maps:
            if t[i] == 0.0:
                out.append(neutral)
            else:
                x = min(max(v[i], -VOLTAGE_LIMIT), VOLTAGE_LIMIT)
                out.append(neutral + x / VOLTAGE_LIMIT * (forward if x >= 0.0 else reverse))
        return out

    def _watchdog(self) -> None:
        if self.supply.check(time.monotonic()):
            self.get_logger().warning(
                f'battery_state older than {self.config.supply.stale_timeout:g} s: ESC '
                'thrusters at their nominal supply_voltage')
            self._apply_supply()
        now = time.monotonic_ns()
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
        sec, nanosec = divmod(self.now_ns(), 1_000_000_000)
        self._publish(sec, nanosec, np.zeros(n), np.zeros(6), np.zeros(6), False)

    def diagnostic_statuses(self):
        level = DiagnosticStatus.WARN if self._tripped else DiagnosticStatus.OK
        message = 'watchdog: no fresh command, outputs zero' if self._tripped else 'allocating'
        allocation = self.status('allocation', level, message, {
            'commands': self.commands, 'stale_commands': self.stale.count,
            'saturated_commands': self.saturated,
            'solver_fallbacks': self.fallbacks,
            'deadband_unavoidable_commands': self.deadband_unavoidable,
            'watchdog_trips': self.watchdog_trips, 'rejected_messages': self.rejects.total})
        statuses = [allocation, self._availability_status()]
        if self.pwm_pub is not None:
            statuses.append(self._supply_status())
        return statuses

    def _supply_status(self) -> DiagnosticStatus:
        s = self.supply
        fresh, message, values = s.report('compensating at', self.models.supply_voltage)
        level = DiagnosticStatus.OK if fresh else DiagnosticStatus.WARN
        if not s.cfg.compensation:
            level, message = DiagnosticStatus.OK, 'compensation off: nominal supply_voltage'
        reverse, forward = self.models.thrust_limits()
        return self.status('supply compensation', level, message, {
            'compensation': s.cfg.compensation, **values,
            'rejected_readings': self.rejects.counts['battery_state'],
            'supply_updates': self.supply_updates, 'supply_clamped': self.models.supply_clamped,
            'max_forward_thrust_N': ', '.join(f'{v:.4g}' for v in forward),
            'max_reverse_thrust_N': ', '.join(f'{v:.4g}' for v in reverse)})

    def _availability_status(self) -> DiagnosticStatus:
        disabled = [n for n, c in zip(self.names, self.capacity) if c <= 0.0]
        derated = [n for n, c in zip(self.names, self.capacity) if 0.0 < c < 1.0]
        parts = []
        if disabled:
            parts.append('disabled: ' + ', '.join(disabled))
        if derated:
            parts.append('derated: ' + ', '.join(derated))
        if self.lost_directions:
            level = DiagnosticStatus.ERROR
            parts.append('lost DOF: ' + '; '.join(self.lost_directions))
        elif disabled or derated:
            level = DiagnosticStatus.WARN
        else:
            level = DiagnosticStatus.OK
        values = {f'capacity.{n}': f'{c:g}' for n, c in zip(self.names, self.capacity)}
        values.update({
            'lost_dof': '; '.join(self.lost_directions) or 'none',
            'use_availability': self.config.use_availability,
            'wrench_limits_updates': self.wrench_limits_updates,
            'availability_messages': self.availability_updates,
            'allocator_rebuilds': self.rebuilds})
        return self.status('thruster availability', level,
                           '; '.join(parts) if parts else 'all thrusters available', values)


main = main_for(AllocatorNode, 'allocator_node')

if __name__ == '__main__':
    main()
