"""thruster_driver_node: simulated amplifiers and thrusters.

Subscribes thrusters/cmd_voltage; publishes the Hall-sensor shaft speeds, the
true thrusts and the motor currents at ``publish_rate``. The simulation steps
at its fixed ``simulation_rate`` up to the node clock's time (so ``use_sim_time``
is honoured), whenever a command arrives and before every publish.

Watchdog: a voltage command counts as fresh by its arrival time on the steady
clock, never by its stamp, so a sender with a far-future or far-past clock
cannot keep the thrusters running. With nothing fresh for ``command_timeout``
every amplifier input ramps to 0 V at ``watchdog_ramp_rate``, then (with
``watchdog_brake``) the amplifiers brake the rotors to a stop instead of letting
them coast for a second; the next fresh command resumes. The log says what happened
once: the allocator stopped commanding (its own watchdog sends 0 V on every thruster when
no cmd_wrench reaches it), or no command came at all, and when commands resume.

``thrusters/shaft_speed`` carries the Hall speed in ``velocity`` and, in
``effort``, the amplifier input actually applied (V) at the same instant, as an
amplifier board reports it: the estimator judges each thruster against what
its amplifier did, not against a command that may still be on its way.

Fault injection (tests, demos, fault-detection work): per thruster,
``faults.<name>.kind`` (see simulation.FAULT_DESCRIPTIONS) and
``faults.<name>.value`` (the fraction for efficiency and current_limit).

ESC thrusters (``thrusters.<name>.sim.kind: esc``, docs/esc_plant.md) run on a simulated
battery (``battery.*``); the node then publishes ``battery_state``
(sensor_msgs/BatteryState: terminal voltage, current drawn, negative while discharging as
the message defines it, charge, capacity, percentage, cell voltages) at
``battery.publish_rate``, as a vehicle's power monitor would. Their ``motor_current`` is the
supply current each ESC draws, and their shaft speed the ESC's eRPM telemetry.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from sensor_msgs.msg import BatteryState, JointState

from ..plant.battery import Battery
from ..vehicle.config import SystemConfig
from ..ros.diagnostics import StaleCommands
from ..ros.messages import JointStateReader
from ..ros.node_runtime import main_for
from ..ros.node_support import ThrusterNode
from ..ros.qos import MEASUREMENT_QOS, STREAM_INPUT_QOS
from ..plant.simulation import Fault, ThrusterSimulation
from ..ros.wire import JointStateDecoder, JointStateEncoder

# The node's topics, for --help (entry_points reads this literal from the source).
TOPICS = {
    'subscribes': {
        'robot_description': 'std_msgs/String (latched): URDF, with geometry.source '
                             'robot_description',
        'thrusters/cmd_voltage': 'sensor_msgs/JointState: effort = amplifier input (V)',
    },
    'publishes': {
        'thrusters/shaft_speed': 'sensor_msgs/JointState: velocity = Hall shaft speed (rad/s), '
                                 'effort = applied input (V)',
        'thrusters/true_thrust': 'sensor_msgs/JointState: effort = simulated thrust (N)',
        'thrusters/motor_current': 'sensor_msgs/JointState: effort = motor current (A)',
        'battery_state': 'sensor_msgs/BatteryState: the simulated battery (with ESC thrusters)',
        '/diagnostics': 'diagnostic_msgs/DiagnosticArray: watchdog, simulation',
    },
}

MAX_CATCH_UP = 1.0  # s of simulation at most per wake-up (after a pause or a clock jump)
STOP_ACK_WAIT = 0.3  # s at most for the subscribers to acknowledge the last, 0 V, state
# s a trip waits before it is reported as silence: the allocator's watchdog, on the same
# command_timeout, sends its 0 V commands up to its period (0.1 s) after this one trips.
TRIP_REPORT_DELAY = 0.25
# A command more than this fraction of command_timeout after the one before follows a pause
# (the allocator sends at the cmd_wrench rate, and its watchdog's 0 V every 0.1 s).
PAUSE = 0.5


def fault_param(name: str, field: str) -> str:
    return f'faults.{name}.{field}'


class ThrusterDriverNode(ThrusterNode):
    def __init__(self, **kwargs):
        super().__init__('thruster_driver_node', **kwargs)
        cfg = self.config
        plants = cfg.require_plants()
        has_esc = any(p.kind == 'esc' for p in plants)
        self.battery = Battery(cfg.battery) if has_esc else None
        self.sim = ThrusterSimulation(plants, step=1.0 / cfg.simulation_rate,
                                      speed_window=cfg.speed_window, seed=cfg.seed,
                                      battery=self.battery)
        self._max_steps = int(MAX_CATCH_UP * cfg.simulation_rate)
        self._t0 = None  # node-clock ns that simulation time 0 corresponds to
        self.on_config(cfg)
        self._declare_faults()
        self.speed_pub = self.create_publisher(JointState, 'thrusters/shaft_speed',
                                               MEASUREMENT_QOS)
        self.thrust_pub = self.create_publisher(JointState, 'thrusters/true_thrust',
                                                MEASUREMENT_QOS)
        self.current_pub = self.create_publisher(JointState, 'thrusters/motor_current',
                                                 MEASUREMENT_QOS)
        self.create_subscription(JointState, 'thrusters/cmd_voltage', self.on_voltage,
                                 STREAM_INPUT_QOS, raw=True)  # bytes: see wire
        self.commands = 0
        self.stale = StaleCommands(self.get_logger(), 'thrusters/cmd_voltage')
        self.watchdog_trips = 0
        self._last_command = None  # steady-clock ns of the last fresh command
        self._tripped = True  # nothing commanded yet
        self._trip_pending = False  # tripped, not yet said why (see _report_command)
        self._tripped_at = 0  # steady-clock ns of the last trip
        self._reported = None  # the pause last reported: 'silent', 'zero' (0 V commands)
        self._last_tick = None
        self.create_timer(1.0 / cfg.publish_rate, self.on_tick)
        if self.battery is not None:
            self.battery_pub = self.create_publisher(BatteryState, 'battery_state',
                                                     MEASUREMENT_QOS)
            self.create_timer(1.0 / cfg.battery.publish_rate, self.on_battery_tick)

    def on_config(self, cfg: SystemConfig) -> None:
        self.names = list(cfg.names)
        self.voltage_reader = JointStateReader(self.names, 'effort')
        self.voltage_decoder = JointStateDecoder()
        # shaft_speed: Hall speed in velocity, applied amplifier input (V) in effort
        self.speed_encoder = JointStateEncoder(self.names, cfg.frame_id, ('velocity', 'effort'))
        self.effort_encoder = JointStateEncoder(self.names, cfg.frame_id)

    def _declare_faults(self) -> None:
        # faults.<name>.kind/value are declared with the config (param_schema.NODE_ONLY_PARAMS)
        for name in self.names:
            self._apply_fault(name)
        self.add_on_set_parameters_callback(self._validate_faults)
        self.add_post_set_parameters_callback(self._apply_faults)

    def _fault_changes(self, params) -> dict[str, Fault]:
        """New Fault per thruster for the fault parameters in ``params`` (ValueError if bad)."""
        changed = {p.name: p.value for p in params if p.name.startswith('faults.')}
        out = {}
        for name in self.names:
            kind_key, value_key = fault_param(name, 'kind'), fault_param(name, 'value')
            if kind_key in changed or value_key in changed:
                kind = changed.get(kind_key, self.get_parameter(kind_key).value)
                value = changed.get(value_key, self.get_parameter(value_key).value)
                out[name] = Fault(kind, float(value))
        return out

    def _validate_faults(self, params) -> SetParametersResult:
        try:
            self._fault_changes(params)
        except ValueError as err:
            return SetParametersResult(successful=False, reason=f'faults: {err}')
        return SetParametersResult(successful=True)

    def _apply_faults(self, params) -> None:
        for name, fault in self._fault_changes(params).items():
            self._advance()
            self.sim.set_fault(self.names.index(name), fault)
            self.get_logger().info(f'fault on {name}: {fault.kind} ({fault.value:g})')

    def _apply_fault(self, name: str) -> None:
        fault = Fault(self.get_parameter(fault_param(name, 'kind')).value,
                      self.get_parameter(fault_param(name, 'value')).value)
        self.sim.set_fault(self.names.index(name), fault)

    def _advance(self) -> int:
        """Step the simulation to the node clock; its time (ns)."""
        now = self.now_ns()
        if self._t0 is None or now < self._t0 + self.sim.time * 1e9 - 1e9:
            # first call, or the clock went back (sim time reset): restart the time base
            self._t0 = now - int(self.sim.time * 1e9)
        target = (now - self._t0) * 1e-9
        steps = self.sim.advance_to(target, self._max_steps)
        if steps == self._max_steps:  # too far behind: skip ahead instead of stalling
            self._t0 = now - int(self.sim.time * 1e9)
        return now

    def on_voltage(self, data: bytes, info: dict) -> None:
        if self.stale.skip(info, self.config.command_max_age):
            return
        voltage = self.voltage_reader.read(self.voltage_decoder.decode(data))
        if isinstance(voltage, str):
            self.rejects.reject('thrusters/cmd_voltage', voltage)
            return
        self._advance()
        self.sim.set_voltage(voltage)
        self.commands += 1
        now = time.monotonic_ns()
        after_pause = (self._last_command is None
                       or now - self._last_command > PAUSE * self.config.command_timeout * 1e9)
        self._last_command = now
        if self._tripped:  # only a tripped watchdog brakes
            self.sim.set_brake(False)
        self._tripped = False
        if after_pause or self._reported is not None:
            self._report_command(not voltage.any(), after_pause)

    def _report_command(self, all_zero: bool, after_pause: bool) -> None:
        """One line for what a command after a pause means: the allocator's own watchdog
        (0 V on every thruster, which it sends when no cmd_wrench reaches it; before or
        just after this watchdog trips), or commands resumed."""
        if all_zero and after_pause and self.commands > 1 and self._reported != 'zero':
            self.get_logger().warning(
                'the allocator stopped commanding (0 V on every thruster after a pause in '
                'thrusters/cmd_voltage, as it sends when no fresh cmd_wrench reaches it): '
                'thrusters going to 0 V')
            self._reported = 'zero'
        elif not all_zero and self._trip_pending:
            self.get_logger().warning(
                f'no voltage command for {self.config.command_timeout:g} s: the amplifier '
                'inputs ramped toward 0 V until commands resumed')
        elif not all_zero and self._reported is not None:
            self.get_logger().info('voltage commands resumed: thrusters driven again')
            self._reported = None
        self._trip_pending = False

    def _watchdog(self, now: int) -> None:
        fresh = (self._last_command is not None
                 and now - self._last_command <= self.config.command_timeout * 1e9)
        if fresh:
            return
        if not self._tripped:
            self._tripped = True
            self.watchdog_trips += 1
            self._trip_pending = True  # said once it is clear whether 0 V commands follow
            self._tripped_at = now
        if self._trip_pending and now - self._tripped_at > TRIP_REPORT_DELAY * 1e9:
            self._trip_pending = False
            self._reported = 'silent'
            self.get_logger().warning(
                f'no voltage command for {self.config.command_timeout:g} s (is the allocator '
                'running?): ramping every amplifier input to 0 V at '
                f'{self.config.watchdog_ramp_rate:g} V/s')
        dt = 0.0 if self._last_tick is None else (now - self._last_tick) * 1e-9
        v = self.sim.voltage_cmd
        step = self.config.watchdog_ramp_rate * dt
        v = np.sign(v) * np.maximum(np.abs(v) - step, 0.0)
        self.sim.set_voltage(v)
        if self.config.watchdog_brake and not v.any():
            self.sim.set_brake(True)

    def on_tick(self) -> None:
        sec, nanosec = divmod(self._advance(), 1_000_000_000)
        now = time.monotonic_ns()
        self._watchdog(now)
        self._last_tick = now
        sim = self.sim
        # volatile topics: skipped while nobody subscribes (see qos.MEASUREMENT_QOS)
        if self.speed_pub.get_subscription_count():
            self.speed_pub.publish(self.speed_encoder.encode(sec, nanosec, sim.measured_speed,
                                                             sim.voltage_cmd))
        if self.thrust_pub.get_subscription_count():
            self.thrust_pub.publish(self.effort_encoder.encode(sec, nanosec, sim.thrust))
        if self.current_pub.get_subscription_count():
            self.current_pub.publish(self.effort_encoder.encode(sec, nanosec, sim.current))

    def on_stop(self) -> None:
        """Every amplifier input to 0 V at once, published as applied (shaft_speed effort),
        waiting briefly for the subscribers to acknowledge it."""
        self._advance()
        self.sim.set_voltage(np.zeros(len(self.names)))
        self.on_tick()
        if self.speed_pub.get_subscription_count():
            self.speed_pub.wait_for_all_acked(Duration(nanoseconds=int(STOP_ACK_WAIT * 1e9)))
        self.get_logger().info('stopped: every amplifier input at 0 V')

    def battery_message(self, sec: int, nanosec: int) -> BatteryState:
        """The battery as a power monitor reports it (finite values only)."""
        b = self.battery
        cfg = self.config.battery
        msg = BatteryState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = self.config.frame_id
        voltage = b.voltage()
        msg.voltage = float(voltage)
        msg.current = float(-b.current)  # BatteryState: negative while discharging
        msg.charge = float(b.charge)
        msg.capacity = msg.design_capacity = float(b.capacity)
        msg.percentage = float(b.state_of_charge)
        msg.power_supply_status = (BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
                                   if b.current > 0.0 else
                                   BatteryState.POWER_SUPPLY_STATUS_CHARGING
                                   if b.current < 0.0 else
                                   BatteryState.POWER_SUPPLY_STATUS_NOT_CHARGING)
        msg.power_supply_health = BatteryState.POWER_SUPPLY_HEALTH_GOOD
        msg.power_supply_technology = (BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN
                                       if b.fixed else BatteryState.POWER_SUPPLY_TECHNOLOGY_LION)
        msg.present = True
        msg.cell_voltage = [float(voltage / cfg.cells)] * cfg.cells
        return msg

    def on_battery_tick(self) -> None:
        sec, nanosec = divmod(self._advance(), 1_000_000_000)
        if self.battery_pub.get_subscription_count():
            self.battery_pub.publish(self.battery_message(sec, nanosec))

    def diagnostic_statuses(self):
        statuses = []
        if self._tripped:
            level = DiagnosticStatus.WARN if self.watchdog_trips else DiagnosticStatus.OK
            ramping = bool(np.any(self.sim.voltage_cmd != 0.0))
            message = ('watchdog: no fresh voltage command, '
                       + ('ramping to 0 V' if ramping else 'amplifiers at 0 V, braking'
                          if self.config.watchdog_brake else 'amplifiers at 0 V')
                       if self.watchdog_trips else 'idle: no command yet')
        else:
            level, message = DiagnosticStatus.OK, 'running'
        statuses.append(self.status('watchdog', level, message, {
            'commands': self.commands, 'stale_commands': self.stale.count,
            'watchdog_trips': self.watchdog_trips,
            'command_timeout': self.config.command_timeout,
            'rejected_messages': self.rejects.total}))
        faults = {n: f'{f.kind}:{f.value:g}'
                  for n, f in zip(self.names, self.sim.faults, strict=True) if f.kind != 'none'}
        battery = {} if self.battery is None else {
            'battery_voltage': f'{self.battery.voltage():.3f}',
            'battery_current': f'{self.battery.current:.3f}',
            'battery_charge_Ah': f'{self.battery.charge:.4f}'}
        statuses.append(self.status(
            'simulation', DiagnosticStatus.OK,
            'injected faults active' if faults else 'running',
            {'simulated_time': f'{self.sim.time:.3f}', **battery, **faults}))
        return statuses


main = main_for(ThrusterDriverNode, 'thruster_driver_node')

if __name__ == '__main__':
    main()
