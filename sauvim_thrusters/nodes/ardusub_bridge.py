"""ardusub_bridge: thrusters/cmd_pwm -> an ArduSub autopilot over MAVLink, and its telemetry.

Each thruster with ``thrusters.<name>.channel`` n drives autopilot output n: at start the
bridge saves each such output's SERVOn_FUNCTION and sets it to RCINn passthrough (confirmed
by PARAM_VALUE; ``ardusub.configure_outputs: false`` leaves them), then sends the latest
``cmd_pwm`` pulses as RC_CHANNELS_OVERRIDE at ``ardusub.rate`` as system ``ardusub.system_id``
(the vehicle's SYSID_MYGCS), with GCS heartbeats at 1 Hz. Neutral pulses for a cmd_pwm
older than ``command_timeout``, while the link is down, and (``ardusub.require_armed``) while
the vehicle is disarmed and after it re-arms until a newer command; a pulse outside a
thruster's ``pwm`` range or not finite rejects the message (counted). On SIGINT/SIGTERM it
sends neutral, releases the overrides and restores the saved functions, confirmed; if the
vehicle does not confirm within ``ardusub.stop_timeout`` it says so and writes them to a
params file. ``ardusub.signing_key_file``: MAVLink 2 signing. See docs/ardusub.md.

Feedback: ``battery_state`` (SYS_STATUS, BATTERY_STATUS), ``thrusters/output_pwm`` (what the
autopilot outputs, SERVO_OUTPUT_RAW), ``thrusters/shaft_speed`` (ESC_TELEMETRY rpm, signed
by the side of neutral the output is on) where the ESCs report telemetry.
"""

from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import BatteryState, JointState

from ..ardusub.bridge import ArduSubBridge, Listener
from ..ardusub.commands import COMMANDS
from ..ardusub.settings import ardusub_keys, read_settings
from ..ardusub.telemetry import Battery
from ..ros.diagnostics import StaleCommands
from ..ros.node_runtime import main_for
from ..ros.node_support import ThrusterNode
from ..ros.qos import MEASUREMENT_QOS, STREAM_INPUT_QOS
from ..vehicle.config import SystemConfig

# ArduSub's flight modes (HEARTBEAT custom_mode), for /diagnostics
MODES = {0: 'STABILIZE', 1: 'ACRO', 2: 'ALT_HOLD', 3: 'AUTO', 4: 'GUIDED', 7: 'CIRCLE',
         9: 'SURFACE', 16: 'POSHOLD', 19: 'MANUAL', 20: 'MOTOR_DETECT', 21: 'SURFTRAK'}
# The MAVLink thread holds the GIL for up to Python's switch interval (5 ms) when it is
# busy: a cmd_pwm callback would wait that long for it.
SWITCH_INTERVAL = 0.001  # s
SPEED_FRESH = 0.5  # s: the ESC readings gathered into one shaft_speed message are this recent

TOPICS = {
    'subscribes': {
        'thrusters/cmd_pwm': 'sensor_msgs/JointState: effort = ESC pulse width (us) per '
                             'thruster',
    },
    'publishes': {
        'battery_state': "sensor_msgs/BatteryState: the autopilot's battery (V, A, cells)",
        'thrusters/output_pwm': 'sensor_msgs/JointState: effort = pulse the autopilot outputs '
                                '(us)',
        'thrusters/shaft_speed': 'sensor_msgs/JointState: velocity = ESC telemetry shaft speed '
                                 '(rad/s)',
        '/diagnostics': 'diagnostic_msgs/DiagnosticArray: link, armed, mode, outputs, '
                        'overrides',
    },
}


def latency_values(latencies: list[float]) -> dict[str, str]:
    """Median and p99 (ms) of the cmd_pwm -> override-sent times, for /diagnostics."""
    if not latencies:
        return {}
    ordered = sorted(latencies)

    def quantile(q: float) -> float:
        return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]
    return {'cmd_pwm_to_override_median_ms': f'{quantile(0.5) * 1e3:.3f}',
            'cmd_pwm_to_override_p99_ms': f'{quantile(0.99) * 1e3:.3f}'}


