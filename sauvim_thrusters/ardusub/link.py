"""The MAVLink connection to the autopilot (pymavlink): open, sign, send, receive, count.

MAVLink 2 from the first message (ArduSub 4.5 speaks it; signing needs it). What arrives is
sorted here: undecodable bytes and bad signatures (pymavlink's BAD_DATA), messages from a
system other than the vehicle's, and the vehicle's own, which the bridge handles; each kind
is counted. Sends are serialised by a lock (pymavlink's sequence numbers and signing
timestamps are not thread-safe). No rclpy import.
"""

from __future__ import annotations

import os
import select
import struct
import threading
import time

os.environ.setdefault('MAVLINK20', '1')  # before pymavlink picks its dialect
from pymavlink import mavutil  # noqa: E402

from ..vehicle.param_spec import ConfigError  # noqa: E402
from .settings import BridgeSettings  # noqa: E402

mavlink = mavutil.mavlink
SERIAL_PREFIXES = ('/dev/', 'COM')


def _is_serial(url: str) -> bool:
    return url.startswith(SERIAL_PREFIXES) or ':' not in url


def open_connection(settings: BridgeSettings):
    """A pymavlink connection for ``ardusub.url``; ConfigError (one line) if refused."""
    url = settings.url
    if _is_serial(url) and not os.path.exists(url):
        raise ConfigError('ardusub.url', f"serial device '{url}' does not exist (or the URL "
                                         'lacks a udpin:/udpout:/tcp: scheme)')
    try:
        conn = mavutil.mavlink_connection(
            url, baud=settings.baud, source_system=settings.system_id,
            source_component=settings.component_id, autoreconnect=True, dialect='ardupilotmega')
    except Exception as err:  # noqa: BLE001 -- pymavlink raises many kinds; all mean "refused"
        text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError('ardusub.url', f"'{url}' is refused: {text}") from None
    if settings.signing_key is not None:
        # no allow_unsigned_callback: unsigned or badly signed messages are dropped
        conn.setup_signing(settings.signing_key, sign_outgoing=True)
    return conn


class Link:
    """The open connection and its counters."""

    def __init__(self, settings: BridgeSettings, conn=None):
        self.settings = settings
        self.conn = conn if conn is not None else open_connection(settings)
        self.mav = self.conn.mav
        self._lock = threading.Lock()
        self.sent = 0
        self.bad_data = 0
        self.foreign = 0  # messages of another system id
        self.received = 0
        self.send_errors = 0

    @property
    def signature_rejects(self) -> int:
        signing = self.mav.signing
        return signing.reject_count + signing.badsig_count if signing.secret_key else 0

    @property
    def lost(self) -> int:
        """Messages the vehicle sent that never arrived (gaps in its sequence numbers)."""
        return int(getattr(self.conn, 'mav_loss', 0))

    def send(self, method: str, *args) -> bool:
        """``self.mav.<method>_send(*args)``; False when the link refused it."""
        with self._lock:
            try:
                getattr(self.mav, method + '_send')(*args)
            except (OSError, ValueError, mavutil.mavlink.MAVError):
                self.send_errors += 1
                return False
            self.sent += 1
            return True

    def heartbeat(self) -> bool:
        return self.send('heartbeat', mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                         mavlink.MAV_STATE_ACTIVE)

    def rc_override(self, fields: list[int]) -> bool:
        return self.send('rc_channels_override', self.settings.target_system, 1, *fields)

    def param_read(self, name: str) -> bool:
        return self.send('param_request_read', self.settings.target_system, 1,
                         name.encode('ascii'), -1)

    def param_set(self, name: str, value: float) -> bool:
        return self.send('param_set', self.settings.target_system, 1, name.encode('ascii'),
                         float(value), mavlink.MAV_PARAM_TYPE_INT8)

    def message_interval(self, message_id: int, rate: float) -> bool:
        return self.send('command_long', self.settings.target_system, 1,
                         mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, message_id,
                         1e6 / rate, 0, 0, 0, 0, 0)

    def receive(self, timeout: float, wake=None) -> list:
        """The vehicle's messages that arrive within ``timeout`` s (the first wait only);
        ``wake``: a socket whose readiness ends the wait early (drained here)."""
        fd = getattr(self.conn, 'fd', None)
        if fd is not None:
            try:
                ready, _, _ = select.select([fd] + ([wake] if wake else []), [], [], timeout)
                if wake is not None and wake in ready:
                    try:
                        wake.recv(4096)
                    except BlockingIOError:
                        pass
                    ready.remove(wake)
            except (OSError, ValueError):
                time.sleep(timeout)
                return []
            if not ready:
                return []
        else:
            time.sleep(timeout)
        out = []
        for _ in range(1000):  # bounded: a flood cannot hold the loop
            try:
                msg = self.conn.recv_msg()
            except (OSError, ValueError, IndexError, TypeError, UnicodeDecodeError,
                    struct.error, mavutil.mavlink.MAVError):
                self.bad_data += 1
                continue
            if msg is None:
                break
            kind = msg.get_type()
            if kind == 'BAD_DATA':
                self.bad_data += 1
                continue
            if msg.get_srcSystem() != self.settings.target_system:
                self.foreign += 1
                continue
            self.received += 1
            out.append(msg)
        return out

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass
