"""A MAVLink peer on loopback UDP that behaves as ArduSub 4.5 does (BlueROV2 Heavy frame), for
the bridge's tests and benchmarks; pymavlink, no ROS.

What it does, after ArduSub's documented behaviour: HEARTBEAT at 1 Hz (type SUBMARINE,
autopilot ARDUPILOTMEGA, MAV_MODE_FLAG_SAFETY_ARMED while armed, custom mode MANUAL) and
SYSTEM_TIME; PARAM_REQUEST_READ / PARAM_SET of its parameters answered by PARAM_VALUE
(SERVOn_FUNCTION 33..40 on outputs 1..8, SYSID_MYGCS 255, RC_OVERRIDE_TIME 3, FS_GCS_ENABLE);
RC_CHANNELS_OVERRIDE taken only from system SYSID_MYGCS and applied per MAVLink's field
rules (channels 1-8: 0 releases, UINT16_MAX no change; 9-18: 0 and UINT16_MAX no change,
UINT16_MAX-1 releases), copied into the RC inputs at 50 Hz, each channel lapsing
RC_OVERRIDE_TIME after its last override, back to 1500; outputs with an RCINn function
follow RC input n whether armed or not, motor outputs are 1500 (no pilot input);
SERVO_OUTPUT_RAW, SYS_STATUS, BATTERY_STATUS and ESC_TELEMETRY_1_TO_4/5_TO_8 at the rates
MAV_CMD_SET_MESSAGE_INTERVAL sets; FS_GCS_ENABLE 2 disarms 2.5 s after the GCS heartbeats
stop; MAVLink 2 signing (then it takes only signed messages). ``reboot()`` restarts it with
the default parameters; ``silence()`` is a link loss.
"""

from __future__ import annotations

import os
import select
import socket
import threading
import time

os.environ.setdefault('MAVLINK20', '1')
from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink
MANUAL = 19
NO_CHANGE = 65535
TICK = 0.02  # s: ArduSub copies overrides into its RC inputs at 50 Hz
FS_GCS_TIMEOUT = 2.5  # s


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def default_params() -> dict[str, float]:
    params = {f'SERVO{n}_FUNCTION': float(32 + n if n <= 8 else 0) for n in range(1, 17)}
    params.update({'SYSID_MYGCS': 255.0, 'RC_OVERRIDE_TIME': 3.0, 'FS_GCS_ENABLE': 0.0,
                   'SYSID_THISMAV': 1.0})
    return params


class ArduSubPeer:
    def __init__(self, port: int, signing_key: bytes | None = None, armed: bool = False,
                 esc_telemetry: bool = True, fs_gcs_enable: int = 0, system_id: int = 1):
        self.port = port
        self.system_id = system_id
        self.conn = mavutil.mavlink_connection(f'udpout:127.0.0.1:{port}',
                                               source_system=system_id, source_component=1,
                                               dialect='ardupilotmega')
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True)
        self.esc_telemetry = esc_telemetry
        self.lock = threading.RLock()
        self.fs_gcs_enable = fs_gcs_enable
        self._reset(armed)
        # what it received and did, for the tests
        self.overrides: list[tuple[float, tuple[int, ...]]] = []  # accepted
        self.refused_overrides: list[tuple[float, int, tuple[int, ...]]] = []
        self.param_sets: list[tuple[float, str, float]] = []
        self.gcs_heartbeats: list[tuple[float, int]] = []
        self.output_history: list[tuple[float, dict[int, int]]] = []
        self.silent_until = 0.0
        self._running = True
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _reset(self, armed: bool) -> None:
        self.params = default_params()
        self.params['FS_GCS_ENABLE'] = float(self.fs_gcs_enable)
        self.armed = armed
        self.boot = time.monotonic()
        self.override_value = [0] * 18  # 0: none
        self.override_time = [0.0] * 18
        self.rc_in = [1500] * 18
        self.outputs = {n: self._function_output(n) for n in range(1, 17)}
        self.intervals = {mavlink.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
                          mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0}
        self.sent_at: dict[int, float] = {}
        self.esc_count = 0
        self.last_gcs_heartbeat = time.monotonic()

    # --- the tests' controls -----------------------------------------------------------------
    def set_armed(self, armed: bool) -> None:
        with self.lock:
            self.armed = armed

    def reboot(self, downtime: float = 1.0) -> None:
        """A reboot: silent for ``downtime``, then up with the default parameters."""
        with self.lock:
            self.silent_until = time.monotonic() + downtime
            self._reset(False)

    def silence(self, seconds: float) -> None:
        """A link loss: nothing is sent or taken for ``seconds``."""
        with self.lock:
            self.silent_until = time.monotonic() + seconds

    def send_raw(self, data: bytes) -> None:
        self.conn.write(data)

    def function(self, channel: int) -> int:
        with self.lock:
            return int(self.params[f'SERVO{channel}_FUNCTION'])

    def close(self) -> None:
        self._running = False
        self._thread.join(2.0)
        self.conn.close()

    # --- ArduSub ---------------------------------------------------------------------------
    def _function_output(self, n: int) -> int:
        f = int(self.params[f'SERVO{n}_FUNCTION'])
        if 51 <= f <= 66:  # RCINn passthrough: armed or not
            return self.rc_in[f - 51]
        if f == 1:  # RCPassThru: its own channel
            return self.rc_in[n - 1]
        if 33 <= f <= 40:  # a motor: 1500 disarmed, and armed with no pilot input
            return 1500
        return 0

    def _run(self) -> None:
        next_tick = time.monotonic()
        while self._running:
            now = time.monotonic()
            silent = now < self.silent_until
            while True:
                msg = self.conn.recv_msg()
                if msg is None:
                    break
                if not silent and msg.get_type() != 'BAD_DATA':
                    with self.lock:
                        self._handle(msg, time.monotonic())
            if now >= next_tick:
                next_tick += TICK
                if now > next_tick:
                    next_tick = now + TICK
                with self.lock:
                    self._tick(now)
                    if not silent:
                        self._stream(now)
            # wait for the next message (timed as it arrives) or the next tick
            select.select([self.conn.fd], [], [], max(0.0, min(0.001, next_tick - now)))

    def _handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        target = getattr(msg, 'target_system', None)
        if target not in (None, 0, self.system_id):
            return
        if kind == 'HEARTBEAT':
            self.gcs_heartbeats.append((now, msg.get_srcSystem()))
            if msg.get_srcSystem() == int(self.params['SYSID_MYGCS']):
                self.last_gcs_heartbeat = now
        elif kind == 'RC_CHANNELS_OVERRIDE':
            fields = tuple(getattr(msg, f'chan{i}_raw') for i in range(1, 19))
            if msg.get_srcSystem() != int(self.params['SYSID_MYGCS']):
                self.refused_overrides.append((now, msg.get_srcSystem(), fields))
                return
            self.overrides.append((now, fields))
            for i, value in enumerate(fields):
                if i < 8:
                    if value == NO_CHANGE:
                        continue
                elif value in (0, NO_CHANGE):
                    continue
                elif value == NO_CHANGE - 1:
                    value = 0
                self.override_value[i] = value
                self.override_time[i] = now
        elif kind == 'PARAM_REQUEST_READ':
            name = msg.param_id
            if name in self.params:
                self._param_value(name)
        elif kind == 'PARAM_SET':
            name = msg.param_id
            if name in self.params:
                self.params[name] = float(msg.param_value)
                self.param_sets.append((now, name, float(msg.param_value)))
                self._param_value(name)
        elif kind == 'COMMAND_LONG' and msg.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            interval = msg.param2
            if interval < 0:
                self.intervals.pop(int(msg.param1), None)
            elif interval > 0:
                self.intervals[int(msg.param1)] = interval / 1e6
            self.conn.mav.command_ack_send(msg.command, mavlink.MAV_RESULT_ACCEPTED)

    def _param_value(self, name: str) -> None:
        names = sorted(self.params)
        self.conn.mav.param_value_send(name.encode(), self.params[name],
                                       mavlink.MAV_PARAM_TYPE_INT8, len(names),
                                       names.index(name))

    def _tick(self, now: float) -> None:
        lapse = self.params['RC_OVERRIDE_TIME']
        for i in range(18):
            fresh = self.override_value[i] and now - self.override_time[i] <= lapse
            self.rc_in[i] = self.override_value[i] if fresh else 1500
        self.outputs = {n: self._function_output(n) for n in range(1, 17)}
        self.output_history.append((now, dict(self.outputs)))
        if (self.params['FS_GCS_ENABLE'] == 2 and self.armed
                and now - self.last_gcs_heartbeat > FS_GCS_TIMEOUT):
            self.armed = False

    def _due(self, key, period: float, now: float) -> bool:
        if now - self.sent_at.get(key, -1e9) >= period:
            self.sent_at[key] = now
            return True
        return False

    def _stream(self, now: float) -> None:
        mav = self.conn.mav
        if self._due('heartbeat', 1.0, now):
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            mav.heartbeat_send(mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                               base, MANUAL, mavlink.MAV_STATE_ACTIVE if self.armed
                               else mavlink.MAV_STATE_STANDBY)
        if self._due('system_time', 0.5, now):
            mav.system_time_send(int(time.time() * 1e6), int((now - self.boot) * 1000))
        for msg_id, period in list(self.intervals.items()):
            if not self._due(msg_id, period, now):
                continue
            if msg_id == mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW:
                o = self.outputs
                mav.servo_output_raw_send(int((now - self.boot) * 1e6) & 0xFFFFFFFF, 0,
                                          *[o[n] for n in range(1, 17)])
            elif msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
                mav.sys_status_send(0, 0, 0, 500, 15800, 1234, 80, 0, 0, 0, 0, 0, 0)
            elif msg_id == mavlink.MAVLINK_MSG_ID_BATTERY_STATUS:
                mav.battery_status_send(0, 0, 0, 2000, [3950] * 4 + [NO_CHANGE] * 6, 1234,
                                        -1, -1, 80)
            elif self.esc_telemetry and msg_id in (
                    mavlink.MAVLINK_MSG_ID_ESC_TELEMETRY_1_TO_4,
                    mavlink.MAVLINK_MSG_ID_ESC_TELEMETRY_5_TO_8):
                first = 1 if msg_id == mavlink.MAVLINK_MSG_ID_ESC_TELEMETRY_1_TO_4 else 5
                self.esc_count = (self.esc_count + 1) % 65536
                rpm = [self.esc_rpm(n) for n in range(first, first + 4)]
                send = (mav.esc_telemetry_1_to_4_send if first == 1
                        else mav.esc_telemetry_5_to_8_send)
                send([30] * 4, [1580] * 4, [120] * 4, [100] * 4, rpm, [self.esc_count] * 4)

    def esc_rpm(self, channel: int) -> int:
        """The (made-up, monotone) mechanical rpm of the motor on an output."""
        pulse = self.outputs.get(channel, 0)
        return 0 if not pulse else min(abs(pulse - 1500) * 8, 65535)