class ArduSubBridgeNode(ThrusterNode):
    def __init__(self, **kwargs):
        super().__init__('ardusub_bridge', **kwargs)
        sys.setswitchinterval(SWITCH_INTERVAL)
        values = {key: self.get_parameter(key).value for key, _ in
                  ardusub_keys(self.config.names)}
        self.settings = read_settings(values, self.config)
        self.outputs = {o.channel: o for o in self.settings.outputs}
        self.battery_pub = self.create_publisher(BatteryState, 'battery_state', MEASUREMENT_QOS)
        self.output_pub = self.create_publisher(JointState, 'thrusters/output_pwm',
                                                MEASUREMENT_QOS)
        self.speed_pub = self.create_publisher(JointState, 'thrusters/shaft_speed',
                                               MEASUREMENT_QOS)
        self._last_output: dict[int, int] = {}
        self._speeds: dict[int, tuple[float, float]] = {}  # output: (rad/s, monotonic s)
        logger = self.get_logger()
        listener = Listener(battery=self._publish_battery, outputs=self._publish_outputs,
                            speeds=self._publish_speeds, info=logger.info,
                            warning=logger.warning, error=logger.error)
        self.bridge = ArduSubBridge(self.settings, self.config.names, listener)
        self.stale = StaleCommands(logger, 'thrusters/cmd_pwm')
        self.create_subscription(JointState, 'thrusters/cmd_pwm', self.on_pwm, STREAM_INPUT_QOS)
        self.bridge.start()
        logger.info(f'ardusub: {self.settings.url} as system {self.settings.system_id}, '
                    f'vehicle {self.settings.target_system}; outputs ' + ', '.join(
                        f'{o.name}={o.channel}' for o in self.settings.outputs)
                    + ('; signed' if self.settings.signing_key else ''))

    def on_config(self, cfg: SystemConfig) -> None:
        # a live command_timeout change (the pulse maps and channels are read-only)
        self.bridge.interlock.command_timeout = cfg.command_timeout

    def on_pwm(self, msg: JointState, info: dict) -> None:
        if self.stale.skip(info, self.config.command_max_age):  # a held-up bridge's backlog
            return
        reason = self.bridge.command(list(msg.name), list(msg.effort))
        if reason is not None:
            self.rejects.reject('thrusters/cmd_pwm', reason)

    def _stamped(self, names, field: str, values) -> JointState:
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.config.frame_id
        msg.name = list(names)
        setattr(msg, field, [float(v) for v in values])
        return msg

    def _publish_battery(self, battery: Battery) -> None:
        msg = BatteryState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.voltage = battery.voltage
        msg.current = -battery.current if battery.current is not None else math.nan
        msg.percentage = battery.percentage if battery.percentage is not None else math.nan
        msg.cell_voltage = list(battery.cells)
        msg.present = True
        msg.power_supply_status = (BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
                                   if battery.current and battery.current > 0 else
                                   BatteryState.POWER_SUPPLY_STATUS_UNKNOWN)
        self.battery_pub.publish(msg)

    def _publish_outputs(self, pulses: dict[int, int]) -> None:
        self._last_output.update(pulses)
        mine = [(o.name, pulses[c]) for c, o in self.outputs.items() if c in pulses]
        if mine:
            self.output_pub.publish(self._stamped([n for n, _ in mine], 'effort',
                                                  [p for _, p in mine]))

    def _publish_speeds(self, speeds: dict[int, float]) -> None:
        """The estimator takes every thruster's speed in one message: the ESC messages (four
        ESCs each) are gathered and published once the one with the last output arrived."""
        now = time.monotonic()
        for channel, speed in speeds.items():
            output = self.outputs.get(channel)
            if output is None:
                continue
            # the ESC reports no direction: the side of neutral its pulse is on gives it
            pulse = self._last_output.get(channel, output.neutral)
            reverse = (pulse < output.neutral) == output.forward_above and pulse != output.neutral
            self._speeds[channel] = (-speed if reverse else speed, now)
        if max(self.outputs) not in speeds:
            return
        fresh = [c for c, (_, t) in self._speeds.items() if now - t <= SPEED_FRESH]
        if len(fresh) == len(self.outputs):
            self.speed_pub.publish(self._stamped(
                [o.name for o in self.outputs.values()], 'velocity',
                [self._speeds[c][0] for c in self.outputs]))

    def diagnostic_statuses(self) -> list[DiagnosticStatus]:
        b = self.bridge
        state = b.state
        age = (time.monotonic() - state.heartbeat_at) if state.heartbeat_at else math.inf
        link_level = DiagnosticStatus.OK if state.up else DiagnosticStatus.ERROR
        link = self.status('ardusub link', link_level,
                           'vehicle heartbeat' if state.up else 'no vehicle heartbeat', {
                               'heartbeat_age': f'{age:.2f}', 'armed': state.armed,
                               'mode': MODES.get(state.mode, state.mode), 'reconnects': max(state.link_ups - 1, 0),
                               'reboots': state.reboots, 'messages_lost': b.link.lost,
                               'messages_received': b.link.received,
                               'messages_sent': b.link.sent, 'send_errors': b.link.send_errors,
                               'undecodable_or_unsigned': b.link.bad_data,
                               'signature_rejects': b.link.signature_rejects,
                               'other_systems': b.link.foreign,
                               'signed': b.settings.signing_key is not None})
        configured = b.configured
        sending = b.mode_text
        level = DiagnosticStatus.OK
        if configured is False or b.counts.confirmed is False or sending != COMMANDS:
            level = DiagnosticStatus.WARN
        outputs = self.status('ardusub outputs', level, sending, {
            'outputs_configured': 'not managed' if configured is None else configured,
            'overrides_confirmed': ('unknown' if b.counts.confirmed is None
                                    else b.counts.confirmed),
            'overrides_sent': b.counts.overrides,
            'neutral_overrides': b.counts.neutral_overrides,
            'commands': b.counts.commands, 'rejected_commands': b.counts.rejected,
            'stale_commands': self.stale.count,
            'last_reject': b.counts.last_reject, **latency_values(list(b.latencies.copy()))})
        return [link, outputs]

    def on_stop(self) -> None:
        try:
            self.bridge.stop()
        finally:
            self.bridge.close()


main = main_for(ArduSubBridgeNode, 'ardusub_bridge')

if __name__ == '__main__':
    main()
