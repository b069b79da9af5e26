"""From ``cmd_pwm`` to the fields of RC_CHANNELS_OVERRIDE: the command check, the interlock
and the packing with MAVLink's per-range "no change" and "release" values.

RC_CHANNELS_OVERRIDE has 18 channel fields. Channels 1-8: UINT16_MAX means no change and 0
releases the channel to the RC radio; channels 9-18: 0 or UINT16_MAX mean no change and
UINT16_MAX - 1 releases (the MAVLink message definition). No rclpy import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from .settings import Output

FIELDS = 18
NO_CHANGE = 65535
RELEASE_LOW = 0  # channels 1-8
RELEASE_HIGH = 65534  # channels 9-18


def release_value(channel: int) -> int:
    return RELEASE_LOW if channel <= 8 else RELEASE_HIGH


def override_fields(pulses: dict[int, int]) -> list[int]:
    """The 18 fields that set these channels (1-based) and leave the others unchanged."""
    fields = [NO_CHANGE] * FIELDS
    for channel, pulse in pulses.items():
        fields[channel - 1] = pulse
    return fields


def release_fields(channels: Sequence[int]) -> list[int]:
    """The 18 fields that release these channels and leave the others unchanged."""
    fields = [NO_CHANGE] * FIELDS
    for channel in channels:
        fields[channel - 1] = release_value(channel)
    return fields


@dataclass(frozen=True)
class Command:
    """An accepted cmd_pwm: whole pulses per channel and when it arrived (monotonic s)."""

    pulses: dict[int, int]
    received: float


class CommandCheck:
    """cmd_pwm (names, effort in us) -> a Command, or why it is rejected."""

    def __init__(self, outputs: Sequence[Output], known_names: Sequence[str]):
        self.outputs = {o.name: o for o in outputs}
        self.known = set(known_names)

    def check(self, names: Sequence[str], values: Sequence[float],
              received: float) -> Command | str:
        if len(names) != len(values):
            return f'{len(names)} names but {len(values)} effort values'
        if len(set(names)) != len(names):
            return 'duplicated thruster names'
        unknown = [n for n in names if n not in self.known]
        if unknown:
            return f'unknown thruster name(s): {", ".join(unknown[:4])}'
        given = dict(zip(names, values))
        missing = [n for n in self.outputs if n not in given]
        if missing:
            return f'no pulse for driven thruster(s): {", ".join(missing[:4])}'
        pulses = {}
        for name, output in self.outputs.items():
            value = given[name]
            if not output.admits(value):
                shown = f'{value:.6g}' if math.isfinite(value) else str(value)
                return (f"pulse of '{name}' is {shown} us, outside its pwm range "
                        f'{output.pwm_low:g}..{output.pwm_high:g} us')
            pulses[output.channel] = output.pulse(value)
        return Command(pulses, received)


# What the interlock lets through, for /diagnostics
COMMANDS = 'commands'
NEUTRAL_DISARMED = 'neutral: vehicle disarmed'
NEUTRAL_STALE = 'neutral: no fresh cmd_pwm'
NEUTRAL_REARMED = 'neutral: armed again, waiting for a cmd_pwm newer than the arming'
NEUTRAL_RELINKED = 'neutral: link back, waiting for a cmd_pwm newer than its return'
NEUTRAL_LINK = 'neutral: no link to the vehicle'


class Interlock:
    """Which pulses go out: the command, or neutral.

    Neutral while the link is down; with ``require_armed``, while the vehicle reports
    disarmed (passthrough outputs spin the thrusters even then) and, once it arms, until a
    command arrives that is newer than the arming; after a link loss, until a command newer
    than the link's return; always for a command older than ``command_timeout``.
    """

    def __init__(self, outputs: Sequence[Output], require_armed: bool, command_timeout: float):
        self.neutral = {o.channel: o.neutral for o in outputs}
        self.require_armed = require_armed
        self.command_timeout = command_timeout
        self.armed = False
        self.link_up = False
        self._gate = 0.0  # commands received before this are not used
        self._gate_reason = NEUTRAL_STALE

    def update(self, now: float, link_up: bool, armed: bool) -> None:
        if link_up and not self.link_up:
            self._gate, self._gate_reason = now, NEUTRAL_RELINKED
        if armed and not self.armed and self.require_armed:
            self._gate, self._gate_reason = now, NEUTRAL_REARMED
        self.link_up, self.armed = link_up, armed

    def decide(self, now: float, command: Command | None) -> tuple[dict[int, int], str]:
        """(pulses per channel, why): the command's or neutral."""
        if not self.link_up:
            return self.neutral, NEUTRAL_LINK
        if self.require_armed and not self.armed:
            return self.neutral, NEUTRAL_DISARMED
        if command is None or now - command.received > self.command_timeout:
            return self.neutral, NEUTRAL_STALE
        if command.received < self._gate:
            return self.neutral, self._gate_reason
        return command.pulses, COMMANDS
