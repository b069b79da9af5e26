"""The autopilot's telemetry as values: battery, output pulses, ESC shaft speeds.

MAVLink's "unknown" markers become None (SYS_STATUS voltage UINT16_MAX, current -1;
BATTERY_STATUS cells UINT16_MAX, remaining -1); ArduPilot reports ESC rpm as mechanical rpm
(the ESC's eRPM divided by its motor-pole parameter), here in rad/s. No rclpy import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

UINT16_MAX = 65535
RPM_TO_RAD_S = 2.0 * math.pi / 60.0
# ESC_TELEMETRY_1_TO_4 reports ESCs 1-4, _5_TO_8 5-8 (the outputs' order)
ESC_MESSAGES = {'ESC_TELEMETRY_1_TO_4': 1, 'ESC_TELEMETRY_5_TO_8': 5,
                'ESC_TELEMETRY_9_TO_12': 9, 'ESC_TELEMETRY_13_TO_16': 13}


@dataclass(frozen=True)
class Battery:
    voltage: float  # V
    current: float | None  # A, positive discharging
    percentage: float | None  # 0..1
    cells: tuple[float, ...]  # V


def _cells(voltages) -> tuple[float, ...]:
    return tuple(v / 1000.0 for v in voltages if v not in (UINT16_MAX, 0))


def battery_from_sys_status(msg, previous: Battery | None = None) -> Battery | None:
    """SYS_STATUS's battery; the cells (and what it lacks) kept from ``previous``."""
    if msg.voltage_battery in (UINT16_MAX, 0):
        return None
    current = None if msg.current_battery < 0 else msg.current_battery / 100.0
    remaining = None if msg.battery_remaining < 0 else msg.battery_remaining / 100.0
    if previous is not None:
        current = previous.current if current is None else current
        remaining = previous.percentage if remaining is None else remaining
    return Battery(msg.voltage_battery / 1000.0, current, remaining,
                   previous.cells if previous is not None else ())


def merge_battery_status(base: Battery | None, msg) -> Battery | None:
    """BATTERY_STATUS (cells, current, remaining) on top of the SYS_STATUS voltage; its
    own cells' sum where there is no SYS_STATUS yet."""
    if getattr(msg, 'id', 0) != 0:  # the first battery only
        return base
    cells = _cells(list(msg.voltages) + list(getattr(msg, 'voltages_ext', []) or []))
    current = None if msg.current_battery < 0 else msg.current_battery / 100.0
    remaining = None if msg.battery_remaining < 0 else msg.battery_remaining / 100.0
    if base is None:
        if not cells:
            return None
        base = Battery(sum(cells), None, None, ())
    return Battery(base.voltage, current if current is not None else base.current,
                   remaining if remaining is not None else base.percentage,
                   cells or base.cells)


def servo_outputs(msg) -> dict[int, int]:
    """SERVO_OUTPUT_RAW -> {output: pulse us} (port 1 is outputs 9-16); 0 = not output."""
    first = 8 * getattr(msg, 'port', 0) + 1
    out = {}
    for i in range(16):
        value = getattr(msg, f'servo{i + 1}_raw', None)
        if value:
            channel = first + i if i < 8 or first == 1 else None
            if channel is not None and channel <= 16:
                out[channel] = int(value)
    return out


def esc_speeds(msg) -> dict[int, float]:
    """ESC_TELEMETRY_x_TO_y -> {output: shaft speed rad/s}; an ESC that never reported
    (count 0) is left out."""
    first = ESC_MESSAGES[msg.get_type()]
    out = {}
    for i, (rpm, count) in enumerate(zip(msg.rpm, msg.count)):
        if count:
            out[first + i] = rpm * RPM_TO_RAD_S
    return out
