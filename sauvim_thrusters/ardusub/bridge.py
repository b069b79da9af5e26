"""The bridge's MAVLink loop: heartbeats, overrides, output functions, telemetry, the stop.

One worker thread owns the receiving side: it waits for the vehicle's messages, keeps the
link state (heartbeat age, armed, mode, reboots), configures the outputs and sends the
overrides at ``rate``; a new command is sent at once from the caller's thread (the lowest
latency), no sooner than a tenth of a period after the last. ``stop()`` ends the thread and
runs the stop sequence within ``stop_timeout``: neutral, release, restore the saved
functions, confirmed.
What the node publishes comes out through ``Listener``. No rclpy import.
"""

from __future__ import annotations

import socket
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable, Sequence

from .commands import (COMMANDS, Command, CommandCheck, Interlock, NEUTRAL_LINK,
                       override_fields, release_fields)
from .link import Link, mavlink
from .outputs import (READ, OutputFunctions, functions_file, param_name, read_functions,
                      write_functions)
from .settings import BridgeSettings
from .telemetry import (ESC_MESSAGES, Battery, battery_from_sys_status, esc_speeds,
                        merge_battery_status, servo_outputs)

HEARTBEAT_PERIOD = 1.0  # s: GCS heartbeats (FS_GCS_ENABLE disarms ~2.5 s after they stop)
LOOP_WAIT = 0.005  # s: the worker's longest wait for a message (a deferred command wakes it)
STREAMS = ('SERVO_OUTPUT_RAW', 'SYS_STATUS', 'BATTERY_STATUS', 'ESC_TELEMETRY_1_TO_4',
           'ESC_TELEMETRY_5_TO_8')
STREAM_REFRESH = 5.0  # s: the message intervals are asked again (an autopilot reboot forgets)
# A new cmd_pwm is sent at once unless the last override went less than this fraction of
# a period ago (then as soon as it may): bunched messages after a hold-up are not held back
# by a whole period, and a fast cmd_pwm stream cannot flood a serial link.
MIN_SPACING = 0.1
NEUTRAL_REPEATS = 3  # neutral overrides sent on stop, one period apart
CONFIRM_TOLERANCE = 1  # us: output_pwm within this of the command = override confirmed


@dataclass
class Listener:
    """Where the bridge's telemetry and messages go (the node's publishers and logger)."""

    battery: Callable[[Battery], None] = lambda b: None
    outputs: Callable[[dict[int, int]], None] = lambda o: None
    speeds: Callable[[dict[int, float]], None] = lambda s: None
    info: Callable[[str], None] = print
    warning: Callable[[str], None] = print
    error: Callable[[str], None] = print


@dataclass
class LinkState:
    heartbeat_at: float | None = None  # monotonic s of the vehicle's last heartbeat
    armed: bool = False
    mode: int | None = None
    boot_ms: int | None = None
    link_ups: int = 0  # the first is the connection, the others reconnections
    reboots: int = 0
    up: bool = False


@dataclass
class Counters:
    commands: int = 0
    rejected: int = 0
    overrides: int = 0
    neutral_overrides: int = 0
    last_reject: str = ''
    confirmed: bool | None = None


class ArduSubBridge:
    def __init__(self, settings: BridgeSettings, names: Sequence[str], listener: Listener,
                 link: Link | None = None, clock: Callable[[], float] = time.monotonic):
        self.settings = settings
        self.listener = listener
        self.clock = clock
        self.link = link if link is not None else Link(settings)
        self.check = CommandCheck(settings.outputs, names)
        self.interlock = Interlock(settings.outputs, settings.require_armed,
                                   settings.command_timeout)
        self.channels = sorted(o.channel for o in settings.outputs)
        self.restore_path = functions_file(settings.restore_dir, settings.target_system)
        earlier = read_functions(self.restore_path)
        self.functions = (OutputFunctions(self.channels, settings.param_timeout, earlier)
                          if settings.configure_outputs else None)
        self.state = LinkState()
        self.counts = Counters()
        self.mode_text = NEUTRAL_LINK
        self._command: Command | None = None
        self._command_lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._last_override = -1e9
        self._pending = False
        self._pending_since: float | None = None
        # s from a cmd_pwm's arrival to its override sent (the bridge's own latency)
        self.latencies: deque[float] = deque(maxlen=3000)
        self._last_sent: dict[int, int] = {}
        self._battery: Battery | None = None
        self._heartbeat_sent = -1e9
        self._streams_asked = -1e9
        self._saved_written = False
        self._wake_reader, self._wake_writer = socket.socketpair()
        self._wake_reader.setblocking(False)
        self._wake_writer.setblocking(False)
        self._running = False
        self._stopping = False
        self._thread: threading.Thread | None = None

    # --- the caller's side ----------------------------------------------------------------
    def start(self) -> None:
        self._running = True
        self._thread = threading.Thread(target=self._loop, name='ardusub_bridge', daemon=True)
        self._thread.start()

    def command(self, names: Sequence[str], values: Sequence[float]) -> str | None:
        """A cmd_pwm: taken (and sent at once if the interlock lets it), or why not."""
        now = self.clock()
        result = self.check.check(names, values, now)
        if isinstance(result, str):
            self.counts.rejected += 1
            self.counts.last_reject = result
            return result
        with self._command_lock:
            self._command = result
            self.counts.commands += 1
        if now - self._last_override >= MIN_SPACING * self.settings.period:
            self._pending_since = now
            self._send_override(now)
        else:
            self._pending_since = now
            self._pending = True
            try:
                self._wake_writer.send(b'\0')
            except BlockingIOError:  # a wake-up is already waiting
                pass
        return None

    @property
    def configured(self) -> bool | None:
        return None if self.functions is None else self.functions.configured

    # --- the worker -----------------------------------------------------------------------
    def _loop(self) -> None:
        while self._running:
            try:
                self.step(LOOP_WAIT)
            except Exception as err:  # noqa: BLE001 -- the loop must outlive one bad message
                self.listener.error(f'MAVLink loop: {type(err).__name__}: {err}')
                time.sleep(0.05)

    def step(self, wait: float) -> None:
        if self._pending:
            allowed = self._last_override + MIN_SPACING * self.settings.period
            wait = max(0.0, min(wait, allowed - self.clock()))
        for msg in self.link.receive(wait, self._wake_reader):
            self._handle(msg)
        now = self.clock()
        self._update_link(now)
        if now - self._heartbeat_sent >= HEARTBEAT_PERIOD:
            self._heartbeat_sent = now
            self.link.heartbeat()
        if not self.state.up:
            return
        if now - self._streams_asked >= STREAM_REFRESH:
            self._streams_asked = now
            for name in STREAMS:
                self.link.message_interval(getattr(mavlink, f'MAVLINK_MSG_ID_{name}'),
                                           self.settings.telemetry_rate)
        if self.functions is not None:
            self._request_functions(now)
        if ((self._pending and now - self._last_override >= MIN_SPACING * self.settings.period)
                or now - self._last_override >= self.settings.period):
            self._send_override(now)

    def _update_link(self, now: float) -> None:
        heard = self.state.heartbeat_at
        up = heard is not None and now - heard <= self.settings.link_timeout
        if up != self.state.up:
            self.state.up = up
            if up:
                self.listener.info('vehicle heartbeat: link up')
                self.state.link_ups += 1
                if self.functions is not None:
                    self.functions.recheck()
                self._streams_asked = -1e9
            else:
                self.listener.error(f'no vehicle heartbeat for {self.settings.link_timeout:g} '
                                    's: link lost; neutral until it is back')
        with self._send_lock:  # not while the caller's thread decides what to send
            self.interlock.update(now, self.state.up, self.state.armed)

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == 'HEARTBEAT':
            if msg.type != mavlink.MAV_TYPE_SUBMARINE or msg.get_srcComponent() != 1:
                return
            self.state.heartbeat_at = self.clock()
            armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            if armed != self.state.armed:
                self.listener.info('vehicle armed' if armed else 'vehicle disarmed')
            self.state.armed = armed
            self.state.mode = msg.custom_mode
            self._update_link(self.clock())  # a disarm holds the next command at once
        elif kind == 'SYSTEM_TIME':
            boot = msg.time_boot_ms
            if self.state.boot_ms is not None and boot + 100 < self.state.boot_ms:
                self.state.reboots += 1
                self.listener.warning('the autopilot rebooted: checking the output functions '
                                      'again')
                if self.functions is not None:
                    self.functions.recheck()
                self._streams_asked = -1e9
            self.state.boot_ms = boot
        elif kind == 'PARAM_VALUE' and self.functions is not None:
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
            if self.functions.on_param_value(name, msg.param_value):
                self._after_function_change()
        elif kind == 'SERVO_OUTPUT_RAW':
            outputs = servo_outputs(msg)
            self._confirm(outputs)
            self.listener.outputs(outputs)
        elif kind == 'SYS_STATUS':
            self._battery = battery_from_sys_status(msg, self._battery) or self._battery
            if self._battery is not None:
                self.listener.battery(self._battery)
        elif kind == 'BATTERY_STATUS':
            merged = merge_battery_status(self._battery, msg)
            if merged is not None:
                self._battery = merged
                self.listener.battery(merged)
        elif kind in ESC_MESSAGES:
            self.listener.speeds(esc_speeds(msg))

    def _after_function_change(self) -> None:
        for note in self.functions.notes:
            self.listener.warning(note)
        self.functions.notes.clear()
        saved = self.functions.saved
        if not self._saved_written and len(saved) == len(self.channels):
            self._saved_written = True
            try:
                write_functions(self.restore_path, saved, 'SERVOn_FUNCTION before '
                                'ardusub_bridge set RC passthrough; removed once restored')
            except OSError as err:
                self.listener.warning(f'cannot keep the saved functions in '
                                      f'{self.restore_path}: {err}')
            self.listener.info('saved output functions: ' + ', '.join(
                f'{param_name(c)}={f}' for c, f in sorted(saved.items())))
        if self.functions.configured and not self.functions.restoring:
            self.listener.info('outputs configured: ' + ', '.join(
                f'SERVO{c} = RCIN{c}' for c in self.channels))

    def _request_functions(self, now: float) -> None:
        for kind, channel, value in self.functions.due(now):
            if kind == READ:
                self.link.param_read(param_name(channel))
            else:
                self.link.param_set(param_name(channel), value)

    def _confirm(self, outputs: dict[int, int]) -> None:
        """Overrides confirmed: the outputs equal what was sent (passthrough configured)."""
        sent = self._last_sent
        if not sent or not all(c in outputs for c in sent):
            return
        self.counts.confirmed = all(abs(outputs[c] - p) <= CONFIRM_TOLERANCE
                                    for c, p in sent.items())

    def _send_override(self, now: float) -> None:
        with self._send_lock:
            self._pending = False
            if self._stopping:
                return
            with self._command_lock:
                command = self._command
            pulses, why = self.interlock.decide(now, command)
            self.mode_text = why
            if not self.state.up:
                return
            if self.link.rc_override(override_fields(pulses)):
                if self._pending_since is not None and why == COMMANDS:
                    self.latencies.append(self.clock() - self._pending_since)
                self._pending_since = None
                self._last_override = now
                self._last_sent = dict(pulses)
                self.counts.overrides += 1
                self.counts.neutral_overrides += why != COMMANDS

    # --- the stop -------------------------------------------------------------------------
    def stop(self) -> bool:
        """End the loop; neutral, release, restore (confirmed) within ``stop_timeout``.
        Whether the functions are restored (True without configure_outputs)."""
        with self._send_lock:
            self._stopping = True
        self._running = False
        if self._thread is not None:
            self._thread.join(1.0)
        settings = self.settings
        deadline = self.clock() + settings.stop_timeout
        neutral = {o.channel: o.neutral for o in settings.outputs}
        for i in range(NEUTRAL_REPEATS):
            self.link.rc_override(override_fields(neutral))
            self._drain(min(settings.period, 0.02))
        self._last_sent = neutral
        self.link.rc_override(release_fields(self.channels))
        self.listener.info('sent neutral and released the overrides')
        if self.functions is None:
            return True
        if not self.functions.saved:
            self.listener.info('no output function was changed: nothing to restore')
            return True
        self.functions.begin_restore()
        while self.clock() < deadline and not self.functions.restored:
            self._request_functions(self.clock())
            self._drain(LOOP_WAIT * 5)
        if self.functions.restored:
            self.listener.info('restored output functions: ' + ', '.join(
                f'{param_name(c)}={f}' for c, f in sorted(self.functions.saved.items())))
            try:
                self.restore_path.unlink()
            except OSError:
                pass
            return True
        missing = self.functions.unrestored()
        header = ('SERVOn_FUNCTION to restore: ardusub_bridge could not (no confirmation '
                  f'from the vehicle within {settings.stop_timeout:g} s). Apply with '
                  'MAVProxy "param load FILE", or set them in QGroundControl or BlueOS.')
        try:
            write_functions(self.restore_path, missing, header)
            where = f'written to {self.restore_path}'
        except OSError as err:
            where = f'could not be written to {self.restore_path} ({err})'
        self.listener.error(
            'OUTPUT FUNCTIONS NOT RESTORED: the vehicle did not confirm '
            + ', '.join(f'{param_name(c)}={f}' for c, f in sorted(missing.items()))
            + f' within {settings.stop_timeout:g} s (link down?). Those outputs still follow '
            f'RC passthrough; set them back by hand. The saved values are {where}.')
        return False

    def _drain(self, wait: float) -> None:
        for msg in self.link.receive(wait):
            self._handle(msg)

    def close(self) -> None:
        self.link.close()
        self._wake_reader.close()
        self._wake_writer.close()
